"""Compiled CPU kernels (numba, the ``[fast]`` extra), used when the backend is
``"numba"`` (or ``"auto"`` and numba imports): see :func:`hyperbary.set_backend`.

numba is imported, and the kernels compiled (from numba's on-disk cache after
the first run), on first use only: ``import hyperbary`` does not import it.

The coordinate kernel fuses, per query, the Moebius translation to the origin,
the Klein (= gnomonic) image, the planar weights with the boundary cases, the
normalisation and the model's rescaling: the scalar statement of the formulas
of :mod:`hyperbary._backends.formulas`, in the same operation order, held to
them by tests/test_backends.py.
"""

from __future__ import annotations

import numpy as np

from . import KIND_CODE as KIND_ID, MODEL_CODE as MODEL_ID, _choice_allows_numba, get_backend, numba_module
from .._tolerances import (FRAME_ROUNDING_UNITS, HYPERBOLOID_TOL, INPUT_ROUNDING_UNITS, KERNEL_BLOCK_ROWS,
                           MVC_CANCELLATION_TOL, MVC_ERROR_TOL, ON_EDGE_TOL, SPHERE_DH_CANCELLATION_TOL,
                           SPHERE_DH_LIMIT_COS, SPHERE_TOL, VERTEX_TOL)
from .formulas import EPS64, SPLIT64

_EPSF = FRAME_ROUNDING_UNITS * EPS64      # rounding of the frame's offsets
_EPSI = INPUT_ROUNDING_UNITS * EPS64      # rounding of the inputs

__all__ = ["available", "compiled", "coordinates_kernel", "point_weights", "point_weights_jac",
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


def _coordinates_kernel_py(pts, Z, S, kind, model, out, flags):
    """Coordinates of raw model points ``pts (m, d)``; ``flags[i]`` is set to 1 for
    a non-finite point, 2 for one outside the model's domain, 3 below the
    hyperboloid's upper sheet (the caller raises)."""
    m, n = pts.shape[0], Z.shape[0]
    nblocks = (m + KERNEL_BLOCK_ROWS - 1) // KERNEL_BLOCK_ROWS
    for b in _prange(nblocks):
        kx = np.empty(n)
        ky = np.empty(n)
        cc = np.empty(n)
        r = np.empty(n)
        X = np.empty(n)
        D = np.empty(n)
        w = np.empty(n)
        T = np.empty(n)
        G = np.empty((n, 2))
        for i in range(b * KERNEL_BLOCK_ROWS, min(m, (b + 1) * KERNEL_BLOCK_ROWS)):
            if model == 4:
                flags[i] = _sphere_row(pts[i], Z, S, kind, G, kx, ky, cc, r, X, D, T, w, out[i])
                continue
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
            flags[i] = flag
            if flag:
                for j in range(n):
                    out[i, j] = np.nan
                continue
            if point_weights(ux, uy, si, Z, S, kind, model == 0, kx, ky, cc, r, X, D, T, w):
                for j in range(n):
                    out[i, j] = np.nan
                continue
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
                for j in range(n):
                    out[i, j] = w[j] * (s2 * cc[j]) * ((2.0 - S[j]) / (2.0 - si))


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
        t = T[j]
        acc += ((0.5 * _EPSF) * (1.0 + t * t) + (2.0 * EPS64) * abs(t)) * G
    return acc / L + (n + 2.0) * EPS64 * L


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
    discrete harmonic coordinates: :func:`_sphere_discrete_harmonic_py` (defined beyond 90 degrees too).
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
        for j in range(n):
            dx, dy, dz = V[j, 0] - x, V[j, 1] - y, V[j, 2] - z
            ai = V[j, 0] * mx + V[j, 1] * my + V[j, 2] * mz
            md = dx * mx + dy * my + dz * mz
            g = 1.0 / (a * ai)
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
        # discrete harmonic: the continuation beyond 90 degrees (formulas.sphere_discrete_harmonic)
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
    _compiled = numba.njit(parallel=True, cache=True, nogil=True)(_coordinates_kernel_py)
    _built = True


def coordinates_kernel(points, Z, S, kind, model, out=None):
    """Model coordinates of raw ``model`` points ``(m, d)`` w.r.t. the validated disk
    polygon ``Z (n, 2)`` with ``S = 1 - |Z|^2`` (for ``"euclidean"``: the planar
    polygon, ``S`` unused), into ``out (m, n)`` (C-contiguous) when given.

    Returns ``(out, flags)``; ``flags`` (uint8, m) is non-zero where a point was
    invalid (1 non-finite, 2 outside the domain, 3 lower sheet) and that row is NaN.
    """
    if not compiled():
        raise ImportError("the compiled kernels need numba: pip install 'hyperbary[fast]' "
                          "(and a backend other than 'numpy')")
    pts = np.ascontiguousarray(points, dtype=np.float64)
    if out is None:
        out = np.empty((pts.shape[0], Z.shape[0]))
    flags = np.empty(pts.shape[0], dtype=np.uint8)
    _compiled(pts, np.ascontiguousarray(Z), np.ascontiguousarray(S), KIND_ID[kind], MODEL_ID[model], out, flags)
    return out, flags
