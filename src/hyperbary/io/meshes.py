"""Triangle mesh files: reading OBJ, OFF, PLY and STL, writing OBJ with
texture coordinates.

Nothing here checks topology: see :func:`hyperbary.mesh.validated_disk_mesh`.

OBJ and OFF are parsed here, not by trimesh: trimesh (5.2, ``process=False``,
``maintain_order=True``) reads triangle files identically and about twice as
fast on a 1e6-vertex OBJ, but it splits a quad ``a b c d`` into ``(a b c),
(c d a)`` instead of the fan ``(a b c), (a c d)``, regroups the faces of an
OFF file by polygon size, and without ``maintain_order`` drops unreferenced
vertices: the indices of the result would no longer be the file's.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

__all__ = ["MESH_SUFFIXES", "read_mesh", "write_obj"]

#: File suffixes :func:`read_mesh` reads.
MESH_SUFFIXES = (".obj", ".off", ".ply", ".stl")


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
    buf = io.StringIO()
    if len(A):
        np.savetxt(buf, A, fmt=fmt)
    return buf.getvalue()
