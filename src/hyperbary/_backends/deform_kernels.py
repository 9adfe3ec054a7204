"""Compiled kernels of the cage deformation (numba), and their pure-Python statements.

Each ``_py_*`` function is plain Python in numba's subset: :func:`compiled`
compiles them on first use (cached on disk) after binding the compiled
versions to the ``_nb_*`` names they call.  They compute what the NumPy path
of :mod:`hyperbary.deform` computes (the map, Newton's method, the
containment test, bilinear sampling), point by point.

A cage enters every kernel as one :class:`DeformCage` (``f(u) = sum_i
phi_i(u; A) b_i``), Newton's settings as one :class:`NewtonOptions`, and the
per-thread work arrays as one scratch tuple: numba passes such tuples by
value, so the bundles cost nothing against separate arguments (measured on
the warp benchmark).
"""

from __future__ import annotations

from collections import namedtuple
from enum import IntEnum

import numpy as np

from .._tolerances import (
    DEFORM_CHAIN,
    DEFORM_EDGE_REL,
    DEFORM_FD_STEP,
    DEFORM_JAC_EVERY,
    DEFORM_MAP_CHUNK,
    DEFORM_NEWTON_CHUNK,
)
from . import KIND_CODE, MODEL_CODE, get_backend
from . import kernels as _kernels

__all__ = ["DeformCage", "NewtonOptions", "InverseStatus", "make_cage", "compiled", "active"]


class InverseStatus(IntEnum):
    """The outcome of inverting a cage deformation at one point (the kernels' and NumPy's codes)."""

    #: Newton's method reached the tolerance.
    CONVERGED = 0
    #: The start was off the disk, or ``f`` is undefined there.
    BAD_START = 1
    #: No step along the Newton direction decreased the residual.
    STALLED = 2
    #: The iteration limit was reached.
    MAX_ITERATIONS = 3
    #: Outside the disk or the target cage: not attempted.
    OUTSIDE = 4


# plain ints for the kernels (numba freezes module globals as constants)
_CONVERGED = int(InverseStatus.CONVERGED)
_BAD_START = int(InverseStatus.BAD_START)
_STALLED = int(InverseStatus.STALLED)
_MAX_ITERATIONS = int(InverseStatus.MAX_ITERATIONS)
_OUTSIDE = int(InverseStatus.OUTSIDE)
_POINCARE = MODEL_CODE["poincare"]
_NO_GUESS = (0.0, 0.0, 0.0, 0.0)

#: A cage prepared for the kernels: ``A (n, 2)`` the cage whose coordinates are
#: taken, ``SA (n,)`` its ``1 - |a|^2``, ``B``, ``SB`` the cage they are applied
#: to, ``G (n, n)`` ``cosh d(b_i, b_j)`` (the hyperboloid normalisation), and the
#: codes ``kind`` (:data:`KIND_CODE`) and ``model`` (:data:`MODEL_CODE`).
DeformCage = namedtuple("DeformCage", "A SA B SB G kind model")

#: Newton's settings: the squared half-sinh thresholds of convergence and of
#: Jacobian reuse, the iteration limit and the halvings per step.
NewtonOptions = namedtuple("NewtonOptions", "z2tol z2reuse maxit maxhalv")


def make_cage(A, SA, B, SB, kind, model):
    """The :class:`DeformCage` of ``f(u) = sum_i phi_i(u; A) b_i`` (kind, model by name).

    Examples
    --------
    >>> Z = 0.5 * np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    >>> S = 1.0 - (Z ** 2).sum(axis=1)
    >>> c = make_cage(Z, S, Z, S, "mean_value", "hyperboloid")
    >>> c.G.shape, c.kind, c.model
    ((3, 3), 0, 1)
    """
    d = B[:, None, :] - B[None, :, :]
    G = 1.0 + 2.0 * (d[..., 0] ** 2 + d[..., 1] ** 2) / (SB[:, None] * SB[None, :])
    return DeformCage(A, SA, B, SB, G, KIND_CODE[kind], MODEL_CODE[model])


_nb_om2 = _kernels.one_minus_norm2
_nb_weights = _kernels.point_weights
_nb_weights_jac = _kernels.point_weights_jac
_nb_point = _nb_z2 = _nb_point_jac = _nb_fd_jac = _nb_solve = _nb_in_poly = _nb_scratch = None
_prange = range


def _py_scratch(n):
    """The work arrays of the per-query kernels, for a cage of ``n`` vertices."""
    return (np.empty(n), np.empty(n), np.empty(n), np.empty(n),
            np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty((16, n)))


def _py_point(ux, uy, cage, scr):
    """f at one point (the formulas of the NumPy evaluation, scalar); NaN where undefined.

    ``cage`` is a :class:`DeformCage`, ``scr`` the scratch of :func:`_py_scratch`.
    The coordinates come from the core's per-query kernel
    (:func:`hyperbary._backends.kernels.point_weights`), shared with the
    coordinate functions.
    """
    A, SA, B, SB, G, kind, model = cage
    kx, ky, ic, r, X, D, T, lam, d = scr
    n = A.shape[0]
    s = _nb_om2(ux, uy)
    if _nb_weights(ux, uy, s, A, SA, kind, False, kx, ky, ic, r, X, D, T, lam):
        return np.nan, np.nan
    fx = 0.0
    fy = 0.0
    if model == _POINCARE:                   # poincare: phi_i = lambda_hat_i s^2 cc_i, as the core
        s2 = s * s
        for i in range(n):
            phi = lam[i] * (s2 * ic[i])
            fx += phi * B[i, 0]
            fy += phi * B[i, 1]
        return fx, fy
    bz = 0.0                                 # hyperboloid: normalize(sum lambda_i B~_i)
    for i in range(n):
        lam[i] = lam[i] * ((SA[i] * s) * ic[i])     # lambda_i = lambda_hat_i / cosh(theta_i), as the core
        c = lam[i] / SB[i]
        fx += 2.0 * c * B[i, 0]
        fy += 2.0 * c * B[i, 1]
        bz += c * (2.0 - SB[i])
    N2 = 0.0
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += G[i, j] * lam[j]
        N2 += lam[i] * acc
    if not (N2 > 0.0 and bz > 0.0):
        return np.nan, np.nan
    t = 1.0 / (np.sqrt(N2) + bz)
    return fx * t, fy * t


def _py_point_jac(ux, uy, cage, scr):
    """f and its Jacobian at one point, by forward-mode derivatives through the
    per-query kernel (:func:`hyperbary._backends.kernels.point_weights_jac`).

    Returns ``(fx, fy, j00, j01, j10, j11, code)``, ``j_ab = d f_a / d u_b``;
    code 0, 1 where f is undefined (NaN), 2 where the Jacobian is not
    available (a boundary case of the coordinates: f is right, the caller
    takes differences).  f is computed by the operations of :func:`_py_point`.
    """
    A, SA, B, SB, G, kind, model = cage
    kx, ky, ic, r, X, D, T, lam, d = scr
    n = A.shape[0]
    nan = np.nan
    s = _nb_om2(ux, uy)
    code = _nb_weights_jac(ux, uy, s, A, SA, kind, kx, ky, ic, r, X, D, T, lam, d)
    if code == 1:
        return nan, nan, nan, nan, nan, nan, 1
    dsa = -2.0 * ux
    dsb = -2.0 * uy
    fx = fy = 0.0
    j00 = j01 = j10 = j11 = 0.0
    if model == _POINCARE:                   # phi_i = lambda_hat_i s^2 cc_i
        s2 = s * s
        ta = 2.0 * s * dsa
        tb = 2.0 * s * dsb
        for i in range(n):
            q = s2 * ic[i]
            phi = lam[i] * q
            pa = d[0, i] * q + lam[i] * (ta * ic[i] + s2 * d[2, i])
            pb = d[1, i] * q + lam[i] * (tb * ic[i] + s2 * d[3, i])
            fx += phi * B[i, 0]
            fy += phi * B[i, 1]
            j00 += pa * B[i, 0]
            j01 += pb * B[i, 0]
            j10 += pa * B[i, 1]
            j11 += pb * B[i, 1]
        return fx, fy, j00, j01, j10, j11, code
    bz = 0.0
    bza = bzb = 0.0
    for i in range(n):
        cc = ic[i]
        q = (SA[i] * s) * cc                 # 1 / cosh(theta_i) and its derivatives
        la = d[0, i] * q + lam[i] * (SA[i] * (dsa * cc + s * d[2, i]))
        lb = d[1, i] * q + lam[i] * (SA[i] * (dsb * cc + s * d[3, i]))
        d[6, i] = la
        d[7, i] = lb
        lam[i] = lam[i] * q
        c = lam[i] / SB[i]
        fx += 2.0 * c * B[i, 0]
        fy += 2.0 * c * B[i, 1]
        bz += c * (2.0 - SB[i])
        ca = la / SB[i]
        cb = lb / SB[i]
        j00 += 2.0 * ca * B[i, 0]
        j01 += 2.0 * cb * B[i, 0]
        j10 += 2.0 * ca * B[i, 1]
        j11 += 2.0 * cb * B[i, 1]
        bza += ca * (2.0 - SB[i])
        bzb += cb * (2.0 - SB[i])
    N2 = 0.0
    na = nb = 0.0
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += G[i, j] * lam[j]
        N2 += lam[i] * acc
        na += d[6, i] * acc
        nb += d[7, i] * acc
    if not (N2 > 0.0 and bz > 0.0):
        return nan, nan, nan, nan, nan, nan, 1
    N = np.sqrt(N2)
    t = 1.0 / (N + bz)
    ga = (na / N + bza) * t                  # d log(N + bz): dN = d(N2) / (2N), d(N2) = 2 lam G dlam
    gb = (nb / N + bzb) * t
    Fx, Fy = fx * t, fy * t
    return Fx, Fy, j00 * t - Fx * ga, j01 * t - Fx * gb, j10 * t - Fy * ga, j11 * t - Fy * gb, code


def _py_fd_jac(xx, xy, fx, fy, cage, scr):
    """The forward-difference Jacobian (where the analytic one is not available)."""
    h = DEFORM_FD_STEP * _nb_om2(xx, xy)
    gx, gy = _nb_point(xx + h, xy, cage, scr)
    j00, j10 = (gx - fx) / h, (gy - fy) / h
    gx, gy = _nb_point(xx, xy + h, cage, scr)
    return j00, (gx - fx) / h, j10, (gy - fy) / h


def _py_solve(yx, yy, xx, xy, cage, opts, scr, use_j, guess):
    """Newton's method for f(x) = y at one point from the start (xx, xy).

    The Jacobian is analytic (:func:`_py_point_jac`; differences in the
    boundary cases), recomputed at the current iterate unless the residual
    is below DEFORM_JAC_REUSE (then the last one is kept while it gives a
    decrease); each step is halved until the residual decreases.

    With ``use_j`` the given Jacobian (a neighbour's) is tried first, while
    the residual is below DEFORM_JAC_REUSE.

    Returns ``(xx, xy, fx, fy, z2, iterations, status, j00, j01, j10, j11,
    computed)`` with the last Jacobian used (``computed``: by this call, not
    the given one) and status an :class:`InverseStatus` value.  ``opts`` is
    :class:`NewtonOptions`; ``guess`` the given Jacobian ``(j00, j01, j10, j11)``.
    """
    z2tol, z2reuse, maxit, maxhalv = opts
    j00, j01, j10, j11 = guess
    nan = np.nan
    sy = _nb_om2(yx, yy)
    if not (np.isfinite(xx) and np.isfinite(xy) and _nb_om2(xx, xy) > 0.0):
        return xx, xy, nan, nan, np.inf, 0, _BAD_START, nan, nan, nan, nan, False
    computed = not use_j
    if use_j:
        fx, fy = _nb_point(xx, xy, cage, scr)
        zz = _nb_z2(fx, fy, yx, yy, sy)
        have_j = zz <= z2reuse
        fresh = False
    else:
        fx, fy, j00, j01, j10, j11, code = _nb_point_jac(xx, xy, cage, scr)
        zz = _nb_z2(fx, fy, yx, yy, sy)
        if code == 2 and zz < np.inf:
            j00, j01, j10, j11 = _nb_fd_jac(xx, xy, fx, fy, cage, scr)
        have_j = True
        fresh = True
    if not zz < np.inf:
        return xx, xy, fx, fy, zz, 0, _BAD_START, j00, j01, j10, j11, computed
    it = 0
    st = _CONVERGED
    while zz > z2tol:
        if it >= maxit:
            st = _MAX_ITERATIONS
            break
        if not have_j:
            gx, gy, j00, j01, j10, j11, code = _nb_point_jac(xx, xy, cage, scr)
            if code == 2:
                j00, j01, j10, j11 = _nb_fd_jac(xx, xy, fx, fy, cage, scr)
            have_j = True
            fresh = True
            computed = True
        it += 1
        rx, ry = yx - fx, yy - fy
        det = j00 * j11 - j01 * j10
        sx = (j11 * rx - j01 * ry) / det
        sy_ = (j00 * ry - j10 * rx) / det
        t = 1.0
        ok = False
        if np.isfinite(sx) and np.isfinite(sy_):
            for _h in range(maxhalv):
                nx, ny = xx + t * sx, xy + t * sy_
                if _nb_om2(nx, ny) > 0.0:
                    gx, gy = _nb_point(nx, ny, cage, scr)
                    zn = _nb_z2(gx, gy, yx, yy, sy)
                    if zn < zz:
                        xx, xy, fx, fy, zz = nx, ny, gx, gy, zn
                        ok = True
                        break
                t *= 0.5
        if ok:
            fresh = False
            have_j = zz <= z2reuse
        elif fresh:
            st = _STALLED
            break
        else:
            have_j = False                   # retry with a fresh Jacobian
    return xx, xy, fx, fy, zz, it, st, j00, j01, j10, j11, computed


def _py_in_poly(px, py, K):
    """Whether the planar point (px, py) is in the polygon K, boundary included (crossing number)."""
    n = K.shape[0]
    inside = False
    edge = False
    for i in range(n):
        j = i + 1
        if j == n:
            j = 0
        ax, ay, bx, by = K[i, 0], K[i, 1], K[j, 0], K[j, 1]
        ex, ey = bx - ax, by - ay
        cross = ex * (py - ay) - ey * (px - ax)
        along = ex * (px - ax) + ey * (py - ay)
        le2 = ex * ex + ey * ey
        if abs(cross) <= DEFORM_EDGE_REL * le2 and along >= 0.0 and along <= le2:
            edge = True
        if (ay > py) != (by > py):
            if px < ax + (py - ay) * ex / ey:
                inside = not inside
    return inside or edge


#: Columns of an image row inverted as one chain (each pixel's Newton start
#: predicted from its left neighbour's solution); chains start at multiples
#: of this absolute column, so a tiled warp inverts every pixel exactly as
#: the whole-image warp does.


def _py_warp_grid(H, W, r0, r1, c0, c1, stride, box, KQ, fwd, bwd, opts, x, z2, it, status):
    """Invert f at the pixel centres of rows r0:r1, columns c0:c1 of an H x W image.

    ``fwd`` is the map's :class:`DeformCage`, ``bwd`` the backward map's (the
    starts), ``opts`` :class:`NewtonOptions`, ``KQ`` the Klein images of Q;
    ``box`` is ``(xmin, xmax, ymin, ymax)`` of a box containing Q (pixels
    outside it are outside Q).  Pixels outside the disk or Q get status OUTSIDE; the others are
    solved by :func:`_py_solve`, the first pixel of a chain (and any pixel
    whose predicted start fails) from the backward map, the next ones from
    the previous pixel's solution plus its Jacobian's inverse applied to the
    step in y (error O(pixel^2)), so that one Newton step usually converges.
    """
    n = fwd.A.shape[0]
    nr = r1 - r0
    cs = (c0 // DEFORM_CHAIN) * DEFORM_CHAIN
    nch = (c1 - cs + DEFORM_CHAIN - 1) // DEFORM_CHAIN
    ntask = nr * nch
    for tk in _prange(ntask):
        scr = _nb_scratch(n)
        task = (tk * stride) % ntask          # interleaved, so both halves of the picture share the threads
        ri = task // nch
        row = r0 + ri
        yy = 1.0 - (2.0 * row + 1.0) / H
        chain = False
        px = py = pfx = pfy = i00 = i01 = i10 = i11 = 0.0
        ax = ay = bx = by = 0.0
        # the solutions at the three columns before the last (p: the last), nx of all four known
        p1x = p1y = p2x = p2y = p3x = p3y = p4x = p4y = 0.0
        nx = 0
        # the last three Jacobians computed in the chain, at columns col1 > col2 > col3 (-1: none)
        a00 = a01 = a10 = a11 = b00 = b01 = b10 = b11 = e00 = e01 = e10 = e11 = 0.0
        col1 = col2 = col3 = -1
        lo = cs + (task % nch) * DEFORM_CHAIN
        rowin = yy >= box[2] and yy <= box[3]
        for col in range(lo, min(c1, lo + DEFORM_CHAIN)):
            yx = (2.0 * col + 1.0) / W - 1.0
            inside = False
            sy = 0.0
            if rowin and yx >= box[0] and yx <= box[1]:
                sy = _nb_om2(yx, yy)
            if sy > 0.0:
                q = 2.0 - sy
                inside = _nb_in_poly(2.0 * yx / q, 2.0 * yy / q, KQ)
            if not inside:
                chain = False
                if col >= c0:
                    x[ri, col - c0, 0] = np.nan
                    x[ri, col - c0, 1] = np.nan
                    z2[ri, col - c0] = np.nan
                    it[ri, col - c0] = 0
                    status[ri, col - c0] = _OUTSIDE
                continue
            st = _BAD_START
            if chain:
                # first-order prediction plus the last prediction's error (~ x'' h^2 / 2, slowly varying)
                ex, ey = yx - pfx, yy - pfy
                bx = px + i00 * ex + i01 * ey
                by = py + i10 * ex + i11 * ey
                if nx >= 4:
                    # the cubic through the last four solutions: within ~h^4 x^(4) (measured at
                    # 2048^2: median 5e-11, under the tolerance for 70% of the pixels, which then
                    # need no Newton step; the first-order start below is within ~h^3)
                    qx = 4.0 * (p1x + p3x) - 6.0 * p2x - p4x
                    qy = 4.0 * (p1y + p3y) - 6.0 * p2y - p4y
                else:
                    qx = bx + ax
                    qy = by + ay
                reuse = col2 >= 0 and col - col1 < DEFORM_JAC_EVERY
                g00 = g01 = g10 = g11 = 0.0
                if reuse and col3 >= 0:               # quadratic extrapolation of the last three
                    w1 = (col - col2) * (col - col3) / ((col1 - col2) * (col1 - col3))
                    w2 = (col - col1) * (col - col3) / ((col2 - col1) * (col2 - col3))
                    w3 = (col - col1) * (col - col2) / ((col3 - col1) * (col3 - col2))
                    g00 = w1 * a00 + w2 * b00 + w3 * e00
                    g01 = w1 * a01 + w2 * b01 + w3 * e01
                    g10 = w1 * a10 + w2 * b10 + w3 * e10
                    g11 = w1 * a11 + w2 * b11 + w3 * e11
                elif reuse:                           # linear extrapolation of the last two
                    t = (col - col1) / (col1 - col2)
                    g00 = a00 + t * (a00 - b00)
                    g01 = a01 + t * (a01 - b01)
                    g10 = a10 + t * (a10 - b10)
                    g11 = a11 + t * (a11 - b11)
                out = _nb_solve(yx, yy, qx, qy, fwd, opts, scr, reuse, (g00, g01, g10, g11))
                st = out[6]
            if st != _CONVERGED:                           # a chain (re)starts from the backward map
                chain = False
                sx, sy_ = _nb_point(yx, yy, bwd, scr)
                out = _nb_solve(yx, yy, sx, sy_, fwd, opts, scr, False, _NO_GUESS)
                st = out[6]
            xx, xy, fx, fy, zz, nit, st, j00, j01, j10, j11, computed = out
            det = j00 * j11 - j01 * j10
            newchain = st == _CONVERGED and np.isfinite(det) and det != 0.0
            if newchain:
                # for the cubic's history, the solution refined by the Newton step that its last
                # residual gives (no evaluation): one accepted without a step is only within the
                # tolerance, and the cubic would amplify that error eightfold
                rx, ry = yx - fx, yy - fy
                p4x, p4y, p3x, p3y, p2x, p2y = p3x, p3y, p2x, p2y, p1x, p1y
                p1x = xx + (j11 * rx - j01 * ry) / det
                p1y = xy + (j00 * ry - j10 * rx) / det
                if chain:
                    ax, ay = xx - bx, xy - by            # the first-order prediction's error, for the next one
                    nx = min(nx + 1, 4)
                else:
                    ax = ay = 0.0
                    nx = 1
                if computed:
                    if not chain:
                        col2 = col3 = -1
                    else:
                        e00, e01, e10, e11, col3 = b00, b01, b10, b11, col2
                        b00, b01, b10, b11, col2 = a00, a01, a10, a11, col1
                    a00, a01, a10, a11, col1 = j00, j01, j10, j11, col
                px, py, pfx, pfy = xx, xy, fx, fy
                i00, i01, i10, i11 = j11 / det, -j01 / det, -j10 / det, j00 / det
            chain = newchain
            if not chain:
                col1 = col2 = col3 = -1
            if col >= c0:
                x[ri, col - c0, 0] = xx if st == _CONVERGED else np.nan
                x[ri, col - c0, 1] = xy if st == _CONVERGED else np.nan
                z2[ri, col - c0] = zz
                it[ri, col - c0] = nit
                status[ri, col - c0] = st


def _py_batch(x, cage, f):
    """f at every point, in parallel chunks."""
    m = x.shape[0]
    n = cage.A.shape[0]
    chunk = DEFORM_MAP_CHUNK
    for c in _prange((m + chunk - 1) // chunk):
        scr = _nb_scratch(n)
        for p in range(c * chunk, min(m, (c + 1) * chunk)):
            fx, fy = _nb_point(x[p, 0], x[p, 1], cage, scr)
            f[p, 0] = fx
            f[p, 1] = fy


def _py_z2(fx, fy, yx, yy, sy):
    """|f - y|^2 / ((1-|f|^2)(1-|y|^2)) = sinh^2(d(f, y) / 2); inf off the disk or undefined."""
    sf = _nb_om2(fx, fy)
    if not (sf > 0.0):
        return np.inf
    dx, dy = fx - yx, fy - yy
    return (dx * dx + dy * dy) / (sf * sy)


def _py_newton(y, x0, cage, opts, x, z2, it, status):
    """Newton's method (:func:`_py_solve`) at every point, in parallel chunks (status: InverseStatus)."""
    m = y.shape[0]
    n = cage.A.shape[0]
    chunk = DEFORM_NEWTON_CHUNK
    for c in _prange((m + chunk - 1) // chunk):
        scr = _nb_scratch(n)
        for p in range(c * chunk, min(m, (c + 1) * chunk)):
            out = _nb_solve(y[p, 0], y[p, 1], x0[p, 0], x0[p, 1], cage, opts, scr, False, _NO_GUESS)
            x[p, 0] = out[0]
            x[p, 1] = out[1]
            z2[p] = out[4]
            it[p] = out[5]
            status[p] = out[6]


def _py_sample(win, wr0, wc0, H, W, x, status, out, C, integer, hi, add_alpha):
    """Bilinear samples (edges clamped, as map_coordinates(order=1, mode="nearest")) of the input
    window ``win`` (rows from wr0, columns from wc0 of an H x W image) at the inverted pixels'
    preimages ``x``, into ``out``; integers rounded and clipped to [0, hi]."""
    nr, nc = status.shape
    h, w = win.shape[0], win.shape[1]
    for i in _prange(nr):
        for j in range(nc):
            if status[i, j] != 0:
                continue
            rr = ((1.0 - x[i, j, 1]) * H - 1.0) * 0.5 - wr0
            cc = ((x[i, j, 0] + 1.0) * W - 1.0) * 0.5 - wc0
            fr = np.floor(rr)
            fc = np.floor(cc)
            tr = rr - fr
            tc = cc - fc
            i0 = min(max(int(fr), 0), h - 1)
            i1 = min(max(int(fr) + 1, 0), h - 1)
            j0 = min(max(int(fc), 0), w - 1)
            j1 = min(max(int(fc) + 1, 0), w - 1)
            for k in range(C):
                v = ((1.0 - tr) * ((1.0 - tc) * win[i0, j0, k] + tc * win[i0, j1, k])
                     + tr * ((1.0 - tc) * win[i1, j0, k] + tc * win[i1, j1, k]))
                if integer:
                    v = min(max(np.rint(v), 0.0), hi)
                out[i, j, k] = v
            if add_alpha:
                out[i, j, C] = hi


def _py_in_polygon(k, K, out):
    """Crossing-number test of planar points ``k`` against the polygon ``K``, boundary included."""
    for p in _prange(k.shape[0]):
        out[p] = _nb_in_poly(k[p, 0], k[p, 1], K)



Kernels = namedtuple("Kernels", "batch newton in_polygon warp_grid sample point point_jac")
_COMPILED = None


def _build():
    global _nb_point, _nb_z2, _nb_point_jac, _nb_fd_jac, _nb_solve, _nb_in_poly, _nb_scratch, _prange
    global _nb_om2, _nb_weights, _nb_weights_jac
    import numba

    # the coordinate kernels are compiled lazily too (by compiled() below): bind their compiled versions
    _nb_om2 = _kernels.one_minus_norm2
    _nb_weights = _kernels.point_weights
    _nb_weights_jac = _kernels.point_weights_jac

    opts = dict(cache=True, error_model="numpy", nogil=True)
    _prange = numba.prange
    _nb_scratch = numba.njit(**opts)(_py_scratch)
    _nb_point = numba.njit(**opts)(_py_point)
    _nb_z2 = numba.njit(**opts)(_py_z2)
    _nb_point_jac = numba.njit(**opts)(_py_point_jac)
    _nb_fd_jac = numba.njit(**opts)(_py_fd_jac)
    _nb_solve = numba.njit(**opts)(_py_solve)
    _nb_in_poly = numba.njit(**opts)(_py_in_poly)
    return Kernels(numba.njit(parallel=True, **opts)(_py_batch),
                   numba.njit(parallel=True, **opts)(_py_newton),
                   numba.njit(parallel=True, **opts)(_py_in_polygon),
                   numba.njit(parallel=True, **opts)(_py_warp_grid),
                   numba.njit(parallel=True, **opts)(_py_sample),
                   _nb_point, _nb_point_jac)


def compiled():
    """The compiled deformation kernels (a :class:`Kernels` tuple), or None without numba.

    Compiled on first call; None when numba is not installed or the
    coordinate kernels were not compiled (``HYPERBARY_BACKEND=numpy`` at import).
    """
    global _COMPILED
    if _COMPILED is None:
        _COMPILED = _build() if _kernels.compiled() else False
    return _COMPILED or None


def active():
    """The compiled kernels when the backend switch says numba (:func:`get_backend`), else None."""
    if get_backend() != "numba":
        return None
    return compiled()
