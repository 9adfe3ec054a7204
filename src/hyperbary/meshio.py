"""Triangle meshes: reading (OBJ, OFF, PLY, STL), writing OBJ with texture
coordinates, and the checks that make a mesh a valid topological disk.

A parameterization needs a *disk-like* mesh: one connected, edge- and
vertex-manifold, consistently oriented surface with exactly one boundary loop
and Euler characteristic 1.  :func:`validated_disk_mesh` refuses everything
else with a message that says what it found.  Vertices that no face uses are
not an error: they are ignored and listed in :attr:`DiskMesh.unreferenced`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

__all__ = ["DiskMesh", "read_mesh", "write_obj", "validated_disk_mesh", "checked_faces"]

MESH_SUFFIXES = (".obj", ".off", ".ply", ".stl")


# --------------------------------------------------------------------------
# Reading and writing

def read_mesh(path):
    """Read a triangle mesh from an OBJ, OFF, PLY or STL file.

    OBJ and OFF are parsed here, keeping the file's vertex order and every
    vertex (also the unreferenced ones); polygons are split into triangle
    fans.  PLY and STL go through trimesh without processing; the triangle
    soup of an STL file is welded at exactly equal positions.  Nothing is
    validated beyond the file's syntax: see :func:`validated_disk_mesh`.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    V : ndarray, shape (n, 3), float64
    F : ndarray, shape (m, 3), int64
        May hold out-of-range or repeated indices if the file does.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp(); p = os.path.join(d, "t.obj")
    >>> _ = open(p, "w").write("v 0 0 0\\nv 1 0 0\\nv 0 1 0\\nf 1/1 2/2 3/3\\n")
    >>> V, F = read_mesh(p)
    >>> V.shape, F.tolist()
    ((3, 3), [[0, 1, 2]])
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"mesh file {path} does not exist")
    suffix = path.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise ValueError(f"mesh file {path} must end in one of {', '.join(MESH_SUFFIXES)}; got {suffix!r}")
    if suffix == ".obj":
        return _read_obj(path)
    if suffix == ".off":
        return _read_off(path)
    return _read_trimesh(path, suffix)


def _fan_triangles(polys, name):
    """Split polygons (lists of indices) into triangle fans, grouped by size."""
    sizes = np.fromiter((len(p) for p in polys), dtype=np.int64, count=len(polys))
    if np.any(sizes < 3):
        bad = int(np.flatnonzero(sizes < 3)[0])
        raise ValueError(f"{name}: face {bad} has {sizes[bad]} vertices; faces need at least 3")
    tris = []
    for k in np.unique(sizes):  # one pass per polygon size, not per face
        idx = np.flatnonzero(sizes == k)
        P = np.array([polys[i] for i in idx], dtype=np.int64)
        fan = np.stack([np.repeat(P[:, :1], k - 2, axis=1), P[:, 1:-1], P[:, 2:]], axis=-1)
        tris.append((idx, fan.reshape(-1, 3)))
    order = np.argsort(np.concatenate([np.repeat(i, (sizes[i] - 2)) for i, _ in tris]), kind="stable")
    return np.concatenate([t for _, t in tris])[order]


def _floats(lines, name, what):
    try:
        rows = [line.split()[:3] for line in lines]
        V = np.array(rows, dtype=np.float64)
    except ValueError as exc:
        raise ValueError(f"{name}: could not read the {what} coordinates ({exc})") from None
    if V.ndim != 2 or V.shape[1] != 3:
        raise ValueError(f"{name}: every vertex needs 3 coordinates")
    return V


def _read_obj(path):
    name = str(path)
    text = path.read_text(errors="replace")
    vlines, flines = [], []
    for line in text.splitlines():  # parsing a text file, line by line
        if line.startswith("v "):
            vlines.append(line[2:])
        elif line.startswith("f "):
            flines.append(line[2:])
    if not vlines:
        raise ValueError(f"{name}: no vertices ('v' lines) found")
    if not flines:
        raise ValueError(f"{name}: no faces ('f' lines) found")
    V = _floats(vlines, name, "vertex")
    n = len(V)
    try:
        polys = [[int(tok.split("/")[0]) for tok in fl.split()] for fl in flines]
    except ValueError as exc:
        raise ValueError(f"{name}: could not read a face ({exc})") from None
    F = _fan_triangles(polys, name)
    if np.any(F == 0):
        raise ValueError(f"{name}: OBJ vertex indices start at 1; found index 0")
    F = np.where(F > 0, F - 1, n + F)  # negative indices count from the end
    return V, F


def _read_off(path):
    name = str(path)
    text = path.read_text(errors="replace")
    lines = [ln.split("#", 1)[0].strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln]
    if not lines or not lines[0].upper().endswith("OFF") and not lines[0].upper().startswith("OFF"):
        raise ValueError(f"{name}: not an OFF file (the first line must be 'OFF')")
    head = lines[0].split()
    if len(head) > 1:  # "OFF n m e" on one line
        counts, body = head[1:], lines[1:]
    else:
        counts, body = lines[1].split(), lines[2:]
    try:
        nv, nf = int(counts[0]), int(counts[1])
    except (ValueError, IndexError):
        raise ValueError(f"{name}: the OFF header must give the vertex and face counts") from None
    if len(body) < nv + nf:
        raise ValueError(f"{name}: the header announces {nv} vertices and {nf} faces, "
                         f"but the file has only {len(body)} data lines")
    V = _floats(body[:nv], name, "vertex")
    try:
        rows = [ln.split() for ln in body[nv:nv + nf]]
        polys = [[int(x) for x in r[1:1 + int(r[0])]] for r in rows]
    except (ValueError, IndexError) as exc:
        raise ValueError(f"{name}: could not read a face ({exc})") from None
    return V, _fan_triangles(polys, name)


def _read_trimesh(path, suffix):
    import trimesh

    try:
        mesh = trimesh.load(str(path), process=False, force="mesh")
    except Exception as exc:  # trimesh raises many kinds
        raise ValueError(f"{path}: could not read the mesh ({exc})") from None
    V = np.asarray(mesh.vertices, dtype=np.float64)
    F = np.asarray(mesh.faces, dtype=np.int64)
    if suffix == ".stl" and len(V):
        # an STL file is a triangle soup: weld exactly equal positions
        V, inv = np.unique(V, axis=0, return_inverse=True)
        F = inv.reshape(-1)[F]
    if F.ndim != 2 or F.shape[1:] != (3,) or len(F) == 0:
        raise ValueError(f"{path}: no triangle faces found")
    return V, F


def write_obj(path, V, F, UV=None):
    """Write a mesh as OBJ: positions ``V``, faces ``F`` and, if given,
    texture coordinates ``UV`` as ``vt`` lines (faces as ``f v/vt``).

    Vertices no face uses keep their ``v`` line; rows of ``UV`` that are
    NaN (unreferenced vertices) get no ``vt`` line.

    Parameters
    ----------
    path : str or path-like
    V : array_like, shape (n, 3)
    F : array_like, shape (m, 3), int
    UV : array_like, shape (n, 2), optional

    Returns
    -------
    pathlib.Path

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "t.obj")
    >>> _ = write_obj(p, np.eye(3), [[0, 1, 2]], UV=[[0, 0], [.5, 0], [0, .5]])
    >>> open(p).read().count("vt ")
    3
    """
    path = Path(path)
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    if V.ndim != 2 or V.shape[1] not in (2, 3):
        raise ValueError(f"V must have shape (n, 3); got {V.shape}")
    if V.shape[1] == 2:
        V = np.column_stack([V, np.zeros(len(V))])
    if F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"F must have shape (m, 3); got {F.shape}")
    parts = ["# written by hyperbary\n", _rows(V, "v %.17g %.17g %.17g")]
    if UV is None:
        parts.append(_rows(F + 1, "f %d %d %d"))
    else:
        UV = np.asarray(UV, dtype=np.float64)
        if UV.shape != (len(V), 2):
            raise ValueError(f"UV must have shape ({len(V)}, 2), one row per vertex; got {UV.shape}")
        has = np.all(np.isfinite(UV), axis=1)
        if not np.all(has[F]):
            raise ValueError("UV has NaN rows for vertices that faces use")
        vt_index = np.cumsum(has)  # 1-based index of each vertex's vt line
        parts.append(_rows(UV[has], "vt %.17g %.17g"))
        cols = np.stack([F + 1, vt_index[F]], axis=-1).reshape(len(F), 6)
        parts.append(_rows(cols, "f %d/%d %d/%d %d/%d"))
    path.write_text("".join(parts))
    return path


def _rows(A, fmt):
    """Format each row of ``A`` as one line (numpy's C-level formatter)."""
    import io

    buf = io.StringIO()
    if len(A):
        np.savetxt(buf, A, fmt=fmt)
    return buf.getvalue()


# --------------------------------------------------------------------------
# Validation

@dataclass(frozen=True)
class DiskMesh:
    """A triangle mesh checked to be a topological disk.

    Attributes
    ----------
    V : ndarray, shape (n, 3), float64
    F : ndarray, shape (m, 3), int64
    loop : ndarray, shape (L,), int64
        The boundary vertices in order, the mesh on the left of the loop
        (counterclockwise when the faces are).
    interior : ndarray, shape (k,), int64
        The referenced vertices that are not on the boundary.
    unreferenced : ndarray, shape (r,), int64
        Vertices that no face uses (ignored).
    twin : ndarray, shape (3 m,), int64
        Half-edge ``h = 3 f + c`` runs from ``F[f, c]`` to ``F[f, (c + 1) % 3]``;
        ``twin[h]`` is the opposite half-edge, -1 on the boundary.
    """

    V: np.ndarray
    F: np.ndarray
    loop: np.ndarray
    interior: np.ndarray
    unreferenced: np.ndarray
    twin: np.ndarray

    @property
    def n(self):
        return len(self.V)


def checked_faces(F, n=None, name="F"):
    """``F`` as an int64 array of shape (m, 3), with every index in
    ``range(n)`` and no face repeating an index, or a ValueError/TypeError
    saying what was found.

    Parameters
    ----------
    F : array_like, shape (m, 3), int
    n : int, optional
        Number of vertices; without it only negative indices are refused.

    Returns
    -------
    ndarray, shape (m, 3), int64

    Examples
    --------
    >>> checked_faces([[0, 1, 2]], n=3).dtype
    dtype('int64')
    >>> checked_faces([[0, 1, 1]], n=3)
    Traceback (most recent call last):
    ...
    ValueError: F has 1 face(s) with a repeated vertex index (first: face 0 = [0, 1, 1])
    """
    if isinstance(F, (str, bytes)) or F is None:
        raise TypeError(f"{name} must be an integer array of shape (m, 3); got {type(F).__name__}")
    F = np.asarray(F)
    if F.size == 0:
        raise ValueError(f"{name} has no faces; expected an integer array of shape (m, 3), m >= 1")
    if not np.issubdtype(F.dtype, np.integer) or F.dtype == bool:
        raise TypeError(f"{name} must be an integer array of vertex indices; got dtype {F.dtype}")
    if F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"{name} must have shape (m, 3) (triangles); got shape {F.shape}")
    F = F.astype(np.int64, copy=False)
    lo, hi = int(F.min()), int(F.max())
    if lo < 0 or (n is not None and hi >= n):
        bad = (F < 0) | (F >= (n if n is not None else np.iinfo(np.int64).max))
        rows = np.flatnonzero(bad.any(axis=1))
        rng = f"0..{n - 1}" if n is not None else ">= 0"
        raise ValueError(
            f"{name} has {len(rows)} face(s) with vertex indices out of range (expected {rng}"
            f"{f' for {n} vertices' if n is not None else ''}; found {lo}..{hi}; "
            f"first: face {rows[0]} = {F[rows[0]].tolist()})")
    rep = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])
    if np.any(rep):
        rows = np.flatnonzero(rep)
        raise ValueError(f"{name} has {len(rows)} face(s) with a repeated vertex index "
                         f"(first: face {rows[0]} = {F[rows[0]].tolist()})")
    return F


def _checked_vertices(V):
    if isinstance(V, (str, bytes)) or V is None:
        raise TypeError(f"V must be a float array of shape (n, 3); got {type(V).__name__}")
    try:
        V = np.asarray(V)
    except Exception as exc:
        raise ValueError(f"V must be a rectangular array of numbers ({exc})") from None
    if V.dtype == object or not (np.issubdtype(V.dtype, np.number)) or np.iscomplexobj(V):
        raise TypeError(f"V must be an array of real numbers; got dtype {V.dtype}")
    if V.ndim != 2 or V.shape[1] not in (2, 3):
        raise ValueError(f"V must have shape (n, 3) (or (n, 2) for a planar mesh); got shape {V.shape}")
    V = V.astype(np.float64, copy=False)
    if V.shape[1] == 2:
        V = np.column_stack([V, np.zeros(len(V))])
    bad = ~np.all(np.isfinite(V), axis=1)
    if np.any(bad):
        rows = np.flatnonzero(bad)
        raise ValueError(f"V has {len(rows)} vertex(es) with NaN or infinite coordinates "
                         f"(first: vertex {rows[0]} = {V[rows[0]].tolist()})")
    return V


def _edge_name(n, key):
    return f"({int(key // n)}, {int(key % n)})"


def _next_half_edges(m):
    """``nxt[h]``: the half-edge after ``h = 3 f + c`` in its face, for all ``3 m``
    half-edges (a table: gathers are much cheaper than ``%`` on int64)."""
    return np.arange(3 * m, dtype=np.int64) + np.tile(np.array([1, 1, -2], dtype=np.int64), m)


def _weak_components(succ):
    """Weakly connected components of the graph k -> succ[k] (succ = -1: none)."""
    k = len(succ)
    has = succ >= 0
    indptr = np.zeros(k + 1, dtype=np.int64)
    np.cumsum(has, out=indptr[1:])
    G = sp.csr_matrix((np.ones(int(indptr[-1]), dtype=np.int8), succ[has], indptr), shape=(k, k))
    return csgraph.connected_components(G, directed=True, connection="weak")


def _topology(F, n):
    """Check that the (already index-checked) faces form a disk; return
    ``(loop, referenced_mask, twin)``.  Half-edge ``h = 3 f + c`` goes from
    ``F[f, c]`` to ``F[f, (c + 1) % 3]``; ``twin[h]`` is the opposite
    half-edge, -1 on the boundary."""
    m = len(F)
    a = F.reshape(-1)
    b = F[:, [1, 2, 0]].reshape(-1)
    # --- edges: manifold and consistently oriented
    ukey = np.minimum(a, b) * n + np.maximum(a, b)
    order = np.argsort(ukey)
    sk = ukey[order]
    new = np.empty(len(sk), dtype=bool)
    new[0] = True
    np.not_equal(sk[1:], sk[:-1], out=new[1:])
    start = np.flatnonzero(new)
    count = np.diff(np.r_[start, len(sk)])
    if np.any(count > 2):
        bad = np.flatnonzero(count > 2)
        e = sk[start[bad[0]]]
        raise ValueError(
            f"the mesh has {len(bad)} non-manifold edge(s) shared by more than two faces "
            f"(first: edge {_edge_name(n, e)} in {count[bad[0]]} faces); expected a manifold disk")
    pair = start[count == 2]
    h1, h2 = order[pair], order[pair + 1]
    same = a[h1] == a[h2]
    if np.any(same):
        e = ukey[h1[same][0]]
        raise ValueError(
            f"the faces are not consistently oriented: {int(same.sum())} edge(s) are traversed in the "
            f"same direction by both of their faces (first: edge {_edge_name(n, e)}); "
            "expected an oriented disk")
    twin = np.full(3 * m, -1, dtype=np.int64)
    twin[h1], twin[h2] = h2, h1
    # --- vertices: one fan each.  Across the edge h = (i -> j), the corner of h (at i)
    # is linked to the corner at i of the twin's face, i.e. of next(twin(h)).
    has = twin >= 0
    succ = np.where(has, _next_half_edges(m)[twin], -1)   # twin = -1 reads a value that is masked
    nfan, clab = _weak_components(succ)
    fan_vertex = np.empty(nfan, dtype=np.int64)
    fan_vertex[clab] = a
    fans = np.bincount(fan_vertex, minlength=n)
    if np.any(fans > 1):
        bad = np.flatnonzero(fans > 1)
        raise ValueError(
            f"the mesh has {len(bad)} non-manifold vertex(es) where several fans of faces meet "
            f"(first: vertex {bad[0]} with {fans[bad[0]]} fans); expected a manifold disk")
    referenced = fans > 0
    # --- connected components (faces across edges; with one fan per vertex this is
    # also the vertices' connectivity)
    fsucc = np.where(has, np.where(has, twin, 0) // 3, -1).reshape(m, 3)
    indptr = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(has.reshape(m, 3).sum(axis=1), out=indptr[1:])
    G = sp.csr_matrix((np.ones(int(indptr[-1]), dtype=np.int8), fsucc[fsucc >= 0], indptr), shape=(m, m))
    ncomp, flab = csgraph.connected_components(G, directed=True, connection="weak")
    if ncomp > 1:
        vlab = np.empty(n, dtype=np.int64)
        vlab[F.reshape(-1)] = np.repeat(flab, 3)
        sizes = np.bincount(vlab[referenced], minlength=ncomp)
        big = ", ".join(str(s) for s in np.sort(sizes)[::-1][:5])
        raise ValueError(f"the mesh has {ncomp} connected components (vertex counts {big}"
                         f"{', ...' if ncomp > 5 else ''}); expected one disk")
    # --- boundary: with one fan per vertex every boundary vertex has one outgoing
    # boundary half-edge, so the boundary is a union of disjoint loops
    bh = np.flatnonzero(~has)
    if len(bh) == 0:
        raise ValueError("the mesh is closed (it has no boundary edges); a disk-like mesh with one "
                         "boundary loop is needed: cut it open first")
    ba, bb = a[bh], b[bh]
    nxt = np.full(n, -1, dtype=np.int64)
    nxt[ba] = bb
    _, blab = _weak_components(nxt)
    loops, lens = np.unique(blab[ba], return_counts=True)
    if len(loops) > 1:
        big = ", ".join(str(s) for s in np.sort(lens)[::-1][:5])
        raise ValueError(f"the mesh has {len(loops)} boundary loops (of {big}{', ...' if len(loops) > 5 else ''} "
                         "edges); expected exactly one (a disk): fill the holes or cut them together")
    # --- Euler characteristic
    chi = int(referenced.sum()) - len(count) + m
    if chi != 1:
        raise ValueError(f"the mesh is not a topological disk: it has one boundary loop but Euler "
                         f"characteristic {chi} (genus {(1 - chi) / 2:g}); expected 1")
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(nxt >= 0, out=indptr[1:])
    Bg = sp.csr_matrix((np.ones(len(bh), dtype=np.int8), nxt[nxt >= 0], indptr), shape=(n, n))
    loop = csgraph.depth_first_order(Bg, int(ba.min()), directed=True, return_predecessors=False)
    return loop.astype(np.int64), referenced, twin


def validated_disk_mesh(V, F):
    """Check that ``(V, F)`` is a disk-like triangle mesh and return it with
    its boundary loop.

    Refused, each with a message that says what was found: NaN or infinite
    coordinates, faces with indices out of range or repeated, non-manifold
    edges or vertices, inconsistent orientation, several connected
    components, a closed mesh (no boundary), several boundary loops, and
    other topology (Euler characteristic not 1).  Vertices that no face uses
    are allowed and listed in ``unreferenced``.

    Parameters
    ----------
    V : array_like, shape (n, 3) (or (n, 2) for a planar mesh), float
    F : array_like, shape (m, 3), int

    Returns
    -------
    DiskMesh

    Examples
    --------
    >>> V = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]
    >>> validated_disk_mesh(V, [[0, 1, 2], [1, 3, 2]]).loop.tolist()
    [0, 1, 3, 2]
    """
    V = _checked_vertices(V)
    F = checked_faces(F, len(V))
    loop, referenced, twin = _topology(F, len(V))
    on_loop = np.zeros(len(V), dtype=bool)
    on_loop[loop] = True
    interior = np.flatnonzero(referenced & ~on_loop)
    return DiskMesh(V=V, F=F, loop=loop, interior=interior, unreferenced=np.flatnonzero(~referenced),
                    twin=twin)
