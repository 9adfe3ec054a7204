"""Compiled kernels of the cage deformation (numba), and their pure-Python statements.

Each ``_py_*`` function is plain Python in numba's subset: :func:`compiled`
compiles them on first use (cached on disk) after binding the compiled
versions to the ``_nb_*`` names they call.  They compute what the NumPy path
of :mod:`hyperbary.deform` computes (the map, Newton's method, the
containment test, bilinear sampling), point by point; the image inverse
evaluates f for many pixels at once (:func:`_py_lanes_point`, the same
operations as the scalar :func:`_py_point` in lanes, held to it bit for bit
by tests/deform/test_deform_scale.py).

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
    DEFORM_EDGE_REL,
    DEFORM_FD_STEP,
    DEFORM_MAP_CHUNK,
    DEFORM_LANE_STEPS,
    DEFORM_LANES,
    DEFORM_NEWTON_CHUNK,
    DEFORM_ROW_BLOCK,
    FRAME_ROUNDING_UNITS,
    INPUT_ROUNDING_UNITS,
    MVC_ERROR_TOL,
    ON_EDGE_TOL,
    VERTEX_TOL,
)
from . import KIND_CODE, MODEL_CODE, get_backend
from . import kernels as _kernels
from .formulas import EPS64

_EPSF = FRAME_ROUNDING_UNITS * EPS64      # as the core's kernels (hyperbary._backends.kernels)
_EPSI = INPUT_ROUNDING_UNITS * EPS64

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
_nb_lanes_scratch = _nb_lanes_point = _nb_scalar_pixel = None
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


def _py_scalar_pixel(yx, yy, sx, sy_, fwd, bwd, opts, scr):
    """One pixel by the scalar Newton's method from (sx, sy_), then (if that fails) from
    the backward map's value; :func:`_py_solve`'s tuple."""
    out = _nb_solve(yx, yy, sx, sy_, fwd, opts, scr, False, _NO_GUESS)
    if out[6] != _CONVERGED:
        bx, by = _nb_point(yx, yy, bwd, scr)
        out = _nb_solve(yx, yy, bx, by, fwd, opts, scr, False, _NO_GUESS)
    return out


def _py_warp_grid(H, W, r0, r1, c0, c1, stride, box, KQ, fwd, bwd, opts, x, z2, it, status):
    """Invert f at the pixel centres of rows r0:r1, columns c0:c1 of an H x W image.

    ``fwd`` is the map's :class:`DeformCage`, ``bwd`` the backward map's (the
    starts), ``opts`` :class:`NewtonOptions`, ``KQ`` the Klein images of Q;
    ``box`` is ``(xmin, xmax, ymin, ymax)`` of a box containing Q (pixels
    outside it are outside Q).  Pixels outside the disk or Q get status OUTSIDE.

    The picture is cut into strips of DEFORM_LANES columns and blocks of
    DEFORM_ROW_BLOCK rows (at absolute multiples: a pixel's result does not
    depend on the block asked for); a task walks down a strip's block row by
    row, the columns as lanes.  A lane whose column has two or more solutions
    in the rows just above starts from their polynomial extrapolation
    (cubic from four: within ~h^4) and takes Newton steps with the inverse
    Jacobian of differences of the row above (error ~h, so each step gains
    ~3 digits): f evaluated for all such lanes at once
    (:func:`_py_lanes_point`), the converged ones dropped after each step.
    The others (the first rows, a special case of the coordinates, no
    decrease) are solved by :func:`_py_solve`, as the pointwise inverse.
    Convergence is always :func:`_py_solve`'s test: ``sinh^2(d(f(x), y) / 2)
    <= z2tol`` with f evaluated by the same operations.
    """
    n = fwd.A.shape[0]
    L = DEFORM_LANES
    RB = DEFORM_ROW_BLOCK
    z2tol = opts[0]
    maxit = opts[2]
    rbs = (r0 // RB) * RB
    nrb = (r1 - rbs + RB - 1) // RB
    css = (c0 // L) * L
    nst = (c1 - css + L - 1) // L
    ntask = nrb * nst
    dcol = 2.0 / W
    drow = -2.0 / H
    for tk in _prange(ntask):
        scr = _nb_scratch(n)
        ls = _nb_lanes_scratch(n, L)
        task = (tk * stride) % ntask
        rb = rbs + (task // nst) * RB
        cs = css + (task % nst) * L
        nl = min(W, cs + L) - cs
        hx = np.zeros((4, L))                 # the (refined) solutions of the last rows, 0: the latest
        hy = np.zeros((4, L))
        nh = np.zeros(L, dtype=np.int64)      # how many of those rows are known, consecutively
        ins = np.zeros(L, dtype=np.bool_)
        done = np.zeros(L, dtype=np.bool_)
        sol = np.zeros((4, L))                # this row: x, refined x
        g = np.zeros((4, L))                  # this row: each lane's inverse Jacobian
        res = np.zeros(L)
        nit = np.zeros(L, dtype=np.int64)
        sts = np.zeros(L, dtype=np.int64)
        qx = np.empty(L)
        qy = np.empty(L)
        px = np.empty(L)
        py = np.empty(L)
        fx = np.empty(L)
        fy = np.empty(L)
        zb = np.empty(L)
        bad = np.zeros(L, dtype=np.bool_)
        idx = np.empty(L, dtype=np.int64)
        # per lane: the last cubic prediction's error (0, 1), this row's start (2, 3), whether
        # this row's lane converged from it (4)
        ex_ = np.zeros((5, L))
        for row in range(rb, min(r1, rb + RB)):
            yy = 1.0 - (2.0 * row + 1.0) / H
            rowin = yy >= box[2] and yy <= box[3]
            m = 0
            for l in range(nl):
                yx = (2.0 * (cs + l) + 1.0) / W - 1.0
                inside = False
                if rowin and yx >= box[0] and yx <= box[1]:
                    sy = _nb_om2(yx, yy)
                    if sy > 0.0:
                        q = 2.0 - sy
                        inside = _nb_in_poly(2.0 * yx / q, 2.0 * yy / q, KQ)
                ins[l] = inside
                done[l] = False
                ex_[4, l] = 0.0
                sts[l] = _OUTSIDE
                if not inside or nh[l] < 1:
                    continue
                # the inverse Jacobian: differences of the row above where its neighbours and the
                # row before are known, else the one of the row above (nh >= 1: g holds it)
                lv = l > 0 and nh[l - 1] >= 1
                rv = l + 1 < nl and nh[l + 1] >= 1
                k = nh[l]
                if k >= 2 and (lv or rv):
                    if lv and rv:
                        g[0, l] = (hx[0, l + 1] - hx[0, l - 1]) / (2.0 * dcol)
                        g[2, l] = (hy[0, l + 1] - hy[0, l - 1]) / (2.0 * dcol)
                    elif rv:
                        g[0, l] = (hx[0, l + 1] - hx[0, l]) / dcol
                        g[2, l] = (hy[0, l + 1] - hy[0, l]) / dcol
                    else:
                        g[0, l] = (hx[0, l] - hx[0, l - 1]) / dcol
                        g[2, l] = (hy[0, l] - hy[0, l - 1]) / dcol
                    g[1, l] = (hx[0, l] - hx[1, l]) / drow
                    g[3, l] = (hy[0, l] - hy[1, l]) / drow
                if k >= 4:                    # the cubic through the last four rows' solutions
                    sx = 4.0 * (hx[0, l] + hx[2, l]) - 6.0 * hx[1, l] - hx[3, l]
                    sy_ = 4.0 * (hy[0, l] + hy[2, l]) - 6.0 * hy[1, l] - hy[3, l]
                    if k >= 5:                # plus the cubic's error in the row above (~h^4, varying by ~h^5)
                        sx += ex_[0, l]
                        sy_ += ex_[1, l]
                elif k == 3:
                    sx = 3.0 * (hx[0, l] - hx[1, l]) + hx[2, l]
                    sy_ = 3.0 * (hy[0, l] - hy[1, l]) + hy[2, l]
                elif k == 2:
                    sx = 2.0 * hx[0, l] - hx[1, l]
                    sy_ = 2.0 * hy[0, l] - hy[1, l]
                else:                         # one row known: its solution, a first-order step down
                    sx = hx[0, l] + g[1, l] * drow
                    sy_ = hy[0, l] + g[3, l] * drow
                idx[m] = l
                px[m] = sx
                py[m] = sy_
                ex_[2, l] = sx
                ex_[3, l] = sy_
                zb[m] = np.inf
                m += 1
            # the lanes, stepping together: px, py the current iterates
            step = 0
            while m > 0:
                for k in range(m):
                    qx[k] = px[k]
                    qy[k] = py[k]
                _nb_lanes_point(m, qx, qy, fwd, ls, fx, fy, bad)
                mm = 0
                for k in range(m):
                    l = idx[k]
                    yx = (2.0 * (cs + l) + 1.0) / W - 1.0
                    zz = np.inf
                    if not bad[k]:
                        zz = _nb_z2(fx[k], fy[k], yx, yy, _nb_om2(yx, yy))
                    if not zz < zb[k]:        # no decrease (or a bad lane): the scalar path below
                        continue
                    rx, ry = yx - fx[k], yy - fy[k]
                    nx_ = qx[k] + (g[0, l] * rx + g[1, l] * ry)
                    ny_ = qy[k] + (g[2, l] * rx + g[3, l] * ry)
                    if zz <= z2tol:
                        done[l] = True
                        sol[0, l] = qx[k]
                        sol[1, l] = qy[k]
                        sol[2, l] = nx_             # refined by the step its residual gives (no evaluation)
                        sol[3, l] = ny_
                        ex_[4, l] = 1.0
                        res[l] = zz
                        nit[l] = step
                        sts[l] = _CONVERGED
                        continue
                    if step >= DEFORM_LANE_STEPS or step >= maxit or not (_nb_om2(nx_, ny_) > 0.0):
                        continue
                    idx[mm] = l
                    px[mm] = nx_
                    py[mm] = ny_
                    zb[mm] = zz
                    mm += 1
                m = mm
                step += 1
            # the rest, left to right: the scalar Newton's method
            for l in range(nl):
                if not ins[l] or done[l]:
                    continue
                yx = (2.0 * (cs + l) + 1.0) / W - 1.0
                left = l > 0 and sts[l - 1] == _CONVERGED and done[l - 1]
                if nh[l] >= 1:
                    sx, sy_ = hx[0, l], hy[0, l]
                elif left:                    # the left neighbour's, a first-order step
                    sx = sol[2, l - 1] + g[0, l - 1] * dcol
                    sy_ = sol[3, l - 1] + g[2, l - 1] * dcol
                else:
                    sx, sy_ = _nb_point(yx, yy, bwd, scr)
                out = (0.0, 0.0, 0.0, 0.0, 0.0, 0, _BAD_START, 0.0, 0.0, 0.0, 0.0, False)
                if left and nh[l] == 0:       # first with the left neighbour's Jacobian (kept while it gains)
                    det = g[0, l - 1] * g[3, l - 1] - g[1, l - 1] * g[2, l - 1]
                    guess = (g[3, l - 1] / det, -g[1, l - 1] / det, -g[2, l - 1] / det, g[0, l - 1] / det)
                    out = _nb_solve(yx, yy, sx, sy_, fwd, opts, scr, True, guess)
                if out[6] != _CONVERGED:
                    out = _nb_scalar_pixel(yx, yy, sx, sy_, fwd, bwd, opts, scr)
                xx, xy, ffx, ffy, zz, ni, st, j00, j01, j10, j11, computed = out
                det = j00 * j11 - j01 * j10
                sts[l] = st
                res[l] = zz
                nit[l] = ni
                sol[0, l] = xx
                sol[1, l] = xy
                if st == _CONVERGED and np.isfinite(det) and det != 0.0:
                    g[0, l] = j11 / det
                    g[1, l] = -j01 / det
                    g[2, l] = -j10 / det
                    g[3, l] = j00 / det
                    rx, ry = yx - ffx, yy - ffy
                    sol[2, l] = xx + (g[0, l] * rx + g[1, l] * ry)
                    sol[3, l] = xy + (g[2, l] * rx + g[3, l] * ry)
                    done[l] = True
            # the history, and the output
            for l in range(nl):
                if done[l]:
                    for k in range(3, 0, -1):
                        hx[k, l] = hx[k - 1, l]
                        hy[k, l] = hy[k - 1, l]
                    hx[0, l] = sol[2, l]
                    hy[0, l] = sol[3, l]
                    if nh[l] >= 4 and ex_[4, l] > 0.0:
                        if nh[l] == 4:            # the error of the plain cubic
                            ex_[0, l] = sol[2, l] - ex_[2, l]
                            ex_[1, l] = sol[3, l] - ex_[3, l]
                        else:                     # of the corrected one: the cubic's is that plus the correction
                            ex_[0, l] += sol[2, l] - ex_[2, l]
                            ex_[1, l] += sol[3, l] - ex_[3, l]
                        nh[l] = 5
                    else:
                        nh[l] = min(nh[l] + 1, 4)
                else:
                    nh[l] = 0
                col = cs + l
                if row < r0 or col < c0 or col >= c1:
                    continue
                i = row - r0
                j = col - c0
                st = sts[l]
                if not ins[l]:
                    x[i, j, 0] = np.nan
                    x[i, j, 1] = np.nan
                    z2[i, j] = np.nan
                    it[i, j] = 0
                    status[i, j] = _OUTSIDE
                    continue
                x[i, j, 0] = sol[0, l] if st == _CONVERGED else np.nan
                x[i, j, 1] = sol[1, l] if st == _CONVERGED else np.nan
                z2[i, j] = res[l]
                it[i, j] = nit[l]
                status[i, j] = st


def _py_lanes_scratch(n, L):
    """The work arrays of :func:`_py_lanes_point` for ``L`` lanes and a cage of ``n`` vertices."""
    return (np.empty((n, L)), np.empty((n, L)), np.empty((n, L)), np.empty((n, L)),
            np.empty((n, L)), np.empty((n, L)), np.empty((n, L)), np.empty((n, L)),
            np.empty((8, L)), np.zeros((5, L), dtype=np.bool_))


def _py_lanes_point(m, ux, uy, cage, ls, fx, fy, bad):
    """f at the points ``(ux[l], uy[l])``, l < m, as lanes: the operations of
    :func:`_py_point` (and of the core's per-query kernel it calls), in the same
    order, one vertex at a time for all lanes (branch-free inner loops, which
    LLVM vectorises).

    ``bad[l]`` is set where the scalar kernel takes another branch (a vertex or
    edge case, NaN coordinates, the hyperboloid normalisation undefined):
    ``fx``, ``fy`` are then meaningless and the caller evaluates that point by
    the scalar kernel.  Elsewhere they are bit for bit :func:`_py_point`'s.
    """
    A, SA, B, SB, G, kind, model = cage
    kx, ky, cc, r, X, D, T, w, v, fl = ls
    n = A.shape[0]
    si, rmax, nu, tot, atot, acc, bz, N2 = v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]
    special, pos, neg, beyond, nanw = fl[0], fl[1], fl[2], fl[3], fl[4]
    for l in range(m):
        x = ux[l]
        y = uy[l]
        si[l] = _nb_om2(x, y)
        nu[l] = np.sqrt(x * x + y * y) / si[l]        # |u| / si, the same for every vertex
        rmax[l] = 0.0
        tot[l] = 0.0
        atot[l] = 0.0
        N2[l] = 0.0
        special[l] = False
        pos[l] = False
        neg[l] = False
        beyond[l] = False
        acc[l] = 0.0                          # the number of blurred vertices
    for j in range(n):
        zx = A[j, 0]
        zy = A[j, 1]
        Sj = SA[j]
        nz = np.sqrt(zx * zx + zy * zy)
        for l in range(m):
            x = ux[l]
            y = uy[l]
            s = si[l]
            dx = zx - x
            dy = zy - y
            dd = dx * dx + dy * dy
            c = 1.0 / ((dd + Sj * s) + dd)
            cc[j, l] = c
            re = s - (x * dx + y * dy)
            im = y * dx - x * dy
            g = 2.0 * c
            a = (dx * re + dy * im) * g
            b = (dy * re - dx * im) * g
            kx[j, l] = a
            ky[j, l] = b
            T[j, l] = (2.0 * _EPSI) * (nu[l] + nz * (s * c))
            rj = np.sqrt(a * a + b * b)
            r[j, l] = rj
            rmax[l] = max(rmax[l], rj)
    for j in range(n):
        jn = j + 1 if j + 1 < n else 0
        for l in range(m):
            Xj = kx[j, l] * ky[jn, l] - ky[j, l] * kx[jn, l]
            Dj = kx[j, l] * kx[jn, l] + ky[j, l] * ky[jn, l]
            X[j, l] = Xj
            D[j, l] = Dj
            rj = r[j, l]
            rn = r[jn, l]
            Tj = T[j, l]
            ex = _EPSF * (rj * rn) + Tj * rn + T[jn, l] * rj
            blur = rj <= 2.0 * Tj
            acc[l] += 1.0 if blur else 0.0
            aX = abs(Xj)
            special[l] |= (rj <= VERTEX_TOL * rmax[l]) | blur | (
                ((aX <= ON_EDGE_TOL * (rj + rn) * rmax[l]) | (aX <= ex)) & (Dj < 0.0))
            far = aX > ex
            pos[l] |= far & (Xj > 0.0)
            neg[l] |= far & (Xj < 0.0)
            beyond[l] |= (aX <= ex) & (Dj >= 0.0)
    for l in range(m):
        b = (acc[l] >= 2.0) | special[l]
        if kind != 0:
            b |= (pos[l] & neg[l]) | beyond[l]
        bad[l] = b
    if kind == 0:
        for j in range(n):
            jn = j + 1 if j + 1 < n else 0
            for l in range(m):
                rr = r[j, l] * r[jn, l]
                Dj = D[j, l]
                Xj = X[j, l]
                p = Dj >= 0.0
                T[j, l] = (Xj if p else rr - Dj) / (rr + Dj if p else Xj)
        for j in range(n):
            jp = j - 1 if j > 0 else n - 1
            for l in range(m):
                wj = (T[jp, l] + T[j, l]) / r[j, l]
                w[j, l] = wj
                tot[l] += wj
                atot[l] += abs(wj)
        # _mvc_error_bound, lane by lane (acc: its sum); the normalized weights w / tot and the
        # 1 / r it takes twice each computed once (X: 1 / r, no longer needed)
        for j in range(n):
            for l in range(m):
                w[j, l] = w[j, l] / tot[l]
                X[j, l] = 1.0 / r[j, l]
        for l in range(m):
            acc[l] = 0.0
            bz[l] = atot[l] / abs(tot[l])     # L of the bound
        for j in range(n):
            jn = j + 1 if j + 1 < n else 0
            for l in range(m):
                aW = abs(tot[l])
                Lb = bz[l]
                lj = w[j, l]
                ljn = w[jn, l]
                ir = X[j, l]
                irn = X[jn, l]
                bb = ir + irn
                rest = max(Lb - abs(lj) - abs(ljn), 0.0)
                Gj = (abs(ir - lj * bb) + abs(irn - ljn * bb) + bb * rest) / aW
                t = T[j, l]
                acc[l] += ((0.5 * _EPSF) * (1.0 + t * t) + (2.0 * EPS64) * abs(t)) * Gj
        for l in range(m):
            Lb = bz[l]
            bound = acc[l] / Lb + (n + 2.0) * EPS64 * Lb
            if not abs(tot[l]) > 0.0:
                bound = np.inf
            bad[l] |= not (bound <= MVC_ERROR_TOL)
    else:
        for j in range(n):
            jp = j - 1 if j > 0 else n - 1
            jn = j + 1 if j + 1 < n else 0
            for l in range(m):
                if kind == 1:
                    ex, ey = kx[jn, l] - kx[j, l], ky[jn, l] - ky[j, l]
                    px, py = kx[j, l] - kx[jp, l], ky[j, l] - ky[jp, l]
                    wj = (px * ey - py * ex) / (X[jp, l] * X[j, l])
                else:
                    rp = r[jp, l]
                    rn = r[jn, l]
                    wj = (rp * rp - D[jp, l]) / X[jp, l] + (rn * rn - D[j, l]) / X[j, l]
                w[j, l] = wj
                tot[l] += wj
        for j in range(n):
            for l in range(m):
                w[j, l] = w[j, l] / tot[l]
    for l in range(m):
        fx[l] = 0.0
        fy[l] = 0.0
        bz[l] = 0.0
    if model == _POINCARE:
        for i in range(n):
            b0 = B[i, 0]
            b1 = B[i, 1]
            for l in range(m):
                s = si[l]
                phi = w[i, l] * ((s * s) * cc[i, l])
                fx[l] += phi * b0
                fy[l] += phi * b1
        return
    for i in range(n):
        b0 = B[i, 0]
        b1 = B[i, 1]
        Si = SA[i]
        Sb = SB[i]
        for l in range(m):
            lam = w[i, l] * ((Si * si[l]) * cc[i, l])
            w[i, l] = lam
            c = lam / Sb
            fx[l] += 2.0 * c * b0
            fy[l] += 2.0 * c * b1
            bz[l] += c * (2.0 - Sb)
    for i in range(n):
        for l in range(m):
            acc[l] = 0.0
        for j in range(n):
            gij = G[i, j]
            for l in range(m):
                acc[l] += gij * w[j, l]
        for l in range(m):
            N2[l] += w[i, l] * acc[l]
    for l in range(m):
        q = N2[l]
        z = bz[l]
        bad[l] |= not (q > 0.0 and z > 0.0)
        t = 1.0 / (np.sqrt(q) + z)
        fx[l] = fx[l] * t
        fy[l] = fy[l] * t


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


def _py_extent(x, ext):
    """Per row i of ``x (nr, nc, 2)``: ``ext[i] = (min x0, max x0, min x1, max x1)``, NaN
    left out (inf, -inf where all are NaN)."""
    nr, nc = x.shape[0], x.shape[1]
    for i in _prange(nr):
        lo0 = lo1 = np.inf
        hi0 = hi1 = -np.inf
        for j in range(nc):
            a = x[i, j, 0]
            b = x[i, j, 1]
            if a == a:
                lo0 = min(lo0, a)
                hi0 = max(hi0, a)
            if b == b:
                lo1 = min(lo1, b)
                hi1 = max(hi1, b)
        ext[i, 0] = lo0
        ext[i, 1] = hi0
        ext[i, 2] = lo1
        ext[i, 3] = hi1


def _py_in_polygon(k, K, out):
    """Crossing-number test of planar points ``k`` against the polygon ``K``, boundary included."""
    for p in _prange(k.shape[0]):
        out[p] = _nb_in_poly(k[p, 0], k[p, 1], K)



Kernels = namedtuple("Kernels", "batch newton in_polygon warp_grid sample point point_jac "
                     "lanes_scratch lanes_point extent")
_COMPILED = None


def _build():
    global _nb_point, _nb_z2, _nb_point_jac, _nb_fd_jac, _nb_solve, _nb_in_poly, _nb_scratch, _prange
    global _nb_om2, _nb_weights, _nb_weights_jac, _nb_lanes_scratch, _nb_lanes_point, _nb_scalar_pixel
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
    _nb_lanes_scratch = numba.njit(**opts)(_py_lanes_scratch)
    _nb_lanes_point = numba.njit(**opts)(_py_lanes_point)
    _nb_scalar_pixel = numba.njit(**opts)(_py_scalar_pixel)
    return Kernels(numba.njit(parallel=True, **opts)(_py_batch),
                   numba.njit(parallel=True, **opts)(_py_newton),
                   numba.njit(parallel=True, **opts)(_py_in_polygon),
                   numba.njit(parallel=True, **opts)(_py_warp_grid),
                   numba.njit(parallel=True, **opts)(_py_sample),
                   _nb_point, _nb_point_jac, _nb_lanes_scratch, _nb_lanes_point,
                   numba.njit(parallel=True, **opts)(_py_extent))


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
