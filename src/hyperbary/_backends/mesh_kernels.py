"""Compiled kernels of the mesh checks and of the Tutte system (numba), used when
the backend is numba (:func:`hyperbary.set_backend`) and the mesh is large
(``PARAM_COMPILED_MIN_FACES``); ``None`` from :func:`active` otherwise, and the
callers take their NumPy paths.

* :func:`_py_disk` certifies that faces form a topological disk in a few passes
  over the half-edges (no sort), returning the twins and the boundary loop; it
  only says yes or no: the NumPy :func:`hyperbary.mesh.mesh_topology` says *what*
  is wrong, with the same verdict (see the proof in :func:`_py_disk`).
* :func:`_py_mean_value_system` computes Floater's mean value weights of the
  half-edges leaving interior vertices (the formulas of
  :func:`hyperbary.param.weights.weight_entries`: the corners' tangents once per face,
  :func:`_py_corner_tangents`, then each half-edge's weight, :func:`_py_edge_weight`)
  row by row, straight into the sorted CSR arrays of the Tutte matrix ``I - W_II`` and
  of ``W_IB``; :func:`_py_tutte_csr` assembles those of any weights' entries.
* :func:`_py_tutte_rhs` and :func:`_py_tutte_finish`: the solve's right-hand side, and
  its residual check and placing of the solution (Klein to Poincare) in ``UV``.

Each ``_py_*`` function is plain Python in numba's subset, compiled on first use
(numba's on-disk cache after the first run).  Fresh pages are what a cold call pays
most for here (0.06-2 ms per MB on the benchmark machine, whose host backs memory
lazily), so the kernels write into few, tight arrays.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from .. import _tolerances
from . import get_backend, kernels, numba_module

__all__ = ["MeshKernels", "active", "compiled"]


def _py_disk(F, n, offsets, fill, out, head, twin, seen):
    """Whether the faces ``F`` (m, 3) (checked: indices in range(n), none repeated
    within a face) form a topological disk, and its half-edge structure.

    The arrays after ``n`` are the work space (:func:`_disk`): ``offsets`` (n + 1,)
    zeros, and ``fill`` (n,), ``out``, ``twin`` (3m,) int64, ``head`` (3m,) of an
    integer type that holds ``max(n, m)``, ``seen`` (m,) bool, of any contents.
    ``fill`` is then each vertex's boundary successor, ``head`` the breadth-first queue.

    Returns ``(ok, twin, loop, offsets, out)``: ``twin`` (3m,) as in
    :class:`hyperbary.mesh.DiskMesh`; ``loop`` the boundary loop from its smallest
    vertex, the mesh on its left; ``offsets`` (n + 1,) and ``out`` (3m,): the
    half-edges leaving each vertex ``v`` are ``out[offsets[v]:offsets[v + 1]]``,
    in increasing order.  When ``ok`` is False the other values are meaningless.

    The certificate: (a) no directed half-edge twice and no undirected edge
    with two half-edges the same way or more than two (edge-manifold,
    oriented); (b) at most one boundary half-edge leaves each vertex; (c) the
    boundary half-edges form one cycle; (d) V - E + F = 1 over the referenced
    vertices; (e) the faces are connected across edges.  A disk has all five.
    Conversely, split every vertex into its fans: an oriented surface S with
    sum(fans) vertices, connected by (e), whose boundary is the mesh's (by (b)
    each vertex has at most one open fan), one loop by (c); so chi(S) =
    1 - 2 g <= 1, while chi(S) = chi + sum(fans - 1) >= 1 by (d).  Hence
    every vertex has one fan and g = 0: a disk.
    """
    m = F.shape[0]
    H = 3 * m
    for f in range(m):
        for c in range(3):
            offsets[F[f, c] + 1] += 1
    for v in range(n):
        offsets[v + 1] += offsets[v]
        fill[v] = offsets[v]
    for f in range(m):                           # head[k]: the head of out[k], so the scans read one run
        for c in range(3):
            v = F[f, c]
            k = fill[v]
            out[k] = 3 * f + c
            head[k] = F[f, c + 1] if c < 2 else F[f, 0]
            fill[v] = k + 1
    bnext = fill                                       # the fill cursors are done with
    for v in range(n):
        bnext[v] = -1
    loop = np.empty(0, dtype=np.int64)
    chunk = 4096
    bad = 0
    for ch in _prange((n + chunk - 1) // chunk):       # each vertex writes the twins of its own half-edges
        for a in range(ch * chunk, min(n, (ch + 1) * chunk)):
            for k in range(offsets[a], offsets[a + 1]):
                b = head[k]
                for q in range(k + 1, offsets[a + 1]):     # (a): a -> b twice
                    if head[q] == b:
                        bad += 1
                t = -1
                for q in range(offsets[b], offsets[b + 1]):
                    if head[q] == a:
                        if t >= 0:                         # (a): b -> a twice
                            bad += 1
                        t = out[q]
                twin[out[k]] = t
    if bad:
        return False, twin, loop, offsets, out
    nb = 0
    for h in range(H):
        if twin[h] < 0:
            f = h // 3
            c = h - 3 * f
            a = F[f, c]
            if bnext[a] >= 0:                              # (b)
                return False, twin, loop, offsets, out
            bnext[a] = _head(F, h)
            nb += 1
    nref = 0
    for v in range(n):
        if offsets[v + 1] > offsets[v]:
            nref += 1
    if nb == 0 or nref - (H + nb) // 2 + m != 1:       # (d), and not closed
        return False, twin, loop, offsets, out
    start = 0
    while bnext[start] < 0:
        start += 1
    loop = np.empty(nb, dtype=np.int64)
    v = start
    for s in range(nb):                                # (c)
        if v < 0 or (s > 0 and v == start):
            return False, twin, loop, offsets, out
        loop[s] = v
        v = bnext[v]
    if v != start:
        return False, twin, loop, offsets, out
    # (e): breadth-first over faces; a queue, not a stack, so that the next faces are
    # known ahead and their twins' loads overlap (depth-first waited on each: 3x slower)
    queue = head                                       # the heads are done with
    seen[:] = False
    queue[0] = 0
    seen[0] = True
    first = 0
    count = 1
    while first < count:
        f = queue[first]
        first += 1
        for c in range(3):
            t = twin[3 * f + c]
            if t >= 0:
                g = t // 3
                if not seen[g]:
                    seen[g] = True
                    queue[count] = g
                    count += 1
    return count == m, twin, loop, offsets, out


def _py_corner_tangents(U, F, th):
    """The half-angle tangents of the corners of the faces ``F`` (m, 3) of ``U``
    (n, 3) into ``th`` (3m,): ``th[3 f + c]`` at vertex ``F[f, c]``, as
    ``|d_0 x d_1| / (l_1 l_2 + dot)`` (the statement of
    :func:`hyperbary.param.weights._corner_geometry`, corner by corner).  Returns the
    number of degenerate faces (a cross product that is not > 0)."""
    m = F.shape[0]
    chunk = 4096
    bad = 0
    for ch in _prange((m + chunk - 1) // chunk):
        for f in range(ch * chunk, min(m, (ch + 1) * chunk)):
            p0, p1, p2 = F[f, 0], F[f, 1], F[f, 2]
            ax = U[p1, 0] - U[p0, 0]                   # edge c runs F[f, c] -> F[f, c + 1]
            ay = U[p1, 1] - U[p0, 1]
            az = U[p1, 2] - U[p0, 2]
            bx = U[p2, 0] - U[p1, 0]
            by = U[p2, 1] - U[p1, 1]
            bz = U[p2, 2] - U[p1, 2]
            cx = U[p0, 0] - U[p2, 0]
            cy = U[p0, 1] - U[p2, 1]
            cz = U[p0, 2] - U[p2, 2]
            nx = ay * bz - az * by
            ny = az * bx - ax * bz
            nz = ax * by - ay * bx
            cr = np.sqrt(nx * nx + ny * ny + nz * nz)
            if not cr > 0.0:
                bad += 1
            la = np.sqrt(ax * ax + ay * ay + az * az)
            lb = np.sqrt(bx * bx + by * by + bz * bz)
            lc = np.sqrt(cx * cx + cy * cy + cz * cz)
            th[3 * f] = cr / (la * lc - (ax * cx + ay * cy + az * cz))
            th[3 * f + 1] = cr / (lb * la - (bx * ax + by * ay + bz * az))
            th[3 * f + 2] = cr / (lc * lb - (cx * bx + cy * by + cz * bz))
    return bad


def _py_head(F, h):
    """The vertex the half-edge ``h`` (face ``h // 3``, corner ``h % 3``) points to."""
    f = h // 3
    c = h - 3 * f
    return F[f, c + 1] if c < 2 else F[f, 0]


def _py_edge_weight(U, F, twin, th, h, px, py, pz):
    """The head ``b`` of the half-edge ``h`` (leaving ``v`` at ``(px, py, pz)``) and
    its mean value weight ``tan(a/2) / |v_b - v| + tan(b/2) / |v_b - v|``, from the
    corner tangents ``th`` of its face and of its twin's (:func:`_py_corner_tangents`)."""
    b = _head(F, h)
    g = twin[h]                                    # b -> v; the twin face's corner at v:
    fg = g // 3
    cg = g - 3 * fg
    gv = g + 1 if cg < 2 else 3 * fg              # the half-edge after it
    ux = U[b, 0] - px
    uy = U[b, 1] - py
    uz = U[b, 2] - pz
    lu = np.sqrt(ux * ux + uy * uy + uz * uz)
    return b, th[h] / lu + th[gv] / lu


def _py_mean_value_system(U, F, twin, offsets, out, interior, pos, bpos, th, mp, mi, md, bp, bi, bd):
    """The Tutte system ``M = I - W_II`` (k, k) and ``W_IB`` (k, L) of Floater's mean
    value weights of the half-edges leaving the interior vertices (``interior`` (k,),
    increasing), straight into sorted CSR arrays: what :func:`_py_tutte_csr` makes of
    those weights' entries, to the bit.  Row by row, each row normalised to 1; the
    corner tangents in ``th`` once per face (:func:`_py_corner_tangents`), each
    weight :func:`_py_edge_weight`.

    ``U`` is ``V`` in the unit frame of :func:`hyperbary.param.weights._corner_geometry`,
    whose statement this is, so that both refuse the same degenerate faces.

    ``pos``, ``bpos`` (n,) as in :func:`_py_tutte_csr`; ``th`` (3m,) work space;
    ``mp``, ``bp`` (k + 1,) zeros; ``mi``, ``md`` (at least nnz + k) and ``bi``, ``bd``
    (at least nnz), cut to length by the caller (:func:`_mean_value_system`).
    Returns ``(mp, mi, md, bp, bi, bd, bad, negative)``: ``bad`` True where a face is
    degenerate or a row sums to <= 0 (the caller then lets the NumPy path say which),
    ``negative`` the number of weights < 0.
    """
    k = interior.shape[0]
    chunk = 4096
    if _corner_tangents(U, F, th):
        return mp, mi, md, bp, bi, bd, True, 0
    # row lengths.  An interior vertex's neighbours are interior or on the loop, and
    # its edge to a loop vertex u is an inner edge, so it is also the half-edge u -> v:
    # the boundary entries are counted from the loop's out-lists (few), the rest is the degree
    for u in range(bpos.shape[0]):
        if bpos[u] >= 0:
            for q in range(offsets[u], offsets[u + 1]):
                b = _head(F, out[q])
                if pos[b] >= 0:
                    bp[pos[b] + 1] += 1
    for r in range(k):
        v = interior[r]
        mp[r + 1] = mp[r] + 1 + offsets[v + 1] - offsets[v] - bp[r + 1]
        bp[r + 1] += bp[r]
    bad = 0
    negative = 0
    for ch in _prange((k + chunk - 1) // chunk):
        for r in range(ch * chunk, min(k, (ch + 1) * chunk)):
            v = interior[r]
            px, py, pz = U[v, 0], U[v, 1], U[v, 2]
            p = mp[r]
            mi[p] = r
            md[p] = 1.0
            p += 1
            s = bp[r]
            total = 0.0
            for q in range(offsets[v], offsets[v + 1]):
                b, w = _edge_weight(U, F, twin, th, out[q], px, py, pz)
                total += w
                if w < 0.0:
                    negative += 1
                if pos[b] >= 0:
                    mi[p] = pos[b]
                    md[p] = w
                    p += 1
                elif bpos[b] >= 0:
                    bi[s] = bpos[b]
                    bd[s] = w
                    s += 1
            if not total > 0.0:
                bad += 1
            for p in range(mp[r] + 1, mp[r + 1]):
                md[p] = -(md[p] / total)
            for s in range(bp[r], bp[r + 1]):
                bd[s] /= total
            _sort_row(mi, md, mp[r], mp[r + 1])
            _sort_row(bi, bd, bp[r], bp[r + 1])
    return mp, mi, md, bp, bi, bd, bad > 0, negative


def _py_sort_row(idx, dat, lo, hi):
    """Insertion sort of ``idx[lo:hi]`` with ``dat`` alongside (rows are short)."""
    for p in range(lo + 1, hi):
        c = idx[p]
        d = dat[p]
        s = p - 1
        while s >= lo and idx[s] > c:
            idx[s + 1] = idx[s]
            dat[s + 1] = dat[s]
            s -= 1
        idx[s + 1] = c
        dat[s + 1] = d


def _py_tutte_csr(k, i, j, w, pos, bpos, mp, mi, md, bp, bi, bd):
    """The CSR arrays of ``M = I - W_II`` (k, k) and ``W_IB`` (k, L) from the
    weights ``(i, j, w)`` (no repeated ``(i, j)``): ``pos`` (n,) is the row of
    each interior vertex (-1 for the others), ``bpos`` (n,) the column of each
    boundary vertex in ``W_IB`` (-1 for the others); entries in the columns of
    vertices that are neither are dropped.  Columns sorted within each row.

    Written into ``mp``, ``bp`` (k + 1,) zeros and ``mi``, ``md`` (at least e + k),
    ``bi``, ``bd`` (at least e) (:func:`_tutte_csr`, which cuts them to length)."""
    e = i.shape[0]
    for q in range(e):
        r = pos[i[q]]
        if pos[j[q]] >= 0:
            mp[r + 1] += 1
        elif bpos[j[q]] >= 0:
            bp[r + 1] += 1
    for r in range(k):
        mp[r + 1] += mp[r] + 1                         # + the diagonal
        bp[r + 1] += bp[r]
    # mp[r], bp[r] are row r's fill cursors, which end at the next row's start:
    # shifted back by one row after (no copy of them)
    for r in range(k):
        mi[mp[r]] = r
        md[mp[r]] = 1.0
        mp[r] += 1
    for q in range(e):
        r = pos[i[q]]
        c = pos[j[q]]
        if c >= 0:
            p = mp[r]
            mi[p] = c
            md[p] = -w[q]
            mp[r] = p + 1
        elif bpos[j[q]] >= 0:
            p = bp[r]
            bi[p] = bpos[j[q]]
            bd[p] = w[q]
            bp[r] = p + 1
    for r in range(k, 0, -1):
        mp[r] = mp[r - 1]
        bp[r] = bp[r - 1]
    mp[0] = 0
    bp[0] = 0
    for r in _prange(k):
        _sort_row(mi, md, mp[r], mp[r + 1])
        _sort_row(bi, bd, bp[r], bp[r + 1])
    return mp, mi, md, bp, bi, bd


def _py_row_product(ptr, idx, dat, X, r):
    """Row ``r`` of ``A @ X`` for the CSR arrays of ``A`` and ``X`` (., 2): the sums in
    row order, as SciPy's."""
    a0 = 0.0
    a1 = 0.0
    for p in range(ptr[r], ptr[r + 1]):
        a0 += dat[p] * X[idx[p], 0]
        a1 += dat[p] * X[idx[p], 1]
    return a0, a1


def _py_tutte_rhs(bp, bi, bd, XB, rhs):
    """``rhs = W_IB @ XB`` (k, 2), for ``W_IB``'s CSR arrays."""
    for r in _prange(rhs.shape[0]):
        rhs[r, 0], rhs[r, 1] = _row_product(bp, bi, bd, XB, r)
    return rhs


def _py_tutte_finish(mp, mi, md, rhs, X, interior, klein, UV):
    """The check and the placing of a Tutte solution ``X`` (k, 2) of ``M X = rhs``
    (``M``'s CSR arrays): returns ``(res2, scale2, nonfinite, outside)``, the squared
    norms of ``rhs - M X`` and of ``rhs``, the number of rows of ``X`` that are not
    finite and of those not inside the unit disk (``1 - |x|^2 <= 0``, to a few ulps:
    the scalar ``one_minus_norm2``), and writes ``UV[interior[r]]``: ``X[r]``, or with
    ``klein`` its Poincare point ``X[r] / (1 + sqrt(1 - |X[r]|^2))``."""
    res2 = 0.0
    scale2 = 0.0
    nonfinite = 0
    outside = 0
    for r in _prange(X.shape[0]):
        a0, a1 = _row_product(mp, mi, md, X, r)
        b0 = rhs[r, 0]
        b1 = rhs[r, 1]
        d0 = b0 - a0
        d1 = b1 - a1
        res2 += d0 * d0 + d1 * d1
        scale2 += b0 * b0 + b1 * b1
        x = X[r, 0]
        y = X[r, 1]
        if not (np.isfinite(x) and np.isfinite(y)):
            nonfinite += 1
        om = _one_minus_norm2(x, y)
        if not om > 0.0:
            outside += 1
        if klein:
            q = 1.0 + np.sqrt(om)
            x = x / q
            y = y / q
        UV[interior[r], 0] = x
        UV[interior[r], 1] = y
    return res2, scale2, nonfinite, outside


# The work and result arrays are NumPy's, made here and passed in: NumPy asks for
# transparent huge pages for its large arrays, numba's allocator does not, and a first
# write to memory mapped in 4 KiB pages took 5x as long (200 MB: 130 ms against 25 on
# the 2-core benchmark machine; 0.2-0.4 s of a cold 1e6-vertex parameterize).

def _disk(kernel):
    def disk(F, n):
        """:func:`_py_disk` of ``F`` (m, 3) and ``n`` on work arrays made here."""
        m = F.shape[0]
        small = np.int32 if max(n, m) < 2 ** 31 else np.int64       # half the heads' pages and scans
        return kernel(F, n, np.zeros(n + 1, dtype=np.int64), np.empty(n, dtype=np.int64),
                      np.empty(3 * m, dtype=np.int64), np.empty(3 * m, dtype=small),
                      np.empty(3 * m, dtype=np.int64), np.empty(m, dtype=np.bool_))
    return disk


def _mean_value_system(kernel):
    def mean_value_system(U, F, twin, offsets, out, interior, pos, bpos):
        """:func:`_py_mean_value_system` into arrays made here, cut to length."""
        k = len(interior)
        H = 3 * F.shape[0]                 # bounds on the entries: pages never written are never mapped
        mp, mi, md, bp, bi, bd, bad, negative = kernel(
            U, F, twin, offsets, out, interior, pos, bpos, np.empty(H), np.zeros(k + 1, dtype=np.int64),
            np.empty(H + k, dtype=np.int32), np.empty(H + k), np.zeros(k + 1, dtype=np.int64),
            np.empty(H, dtype=np.int32), np.empty(H))
        return mp, mi[:mp[k]], md[:mp[k]], bp, bi[:bp[k]], bd[:bp[k]], bad, negative
    return mean_value_system


def _tutte_csr(kernel):
    def tutte_csr(k, i, j, w, pos, bpos):
        """:func:`_py_tutte_csr` into arrays made here, cut to length."""
        e = len(i)
        # upper bounds (every entry inner, or every entry on the boundary): the pages
        # never written are never mapped
        mp, mi, md, bp, bi, bd = kernel(
            k, i, j, w, pos, bpos, np.zeros(k + 1, dtype=np.int64), np.empty(e + k, dtype=np.int32),
            np.empty(e + k), np.zeros(k + 1, dtype=np.int64), np.empty(e, dtype=np.int32), np.empty(e))
        return mp, mi[:mp[k]], md[:mp[k]], bp, bi[:bp[k]], bd[:bp[k]]
    return tutte_csr


MeshKernels = namedtuple("MeshKernels", "disk mean_value_system tutte_csr tutte_rhs tutte_finish")
_COMPILED = None
# what the kernels call: plain Python until compiled() compiles them
_prange = range
_corner_tangents = _py_corner_tangents
_head = _py_head
_edge_weight = _py_edge_weight
_sort_row = _py_sort_row
_row_product = _py_row_product
_one_minus_norm2 = kernels.one_minus_norm2


def compiled():
    """The compiled kernels (a :class:`MeshKernels`), or None without numba."""
    global _COMPILED, _prange, _corner_tangents, _head, _edge_weight, _sort_row, _row_product, _one_minus_norm2
    if _COMPILED is None:
        numba = numba_module()
        if numba is None:
            _COMPILED = False
        else:
            _prange = numba.prange
            opts = dict(cache=True, nogil=True, parallel=True)
            _corner_tangents = numba.njit(**opts)(_py_corner_tangents)
            # inlined into the row loops (as calls: 5-10 % slower)
            _head = numba.njit(cache=True, nogil=True, inline="always")(_py_head)
            _edge_weight = numba.njit(cache=True, nogil=True, inline="always")(_py_edge_weight)
            _sort_row = numba.njit(cache=True, nogil=True, inline="always")(_py_sort_row)
            _row_product = numba.njit(cache=True, nogil=True, inline="always")(_py_row_product)
            # the statement of hyperbary._backends.formulas.one_minus_norm2, one point at a time
            _one_minus_norm2 = numba.njit(cache=True, nogil=True)(
                getattr(kernels.one_minus_norm2, "py_func", kernels.one_minus_norm2))
            _COMPILED = MeshKernels(_disk(numba.njit(**opts)(_py_disk)),
                                    _mean_value_system(numba.njit(**opts)(_py_mean_value_system)),
                                    _tutte_csr(numba.njit(**opts)(_py_tutte_csr)),
                                    numba.njit(**opts)(_py_tutte_rhs),
                                    numba.njit(**opts)(_py_tutte_finish))
    return _COMPILED or None


def active(faces):
    """The compiled kernels for a mesh of ``faces`` faces when the backend switch
    says numba and the mesh has at least ``PARAM_COMPILED_MIN_FACES`` faces
    (read at each call), else None."""
    if faces < _tolerances.PARAM_COMPILED_MIN_FACES or get_backend() != "numba":
        return None
    return compiled()
