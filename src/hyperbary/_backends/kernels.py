"""Compiled CPU kernels (numba, the ``[fast]`` extra), used when the backend is
``"numba"`` (or ``"auto"`` and numba imports): see :func:`hyperbary.set_backend`.

numba is imported, and the kernels compiled (from numba's on-disk cache after
the first run), on first use only: ``import hyperbary`` does not import it.

The coordinate kernel fuses, per query, the Moebius translation to the origin,
the Klein (= gnomonic) image, the planar weights with the boundary cases, the
normalisation and the model's rescaling: the scalar statement of the formulas
of :mod:`hyperbary._backends.formulas`, in the same operation order, held to
them by tests/test_backends.py.

It runs in two tiers.  The fast path (:func:`_fast_block_py`) takes a block of
rows at a time, laid out as lanes (structure of arrays) with branch-free inner
loops over the rows, which LLVM vectorises; it performs the careful path's
operations in the same order, so its values are the careful path's bit for bit,
and flags the rows it cannot settle (bad input, vertex and edge cases, the
sphere's visibility and cancellation, a mean value error bound it cannot prove
small).  Only those rows run through the careful scalar path
(:func:`_careful_row_py`: :func:`_point_weights_py`, :func:`_sphere_row_py`).
No fastmath: the error-free transformations (the Dekker split) need IEEE
arithmetic as written; ``error_model="numpy"`` drops the zero-division checks
that would put a branch in every lane loop.  tests/backends/test_kernels.py
holds the two tiers to each other.

Polygons of 3 to SMALL_POLYGON_MAX_VERTICES vertices do not come here first:
:func:`hyperbary.coordinates` runs them through
:func:`hyperbary._backends.triangle_kernels.polygon3_kernel` (every family is then the
barycentric coordinates, one quotient per point) and
:func:`hyperbary._backends.triangle_kernels.small_polygon_kernel` (each family without the
gnomonic division, straight-line code per point), which send here only the rows they
leave: boundary, outside, bad input.
"""

from __future__ import annotations

import numpy as np

from . import KIND_CODE as KIND_ID, MODEL_CODE as MODEL_ID, _choice_allows_numba, get_backend, numba_module
from .._tolerances import (FRAME_ROUNDING_UNITS, HYPERBOLOID_TOL, INPUT_ROUNDING_UNITS, KERNEL_CHUNK_ROWS,
                           KERNEL_LANE_PAIRS, KERNEL_LANES_MAX, KERNEL_LANES_MIN,
                           MVC_CANCELLATION_TOL, MVC_ERROR_TOL, ON_EDGE_TOL, SPHERE_DH_CANCELLATION_TOL,
                           SPHERE_DH_LIMIT_COS, SPHERE_TOL, VERTEX_TOL)
from .formulas import EPS64, SPLIT64

_EPSF = FRAME_ROUNDING_UNITS * EPS64      # rounding of the frame's offsets
_EPSI = INPUT_ROUNDING_UNITS * EPS64      # rounding of the inputs

__all__ = ["available", "compiled", "coordinates_kernel", "polygon_argument", "point_weights", "point_weights_jac",
           "one_minus_norm2", "KIND_ID", "MODEL_ID"]


_built = False      # True once the numba versions are bound to the module's names


def compiled():
    """Whether the kernels of this module are compiled; compiles them on the first call
    where the backend allows numba and numba imports (``point_weights``,
    ``point_weights_jac``, ``one_minus_norm2`` are then the compiled functions)."""
    if not _built and _choice_allows_numba() and numba_module() is not None:
        _build(numba_module())
    return _built


def available():
    """Whether the compiled kernels are in use (numba installed and chosen)."""
    return get_backend() == "numba" and compiled()


def _one_minus_norm2_py(x, y):
    """1 - x^2 - y^2 with exactly split squares (:func:`hyperbary._backends.formulas.one_minus_norm2`)."""
    ax, ay = abs(x), abs(y)
    big, small = max(ax, ay), min(ax, ay)
    pb = big * big
    c = SPLIT64 * big
    hi = c - (c - big)
    lo = big - hi
    eb = ((hi * hi - pb) + 2.0 * hi * lo) + lo * lo
    ps = small * small
    c = SPLIT64 * small
    hi = c - (c - small)
    lo = small - hi
    es = ((hi * hi - ps) + 2.0 * hi * lo) + lo * lo
    return ((1.0 - pb) - ps) - (eb + es)


def _point_weights_py(ux, uy, si, Z, S, kind, planar, kx, ky, cc, r, X, D, T, w):
    """Planar coordinates of one query seen through the gnomonic projection.

    Writes into ``w`` the normalized planar coordinates lambda_hat of the
    query (``planar``: of the point ``(ux, uy)`` w.r.t. the planar polygon
    ``Z``; else of 0 w.r.t. the gnomonic image of the disk polygon ``Z`` seen
    from the disk point ``(ux, uy)`` with ``1 - |u|^2 = si``), and into ``cc``
    the factors with ``1 / cosh(theta_j) = S_j si cc_j``.  The other arrays
    are scratch space of length n.  Returns True where the coordinates are
    NaN (outside a convex polygon, or mean value weights that cancel beyond
    float64).  The arithmetic of :func:`hyperbary._backends.formulas.planar_weights`
    and :func:`hyperbary._backends.formulas.gnomonic`, one query at a time.
    """
    n = Z.shape[0]
    rmax = 0.0
    nu = np.sqrt(ux * ux + uy * uy)
    for j in range(n):
        dx = Z[j, 0] - ux
        dy = Z[j, 1] - uy
        nz = np.sqrt(Z[j, 0] * Z[j, 0] + Z[j, 1] * Z[j, 1])
        if planar:
            kx[j] = dx
            ky[j] = dy
            T[j] = _EPSI * (nu + nz)              # planar_offset_rounding
        else:
            dd = dx * dx + dy * dy
            c = 1.0 / ((dd + S[j] * si) + dd)
            cc[j] = c
            re = si - (ux * dx + uy * dy)
            im = uy * dx - ux * dy
            g = 2.0 * c
            kx[j] = (dx * re + dy * im) * g
            ky[j] = (dy * re - dx * im) * g
            T[j] = (2.0 * _EPSI) * (nu / si + nz * (si * c))     # offset_rounding
        rj = np.sqrt(kx[j] * kx[j] + ky[j] * ky[j])
        r[j] = rj
        rmax = max(rmax, rj)
    special = False
    nblur = 0
    pos = False
    neg = False
    beyond = False
    for j in range(n):
        jn = j + 1 if j + 1 < n else 0
        Xj = kx[j] * ky[jn] - ky[j] * kx[jn]
        Dj = kx[j] * kx[jn] + ky[j] * ky[jn]
        X[j] = Xj
        D[j] = Dj
        ex = _EPSF * (r[j] * r[jn]) + T[j] * r[jn] + T[jn] * r[j]
        if r[j] <= 2.0 * T[j]:
            nblur += 1
        special |= (r[j] <= VERTEX_TOL * rmax) or (r[j] <= 2.0 * T[j]) or (
            (abs(Xj) <= ON_EDGE_TOL * (r[j] + r[jn]) * rmax or abs(Xj) <= ex) and Dj < 0.0)
        if abs(Xj) > ex:
            pos |= Xj > 0.0
            neg |= Xj < 0.0
        else:
            beyond |= Dj >= 0.0
    if nblur >= 2:              # the inputs' rounding reaches two vertices: nothing resolved
        return True
    if special:
        _boundary(r, X, D, rmax, w, n, T)
    else:
        nan = False
        if kind != 0:
            nan = (pos and neg) or beyond
        tot = 0.0
        atot = 0.0
        if not nan:
            if kind == 0:
                for j in range(n):
                    # tan(alpha_j / 2): the form without cancellation, one division
                    jn = j + 1 if j + 1 < n else 0
                    rr = r[j] * r[jn]
                    pos = D[j] >= 0.0
                    T[j] = (X[j] if pos else rr - D[j]) / (rr + D[j] if pos else X[j])
                for j in range(n):
                    jp = j - 1 if j > 0 else n - 1
                    wj = (T[jp] + T[j]) / r[j]
                    w[j] = wj
                    tot += wj
                    atot += abs(wj)
                nan = not (_mvc_error_bound(T, w, r, tot, atot, n) <= MVC_ERROR_TOL)
            else:
                for j in range(n):
                    jp = j - 1 if j > 0 else n - 1
                    jn = j + 1 if j + 1 < n else 0
                    if kind == 1:
                        ex, ey = kx[jn] - kx[j], ky[jn] - ky[j]
                        px, py = kx[j] - kx[jp], ky[j] - ky[jp]
                        wj = (px * ey - py * ex) / (X[jp] * X[j])
                    else:
                        wj = (r[jp] * r[jp] - D[jp]) / X[jp] + (r[jn] * r[jn] - D[j]) / X[j]
                    w[j] = wj
                    tot += wj
        if nan:
            return True
        for j in range(n):
            w[j] = w[j] / tot
    return False


def _point_weights_jac_py(ux, uy, si, Z, S, kind, kx, ky, cc, r, X, D, T, w, d):
    """:func:`_point_weights_py` (disk queries) with forward-mode derivatives.

    Writes ``w`` and ``cc`` exactly as ``_point_weights_py(..., planar=False, ...)``
    does (same operations), and into ``d`` (scratch of shape ``(16, n)``) the
    partial derivatives with respect to the query's coordinates, with
    ``si = 1 - ux^2 - uy^2`` taken as a function of them: ``d[0]``, ``d[1]``
    are d w / d ux, d w / d uy and ``d[2]``, ``d[3]`` are d cc / d ux,
    d cc / d uy (rows 4..15 are scratch).  Returns 0, 1 where the
    coordinates are NaN (as ``_point_weights_py`` returning True), or 2 where
    the query is on the boundary (vertex or edge case): ``w`` and ``cc`` are
    then right but the derivatives are not computed.

    The chain: Moebius translation (``re = 1 - u.z``, ``im = u x z`` are linear
    in ``u``), Klein offsets ``k``, their lengths ``r``, cross and dot products
    ``X``, ``D``, then for mean value ``d tan(a/2) = (1 + tan^2(a/2)) / 2 da``
    with ``da = (D dX - X dD) / (r_j r_j+1)^2``, and the quotient rule for
    the weights and their normalisation.
    """
    n = Z.shape[0]
    rmax = 0.0
    dsa = -2.0 * ux
    dsb = -2.0 * uy
    nu = np.sqrt(ux * ux + uy * uy)
    for j in range(n):
        zx = Z[j, 0]
        zy = Z[j, 1]
        dx = zx - ux
        dy = zy - uy
        dd = dx * dx + dy * dy
        c = 1.0 / ((dd + S[j] * si) + dd)
        cc[j] = c
        re = si - (ux * dx + uy * dy)
        im = uy * dx - ux * dy
        g = 2.0 * c
        A = dx * re + dy * im
        B = dy * re - dx * im
        kx[j] = A * g
        ky[j] = B * g
        # derivatives (a: d/dux, b: d/duy)
        dca = -c * c * (-4.0 * dx + S[j] * dsa)
        dcb = -c * c * (-4.0 * dy + S[j] * dsb)
        d[2, j] = dca
        d[3, j] = dcb
        dAa = -re - dx * zx - dy * zy
        dAb = -im - dx * zy + dy * zx
        dBa = im - dy * zx + dx * zy
        dBb = -re - dy * zy - dx * zx
        d[4, j] = dAa * g + A * 2.0 * dca
        d[5, j] = dAb * g + A * 2.0 * dcb
        d[6, j] = dBa * g + B * 2.0 * dca
        d[7, j] = dBb * g + B * 2.0 * dcb
        T[j] = (2.0 * _EPSI) * (nu / si + np.sqrt(zx * zx + zy * zy) * (si * c))     # offset_rounding
        rj = np.sqrt(kx[j] * kx[j] + ky[j] * ky[j])
        r[j] = rj
        rmax = max(rmax, rj)
    for j in range(n):
        if r[j] > 0.0:
            d[8, j] = (kx[j] * d[4, j] + ky[j] * d[6, j]) / r[j]
            d[9, j] = (kx[j] * d[5, j] + ky[j] * d[7, j]) / r[j]
        else:
            d[8, j] = 0.0
            d[9, j] = 0.0
    special = False
    nblur = 0
    pos = False
    neg = False
    beyond = False
    for j in range(n):
        jn = j + 1 if j + 1 < n else 0
        Xj = kx[j] * ky[jn] - ky[j] * kx[jn]
        Dj = kx[j] * kx[jn] + ky[j] * ky[jn]
        X[j] = Xj
        D[j] = Dj
        d[10, j] = d[4, j] * ky[jn] + kx[j] * d[6, jn] - d[6, j] * kx[jn] - ky[j] * d[4, jn]
        d[11, j] = d[5, j] * ky[jn] + kx[j] * d[7, jn] - d[7, j] * kx[jn] - ky[j] * d[5, jn]
        d[12, j] = d[4, j] * kx[jn] + kx[j] * d[4, jn] + d[6, j] * ky[jn] + ky[j] * d[6, jn]
        d[13, j] = d[5, j] * kx[jn] + kx[j] * d[5, jn] + d[7, j] * ky[jn] + ky[j] * d[7, jn]
        ex = _EPSF * (r[j] * r[jn]) + T[j] * r[jn] + T[jn] * r[j]
        if r[j] <= 2.0 * T[j]:
            nblur += 1
        special |= (r[j] <= VERTEX_TOL * rmax) or (r[j] <= 2.0 * T[j]) or (
            (abs(Xj) <= ON_EDGE_TOL * (r[j] + r[jn]) * rmax or abs(Xj) <= ex) and Dj < 0.0)
        if abs(Xj) > ex:
            pos |= Xj > 0.0
            neg |= Xj < 0.0
        else:
            beyond |= Dj >= 0.0
    if nblur >= 2:
        return 1
    if special:
        _boundary(r, X, D, rmax, w, n, T)
        return 2
    if kind != 0 and ((pos and neg) or beyond):
        return 1
    tot = 0.0
    atot = 0.0
    ta = 0.0
    tb = 0.0
    if kind == 0:
        for j in range(n):
            jn = j + 1 if j + 1 < n else 0
            rr = r[j] * r[jn]
            pos = D[j] >= 0.0
            Tj = (X[j] if pos else rr - D[j]) / (rr + D[j] if pos else X[j])
            T[j] = Tj
            h = 0.5 * (1.0 + Tj * Tj) / (rr * rr)
            d[14, j] = h * (D[j] * d[10, j] - X[j] * d[12, j])
            d[15, j] = h * (D[j] * d[11, j] - X[j] * d[13, j])
        for j in range(n):
            jp = j - 1 if j > 0 else n - 1
            wj = (T[jp] + T[j]) / r[j]
            w[j] = wj
            tot += wj
            atot += abs(wj)
            d[0, j] = ((d[14, jp] + d[14, j]) - wj * d[8, j]) / r[j]
            d[1, j] = ((d[15, jp] + d[15, j]) - wj * d[9, j]) / r[j]
            ta += d[0, j]
            tb += d[1, j]
        if not (_mvc_error_bound(T, w, r, tot, atot, n) <= MVC_ERROR_TOL):
            return 1
    else:
        for j in range(n):
            jp = j - 1 if j > 0 else n - 1
            jn = j + 1 if j + 1 < n else 0
            if kind == 1:
                ex, ey = kx[jn] - kx[j], ky[jn] - ky[j]
                px, py = kx[j] - kx[jp], ky[j] - ky[jp]
                q = X[jp] * X[j]
                wj = (px * ey - py * ex) / q
                dexa, deya = d[4, jn] - d[4, j], d[6, jn] - d[6, j]
                dexb, deyb = d[5, jn] - d[5, j], d[7, jn] - d[7, j]
                dpxa, dpya = d[4, j] - d[4, jp], d[6, j] - d[6, jp]
                dpxb, dpyb = d[5, j] - d[5, jp], d[7, j] - d[7, jp]
                dCa = dpxa * ey + px * deya - dpya * ex - py * dexa
                dCb = dpxb * ey + px * deyb - dpyb * ex - py * dexb
                d[0, j] = (dCa - wj * (d[10, jp] * X[j] + X[jp] * d[10, j])) / q
                d[1, j] = (dCb - wj * (d[11, jp] * X[j] + X[jp] * d[11, j])) / q
            else:
                a1 = r[jp] * r[jp] - D[jp]
                a2 = r[jn] * r[jn] - D[j]
                wj = a1 / X[jp] + a2 / X[j]
                d[0, j] = ((2.0 * r[jp] * d[8, jp] - d[12, jp]) - a1 / X[jp] * d[10, jp]) / X[jp] \
                    + ((2.0 * r[jn] * d[8, jn] - d[12, j]) - a2 / X[j] * d[10, j]) / X[j]
                d[1, j] = ((2.0 * r[jp] * d[9, jp] - d[13, jp]) - a1 / X[jp] * d[11, jp]) / X[jp] \
                    + ((2.0 * r[jn] * d[9, jn] - d[13, j]) - a2 / X[j] * d[11, j]) / X[j]
            w[j] = wj
            tot += wj
            ta += d[0, j]
            tb += d[1, j]
    for j in range(n):
        wj = w[j] / tot
        w[j] = wj
        d[0, j] = (d[0, j] - wj * ta) / tot
        d[1, j] = (d[1, j] - wj * tb) / tot
    return 0


def _careful_row_py(pts, i, Z, S, kind, model, G, kx, ky, cc, r, X, D, T, w, out):
    """Coordinates of the raw model point ``pts[i]`` into ``out[i]`` by the scalar statement
    of the formulas, every case handled; returns the flag (0; 1 non-finite, 2 outside the
    model's domain, 3 below the hyperboloid's upper sheet: the row is NaN)."""
    n = Z.shape[0]
    if model == 4:
        return _sphere_row(pts[i], Z, S, kind, G, kx, ky, cc, r, X, D, T, w, out[i])
    flag = 0
    si = 1.0
    if model == 1:
        x, y, z = pts[i, 0], pts[i, 1], pts[i, 2]
        if not (np.isfinite(x) and np.isfinite(y) and np.isfinite(z)):
            flag = 1
        elif z <= 0.0:
            flag = 3
        elif not abs(x * x + y * y - z * z + 1.0) <= HYPERBOLOID_TOL * (1.0 + z * z):   # NaN: off
            flag = 2
        zp1 = 1.0 + z
        ux, uy, si = x / zp1, y / zp1, 2.0 / zp1
    else:
        x, y = pts[i, 0], pts[i, 1]
        if not (np.isfinite(x) and np.isfinite(y)):
            flag = 1
        ux, uy = x, y
        if model == 2:
            si = one_minus_norm2(x, y)
            if flag == 0 and not si > 0.0:
                flag = 2
        elif model == 3:
            q2 = one_minus_norm2(x, y)
            if flag == 0 and not q2 > 0.0:
                flag = 2
            q = np.sqrt(max(q2, 0.0))
            ux, uy, si = x / (1.0 + q), y / (1.0 + q), 2.0 * q / (1.0 + q)
    if flag:
        for j in range(n):
            out[i, j] = np.nan
        return flag
    if point_weights(ux, uy, si, Z, S, kind, model == 0, kx, ky, cc, r, X, D, T, w):
        for j in range(n):
            out[i, j] = np.nan
        return 0
    if model == 0:
        for j in range(n):
            out[i, j] = w[j]
    elif model == 1:
        for j in range(n):
            out[i, j] = w[j] * ((S[j] * si) * cc[j])
    elif model == 2:
        s2 = si * si
        for j in range(n):
            out[i, j] = w[j] * (s2 * cc[j])
    else:
        s2 = si * si
        kf = 1.0 / (2.0 - si)       # one division per point, not per vertex
        for j in range(n):
            out[i, j] = w[j] * (s2 * cc[j]) * ((2.0 - S[j]) * kf)
    return 0


CAREFUL = 4     # flags bit: the row took the careful scalar path


def _coordinates_kernel_py(pts, Z, S, kind, model, out, flags, counts, fast):
    """Coordinates of raw model points ``pts (m, d)`` into ``out (m, n)``.

    ``flags[i]`` gets 1 for a non-finite point, 2 for one outside the model's
    domain, 3 below the hyperboloid's upper sheet (the caller raises), plus
    ``CAREFUL`` where the row took the careful scalar path; ``counts (chunks, 4)``
    the number of rows with each of the flags 0..3, per chunk of KERNEL_CHUNK_ROWS
    rows (one parallel task each).

    With ``fast``, each block of rows (KERNEL_LANE_PAIRS / n of them, within
    KERNEL_LANES_MIN..KERNEL_LANES_MAX) runs first through
    :func:`_fast_block_py`, vectorised over the rows, which flags the rows it
    cannot settle (bad input, vertex, edge, outside, a mean value error bound it
    cannot prove small); only those are recomputed by :func:`_careful_row_py`.
    The others come out bit for bit as the careful path computes them (the same
    operations in the same order).
    """
    m, n = pts.shape[0], Z.shape[0]
    nchunks = (m + KERNEL_CHUNK_ROWS - 1) // KERNEL_CHUNK_ROWS
    for b in _prange(nchunks):
        lanes = max(KERNEL_LANES_MIN, min(KERNEL_LANES_MAX, KERNEL_LANE_PAIRS // n))
        A = np.empty((_NLANE, lanes))
        K = np.empty((_NVERT, n, lanes))
        C = np.empty((4, lanes), dtype=np.uint8)
        for k in range(4):
            counts[b, k] = 0
        for lo in range(b * KERNEL_CHUNK_ROWS, min(m, (b + 1) * KERNEL_CHUNK_ROWS), lanes):
            hi = min(m, lo + lanes)
            if fast:
                _fast_block(pts, lo, hi, Z, S, kind, model, out, C, A, K)
            else:
                for i in range(hi - lo):
                    C[0, i] = 1
            ncare = 0
            for i in range(hi - lo):
                ncare += C[0, i]
                flags[lo + i] = 0
            counts[b, 0] += hi - lo
            if ncare:
                # (not "counts[b, 0] -= _careful_rows(...)": that reads counts[b, 0] before the call adds to it)
                took = _careful_rows(pts, lo, hi, C[0], Z, S, kind, model, out, flags, counts[b])
                counts[b, 0] -= took


def _careful_rows_py(pts, lo, hi, care, Z, S, kind, model, out, flags, counts):
    """The careful path (:func:`_careful_row_py`) on the rows ``lo + i`` with ``care[i]``:
    ``flags`` there get its flag plus ``CAREFUL``, ``counts[f]`` one more for its flag ``f``;
    returns how many rows it took."""
    n = Z.shape[0]
    kx = np.empty(n)
    ky = np.empty(n)
    cc = np.empty(n)
    r = np.empty(n)
    X = np.empty(n)
    D = np.empty(n)
    w = np.empty(n)
    T = np.empty(n)
    G = np.empty((n, 2))
    k = 0
    for i in range(hi - lo):
        if care[i]:
            f = _careful_row(pts, lo + i, Z, S, kind, model, G, kx, ky, cc, r, X, D, T, w, out)
            flags[lo + i] = f | CAREFUL
            counts[f] += 1
            k += 1
    return k


_NLANE = 24     # rows of the lane scratch of _fast_block_py
_NVERT = 9      # rows of its vertex scratch


def _fast_block_py(pts, lo, hi, Z, S, kind, model, out, C, A, K):
    """Coordinates of the rows ``lo:hi`` of ``pts`` (as many as the scratch has lanes), vectorised over them.

    The same operations in the same order as :func:`_careful_row_py` (hence
    :func:`_point_weights_py`, :func:`_sphere_row_py`) for each row, but laid
    out as lanes (``A[q, i]`` per row, ``K[q, j, i]`` per row and vertex),
    with branch-free inner loops over the rows: LLVM vectorises them.  Writes
    ``out[lo:hi]`` and sets ``C[0, i]`` (the care flag) on every row it cannot
    settle, which the caller recomputes with the careful path: bad input
    (non-finite, outside the domain), the vertex and edge cases (the same
    tests), the sphere's visibility and cancellation tests, and mean value rows whose
    error bound a cheaper bound does not prove small
    (:func:`_mvc_cheap_bound_py`).  Every other row's values are the
    careful path's, bit for bit; Wachspress and discrete harmonic rows
    outside the polygon by the careful path's sign tests (and in no vertex or
    edge case) are NaN here, as there.
    """
    nb = hi - lo
    n = Z.shape[0]
    # views: indices from 0 are known non-negative (no wraparound select), so that LLVM can
    # bound the accesses and vectorise
    pb = pts[lo:hi]
    ob = out[lo:hi]
    care = C[0]
    pos = C[1]
    neg = C[2]
    outside = C[3]
    ux = A[0]
    uy = A[1]
    si = A[2]
    nu = A[3]
    rmax = A[4]
    tot = A[5]
    atot = A[6]
    esum = A[7]
    rmin = A[8]
    # ---- the query: its disk point (hyperbolic models) or its frame (the sphere)
    if model == 4:
        px = A[9]
        py = A[10]
        pz = A[11]
        e1x = A[12]
        e1y = A[13]
        e1z = A[14]
        e2x = A[15]
        e2y = A[16]
        e2z = A[17]
        nvl = A[18]
        nv2l = A[19]
        al = A[20]
        ve1l = A[21]
        ve2l = A[22]
        ial = A[23]
        mx, my, mz = S[0], S[1], S[2]
        sm = 1.0 if mz >= 0.0 else -1.0
        am = -1.0 / (sm + mz)
        bm = mx * my * am
        f1x, f1y, f1z = 1.0 + sm * mx * mx * am, sm * bm, -sm * mx
        f2x, f2y, f2z = bm, sm + my * my * am, -my
        # three loops, each writing a few lanes: LLVM needs a runtime overlap check per pair of
        # lanes a loop writes, and gives up vectorising beyond a handful
        for i in range(nb):
            x = pb[i, 0]
            y = pb[i, 1]
            z = pb[i, 2]
            nv2 = x * x + y * y + z * z
            px[i] = x
            py[i] = y
            pz[i] = z
            nv2l[i] = nv2
            nvl[i] = np.sqrt(nv2)
        for i in range(nb):
            nv = nvl[i]
            hx, hy, hz = px[i] / nv, py[i] / nv, pz[i] / nv
            sign = 1.0 if hz >= 0.0 else -1.0
            a = -1.0 / (sign + hz)
            b = hx * hy * a
            e1x[i] = 1.0 + sign * hx * hx * a
            e1y[i] = sign * b
            e1z[i] = -sign * hx
            e2x[i] = b
            e2y[i] = sign + hy * hy * a
        for i in range(nb):
            x = px[i]
            y = py[i]
            z = pz[i]
            e2z[i] = -(y / nvl[i])
            good = ((x - x) == 0.0) & ((y - y) == 0.0) & ((z - z) == 0.0) & (abs(nv2l[i] - 1.0) <= SPHERE_TOL)
            a = x * mx + y * my + z * mz
            al[i] = a
            ial[i] = 1.0 / a
            ve1l[i] = x * f1x + y * f1y + z * f1z
            ve2l[i] = x * f2x + y * f2y + z * f2z
            if kind == 1:
                good = good & (a > 0.0)
            care[i] = not good
            rmax[i] = 0.0
        for j in range(n):
            Vx, Vy, Vz = Z[j, 0], Z[j, 1], Z[j, 2]
            ai = Vx * mx + Vy * my + Vz * mz
            iai = 1.0 / ai
            kxj = K[0, j]
            kyj = K[1, j]
            rj_ = K[2, j]
            Tj = K[3, j]
            ccj = K[6, j]
            if kind == 0:
                for i in range(nb):
                    x = px[i]
                    y = py[i]
                    z = pz[i]
                    dx, dy, dz = Vx - x, Vy - y, Vz - z
                    gx = dx * e1x[i] + dy * e1y[i] + dz * e1z[i]
                    gy = dx * e2x[i] + dy * e2y[i] + dz * e2z[i]
                    ccj[i] = Vx * x + Vy * y + Vz * z
                    kx_ = gx - 0.0
                    ky_ = gy - 0.0
                    kxj[i] = kx_
                    kyj[i] = ky_
                    Tj[i] = _EPSI * (0.0 + np.sqrt(gx * gx + gy * gy))
                    rj = np.sqrt(kx_ * kx_ + ky_ * ky_)
                    rj_[i] = rj
                    rmax[i] = max(rmax[i], rj)
            elif kind == 1:
                for i in range(nb):
                    x = px[i]
                    y = py[i]
                    z = pz[i]
                    a = al[i]
                    dx, dy, dz = Vx - x, Vy - y, Vz - z
                    md = dx * mx + dy * my + dz * mz
                    g = ial[i] * iai
                    gx = (a * (dx * f1x + dy * f1y + dz * f1z) - md * ve1l[i]) * g
                    gy = (a * (dx * f2x + dy * f2y + dz * f2z) - md * ve2l[i]) * g
                    ccj[i] = a / ai
                    kx_ = gx - 0.0
                    ky_ = gy - 0.0
                    kxj[i] = kx_
                    kyj[i] = ky_
                    Tj[i] = _EPSI * (0.0 + np.sqrt(gx * gx + gy * gy))
                    rj = np.sqrt(kx_ * kx_ + ky_ * ky_)
                    rj_[i] = rj
                    rmax[i] = max(rmax[i], rj)
            else:
                for i in range(nb):
                    x = px[i]
                    y = py[i]
                    z = pz[i]
                    dot = Vx * x + Vy * y + Vz * z
                    vis = dot > 0.0
                    care[i] = care[i] | (not vis)
                    dot = dot if vis else 1.0
                    dx, dy, dz = Vx - x, Vy - y, Vz - z
                    g = nvl[i] / dot
                    gx = (dx * e1x[i] + dy * e1y[i] + dz * e1z[i]) * g
                    gy = (dx * e2x[i] + dy * e2y[i] + dz * e2z[i]) * g
                    ccj[i] = nv2l[i] / dot
                    kx_ = gx - 0.0
                    ky_ = gy - 0.0
                    kxj[i] = kx_
                    kyj[i] = ky_
                    Tj[i] = _EPSI * (0.0 + np.sqrt(gx * gx + gy * gy))
                    rj = np.sqrt(kx_ * kx_ + ky_ * ky_)
                    rj_[i] = rj
                    rmax[i] = max(rmax[i], rj)
    else:
        for i in range(nb):
            x = pb[i, 0]
            y = pb[i, 1]
            good = ((x - x) == 0.0) & ((y - y) == 0.0)
            if model == 1:
                z = pb[i, 2]
                good = good & ((z - z) == 0.0) & (z > 0.0) & (
                    abs(x * x + y * y - z * z + 1.0) <= HYPERBOLOID_TOL * (1.0 + z * z))
                zp1 = 1.0 + z
                u, v, s = x / zp1, y / zp1, 2.0 / zp1
            elif model == 2:
                s = one_minus_norm2(x, y)
                good = good & (s > 0.0)
                u, v = x, y
            elif model == 3:
                q2 = one_minus_norm2(x, y)
                good = good & (q2 > 0.0)
                q = np.sqrt(max(q2, 0.0))
                u, v, s = x / (1.0 + q), y / (1.0 + q), 2.0 * q / (1.0 + q)
            else:
                u, v, s = x, y, 1.0
            ux[i] = u
            uy[i] = v
            si[i] = s
            nuq = np.sqrt(u * u + v * v)
            nu[i] = nuq if model == 0 else nuq / s      # the careful path's nu, nu / si
            care[i] = not good
            rmax[i] = 0.0
        for j in range(n):
            zx = Z[j, 0]
            zy = Z[j, 1]
            Sj = S[j]
            nz = np.sqrt(zx * zx + zy * zy)
            kxj = K[0, j]
            kyj = K[1, j]
            rj_ = K[2, j]
            Tj = K[3, j]
            ccj = K[6, j]
            if model == 0:
                for i in range(nb):
                    dx = zx - ux[i]
                    dy = zy - uy[i]
                    kxj[i] = dx
                    kyj[i] = dy
                    Tj[i] = _EPSI * (nu[i] + nz)
                    rj = np.sqrt(dx * dx + dy * dy)
                    rj_[i] = rj
                    rmax[i] = max(rmax[i], rj)
            else:
                for i in range(nb):
                    u = ux[i]
                    v = uy[i]
                    s = si[i]
                    dx = zx - u
                    dy = zy - v
                    dd = dx * dx + dy * dy
                    c = 1.0 / ((dd + Sj * s) + dd)
                    ccj[i] = c
                    re = s - (u * dx + v * dy)
                    im = v * dx - u * dy
                    g = 2.0 * c
                    kx_ = (dx * re + dy * im) * g
                    ky_ = (dy * re - dx * im) * g
                    kxj[i] = kx_
                    kyj[i] = ky_
                    Tj[i] = (2.0 * _EPSI) * (nu[i] + nz * (s * c))
                    rj = np.sqrt(kx_ * kx_ + ky_ * ky_)
                    rj_[i] = rj
                    rmax[i] = max(rmax[i], rj)
    # ---- the planar tests (vertex, edge, outside) of _point_weights_py
    for i in range(nb):
        pos[i] = 0
        neg[i] = 0
        outside[i] = 0
    for j in range(n):
        jn = j + 1 if j + 1 < n else 0
        kxj = K[0, j]
        kyj = K[1, j]
        kxn = K[0, jn]
        kyn = K[1, jn]
        rj_ = K[2, j]
        rn_ = K[2, jn]
        Tj = K[3, j]
        Tn = K[3, jn]
        if kind == 0:
            # mean value: the half tangent at once, from the cross and dot products in registers
            tj_ = K[8, j]
            for i in range(nb):
                Xj = kxj[i] * kyn[i] - kyj[i] * kxn[i]
                Dj = kxj[i] * kxn[i] + kyj[i] * kyn[i]
                rj = rj_[i]
                rn = rn_[i]
                rm = rmax[i]
                ex = _EPSF * (rj * rn) + Tj[i] * rn + Tn[i] * rj
                aX = abs(Xj)
                special = (rj <= VERTEX_TOL * rm) | (rj <= 2.0 * Tj[i]) | (
                    ((aX <= ON_EDGE_TOL * (rj + rn) * rm) | (aX <= ex)) & (Dj < 0.0))
                care[i] = care[i] | special
                rr = rj * rn
                p = Dj >= 0.0
                tj_[i] = (Xj if p else rr - Dj) / (rr + Dj if p else Xj)
        else:
            Xj_ = K[4, j]
            Dj_ = K[5, j]
            for i in range(nb):
                Xj = kxj[i] * kyn[i] - kyj[i] * kxn[i]
                Dj = kxj[i] * kxn[i] + kyj[i] * kyn[i]
                Xj_[i] = Xj
                Dj_[i] = Dj
                rj = rj_[i]
                rn = rn_[i]
                rm = rmax[i]
                ex = _EPSF * (rj * rn) + Tj[i] * rn + Tn[i] * rj
                aX = abs(Xj)
                special = (rj <= VERTEX_TOL * rm) | (rj <= 2.0 * Tj[i]) | (
                    ((aX <= ON_EDGE_TOL * (rj + rn) * rm) | (aX <= ex)) & (Dj < 0.0))
                definite = aX > ex
                outside[i] = outside[i] | ((not definite) & (Dj >= 0.0))
                pos[i] = pos[i] | (definite & (Xj > 0.0))
                neg[i] = neg[i] | (definite & (Xj < 0.0))
                care[i] = care[i] | special
    # ---- the weights and their sum
    for i in range(nb):
        tot[i] = 0.0
        atot[i] = 0.0
        esum[i] = 0.0
        rmin[i] = np.inf
    if kind == 0:
        for j in range(n):
            jp = j - 1 if j > 0 else n - 1
            Tj = K[8, j]
            Tp = K[8, jp]
            rj_ = K[2, j]
            wj_ = K[7, j]
            for i in range(nb):
                t = Tj[i]
                rj = rj_[i]
                wj = (Tp[i] + t) / rj
                wj_[i] = wj
                tot[i] += wj
                atot[i] += abs(wj)
                esum[i] += _mvc_angle_error(t)
                rmin[i] = min(rmin[i], rj)
        for i in range(nb):
            bound = _mvc_cheap_bound(tot[i], atot[i], esum[i], rmin[i], n)
            care[i] = care[i] | (not (bound <= 0.5 * MVC_ERROR_TOL))
    else:
        for i in range(nb):
            outside[i] = outside[i] | (pos[i] & neg[i])
        for j in range(n):
            jp = j - 1 if j > 0 else n - 1
            jn = j + 1 if j + 1 < n else 0
            wj_ = K[7, j]
            Xj_ = K[4, j]
            Xp_ = K[4, jp]
            if kind == 1:
                kxj = K[0, j]
                kyj = K[1, j]
                kxn = K[0, jn]
                kyn = K[1, jn]
                kxp = K[0, jp]
                kyp = K[1, jp]
                for i in range(nb):
                    ex, ey = kxn[i] - kxj[i], kyn[i] - kyj[i]
                    qx, qy = kxj[i] - kxp[i], kyj[i] - kyp[i]
                    wj = (qx * ey - qy * ex) / (Xp_[i] * Xj_[i])
                    wj_[i] = wj
                    tot[i] += wj
            else:
                rp_ = K[2, jp]
                rn_ = K[2, jn]
                Dp_ = K[5, jp]
                Dj_ = K[5, j]
                for i in range(nb):
                    rp = rp_[i]
                    rn = rn_[i]
                    wj = (rp * rp - Dp_[i]) / Xp_[i] + (rn * rn - Dj_[i]) / Xj_[i]
                    wj_[i] = wj
                    tot[i] += wj
    # ---- normalisation and the model's scale
    if model == 4:
        if kind == 0:
            den = A[9]      # the query's coordinates are no longer needed
            aden = A[10]
            for i in range(nb):
                den[i] = 0.0
                aden[i] = 0.0
            for j in range(n):
                wj_ = K[7, j]
                ccj = K[6, j]
                for i in range(nb):
                    lam = wj_[i] / tot[i]
                    wj_[i] = lam
                    tj = lam * ccj[i]
                    den[i] += tj
                    aden[i] += abs(tj)
            for i in range(nb):
                care[i] = care[i] | (not (abs(den[i]) > MVC_CANCELLATION_TOL * aden[i]))
                den[i] = nv2l[i] / den[i]
            for j in range(n):
                wj_ = K[7, j]
                for i in range(nb):
                    wj_[i] = wj_[i] * den[i]
        else:
            for j in range(n):
                wj_ = K[7, j]
                ccj = K[6, j]
                for i in range(nb):
                    v = (wj_[i] / tot[i]) * ccj[i]
                    wj_[i] = np.nan if outside[i] else v
        _rows_from_lanes(K[7], ob, nb, n)
        return
    kf = A[9]               # Klein: 1 / (2 - s), per row (the sphere's lane; free here)
    if model == 3:
        for i in range(nb):
            kf[i] = 1.0 / (2.0 - si[i])
    for j in range(n):
        wj_ = K[7, j]
        ccj = K[6, j]
        Sj = S[j]
        if model == 0:
            for i in range(nb):
                v = wj_[i] / tot[i]
                wj_[i] = np.nan if outside[i] else v
        elif model == 1:
            for i in range(nb):
                v = (wj_[i] / tot[i]) * ((Sj * si[i]) * ccj[i])
                wj_[i] = np.nan if outside[i] else v
        elif model == 2:
            for i in range(nb):
                s = si[i]
                v = (wj_[i] / tot[i]) * ((s * s) * ccj[i])
                wj_[i] = np.nan if outside[i] else v
        else:
            for i in range(nb):
                s = si[i]
                v = (wj_[i] / tot[i]) * ((s * s) * ccj[i]) * ((2.0 - Sj) * kf[i])
                wj_[i] = np.nan if outside[i] else v
    _rows_from_lanes(K[7], ob, nb, n)


def _rows_from_lanes_py(W, ob, nb, n):
    """``ob[i, j] = W[j, i]``: the coordinates, computed in lanes (one per vertex), into
    the rows of the output, a row at a time (contiguous stores: measured ~12% faster at
    n = 16 than writing each lane into its strided output column)."""
    for i in range(nb):
        for j in range(n):
            ob[i, j] = W[j, i]


def _mvc_error_bound_py(T, w, r, tot, atot, n):
    """:func:`hyperbary._backends.formulas._mvc_error_bound` for one query (``T``: the
    half tangents, ``w``: the weights, ``tot``, ``atot``: their sum and sum of moduli)."""
    aW = abs(tot)
    if not aW > 0.0:
        return np.inf
    L = atot / aW
    acc = 0.0
    for j in range(n):
        jn = j + 1 if j + 1 < n else 0
        lj = w[j] / tot
        ljn = w[jn] / tot
        b = 1.0 / r[j] + 1.0 / r[jn]
        rest = max(L - abs(lj) - abs(ljn), 0.0)
        G = (abs(1.0 / r[j] - lj * b) + abs(1.0 / r[jn] - ljn * b) + b * rest) / aW
        acc += _mvc_angle_error(T[j]) * G
    return acc / L + (n + 2.0) * EPS64 * L


def _mvc_angle_error_py(t):
    """The error of ``w`` from the half tangent ``t = tan(alpha / 2)``'s rounding, per unit of
    sensitivity: the weight of ``G_j`` in :func:`_mvc_error_bound_py`."""
    return (0.5 * _EPSF) * (1.0 + t * t) + (2.0 * EPS64) * abs(t)


#: :func:`_mvc_angle_error_py` ``(t) = ANGLE_ERROR_UNIT (1 + |t| (|t| + _ANGLE_ERROR_SLOPE))``
#: (in exact arithmetic): the small-polygon path bounds their sum from ``sum_j |t_j|``.
ANGLE_ERROR_UNIT = 0.5 * _EPSF
_ANGLE_ERROR_SLOPE = (2.0 * EPS64) / ANGLE_ERROR_UNIT     # 4 / FRAME_ROUNDING_UNITS: exact


def _mvc_angle_errors_bound_py(tsum, n):
    """An upper bound on ``sum_j _mvc_angle_error_py(t_j)`` over ``n`` half tangents, over
    ANGLE_ERROR_UNIT, from ``tsum = sum_j |t_j|``: ``n + tsum (tsum + _ANGLE_ERROR_SLOPE)``
    (``sum_j t_j^2 <= tsum^2``; the one sum a vertex adds to, where the errors take three
    products each).  At most ``n`` times the sum, and close to it where one ``|t_j|``
    dominates, as near an edge, the only rows the cheap bound sends away; elsewhere that
    bound is orders of magnitude inside its tolerance."""
    return n + tsum * (tsum + _ANGLE_ERROR_SLOPE)


def _mvc_cheap_bound_py(tot, atot, esum, rmin, n):
    """An upper bound on :func:`_mvc_error_bound_py`, from the sum ``tot``, the sum of moduli
    ``atot`` of the weights, ``esum = sum_j _mvc_angle_error_py(t_j)`` and the smallest ``r_j``
    (the fast path accepts a row where it is at most ``MVC_ERROR_TOL / 2``).

    With ``l_j = w_j / W``, ``L = sum |l_j| = atot / |W|``, ``b_j = 1/r_j + 1/r_{j+1}``
    and ``rest_j = max(L - |l_j| - |l_{j+1}|, 0)``, the triangle inequality gives
    ``|1/r_j - l_j b_j| + |1/r_{j+1} - l_{j+1} b_j| + b_j rest_j <= b_j (1 + L)``
    (as ``|l_j| + |l_{j+1}| + rest_j = max(L, |l_j| + |l_{j+1}|) = L``), so each
    ``G_j <= b_j (1 + L) / |W|`` with ``b_j <= 2 / min_j r_j``, and the full bound is at most
    ``(1 + L) (2 / min r) esum / atot + (n + 2) eps L``.  This takes ``1 + 2 L`` for
    ``1 + L`` in the first term (L >= 1: a factor 3/2 at least, far above the relative
    rounding of either first term, a few n ulps; the second term is the full bound's,
    computed alike), and the caller a factor 2 more, so that where this is at most
    MVC_ERROR_TOL / 2 the full bound as computed is within MVC_ERROR_TOL and the row is
    not NaN on the careful path either: the NaN decisions stay the careful path's.
    Near an edge the full bound's exact sensitivities cancel what the triangle
    inequality cannot: those rows fail this bound and take the careful path.
    """
    L = atot / abs(tot)
    return (1.0 + 2.0 * L) * (2.0 / rmin) * esum / atot + (n + 2.0) * EPS64 * L


def _mvc_cheap_bound_within_py(tot, atot, escaled, imax, n):
    """Whether :func:`_mvc_cheap_bound_py` ``(tot, atot, ANGLE_ERROR_UNIT * escaled, 1 /
    imax, n)`` is at most ``MVC_ERROR_TOL / 2``, without a division: with ``W = tot``,
    ``a = atot``, ``U = ANGLE_ERROR_UNIT`` and ``T = MVC_ERROR_TOL / 2``, the inequality
    multiplied by its positive ``a |W| / U``,
    ``2 (|W| + 2 a) imax escaled + (n + 2) (eps / U) a^2 <= (T / U) a |W|``
    (the same within a few units of rounding, inside the factor 2 of the caller's half
    tolerance).  ``W = 0`` or NaN fails it, as the quotient's infinity or NaN does; the
    caller keeps the magnitudes where no product over- or underflows."""
    aw = abs(tot)
    lhs = 2.0 * ((aw + 2.0 * atot) * imax * escaled) + ((n + 2.0) * (EPS64 / ANGLE_ERROR_UNIT)) * (atot * atot)
    return lhs <= ((0.5 * MVC_ERROR_TOL) / ANGLE_ERROR_UNIT) * (atot * aw)


def _boundary_py(r, X, D, rmax, w, n, delta):
    """Lagrange vector at the nearest vertex, else 1-D coordinates on the first edge
    (the tests of :func:`hyperbary._backends.formulas.planar_weights`)."""
    iv = -1
    best = np.inf
    for j in range(n):
        if (r[j] <= VERTEX_TOL * rmax or r[j] <= 2.0 * delta[j]) and r[j] < best:
            best = r[j]
            iv = j
    for j in range(n):
        w[j] = 0.0
    if iv >= 0:
        w[iv] = 1.0
        return
    for j in range(n):
        jn = j + 1 if j + 1 < n else 0
        ex = _EPSF * (r[j] * r[jn]) + delta[j] * r[jn] + delta[jn] * r[j]
        if (abs(X[j]) <= ON_EDGE_TOL * (r[j] + r[jn]) * rmax or abs(X[j]) <= ex) and D[j] < 0.0:
            a, c = r[j], r[jn]
            w[j] = c / (a + c)
            w[jn] = a / (a + c)
            return


def _sphere_discrete_harmonic_py(x, y, z, nv2, e1x, e1y, e1z, e2x, e2y, e2z, V, G, cc, r, X, D, T, w, out):
    """Discrete harmonic coordinates of ``v = (x, y, z)`` (``|v|^2 = nv2``, the frame ``e1, e2`` at
    it) w.r.t. ``V (n, 3)`` into ``out``: the scalar statement of
    :func:`hyperbary._backends.formulas.sphere_discrete_harmonic` (the rational continuation
    of the gnomonic construction, defined beyond 90 degrees; NaN outside, on its poles, and
    where two ``<v, V_j>`` are 0 exactly).  ``G (n, 2)``, ``cc, r, X, D, T, w (n,)``: scratch."""
    n = V.shape[0]
    rmax = 0.0
    nzero = 0
    k = -1          # the factor cancelled: the smallest |c_k|, where it is at most SPHERE_DH_LIMIT_COS
    cmin = SPHERE_DH_LIMIT_COS
    for j in range(n):
        dx, dy, dz = V[j, 0] - x, V[j, 1] - y, V[j, 2] - z
        G[j, 0] = dx * e1x + dy * e1y + dz * e1z
        G[j, 1] = dx * e2x + dy * e2y + dz * e2z
        c = V[j, 0] * x + V[j, 1] * y + V[j, 2] * z
        cc[j] = c
        if abs(c) <= cmin and (k < 0 or abs(c) < cmin):
            cmin = abs(c)
            k = j
        if c == 0.0:
            nzero += 1
        r[j] = np.sqrt(G[j, 0] * G[j, 0] + G[j, 1] * G[j, 1])
        rmax = max(rmax, r[j])
        T[j] = 0.0
    special = False
    pos = False
    neg = False
    beyond = False
    for j in range(n):
        jn = j + 1 if j + 1 < n else 0
        Xj = G[j, 0] * G[jn, 1] - G[j, 1] * G[jn, 0]
        Dj = G[j, 0] * G[jn, 0] + G[j, 1] * G[jn, 1]
        X[j] = Xj
        D[j] = Dj
        ex = _EPSF * (r[j] * r[jn])
        special |= (r[j] <= VERTEX_TOL * rmax) or ((abs(Xj) <= ON_EDGE_TOL * (r[j] + r[jn]) * rmax or abs(Xj) <= ex)
                                                  and Dj < 0.0)
        if abs(Xj) > ex:
            pos |= Xj > 0.0
            neg |= Xj < 0.0
        else:
            beyond |= Dj >= 0.0
    if special:
        _boundary(r, X, D, rmax, w, n, T)
        den = 0.0
        for j in range(n):
            den += w[j] * cc[j]
        if not den > 0.0:                  # the antipode of a vertex or of an edge
            for j in range(n):
                out[j] = np.nan
            return
        for j in range(n):
            out[j] = w[j] * (nv2 / den)
        return
    # the polygon's orientation (sum_j det(v_{j-1}, v_j, v_{j+1})): its antipode has the other sign
    orient = 0.0
    for j in range(n):
        jp = j - 1 if j > 0 else n - 1
        jn = j + 1 if j + 1 < n else 0
        E = G[jp, 0] * G[jn, 1] - G[jp, 1] * G[jn, 0]
        orient += cc[jp] * X[j] - cc[j] * E + cc[jn] * X[jp]
    for j in range(n):
        jn = j + 1 if j + 1 < n else 0
        if abs(X[j]) > _EPSF * (r[j] * r[jn]) and not X[j] * orient > 0.0:
            neg = pos = True
    if (pos and neg) or beyond or nzero >= 2:
        for j in range(n):
            out[j] = np.nan
        return
    sigma = cc[k] if k >= 0 else 1.0       # the factor c_k cancelled symbolically
    tot = 0.0
    atot = 0.0
    for j in range(n):
        # w (sigma w_j) from the cotangents at p_{j-1} and p_{j+1} of the triangles at the edges of j
        jp = j - 1 if j > 0 else n - 1
        jn = j + 1 if j + 1 < n else 0
        qp = 1.0 if jp == k else sigma / cc[jp]
        qn = 1.0 if jn == k else sigma / cc[jn]
        wj = ((r[jp] * r[jp] * cc[j] * qp - sigma * D[jp]) / X[jp]
              + (r[jn] * r[jn] * cc[j] * qn - sigma * D[j]) / X[j])
        w[j] = wj
        tot += wj
        atot += abs(wj)
    if not abs(tot) > SPHERE_DH_CANCELLATION_TOL * atot:
        for j in range(n):
            out[j] = np.nan
        return
    for j in range(n):
        if j == k:
            # w_k / c_k: its unscaled weight, which has no 1 / c_k in it
            jp = j - 1 if j > 0 else n - 1
            jn = j + 1 if j + 1 < n else 0
            num = ((r[jp] * r[jp] * cc[j] / cc[jp] - D[jp]) / X[jp]
                   + (r[jn] * r[jn] * cc[j] / cc[jn] - D[j]) / X[j])
        else:
            num = w[j] / cc[j]
        out[j] = num * (nv2 / tot)


def _sphere_row_py(v, V, m, kind, G, kx, ky, cc, r, X, D, T, w, out):
    """Coordinates of one point ``v (3,)`` of the sphere w.r.t. the polygon ``V (n, 3)`` (with
    its hemisphere centre ``m (3,)``) into ``out (n,)``; returns the flag (0, 1 non-finite,
    2 off the sphere).

    The scalar statement of :func:`hyperbary._backends.formulas.sphere_gnomonic`
    (Duff et al.'s frame at ``v``, offsets from the exact ``V_j - v``) followed
    by the planar weights of :func:`_point_weights_py` at the gnomonic image
    ``G`` (the query at its origin) and ``lambda_j = lambda_hat_j |v|^2 / <v, V_j>``;
    NaN where a vertex is not in the open hemisphere centred at ``v``.  Mean value
    coordinates: :func:`hyperbary._backends.formulas.sphere_mean_value`'s form,
    from the undivided tangent images (defined beyond 90 degrees too); Wachspress
    coordinates: in the chart of ``m`` (:func:`hyperbary._backends.formulas.sphere_chart_offsets`);
    discrete harmonic coordinates: where a vertex is 90 degrees or more away,
    :func:`_sphere_discrete_harmonic_py` (the continuation of this construction).
    """
    n = V.shape[0]
    x, y, z = v[0], v[1], v[2]
    if not (np.isfinite(x) and np.isfinite(y) and np.isfinite(z)):
        for j in range(n):
            out[j] = np.nan
        return 1
    nv2 = x * x + y * y + z * z
    if not abs(nv2 - 1.0) <= SPHERE_TOL:
        for j in range(n):
            out[j] = np.nan
        return 2
    nv = np.sqrt(nv2)
    hx, hy, hz = x / nv, y / nv, z / nv
    sign = 1.0 if hz >= 0.0 else -1.0
    a = -1.0 / (sign + hz)
    b = hx * hy * a
    e1x, e1y, e1z = 1.0 + sign * hx * hx * a, sign * b, -sign * hx
    e2x, e2y, e2z = b, sign + hy * hy * a, -hy
    if kind == 1:
        # Wachspress: the polygon's chart at m (formulas.sphere_chart_offsets)
        mx, my, mz = m[0], m[1], m[2]
        sm = 1.0 if mz >= 0.0 else -1.0
        am = -1.0 / (sm + mz)
        bm = mx * my * am
        f1x, f1y, f1z = 1.0 + sm * mx * mx * am, sm * bm, -sm * mx
        f2x, f2y, f2z = bm, sm + my * my * am, -my
        a = x * mx + y * my + z * mz
        if not a > 0.0:
            for j in range(n):
                out[j] = np.nan
            return 0
        ve1 = x * f1x + y * f1y + z * f1z
        ve2 = x * f2x + y * f2y + z * f2z
        ia = 1.0 / a
        for j in range(n):
            dx, dy, dz = V[j, 0] - x, V[j, 1] - y, V[j, 2] - z
            ai = V[j, 0] * mx + V[j, 1] * my + V[j, 2] * mz
            md = dx * mx + dy * my + dz * mz
            iai = 1.0 / ai
            g = ia * iai
            G[j, 0] = (a * (dx * f1x + dy * f1y + dz * f1z) - md * ve1) * g
            G[j, 1] = (a * (dx * f2x + dy * f2y + dz * f2z) - md * ve2) * g
            cc[j] = a / ai
        if point_weights(0.0, 0.0, 1.0, G, cc, kind, True, kx, ky, cc, r, X, D, T, w):
            for j in range(n):
                out[j] = np.nan
            return 0
        for j in range(n):
            out[j] = w[j] * cc[j]
        return 0
    if kind == 0:
        # mean value: the undivided tangent images (formulas.sphere_tangent / sphere_mean_value)
        for j in range(n):
            dx, dy, dz = V[j, 0] - x, V[j, 1] - y, V[j, 2] - z
            G[j, 0] = dx * e1x + dy * e1y + dz * e1z
            G[j, 1] = dx * e2x + dy * e2y + dz * e2z
            cc[j] = V[j, 0] * x + V[j, 1] * y + V[j, 2] * z
        if point_weights(0.0, 0.0, 1.0, G, cc, kind, True, kx, ky, cc, r, X, D, T, w):
            for j in range(n):
                out[j] = np.nan
            return 0
        den = 0.0
        aden = 0.0
        for j in range(n):
            tj = w[j] * cc[j]
            den += tj
            aden += abs(tj)
        if not abs(den) > MVC_CANCELLATION_TOL * aden:
            for j in range(n):
                out[j] = np.nan
            return 0
        for j in range(n):
            out[j] = w[j] * (nv2 / den)
        return 0
    if kind == 2:
        # discrete harmonic with a vertex 90 degrees or more away: the continuation
        # (formulas.sphere_discrete_harmonic); elsewhere the gnomonic image below, the same
        # numbers to a few ulps and the fast path's bit for bit
        seen = True
        for j in range(n):
            seen &= V[j, 0] * x + V[j, 1] * y + V[j, 2] * z > 0.0
        if not seen:
            _sphere_discrete_harmonic(x, y, z, nv2, e1x, e1y, e1z, e2x, e2y, e2z, V, G, cc, r, X, D, T, w, out)
            return 0
    visible = True
    for j in range(n):
        dot = V[j, 0] * x + V[j, 1] * y + V[j, 2] * z
        visible &= dot > 0.0
        if not dot > 0.0:
            dot = 1.0
        dx, dy, dz = V[j, 0] - x, V[j, 1] - y, V[j, 2] - z
        g = nv / dot
        G[j, 0] = (dx * e1x + dy * e1y + dz * e1z) * g
        G[j, 1] = (dx * e2x + dy * e2y + dz * e2z) * g
        cc[j] = nv2 / dot
    if not visible or point_weights(0.0, 0.0, 1.0, G, cc, kind, True, kx, ky, cc, r, X, D, T, w):
        for j in range(n):
            out[j] = np.nan
        return 0
    for j in range(n):
        out[j] = w[j] * cc[j]
    return 0


# Until compiled() builds them, the names are the Python versions (run by
# tests, and by deform's pure-Python references).
_prange = range
_boundary = _boundary_py
_mvc_error_bound = _mvc_error_bound_py
point_weights = _point_weights_py
point_weights_jac = _point_weights_jac_py
one_minus_norm2 = _one_minus_norm2_py
_sphere_row = _sphere_row_py
_careful_row = _careful_row_py
_careful_rows = _careful_rows_py
_fast_block = _fast_block_py
_rows_from_lanes = _rows_from_lanes_py
_mvc_angle_error = _mvc_angle_error_py
_mvc_angle_errors_bound = _mvc_angle_errors_bound_py
_mvc_cheap_bound = _mvc_cheap_bound_py
_mvc_cheap_bound_within = _mvc_cheap_bound_within_py
_sphere_discrete_harmonic = _sphere_discrete_harmonic_py
_compiled = None


def _build(numba):
    """Bind the compiled versions (lazily compiled by numba on their first call)."""
    global _prange, _boundary, _mvc_error_bound, point_weights, point_weights_jac, one_minus_norm2, _compiled, _built
    _prange = numba.prange
    _boundary = numba.njit(cache=True, nogil=True)(_boundary_py)
    _mvc_error_bound = numba.njit(cache=True, nogil=True)(_mvc_error_bound_py)
    point_weights = numba.njit(cache=True, nogil=True, inline="always")(_point_weights_py)
    point_weights_jac = numba.njit(cache=True, nogil=True)(_point_weights_jac_py)
    one_minus_norm2 = numba.njit(cache=True, nogil=True)(_one_minus_norm2_py)
    global _sphere_row, _sphere_discrete_harmonic
    _sphere_discrete_harmonic = numba.njit(cache=True, nogil=True, inline="always")(_sphere_discrete_harmonic_py)
    _sphere_row = numba.njit(cache=True, nogil=True, inline="always")(_sphere_row_py)
    global _careful_row, _careful_rows, _fast_block, _mvc_angle_error, _mvc_angle_errors_bound, _mvc_cheap_bound
    global _mvc_cheap_bound_within, _rows_from_lanes
    _mvc_angle_error = numba.njit(cache=True, nogil=True, inline="always")(_mvc_angle_error_py)
    _mvc_angle_errors_bound = numba.njit(cache=True, nogil=True, inline="always")(_mvc_angle_errors_bound_py)
    _mvc_cheap_bound = numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")(
        _mvc_cheap_bound_py)
    _mvc_cheap_bound_within = numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")(
        _mvc_cheap_bound_within_py)
    _careful_row = numba.njit(cache=True, nogil=True)(_careful_row_py)
    _careful_rows = numba.njit(cache=True, nogil=True)(_careful_rows_py)
    # error_model="numpy": no zero-division checks (a branch per division) in the lanes
    _rows_from_lanes = numba.njit(cache=True, nogil=True, inline="always")(_rows_from_lanes_py)
    _fast_block = numba.njit(cache=True, nogil=True, error_model="numpy")(_fast_block_py)
    _compiled = numba.njit(parallel=True, cache=True, nogil=True)(_coordinates_kernel_py)
    _built = True


def polygon_argument(a):
    """The polygon's ``Z`` or ``S`` as the compiled kernels take them: a fresh writable
    C-contiguous float64 copy (a few values).  A read-only array (a cage deformation keeps
    its cages so) is another type to numba, and another compile of the kernel it enters
    (the careful pass: 34 s)."""
    return np.array(a, dtype=np.float64, order="C")


def coordinates_kernel(points, Z, S, kind, model, out=None, fast=True):
    """Model coordinates of raw ``model`` points ``(m, d)`` w.r.t. the validated disk
    polygon ``Z (n, 2)`` with ``S = 1 - |Z|^2`` (for ``"euclidean"``: the planar
    polygon, ``S`` unused; for ``"sphere"``: the polygon ``(n, 3)`` and its
    hemisphere centre ``(3,)``), into ``out (m, n)`` (float64, C-contiguous) when given.

    ``fast=False`` runs every row through the careful scalar path (the reference
    the fast path is tested against).

    Returns ``(out, flags, counts)``; ``flags`` (uint8, m) is 1 where a point was
    non-finite, 2 outside the domain, 3 below the upper sheet (that row is NaN),
    plus ``CAREFUL`` where the row took the careful path; ``counts (4,)`` the
    number of rows with each of the flags 0..3.
    """
    if not compiled():
        raise ImportError("the compiled kernels need numba: pip install 'hyperbary[fast]' "
                          "(and a backend other than 'numpy')")
    pts = np.ascontiguousarray(points, dtype=np.float64)
    m = pts.shape[0]
    if out is None:
        out = np.empty((m, Z.shape[0]))
    flags = np.empty(m, dtype=np.uint8)
    counts = np.empty(((m + KERNEL_CHUNK_ROWS - 1) // KERNEL_CHUNK_ROWS, 4), dtype=np.int64)
    _compiled(pts, polygon_argument(Z), polygon_argument(S), KIND_ID[kind], MODEL_ID[model], out, flags, counts,
              bool(fast))
    return out, flags, counts.sum(axis=0)
