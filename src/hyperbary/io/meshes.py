"""Triangle mesh files: reading OBJ, OFF, PLY and STL, writing OBJ with
texture coordinates.

Nothing here checks topology: see :func:`hyperbary.mesh.validated_disk_mesh`.

OBJ and OFF are parsed here, vectorized (a regular expression picks the
``v``/``f`` lines, numpy parses the numbers and counts the tokens of each
line), not by trimesh: trimesh 5.2 (``process=False``, ``maintain_order=True``)
reads triangle files identically, but it splits a quad ``a b c d`` into
``(a b c), (c d a)`` instead of the fan ``(a b c), (a c d)``, regroups the
faces of an OFF file by polygon size, and without ``maintain_order`` drops
unreferenced vertices.  Measured side by side (best of 3, one loaded 2-core
machine): a 1e6-vertex OBJ in 8.0 s here, 8.4 s with trimesh, 18.5 s with the
former line-by-line parser; beetle.off (2e4 vertices) in 0.10 s, 0.25 s and
0.27 s.
"""

from __future__ import annotations

import io
import re
import warnings
from pathlib import Path

import numpy as np

from .._validate import as_float_array
from .atomic import atomic_output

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
    if path.is_dir():
        raise IsADirectoryError(f"mesh file {path} is a folder, not a file")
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


# ASCII whitespace, as bytes.split() sees it
_SPACE = np.zeros(256, dtype=bool)
_SPACE[[9, 10, 11, 12, 13, 32]] = True
_V_LINES = re.compile(rb"^[ \t]*v[ \t]([^\n]*)", re.M)       # "v" then any blank (a tab too)
_F_LINES = re.compile(rb"^[ \t]*f[ \t]([^\n]*)", re.M)
_SLASH_TAILS = re.compile(rb"/[^ \t\r\n\x0b\x0c]*")
_COMMENTS = re.compile(rb"#[^\n]*")


def _tokens_per_line(text):
    """How many whitespace-separated tokens each line of ``text`` (bytes)
    has, vectorized over the bytes."""
    buf = np.frombuffer(text + b" ", dtype=np.uint8)      # the sentinel keeps every line start in range
    space = _SPACE[buf]
    start = ~space
    start[1:] &= space[:-1]
    line_start = np.r_[0, np.flatnonzero(buf == 10) + 1]
    return np.add.reduceat(start.view(np.int8), line_start, dtype=np.int64)


def _numbers(text, ntok, dtype):
    """All the tokens of ``text`` (bytes) as numbers, by numpy's C parser.
    ValueError naming the first token that is not a number."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)   # numpy's notice of a stop
            values = np.fromstring(text, dtype=dtype, sep=" ")
    except ValueError:
        values = None
    if values is None or len(values) != ntok:
        _first_bad(text.split(), dtype)
    return values


def _first_bad(tokens, dtype):
    """Raise Python's own message for the first token that is not a number
    (only on the error path, so a loop over the tokens is fine)."""
    parse = int if np.issubdtype(dtype, np.integer) else float
    for t in tokens:
        parse(t.decode("ascii", "replace"))
    raise ValueError("a token is not a number")


def _first3(values, count, first, name):
    """Rows of the first three numbers of each line."""
    if np.any(count < 3):
        raise ValueError(f"{name}: every vertex needs 3 coordinates")
    return values[first[:, None] + np.arange(3)]


def _fans(idx, size, first, name):
    """Triangle fans ``(p0, pj, pj+1)`` of the polygons ``idx[first[k]:first[k] + size[k]]``,
    in the order of the polygons."""
    if np.any(size < 3):
        bad = int(np.flatnonzero(size < 3)[0])
        raise ValueError(f"{name}: face {bad} has {size[bad]} vertices; faces need at least 3")
    ntri = size - 2
    poly = np.repeat(np.arange(len(size)), ntri)
    j = np.arange(int(ntri.sum())) - np.repeat(np.cumsum(ntri) - ntri, ntri) + 1
    base = first[poly]
    return np.column_stack([idx[base], idx[base + j], idx[base + j + 1]])


def _read_obj(path):
    name = str(path)
    data = path.read_bytes()
    vtext = b"\n".join(_V_LINES.findall(data))
    ftext = b"\n".join(_F_LINES.findall(data))
    if not vtext.strip():
        raise ValueError(f"{name}: no vertices ('v' lines) found")
    if not ftext.strip():
        raise ValueError(f"{name}: no faces ('f' lines) found")
    count = _tokens_per_line(vtext)
    try:
        values = _numbers(vtext, int(count.sum()), np.float64)
    except ValueError as exc:
        raise ValueError(f"{name}: could not read the vertex coordinates ({exc})") from None
    V = _first3(values, count, np.cumsum(count) - count, name)
    n = len(V)
    ftext = _SLASH_TAILS.sub(b"", ftext)                      # "7/3/1" -> "7"
    size = _tokens_per_line(ftext)
    try:
        idx = _numbers(ftext, int(size.sum()), np.int64)
    except ValueError as exc:
        raise ValueError(f"{name}: could not read a face ({exc})") from None
    F = _fans(idx, size, np.cumsum(size) - size, name)
    if np.any(F == 0):
        raise ValueError(f"{name}: OBJ vertex indices start at 1; found index 0")
    F = np.where(F > 0, F - 1, n + F)  # negative indices count from the end
    return V, F


def _read_off(path):
    name = str(path)
    text = _COMMENTS.sub(b"", path.read_bytes())
    tok = np.array(text.split())         # mixed ints and floats: parsed per part below
    if len(tok) == 0:
        raise ValueError(f"{name}: not an OFF file (the first line must be 'OFF')")
    count = _tokens_per_line(text)
    count = count[count > 0]                                  # the non-empty lines
    first = np.cumsum(count) - count
    head0 = tok[0].decode("ascii", "replace").upper()
    if not (head0.endswith("OFF") or head0.startswith("OFF")):
        raise ValueError(f"{name}: not an OFF file (the first line must be 'OFF')")
    if count[0] > 1:  # "OFF n m e" on one line
        counts, body = tok[1:count[0]], 1
    else:
        counts, body = tok[first[1]:first[1] + count[1]] if len(count) > 1 else tok[:0], 2
    try:
        nv, nf = int(counts[0]), int(counts[1])
    except (ValueError, IndexError):
        raise ValueError(f"{name}: the OFF header must give the vertex and face counts") from None
    nbody = max(len(count) - body, 0)
    if nbody < nv + nf:
        raise ValueError(f"{name}: the header announces {nv} vertices and {nf} faces, "
                         f"but the file has only {nbody} data lines")
    vl = slice(body, body + nv)
    try:
        V = _first3(tok, count[vl], first[vl], name)
        try:
            V = V.astype(np.float64)
        except ValueError:
            _first_bad(V.reshape(-1).tolist(), np.float64)
    except ValueError as exc:
        raise ValueError(f"{name}: could not read the vertex coordinates ({exc})") from None
    fl = slice(body + nv, body + nv + nf)
    fcount, ffirst = count[fl], first[fl]
    try:
        size = tok[ffirst]
        try:
            size = size.astype(np.int64)
        except ValueError:
            _first_bad(size.tolist(), np.int64)
        if np.any(size > fcount - 1):
            bad = int(np.flatnonzero(size > fcount - 1)[0])
            raise ValueError(f"face {bad} announces {size[bad]} vertices but lists {fcount[bad] - 1}")
        # the indices of all faces, in order (a face's trailing colour values are skipped)
        keep = np.repeat(ffirst + 1, size) + np.arange(int(size.sum())) - np.repeat(np.cumsum(size) - size, size)
        idx = tok[keep]
        try:
            idx = idx.astype(np.int64)
        except ValueError:
            _first_bad(idx.tolist(), np.int64)
    except ValueError as exc:
        raise ValueError(f"{name}: could not read a face ({exc})") from None
    return V, _fans(idx, size, np.cumsum(size) - size, name)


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


def write_obj(path, V, F, UV=None, faces_uv=None):
    """Write a mesh as OBJ: positions ``V``, faces ``F`` and, if given,
    texture coordinates ``UV`` as ``vt`` lines (faces as ``f v/vt``).

    Vertices no face uses keep their ``v`` line; rows of ``UV`` that are
    NaN (unreferenced vertices) get no ``vt`` line.  With ``faces_uv``, the
    texture coordinates are a table of their own (a layout with seams: one
    ``vt`` per row of ``UV``) and corner ``(f, c)`` uses ``UV[faces_uv[f, c]]``.

    Parameters
    ----------
    path : str or path-like
    V : array_like, shape (n, 3)
    F : array_like, shape (m, 3), int
    UV : array_like, shape (n, 2), or (k, 2) with ``faces_uv``, optional
    faces_uv : array_like, shape (m, 3), int, optional
        Indices into ``UV`` per face corner, in the order of ``F``.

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
    V = as_float_array(V, "V", finite=False)
    if V.ndim != 2 or V.shape[1] not in (2, 3):
        raise ValueError(f"V must have shape (n, 3); got {V.shape}")
    if not np.isfinite(V).all():
        raise ValueError(f"V has {int((~np.isfinite(V).all(axis=1)).sum())} row(s) with NaN or infinite "
                         f"positions; an OBJ 'v' line needs finite numbers")
    if V.shape[1] == 2:
        V = np.column_stack([V, np.zeros(len(V))])
    F = _face_indices(F, len(V))
    parts = ["# written by hyperbary\n", _rows(V, "v %.17g %.17g %.17g")]
    if UV is None:
        parts.append(_rows(F + 1, "f %d %d %d"))
    elif faces_uv is not None:
        UV = np.asarray(UV, dtype=np.float64)
        T = np.asarray(faces_uv)
        if not np.issubdtype(T.dtype, np.integer) or T.shape != F.shape:
            raise ValueError(f"faces_uv must be integer indices of shape {F.shape}; got {T.dtype} {T.shape}")
        if UV.ndim != 2 or UV.shape[1] != 2 or not np.all(np.isfinite(UV)):
            raise ValueError(f"UV must be finite, of shape (k, 2); got shape {UV.shape}")
        if T.size and (T.min() < 0 or T.max() >= len(UV)):
            raise ValueError(f"faces_uv has indices outside 0..{len(UV) - 1}")
        parts.append(_rows(UV, "vt %.17g %.17g"))
        cols = np.stack([F + 1, T.astype(np.int64) + 1], axis=-1).reshape(len(F), 6)
        parts.append(_rows(cols, "f %d/%d %d/%d %d/%d"))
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
    text = "".join(parts)
    with atomic_output(path) as tmp:           # never a half-written file
        tmp.write_text(text)
    return path


def _face_indices(F, n):
    """``F`` as (m, 3) int64 indices into ``n`` vertices; integers only (no truncated floats)."""
    if isinstance(F, (str, bytes)) or F is None:
        raise TypeError(f"F must be an array of integer vertex indices; got {type(F).__name__}")
    a = np.asarray(F)
    if a.dtype == bool or not (np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)):
        raise TypeError(f"F must be an array of integer vertex indices; got dtype {a.dtype}")
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"F must have shape (m, 3); got {a.shape}")
    if np.issubdtype(a.dtype, np.floating):
        if not (np.isfinite(a).all() and (a == np.round(a)).all()):
            raise ValueError("F must hold whole-number vertex indices; got fractional or non-finite values")
    a = a.astype(np.int64)
    if a.size and (a.min() < 0 or a.max() >= n):
        raise ValueError(f"F must index the {n} vertices (0 <= index < {n}); got indices from {a.min()} to {a.max()}")
    return a


def _rows(A, fmt):
    """Format each row of ``A`` as one line (numpy's C-level formatter)."""
    buf = io.StringIO()
    if len(A):
        np.savetxt(buf, A, fmt=fmt)
    return buf.getvalue()
