"""Hyperbolic cage deformation of points, meshes and images (Section 7.2, Fig. 7).

Two geodesic polygons of the Poincare disk with the same number of vertices,
a *source* cage ``P = [p_1 ... p_n]`` and a *target* cage ``Q = [q_1 ... q_n]``,
define a map of the disk that carries ``P`` onto (roughly) ``Q``:

``model="poincare"`` (the paper's map)
    ``f(u) = sum_i phi_i(u; P) q_i``, ``phi`` the Poincare disk coordinates
    (eq. 15).  They use Euclidean norms, so this map does **not** commute
    with the isometries of the disk, and it does not map the geodesic edges
    of ``P`` onto those of ``Q``.
``model="hyperboloid"``
    ``f(v) = normalize(sum_i lambda_i(v; P) Q~_i)``, ``lambda`` the hyperboloid
    coordinates (eq. 9), ``Q~`` the target cage lifted to H^2 and
    ``normalize(X) = X / sqrt(-<X, X>)``.  It commutes with every isometry
    (moving ``u``, ``P`` and ``Q`` by one Moebius map moves ``f(u)`` by it) and
    maps each geodesic edge of ``P`` onto the matching edge of ``Q``.

Both take and return disk points; both satisfy ``f(p_i) = q_i`` and are the
identity when ``P = Q``.  Mean value coordinates (the default) extrapolate,
so ``f`` is defined on the whole disk; Wachspress and discrete harmonic
coordinates need convex cages and define ``f`` inside ``P`` only.

:class:`CageDeformation` is the map (call it on points or mesh vertices) and
its exact inverse on ``Q`` (Newton's method on ``f``); :func:`warp_image`
deforms a picture with it, and :func:`warp_image_to_file` one too large for
memory, tile by tile.  The map takes arrays of any array-API library
(PyTorch, ...: differentiable with respect to the points and both cages,
so cages can be fitted by optimisation) and dask arrays (lazily).

Image convention
----------------
An image of ``H`` rows and ``W`` columns covers the disk's bounding square
``[-1, 1]^2`` with **y up**: row 0 is the top edge ``y = 1``, column 0 the
left edge ``x = -1``; the centre of pixel ``(row, col)`` is
``x = -1 + (2 col + 1) / W``, ``y = 1 - (2 row + 1) / H`` (a non-square image
is stretched onto the square).  Pixel coordinates, where used (cages drawn
on a picture), are ``(col, row)`` of those centres, as in image editors:
:func:`disk_from_pixels` and :func:`pixels_from_disk` convert.

Speed
-----
The inverse needs ``f`` and its Jacobian at every pixel.  With numba
installed (the ``[fast]`` extra) a compiled, multi-threaded kernel evaluates
them, the Jacobian analytically (forward-mode derivatives through the
per-query kernel); for an image it walks each row in chains of
``_CHAIN`` pixels, predicting each pixel's preimage from its left
neighbour's (error ~h^3 in the pixel size h), so that one Newton step,
checked by the full convergence test, usually suffices.  Without numba a
NumPy version of the same formulas (Jacobian by differences) does it
(slower, same results to the inverse's tolerance).  Both follow the core's rim-accurate evaluation
(Moebius translation of the cage to the query, planar coordinates of the
Klein image there), so ``f`` here is the ``f`` of
:func:`hyperbary.barycentric_coordinates` to ~1e-15.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ._backends import xp as _array_api
from ._tolerances import (
    DEFORM_FD_STEP,
    DEFORM_INVERSE_TOL,
    DEFORM_JAC_REUSE,
    DEFORM_MAX_HALVINGS,
    DEFORM_MAX_NEWTON_STEPS,
)
from ._validate import as_float_array, as_model_points, check_choice, one_minus_norm2
from .coordinates import barycentric_coordinates, check_polygon, gnomonic_disk
from .geodesics import geodesic
from .planar import KINDS, coordinates_from_offsets

__all__ = [
    "CageDeformation",
    "InverseReport",
    "NotInvertibleWarning",
    "warp_image",
    "warp_image_to_file",
    "disk_from_pixels",
    "pixels_from_disk",
    "interpolated_cages",
    "example_cages",
    "checkerboard_image",
]

DEFORM_MODELS = ("poincare", "hyperboloid")
OUTSIDE_CHOICES = ("keep", "transparent")
_IMAGE_DTYPES = (np.uint8, np.uint16, np.float16, np.float32, np.float64)

_KIND_CODE = {"mean_value": 0, "wachspress": 1, "discrete_harmonic": 2}
_MODEL_CODE = {"poincare": 0, "hyperboloid": 1}

#: "auto" (numba when importable), "numba" or "numpy"; tests switch it.
_BACKEND = "auto"
_BLOCK = 1 << 14          # points per block of the NumPy kernel


class NotInvertibleWarning(UserWarning):
    """Some pixels inside the target cage have no preimage that Newton's method could find."""


# --------------------------------------------------------------------------
# the cage, prepared once

@dataclass(frozen=True)
class _Cage:
    """The arrays a kernel needs: ``A`` is the cage whose coordinates are
    taken, ``B`` the cage they are applied to (``f(u) = sum phi_i(u; A) b_i``)."""

    A: np.ndarray       # (n, 2) disk
    SA: np.ndarray      # (n,)  1 - |a|^2
    B: np.ndarray
    SB: np.ndarray
    G: np.ndarray       # (n, n) cosh d(b_i, b_j), for the hyperboloid normalisation
    kind: int
    model: int

    @classmethod
    def make(cls, A, SA, B, SB, kind, model):
        d = B[:, None, :] - B[None, :, :]
        G = 1.0 + 2.0 * (d[..., 0] ** 2 + d[..., 1] ** 2) / (SB[:, None] * SB[None, :])
        return cls(A, SA, B, SB, G, _KIND_CODE[kind], _MODEL_CODE[model])


def _combine_numpy(lam, s, cage):
    """f from the hyperbolic coordinates ``lam (m, n)`` (w.r.t. A) of points with ``1-|u|^2 = s``."""
    if cage.model == 0:                                      # poincare: phi = s / S_i * lambda
        phi = lam * (s[:, None] / cage.SA)
        return phi @ cage.B
    # hyperboloid: F = sum lambda_i B~_i, B~_i = (2 b_i, 2 - S_i) / S_i;
    # -<F, F> = lambda^T G lambda, a sum of positive terms when lambda >= 0
    c = lam / cage.SB
    a = 2.0 * (c @ cage.B)
    b = c @ (2.0 - cage.SB)
    N2 = np.einsum("mi,ij,mj->m", lam, cage.G, lam)
    with np.errstate(invalid="ignore"):
        good = (N2 > 0.0) & (b > 0.0)
        N = np.sqrt(np.where(good, N2, np.nan))
        return a / (N + b)[:, None]


def _eval_numpy(x, cage):
    """f at disk points ``x (m, 2)``; NaN where undefined."""
    m = len(x)
    out = np.empty((m, 2))
    kind = KINDS[cage.kind]
    for lo in range(0, m, _BLOCK):  # blocks of points, each vectorized
        xb = x[lo:lo + _BLOCK]
        sb = one_minus_norm2(xb)
        k, c = gnomonic_disk(cage.A[None], cage.SA[None], xb[:, None], sb[:, None])
        lam = coordinates_from_offsets(k, kind) * ((cage.SA * sb[:, None]) * c)   # lambda_hat / cosh(theta)
        out[lo:lo + _BLOCK] = _combine_numpy(lam, sb, cage)
    return out


# --------------------------------------------------------------------------
# the numba kernels (optional)
#
# Plain module-level functions in numba's subset of Python, compiled on first
# use by _build_numba, which binds the compiled versions to the _nb_* names the
# kernels call (module-level functions, unlike closures, are cached on disk).
# They compute exactly what _eval_numpy and _newton_numpy compute.

_NUMBA = None
_nb_om2 = _nb_point = _nb_z2 = _nb_weights = None
_nb_weights_jac = _nb_point_jac = _nb_fd_jac = _nb_solve = _nb_in_poly = None
_prange = range


def _py_point(ux, uy, A, SA, B, SB, G, kind, model, kx, ky, ic, r, X, D, T, lam):
    """f at one point (the formulas of _eval_numpy, scalar); NaN where undefined.

    The coordinates come from the core's per-query kernel
    (:func:`hyperbary._backends.kernels._point_weights_py`), shared with the
    coordinate functions.
    """
    n = A.shape[0]
    s = _nb_om2(ux, uy)
    if _nb_weights(ux, uy, s, A, SA, kind, False, kx, ky, ic, r, X, D, T, lam):
        return np.nan, np.nan
    fx = 0.0
    fy = 0.0
    if model == 0:                           # poincare: phi_i = lambda_hat_i s^2 cc_i, as the core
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


def _py_point_jac(ux, uy, A, SA, B, SB, G, kind, model, kx, ky, ic, r, X, D, T, lam, d):
    """f and its Jacobian at one point, by forward-mode derivatives through the
    per-query kernel (:func:`hyperbary._backends.kernels._point_weights_jac_py`).

    Returns ``(fx, fy, j00, j01, j10, j11, code)``, ``j_ab = d f_a / d u_b``;
    code 0, 1 where f is undefined (NaN), 2 where the Jacobian is not
    available (a boundary case of the coordinates: f is right, the caller
    takes differences).  f is computed by the operations of :func:`_py_point`.
    """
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
    if model == 0:                           # phi_i = lambda_hat_i s^2 cc_i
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


def _py_fd_jac(xx, xy, fx, fy, A, SA, B, SB, G, kind, model, kx, ky, ic, r, X, D, T, lam):
    """The forward-difference Jacobian (where the analytic one is not available)."""
    h = DEFORM_FD_STEP * _nb_om2(xx, xy)
    gx, gy = _nb_point(xx + h, xy, A, SA, B, SB, G, kind, model, kx, ky, ic, r, X, D, T, lam)
    j00, j10 = (gx - fx) / h, (gy - fy) / h
    gx, gy = _nb_point(xx, xy + h, A, SA, B, SB, G, kind, model, kx, ky, ic, r, X, D, T, lam)
    return j00, (gx - fx) / h, j10, (gy - fy) / h


def _py_solve(yx, yy, xx, xy, A, SA, B, SB, G, kind, model, z2tol, z2reuse, maxit, maxhalv,
              kx, ky, ic, r, X, D, T, lam, d, use_j, j00, j01, j10, j11):
    """Newton's method for f(x) = y at one point from the start (xx, xy).

    The Jacobian is analytic (:func:`_py_point_jac`; differences in the
    boundary cases), recomputed at the current iterate unless the residual
    is below DEFORM_JAC_REUSE (then the last one is kept while it gives a
    decrease); each step is halved until the residual decreases.

    With ``use_j`` the given Jacobian (a neighbour's) is tried first, while
    the residual is below DEFORM_JAC_REUSE.

    Returns ``(xx, xy, fx, fy, z2, iterations, status, j00, j01, j10, j11,
    computed)`` with the last Jacobian used (``computed``: by this call, not
    the given one); status 0 converged, 1 bad start, 2 stalled, 3 out of
    iterations.
    """
    nan = np.nan
    sy = _nb_om2(yx, yy)
    if not (np.isfinite(xx) and np.isfinite(xy) and _nb_om2(xx, xy) > 0.0):
        return xx, xy, nan, nan, np.inf, 0, 1, nan, nan, nan, nan, False
    computed = not use_j
    if use_j:
        fx, fy = _nb_point(xx, xy, A, SA, B, SB, G, kind, model, kx, ky, ic, r, X, D, T, lam)
        zz = _nb_z2(fx, fy, yx, yy, sy)
        have_j = zz <= z2reuse
        fresh = False
    else:
        fx, fy, j00, j01, j10, j11, code = _nb_point_jac(xx, xy, A, SA, B, SB, G, kind, model,
                                                         kx, ky, ic, r, X, D, T, lam, d)
        zz = _nb_z2(fx, fy, yx, yy, sy)
        if code == 2 and zz < np.inf:
            j00, j01, j10, j11 = _nb_fd_jac(xx, xy, fx, fy, A, SA, B, SB, G, kind, model,
                                            kx, ky, ic, r, X, D, T, lam)
        have_j = True
        fresh = True
    if not zz < np.inf:
        return xx, xy, fx, fy, zz, 0, 1, j00, j01, j10, j11, computed
    it = 0
    st = 0
    while zz > z2tol:
        if it >= maxit:
            st = 3
            break
        if not have_j:
            gx, gy, j00, j01, j10, j11, code = _nb_point_jac(xx, xy, A, SA, B, SB, G, kind, model,
                                                             kx, ky, ic, r, X, D, T, lam, d)
            if code == 2:
                j00, j01, j10, j11 = _nb_fd_jac(xx, xy, fx, fy, A, SA, B, SB, G, kind, model,
                                                kx, ky, ic, r, X, D, T, lam)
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
                    gx, gy = _nb_point(nx, ny, A, SA, B, SB, G, kind, model, kx, ky, ic, r, X, D, T, lam)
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
            st = 2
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
        if abs(cross) <= _EDGE_REL * le2 and along >= 0.0 and along <= le2:
            edge = True
        if (ay > py) != (by > py):
            if px < ax + (py - ay) * ex / ey:
                inside = not inside
    return inside or edge


#: Columns of an image row inverted as one chain (each pixel's Newton start
#: predicted from its left neighbour's solution); chains start at multiples
#: of this absolute column, so a tiled warp inverts every pixel exactly as
#: the whole-image warp does.
_CHAIN = 128

#: In a chain, the Jacobian is computed at one pixel in this many; the others
#: step with the Jacobian extrapolated (quadratically) from the last three
#: computed.  From a prediction off by ~h^3 one such step usually converges;
#: where it does not, Newton's method goes on (measured best of 1..4).
_JAC_EVERY = 4


def _py_warp_grid(H, W, r0, r1, c0, c1, stride, box, KQ, A, SA, B, SB, G, A2, SA2, B2, SB2, G2, kind, model,
                  z2tol, z2reuse, maxit, maxhalv, x, z2, it, status):
    """Invert f at the pixel centres of rows r0:r1, columns c0:c1 of an H x W image.

    ``box`` is ``(xmin, xmax, ymin, ymax)`` of a box containing Q (pixels
    outside it are outside Q).  Pixels outside the disk or Q get status 4; the others are
    solved by :func:`_py_solve`, the first pixel of a chain (and any pixel
    whose predicted start fails) from the backward map, the next ones from
    the previous pixel's solution plus its Jacobian's inverse applied to the
    step in y (error O(pixel^2)), so that one Newton step usually converges.
    """
    n = A.shape[0]
    nr = r1 - r0
    cs = (c0 // _CHAIN) * _CHAIN
    nch = (c1 - cs + _CHAIN - 1) // _CHAIN
    ntask = nr * nch
    for tk in _prange(ntask):
        kx, ky, ic, r = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        X, D, T, lam = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        d = np.empty((16, n))
        task = (tk * stride) % ntask          # interleaved, so both halves of the picture share the threads
        ri = task // nch
        row = r0 + ri
        yy = 1.0 - (2.0 * row + 1.0) / H
        chain = False
        px = py = pfx = pfy = i00 = i01 = i10 = i11 = 0.0
        ax = ay = bx = by = 0.0
        # the last three Jacobians computed in the chain, at columns col1 > col2 > col3 (-1: none)
        a00 = a01 = a10 = a11 = b00 = b01 = b10 = b11 = e00 = e01 = e10 = e11 = 0.0
        col1 = col2 = col3 = -1
        lo = cs + (task % nch) * _CHAIN
        rowin = yy >= box[2] and yy <= box[3]
        for col in range(lo, min(c1, lo + _CHAIN)):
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
                    status[ri, col - c0] = 4
                continue
            st = 1
            if chain:
                # first-order prediction plus the last prediction's error (~ x'' h^2 / 2, slowly varying)
                ex, ey = yx - pfx, yy - pfy
                bx = px + i00 * ex + i01 * ey
                by = py + i10 * ex + i11 * ey
                qx = bx + ax
                qy = by + ay
                reuse = col2 >= 0 and col - col1 < _JAC_EVERY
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
                out = _nb_solve(yx, yy, qx, qy, A, SA, B, SB, G, kind, model, z2tol, z2reuse, maxit, maxhalv,
                                kx, ky, ic, r, X, D, T, lam, d, reuse, g00, g01, g10, g11)
                st = out[6]
            if st != 0:                               # a chain (re)starts from the backward map
                chain = False
                sx, sy_ = _nb_point(yx, yy, A2, SA2, B2, SB2, G2, kind, model, kx, ky, ic, r, X, D, T, lam)
                out = _nb_solve(yx, yy, sx, sy_, A, SA, B, SB, G, kind, model, z2tol, z2reuse, maxit, maxhalv,
                                kx, ky, ic, r, X, D, T, lam, d, False, 0.0, 0.0, 0.0, 0.0)
                st = out[6]
            xx, xy, fx, fy, zz, nit, st, j00, j01, j10, j11, computed = out
            det = j00 * j11 - j01 * j10
            newchain = st == 0 and np.isfinite(det) and det != 0.0
            if newchain:
                if chain:
                    ax, ay = xx - bx, xy - by            # the first-order prediction's error, for the next one
                else:
                    ax = ay = 0.0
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
                x[ri, col - c0, 0] = xx if st == 0 else np.nan
                x[ri, col - c0, 1] = xy if st == 0 else np.nan
                z2[ri, col - c0] = zz
                it[ri, col - c0] = nit
                status[ri, col - c0] = st


def _py_batch(x, A, SA, B, SB, G, kind, model, f):
    """f at every point, in parallel chunks."""
    m = x.shape[0]
    n = A.shape[0]
    chunk = 256
    for c in _prange((m + chunk - 1) // chunk):
        kx, ky, ic, r = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        X, D, T, lam = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        for p in range(c * chunk, min(m, (c + 1) * chunk)):
            fx, fy = _nb_point(x[p, 0], x[p, 1], A, SA, B, SB, G, kind, model, kx, ky, ic, r, X, D, T, lam)
            f[p, 0] = fx
            f[p, 1] = fy


def _py_z2(fx, fy, yx, yy, sy):
    """|f - y|^2 / ((1-|f|^2)(1-|y|^2)) = sinh^2(d(f, y) / 2); inf off the disk or undefined."""
    sf = _nb_om2(fx, fy)
    if not (sf > 0.0):
        return np.inf
    dx, dy = fx - yx, fy - yy
    return (dx * dx + dy * dy) / (sf * sy)


def _py_newton(y, x0, A, SA, B, SB, G, kind, model, z2tol, z2reuse, maxit, maxhalv,
               x, z2, it, status):
    """Newton's method (:func:`_py_solve`) at every point, in parallel chunks.

    status: 0 converged, 1 bad start, 2 stalled, 3 out of iterations.
    """
    m = y.shape[0]
    n = A.shape[0]
    chunk = 64
    for c in _prange((m + chunk - 1) // chunk):
        kx, ky, ic, r = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        X, D, T, lam = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        d = np.empty((16, n))
        for p in range(c * chunk, min(m, (c + 1) * chunk)):
            out = _nb_solve(y[p, 0], y[p, 1], x0[p, 0], x0[p, 1], A, SA, B, SB, G, kind, model,
                            z2tol, z2reuse, maxit, maxhalv, kx, ky, ic, r, X, D, T, lam, d,
                            False, 0.0, 0.0, 0.0, 0.0)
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


def _in_polygon_numpy(k, K):
    px, py = k[:, 0], k[:, 1]
    inside = np.zeros(len(k), dtype=bool)
    edge = np.zeros(len(k), dtype=bool)
    n = len(K)
    for i in range(n):  # a loop over the polygon's edges, all points at once
        ax, ay = K[i]
        bx, by = K[(i + 1) % n]
        ex, ey = bx - ax, by - ay
        cross = ex * (py - ay) - ey * (px - ax)
        along = ex * (px - ax) + ey * (py - ay)
        le2 = ex * ex + ey * ey
        edge |= (np.abs(cross) <= _EDGE_REL * le2) & (along >= 0.0) & (along <= le2)
        straddle = (ay > py) != (by > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            xint = ax + (py - ay) * ex / ey
        inside ^= straddle & (px < xint)
    return inside | edge


#: A point is on a (Klein) edge of the target cage when its distance to the
#: edge's line is at most this times the edge's length.
_EDGE_REL = 1e-13


def _build_numba():
    global _nb_om2, _nb_point, _nb_z2, _nb_weights, _prange
    global _nb_weights_jac, _nb_point_jac, _nb_fd_jac, _nb_solve, _nb_in_poly
    import numba

    from ._backends import kernels as _kernels
    if not _kernels.compiled():
        raise ImportError("numba is not installed, or HYPERBARY_BACKEND=numpy")
    _nb_weights = _kernels.point_weights
    _nb_weights_jac = _kernels.point_weights_jac

    opts = dict(cache=True, error_model="numpy", nogil=True)
    _prange = numba.prange
    _nb_om2 = _kernels.one_minus_norm2
    _nb_point = numba.njit(**opts)(_py_point)
    _nb_z2 = numba.njit(**opts)(_py_z2)
    _nb_point_jac = numba.njit(**opts)(_py_point_jac)
    _nb_fd_jac = numba.njit(**opts)(_py_fd_jac)
    _nb_solve = numba.njit(**opts)(_py_solve)
    _nb_in_poly = numba.njit(**opts)(_py_in_poly)
    return (numba.njit(parallel=True, **opts)(_py_batch),
            numba.njit(parallel=True, **opts)(_py_newton),
            numba.njit(parallel=True, **opts)(_py_in_polygon),
            numba.njit(parallel=True, **opts)(_py_warp_grid),
            numba.njit(parallel=True, **opts)(_py_sample))


def _numba_kernels():
    """The compiled kernels, or None without numba (imported on first use only)."""
    global _NUMBA
    if _NUMBA is None:
        try:
            _NUMBA = _build_numba()
        except ImportError:
            _NUMBA = False
    return _NUMBA or None


def _backend():
    from ._backends import get_backend
    if _BACKEND == "numpy" or (_BACKEND == "auto" and get_backend() == "numpy"):
        return None
    kernels = _numba_kernels()
    if kernels is None and _BACKEND == "numba":
        raise RuntimeError("the numba backend was requested but numba is not installed "
                           "(pip install 'hyperbary[fast]')")
    return kernels


def _evaluate(x, cage):
    """f at disk points ``x (m, 2)``; NaN where undefined (the image may leave the disk)."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    kernels = _backend()
    if kernels is None:
        return _eval_numpy(x, cage)
    f = np.empty((len(x), 2))
    if len(x):
        kernels[0](x, cage.A, cage.SA, cage.B, cage.SB, cage.G, cage.kind, cage.model, f)
    return f


# --------------------------------------------------------------------------
# Newton's method

def _z2(f, y, sy):
    """sinh^2(d(f, y) / 2) = |f - y|^2 / ((1-|f|^2)(1-|y|^2)); inf where f is undefined or off the disk."""
    sf = one_minus_norm2(f)
    with np.errstate(invalid="ignore"):
        good = sf > 0.0
        d = f - y
        z = (d[:, 0] ** 2 + d[:, 1] ** 2) / np.where(good, sf * sy, 1.0)
    return np.where(good, z, np.inf)


def _z2_thresholds(tol):
    return np.sinh(0.5 * tol) ** 2, np.sinh(0.5 * DEFORM_JAC_REUSE) ** 2


def _newton(y, x0, cage, tol=DEFORM_INVERSE_TOL):
    """Solve f(x) = y for all points, from the starts ``x0``.

    Newton's method with the Jacobian analytic (numba) or by forward
    differences (NumPy), reused while the residual is below DEFORM_JAC_REUSE
    (recomputed if a reused one fails to give a decrease); each step is
    halved until the residual decreases.

    Returns ``x`` (NaN where it failed), converged mask, iterations, residual
    (the hyperbolic distance ``d(f(x), y)``).
    """
    y = np.ascontiguousarray(y, dtype=np.float64)
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    z2tol, z2reuse = _z2_thresholds(tol)
    kernels = _backend()
    m = len(y)
    if kernels is None:
        x, z2, it, status = _newton_numpy(y, x0, cage, z2tol, z2reuse)
    else:
        x, z2, it, status = np.empty((m, 2)), np.empty(m), np.empty(m, np.int64), np.empty(m, np.int64)
        if m:
            kernels[1](y, x0, cage.A, cage.SA, cage.B, cage.SB, cage.G, cage.kind, cage.model,
                       z2tol, z2reuse, DEFORM_MAX_NEWTON_STEPS, DEFORM_MAX_HALVINGS, x, z2, it, status)
    converged = status == 0
    x[~converged] = np.nan
    return x, converged, it, 2.0 * np.arcsinh(np.sqrt(z2))


def _jacobian_numpy(x, f, cage):
    h = DEFORM_FD_STEP * one_minus_norm2(x)
    J = np.empty((len(x), 2, 2))
    for k in range(2):  # the two coordinate directions
        xh = x.copy()
        xh[:, k] += h
        J[:, :, k] = (_eval_numpy(xh, cage) - f) / h[:, None]
    return J


def _newton_numpy(y, x0, cage, z2tol, z2reuse):
    """The algorithm of _py_newton, vectorized over the points (a loop over iterations)."""
    m = len(y)
    sy = one_minus_norm2(y)
    x = x0.copy()
    it = np.zeros(m, dtype=np.int64)
    status = np.zeros(m, dtype=np.int64)
    z2 = np.full(m, np.inf)
    f = np.full((m, 2), np.nan)
    J = np.zeros((m, 2, 2))
    have_j = np.zeros(m, dtype=bool)
    good = np.isfinite(x).all(axis=1)
    good[good] = one_minus_norm2(x[good]) > 0.0
    gi = np.flatnonzero(good)
    f[gi] = _eval_numpy(x[gi], cage)
    z2[gi] = _z2(f[gi], y[gi], sy[gi])
    status[~np.isfinite(z2)] = 1
    active = np.flatnonzero((status == 0) & (z2 > z2tol))
    while len(active):  # a loop over iterations, all points at once
        out = it[active] >= DEFORM_MAX_NEWTON_STEPS
        status[active[out]] = 3
        active = active[~out]
        if not len(active):
            break
        fresh = ~(have_j[active] & (z2[active] <= z2reuse))
        fi = active[fresh]
        if len(fi):
            J[fi] = _jacobian_numpy(x[fi], f[fi], cage)
            have_j[fi] = True
        it[active] += 1
        ra = y[active] - f[active]
        Ja = J[active]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            det = Ja[:, 0, 0] * Ja[:, 1, 1] - Ja[:, 0, 1] * Ja[:, 1, 0]
            step = np.stack([(Ja[:, 1, 1] * ra[:, 0] - Ja[:, 0, 1] * ra[:, 1]) / det,
                             (Ja[:, 0, 0] * ra[:, 1] - Ja[:, 1, 0] * ra[:, 0]) / det], axis=1)
        t = np.ones(len(active))
        ok = np.zeros(len(active), dtype=bool)
        pending = np.flatnonzero(np.isfinite(step).all(axis=1))
        for _h in range(DEFORM_MAX_HALVINGS):  # step halving, on the points not yet improved
            if not len(pending):
                break
            pts = active[pending]
            xs = x[pts] + t[pending, None] * step[pending]
            zs = np.full(len(pending), np.inf)
            fs = np.full((len(pending), 2), np.nan)
            inside = one_minus_norm2(xs) > 0.0
            if inside.any():
                fs[inside] = _eval_numpy(xs[inside], cage)
                zs[inside] = _z2(fs[inside], y[pts[inside]], sy[pts[inside]])
            better = zs < z2[pts]
            b = pts[better]
            x[b], f[b], z2[b] = xs[better], fs[better], zs[better]
            ok[pending[better]] = True
            pending = pending[~better]
            t[pending] *= 0.5
        stalled = ~ok & fresh
        status[active[stalled]] = 2
        have_j[active[~ok & ~fresh]] = False          # retry with a fresh Jacobian
        active = active[~stalled & (z2[active] > z2tol)]
    return x, z2, it, status


# --------------------------------------------------------------------------
# public API

@dataclass(frozen=True)
class InverseReport:
    """What :meth:`CageDeformation.inverse` (or :func:`warp_image`) could invert.

    Attributes (arrays of the points' leading shape)
    ----------
    converged : ndarray of bool
        Newton's method reached ``d(f(x), y) <= 1e-10`` (hyperbolic distance).
    outside : ndarray of bool
        The point is outside the target cage ``Q`` (or, for an image, outside
        the disk): not attempted.
    iterations : ndarray of int
        Newton iterations used (0 where the start already solved it).
    residual : ndarray of float
        ``d(f(x), y)`` at the last iterate (inf where ``f`` was undefined).
    """

    converged: np.ndarray
    outside: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray

    @property
    def n_points(self):
        return int(self.converged.size)

    @property
    def n_outside(self):
        return int(np.count_nonzero(self.outside))

    @property
    def n_failed(self):
        """Points inside ``Q`` that could not be inverted."""
        return int(np.count_nonzero(~self.converged & ~self.outside))

    @property
    def max_iterations(self):
        return int(self.iterations[self.converged].max(initial=0))

    @property
    def max_residual(self):
        return float(self.residual[self.converged].max(initial=0.0))

    def summary(self):
        """One line: counts, iterations, largest residual."""
        inside = self.n_points - self.n_outside
        return (f"{inside} point(s) inside the target cage: {inside - self.n_failed} inverted "
                f"(Newton <= {self.max_iterations} iterations, largest residual "
                f"{self.max_residual:.1e} in the disk metric), {self.n_failed} not invertible; "
                f"{self.n_outside} outside")


class CageDeformation:
    """The cage deformation ``f`` taking the source cage ``P`` to the target cage ``Q``.

    Parameters
    ----------
    source, target : array_like, shape (n, 2)
        Simple geodesic polygons of the Poincare disk with the same ``n >= 3``
        (pixel coordinates: convert with :func:`disk_from_pixels`).
        Wachspress and discrete harmonic coordinates need both convex.
    kind : {"mean_value", "wachspress", "discrete_harmonic"}
    model : {"poincare", "hyperboloid"}
        ``"poincare"``: ``f(u) = sum_i phi_i(u; P) q_i`` (the paper's map).
        ``"hyperboloid"``: ``f(v) = normalize(sum_i lambda_i(v; P) Q~_i)`` on
        H^2, isometry-equivariant (see the module docstring).  Points are
        disk points in both.

    Calling it on points ``(..., 2)`` returns their images ``(..., 2)``;
    NaN where ``f`` is undefined: outside ``P`` for Wachspress and discrete
    harmonic, and where the image would leave the disk (possible only where
    the coordinates are negative, outside ``P`` or outside its kernel).  A
    mesh of the disk is deformed by calling it on its vertices.

    Raises
    ------
    ValueError
        Cages of different lengths, fewer than 3 vertices, vertices on or
        outside the unit circle, repeated vertices, self-intersecting (or,
        for Wachspress / discrete harmonic, non-convex) cages, unknown
        ``kind`` or ``model``.

    Examples
    --------
    >>> P = 0.5 * np.array([[1, 0], [0, 1], [-1, 0], [0, -1]])
    >>> Q = np.array([[0.6, 0.1], [0.0, 0.4], [-0.5, 0.0], [0.0, -0.5]])
    >>> f = CageDeformation(P, Q)
    >>> bool(np.allclose(f(P), Q))
    True
    >>> x = f.inverse(f([[0.1, 0.05]]))
    >>> x.round(10) + 0.0
    array([[0.1 , 0.05]])
    """

    def __init__(self, source, target, kind="mean_value", model="poincare"):
        self.kind = check_choice(kind, "kind", KINDS)
        self.model = check_choice(model, "model", DEFORM_MODELS)
        convex = kind != "mean_value"
        # arrays of other array-API libraries (PyTorch, ...) are kept for __call__, so that
        # gradients flow to the cage; the checks and the NumPy paths use host copies
        self._foreign = [a if not _array_api.is_numpy(a) else None for a in (source, target)]
        source, target = (_array_api.to_numpy(a) if f is not None else a
                          for a, f in zip((source, target), self._foreign))
        P, SP = check_polygon(source, "poincare", convex=convex, name="source")
        Q, SQ = check_polygon(target, "poincare", convex=convex, name="target")
        if len(P) != len(Q):
            raise ValueError(f"source and target must have the same number of vertices; "
                             f"got {len(P)} (source) and {len(Q)} (target)")
        P, Q = P.copy(), Q.copy()
        for a in (P, Q, SP, SQ):
            a.setflags(write=False)
        self.source, self.target = P, Q
        self._SP, self._SQ = SP, SQ
        self._forward = _Cage.make(P, SP, Q, SQ, kind, model)
        self._backward = _Cage.make(Q, SQ, P, SP, kind, model)
        # Klein images of Q for the containment test (geodesic edges are chords)
        self._klein_target = 2.0 * Q / (2.0 - SQ)[:, None]
        # a box holding Q: each geodesic edge lies in the triangle of its ends and the
        # origin (it bows towards the origin and meets the rays to its ends only there)
        lo, hi = np.minimum(Q.min(axis=0), 0.0) - 1e-9, np.maximum(Q.max(axis=0), 0.0) + 1e-9
        self._target_box = np.array([lo[0], hi[0], lo[1], hi[1]])

    def __repr__(self):
        return (f"CageDeformation(n={len(self.source)}, kind={self.kind!r}, model={self.model!r})")

    def __call__(self, points):
        """Images ``f(points)``, shape ``(..., 2)``, from :func:`hyperbary.barycentric_coordinates`.

        ``points`` may be an array of any array-API library (PyTorch,
        array-api-strict, ...; through ``array-api-compat``): the result is of
        the same library, on the same device, in its floating dtype, and
        differentiable (PyTorch autograd) with respect to the points and to
        the cages when those were given as such arrays.  A dask array gives a
        lazy dask array, computed chunk by chunk.
        """
        if _array_api.is_dask(points):
            return _array_api.dask_map_points(self._call_numpy, points, 2)
        if not _array_api.is_numpy(points) or any(a is not None for a in self._foreign):
            return self._call_xp(points)
        return self._call_numpy(points)

    def _call_xp(self, points):
        """__call__ on array-API arrays: the formulas of _call_numpy, in the caller's library."""
        src = self.source if self._foreign[0] is None else self._foreign[0]
        tgt = self.target if self._foreign[1] is None else self._foreign[1]
        foreign = [a for a in (points, src, tgt) if not _array_api.is_numpy(a)]
        xp = _array_api.namespace(*foreign)
        dev = _array_api._device(foreign[0])
        dtype = xp.result_type(*foreign)             # NumPy data takes the foreign arrays' dtype
        if not xp.isdtype(dtype, "real floating"):
            dtype = xp.float64
        u, P, Q = (a if not _array_api.is_numpy(a) else xp.asarray(np.array(a, dtype=np.float64), device=dev)
                   for a in (points, src, tgt))
        u, P, Q = (xp.astype(a, dtype) for a in (u, P, Q))
        if u.ndim < 1 or u.shape[-1] != 2:
            raise ValueError(f"points must have shape (..., 2); got shape {tuple(u.shape)}")
        lead = tuple(u.shape[:-1])
        u = xp.reshape(u, (-1, 2))
        om2 = _array_api._one_minus_norm2
        if self.model == "poincare":
            phi = barycentric_coordinates(u, P, kind=self.kind, model="poincare")
            f = phi @ Q
        else:
            s, SP, SQ = om2(u, xp), om2(P, xp), om2(Q, xp)
            X = xp.concat([2.0 * u / s[:, None], ((2.0 - s) / s)[:, None]], axis=1)
            Pt = xp.concat([2.0 * P / SP[:, None], ((2.0 - SP) / SP)[:, None]], axis=1)
            lam = barycentric_coordinates(X, Pt, kind=self.kind, model="hyperboloid")
            # as _combine_numpy: f = a / (N + b), N^2 = lam^T G lam (positive terms)
            c = lam / SQ
            a = 2.0 * (c @ Q)
            b = xp.sum(c * (2.0 - SQ), axis=-1)
            dq = Q[:, None, :] - Q[None, :, :]
            G = 1.0 + 2.0 * (dq[..., 0] ** 2 + dq[..., 1] ** 2) / (SQ[:, None] * SQ[None, :])
            N2 = xp.sum((lam @ G) * lam, axis=-1)
            good = (N2 > 0.0) & (b > 0.0)
            one = xp.ones_like(N2)
            N = xp.sqrt(xp.where(good, N2, one))
            f = xp.where(good[:, None], a / (N + xp.where(good, b, one))[:, None],
                         xp.full_like(a, float("nan")))
        off = ~(om2(f, xp) > 0.0)
        f = xp.where(off[:, None], xp.full_like(f, float("nan")), f)
        return xp.reshape(f, lead + (2,))

    def _call_numpy(self, points):
        u = as_model_points(points, "points", "poincare")
        lead = u.shape[:-1]
        u = u.reshape(-1, 2)
        s = one_minus_norm2(u)
        if self.model == "poincare":
            phi = barycentric_coordinates(u, self.source, kind=self.kind, model="poincare")
            f = phi @ self.target
        else:
            X = np.concatenate([2.0 * u / s[:, None], ((2.0 - s) / s)[:, None]], axis=1)
            Pt = np.concatenate([2.0 * self.source / self._SP[:, None],
                                 ((2.0 - self._SP) / self._SP)[:, None]], axis=1)
            lam = barycentric_coordinates(X, Pt, kind=self.kind, model="hyperboloid")
            f = _combine_numpy(lam, s, self._forward)
        with np.errstate(invalid="ignore"):
            off = ~(one_minus_norm2(f) > 0.0)
        f[off] = np.nan
        return f.reshape(lead + (2,))

    def contains_target(self, points):
        """Whether disk points ``(..., 2)`` lie in the target cage ``Q`` (boundary included).

        Returns
        -------
        ndarray of bool, shape (...)
        """
        u = as_model_points(points, "points", "poincare")
        return self._in_target(u.reshape(-1, 2)).reshape(u.shape[:-1])

    def _in_target(self, u):
        """Whether disk points ``u (m, 2)`` are in Q: crossing number on the Klein
        images (geodesic edges are chords), boundary included."""
        u = np.ascontiguousarray(u, dtype=np.float64)
        s = one_minus_norm2(u)
        k = 2.0 * u / (2.0 - s)[:, None]
        out = np.empty(len(u), dtype=bool)
        kernels = _backend()
        if kernels is None:
            out[:] = _in_polygon_numpy(k, self._klein_target)
        elif len(u):
            kernels[2](k, self._klein_target, out)
        return out

    def inverse(self, points, errors="raise", full_output=False):
        """The exact inverse ``f^-1`` on the target cage ``Q``.

        Newton's method on ``f`` (Jacobian analytic with numba, by forward
        differences without, with backtracking so that every step decreases
        the residual), started from
        the backward map ``sum_i phi_i(y; Q) p_i`` (its hyperboloid analogue
        for ``model="hyperboloid"``), until ``d(f(x), y) <= 1e-10`` in the
        disk's hyperbolic metric.

        Parameters
        ----------
        points : array_like, shape (..., 2)
            Disk points ``y``.
        errors : {"raise", "nan"}
            What to do with points that cannot be inverted (outside ``Q``,
            or where Newton's method does not converge): raise a ValueError
            saying how many, or return NaN for them.
        full_output : bool
            Also return an :class:`InverseReport`.

        Returns
        -------
        x : ndarray, shape (..., 2)
            ``f(x) = y``.
        report : InverseReport
            Only with ``full_output``.

        Raises
        ------
        TypeError
            For arrays other than NumPy's (PyTorch, dask, ...): the inverse
            is an iterative solve; its gradients would need the implicit
            function theorem (``dx = -J^-1 df``), which is not implemented,
            so it is not offered where autograd would be expected.

        Examples
        --------
        >>> P = 0.5 * np.array([[1, 0], [0, 1], [-1, 0], [0, -1]])
        >>> f = CageDeformation(P, 1.2 * P, model="hyperboloid")
        >>> x, rep = f.inverse([[0.0, 0.0], [0.9, 0.0]], errors="nan", full_output=True)
        >>> x.round(12) + 0.0
        array([[ 0.,  0.],
               [nan, nan]])
        >>> rep.outside
        array([False,  True])
        """
        check_choice(errors, "errors", ("raise", "nan"))
        if _array_api.is_dask(points) or not _array_api.is_numpy(points):
            raise TypeError(f"points: the inverse takes NumPy arrays (got {type(points).__module__}."
                            f"{type(points).__name__}); it is an iterative solve whose gradients would "
                            "need the implicit-function theorem, so convert with numpy.asarray")
        y = as_model_points(points, "points", "poincare")
        lead = y.shape[:-1]
        x, rep = self._inverse_flat(y.reshape(-1, 2))
        if errors == "raise" and not rep.converged.all():
            raise ValueError(
                f"points: {rep.n_points - int(rep.converged.sum())} of {rep.n_points} point(s) cannot be "
                f"inverted ({rep.n_outside} outside the target cage, {rep.n_failed} where Newton's method "
                f"did not converge); pass errors='nan' to get NaN there")
        x = x.reshape(lead + (2,))
        if not full_output:
            return x
        return x, InverseReport(*(a.reshape(lead) for a in
                                  (rep.converged, rep.outside, rep.iterations, rep.residual)))

    def _inverse_flat(self, y):
        m = len(y)
        inq = self._in_target(y)
        idx = np.flatnonzero(inq)
        x = np.full((m, 2), np.nan)
        conv = np.zeros(m, dtype=bool)
        it = np.zeros(m, dtype=np.int64)
        res = np.full(m, np.nan)
        if len(idx):
            yq = y[idx]
            x0 = _evaluate(yq, self._backward)
            x[idx], conv[idx], it[idx], res[idx] = _newton(yq, x0, self._forward)
        return x, InverseReport(conv, ~inq, it, res)


def interpolated_cages(source, target, t):
    """Cages between ``source`` and ``target``: each vertex moves along its geodesic.

    Parameters
    ----------
    source, target : array_like, shape (n, 2)
    t : array_like, shape (k,)
        Fractions of the hyperbolic length (0 gives ``source``, 1 ``target``).

    Returns
    -------
    ndarray, shape (k, n, 2)

    Examples
    --------
    >>> interpolated_cages([[0, 0], [0.5, 0], [0, 0.5]], [[0, 0], [0.5, 0], [0, -0.5]], [0.5])[0].round(12) + 0.0
    array([[0. , 0. ],
           [0.5, 0. ],
           [0. , 0. ]])
    """
    P = as_model_points(source, "source", "poincare")
    Q = as_model_points(target, "target", "poincare")
    if P.shape != Q.shape or P.ndim != 2:
        raise ValueError(f"source and target must both have shape (n, 2); got {P.shape} and {Q.shape}")
    tt = as_float_array(t, "t", ndim=1)
    return geodesic(P[None], Q[None], tt[:, None])


# --------------------------------------------------------------------------
# images

def disk_from_pixels(points, shape):
    """Disk coordinates of pixel coordinates ``(col, row)`` of an image of ``shape``.

    ``(col, row) = (0, 0)`` is the centre of the top-left pixel; see the
    module docstring for the convention.

    Parameters
    ----------
    points : array_like, shape (..., 2)
        ``(col, row)`` pairs (fractional values allowed).
    shape : tuple
        The image's shape ``(H, W, ...)``.

    Returns
    -------
    ndarray, shape (..., 2)

    Examples
    --------
    >>> disk_from_pixels([[0, 0], [99.5, 99.5]], (200, 200))
    array([[-0.995,  0.995],
           [ 0.   ,  0.   ]])
    """
    H, W = _image_size(shape)
    p = as_float_array(points, "points", last_dim=2)
    return np.stack([(2.0 * p[..., 0] + 1.0) / W - 1.0, 1.0 - (2.0 * p[..., 1] + 1.0) / H], axis=-1)


def pixels_from_disk(points, shape):
    """Pixel coordinates ``(col, row)`` of disk points; inverse of :func:`disk_from_pixels`.

    Examples
    --------
    >>> pixels_from_disk([[0.0, 0.0], [-0.995, 0.995]], (200, 200)).round(12) + 0.0
    array([[99.5, 99.5],
           [ 0. ,  0. ]])
    """
    H, W = _image_size(shape)
    u = as_float_array(points, "points", last_dim=2)
    return np.stack([((u[..., 0] + 1.0) * W - 1.0) * 0.5, ((1.0 - u[..., 1]) * H - 1.0) * 0.5], axis=-1)


def _image_size(shape):
    try:
        H, W = (int(v) for v in tuple(shape)[:2])
    except (TypeError, ValueError):
        raise ValueError(f"shape must be an image shape (H, W, ...); got {shape!r}") from None
    if H < 1 or W < 1:
        raise ValueError(f"shape must have H, W >= 1; got {shape!r}")
    return H, W


def _pixel_centres(H, W):
    x = (2.0 * np.arange(W) + 1.0) / W - 1.0
    y = 1.0 - (2.0 * np.arange(H) + 1.0) / H
    return np.stack(np.broadcast_arrays(x[None, :], y[:, None]), axis=-1)


def _check_image(image):
    if not isinstance(image, np.ndarray):
        raise ValueError(f"image must be a NumPy array of shape (H, W) or (H, W, C); got {type(image).__name__}")
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] not in (1, 2, 3, 4)):
        raise ValueError(f"image must have shape (H, W) (gray) or (H, W, C) with C in 1 (gray), "
                         f"2 (gray + alpha), 3 (RGB), 4 (RGBA); got shape {image.shape}")
    if image.shape[0] < 2 or image.shape[1] < 2:
        raise ValueError(f"image must be at least 2 x 2 pixels; got shape {image.shape}")
    if image.dtype.type not in _IMAGE_DTYPES:
        raise ValueError(f"image must have dtype uint8, uint16, float16, float32 or float64; got {image.dtype}")
    if image.dtype.kind == "f" and not np.all(np.isfinite(image)):
        raise ValueError("image contains NaN or infinite values")
    return image if image.ndim == 3 else image[:, :, None]


def _opaque(dtype):
    return np.iinfo(dtype).max if np.issubdtype(dtype, np.integer) else 1.0


def warp_image(image, source, target, kind="mean_value", model="poincare", outside="keep",
               full_output=False):
    """The image deformed by the cage deformation from ``source`` to ``target``.

    The image is placed on the disk's bounding square ``[-1, 1]^2`` with y up
    (module docstring).  Each output pixel whose centre ``y`` lies inside the
    target cage takes the colour of the input at ``f^-1(y)``
    (:meth:`CageDeformation.inverse`, converged to 1e-10 in the disk metric),
    sampled bilinearly: the result is the image of the exact map ``f``.

    Parameters
    ----------
    image : ndarray, shape (H, W) or (H, W, C), C in {1, 2, 3, 4}
        Gray, gray + alpha, RGB or RGBA; dtype uint8, uint16 or float.
    source, target : array_like, shape (n, 2)
        Disk coordinates (for pixel coordinates use :func:`disk_from_pixels`).
    kind, model
        As in :class:`CageDeformation`.
    outside : {"keep", "transparent"}
        Pixels outside the target cage (and those inside it that cannot be
        inverted) keep their input colour, or become transparent: an alpha
        channel is then added if the image has none (gray -> gray + alpha,
        RGB -> RGBA), and inverted pixels are opaque unless the input's alpha
        says otherwise.
    full_output : bool
        Also return an :class:`InverseReport` over the pixels, shape (H, W).

    Returns
    -------
    ndarray
        Same dtype as ``image``; same shape, except for the alpha channel
        added by ``outside="transparent"``.  A :class:`NotInvertibleWarning`
        is issued if pixels inside the target cage could not be inverted.

    Examples
    --------
    >>> img = np.zeros((32, 32), dtype=np.uint8); img[:, 16:] = 200
    >>> P = 0.6 * np.array([[1, 0], [0, 1], [-1, 0], [0, -1]])
    >>> out = warp_image(img, P, P + [0.15, 0.0])
    >>> out.shape, out.dtype
    ((32, 32), dtype('uint8'))
    >>> img[16, 14:20]
    array([  0,   0, 200, 200, 200, 200], dtype=uint8)
    >>> out[16, 14:20]                          # the edge moved right by ~1.3 pixels
    array([  0,   0,   0,  47, 200, 200], dtype=uint8)
    """
    img = _check_image(image)
    outside = check_choice(outside, "outside", OUTSIDE_CHOICES)
    f = CageDeformation(source, target, kind=kind, model=model)
    H, W = img.shape[:2]
    x, status, it, z2 = _invert_block(f, H, W, 0, H, 0, W)
    out, _ = _render_block(img, H, W, 0, 0, x, status, outside)
    if image.ndim == 2 and out.shape[2] == 1:
        out = out[:, :, 0]
    n_failed = int(np.count_nonzero((status != 0) & (status != _OUTSIDE)))
    if n_failed:
        warnings.warn(NotInvertibleWarning(
            f"{n_failed} pixel(s) inside the target cage could not be inverted and were treated as outside"),
            stacklevel=2)
    if not full_output:
        return out
    with np.errstate(invalid="ignore"):
        res = np.where(status == _OUTSIDE, np.nan, 2.0 * np.arcsinh(np.sqrt(z2)))
    return out, InverseReport(status == 0, status == _OUTSIDE, it.astype(np.int64), res)


#: status of a pixel outside the disk or the target cage (not attempted)
_OUTSIDE = 4


def _block_centres(H, W, r0, r1, c0, c1):
    """Pixel centres of rows r0:r1, columns c0:c1 (the values of _pixel_centres there)."""
    x = (2.0 * np.arange(c0, c1) + 1.0) / W - 1.0
    y = 1.0 - (2.0 * np.arange(r0, r1) + 1.0) / H
    return np.stack(np.broadcast_arrays(x[None, :], y[:, None]), axis=-1)


def _invert_block(f, H, W, r0, r1, c0, c1):
    """f^-1 at the pixel centres of a block of an H x W image.

    Returns ``x (nr, nc, 2)`` (NaN where not inverted), ``status (nr, nc)`` (0 inverted, _OUTSIDE outside the
    disk or Q, else failed), iterations and ``sinh^2(residual / 2)``.  Each pixel's result depends on its position only, not on
    the block (numba: chains start at absolute multiples of _CHAIN columns).
    """
    nr, nc = r1 - r0, c1 - c0
    kernels = _backend()
    z2tol, z2reuse = _z2_thresholds(DEFORM_INVERSE_TOL)
    if kernels is not None:
        x = np.empty((nr, nc, 2))
        z2 = np.empty((nr, nc))
        it = np.empty((nr, nc), dtype=np.int8)
        status = np.empty((nr, nc), dtype=np.int8)
        if nr and nc:
            cs = (c0 // _CHAIN) * _CHAIN
            ntask = nr * ((c1 - cs + _CHAIN - 1) // _CHAIN)
            stride = next(p for p in (7919, 7907, 7901) if ntask % p)
            fw, bw = f._forward, f._backward
            kernels[3](H, W, r0, r1, c0, c1, stride, f._target_box, f._klein_target,
                       fw.A, fw.SA, fw.B, fw.SB, fw.G, bw.A, bw.SA, bw.B, bw.SB, bw.G, fw.kind, fw.model,
                       z2tol, z2reuse, DEFORM_MAX_NEWTON_STEPS, DEFORM_MAX_HALVINGS, x, z2, it, status)
        return x, status, it, z2
    y = _block_centres(H, W, r0, r1, c0, c1).reshape(-1, 2)
    idx = np.flatnonzero(one_minus_norm2(y) > 0.0)
    x = np.full((nr * nc, 2), np.nan)
    status = np.full(nr * nc, _OUTSIDE, dtype=np.int8)
    it = np.zeros(nr * nc, dtype=np.int64)
    res = np.full(nr * nc, np.nan)
    xd, rep = f._inverse_flat(y[idx])
    x[idx] = xd
    status[idx] = np.where(rep.converged, 0, np.where(rep.outside, _OUTSIDE, 2))
    it[idx] = rep.iterations
    res[idx] = np.sinh(0.5 * rep.residual) ** 2
    return x.reshape(nr, nc, 2), status.reshape(nr, nc), it.reshape(nr, nc), res.reshape(nr, nc)


def _preimage_window(x, H, W):
    """Rows r0:r1, columns c0:c1 of the input that bilinear sampling at the disk points
    ``x (..., 2)`` (NaN: none) reads; empty when there are none.

    From the extreme coordinates only (the pixel coordinates are monotone in
    them, and so is their rounding), without temporaries of the size of x.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)       # all-NaN
        lo0, hi0 = np.nanmin(x[..., 0], initial=np.inf), np.nanmax(x[..., 0], initial=-np.inf)
        lo1, hi1 = np.nanmin(x[..., 1], initial=np.inf), np.nanmax(x[..., 1], initial=-np.inf)
    if not lo0 <= hi0:
        return 0, 0, 0, 0
    rmin, rmax = ((1.0 - hi1) * H - 1.0) * 0.5, ((1.0 - lo1) * H - 1.0) * 0.5
    cmin, cmax = ((lo0 + 1.0) * W - 1.0) * 0.5, ((hi0 + 1.0) * W - 1.0) * 0.5
    r0 = int(min(max(np.floor(rmin), 0), H - 1))
    c0 = int(min(max(np.floor(cmin), 0), W - 1))
    r1 = int(min(max(np.floor(rmax) + 2, r0 + 1), H))
    c1 = int(min(max(np.floor(cmax) + 2, c0 + 1), W))
    return r0, r1, c0, c1


def _render_block(src, H, W, r0, c0, x, status, outside):
    """Output pixels of a block (rows r0:, columns c0:, shape of ``status``) of the warp of
    ``src (H, W, C)`` (array or memory map: only the block and the preimage window are read),
    and the window ``(r0, r1, c0, c1)`` read."""
    from scipy.ndimage import map_coordinates

    nr, nc = status.shape
    C = src.shape[2]
    dtype = src.dtype
    alpha_in = C in (2, 4)
    add_alpha = outside == "transparent" and not alpha_in
    Cout = C + 1 if add_alpha else C
    if outside == "keep":
        out = np.array(src[r0:r0 + nr, c0:c0 + nc])
    else:
        out = np.zeros((nr, nc, Cout), dtype=dtype)
    flat = out.reshape(-1, Cout)
    window = wr0, wr1, wc0, wc1 = _preimage_window(x, H, W)
    if wr1 > wr0:
        win = np.asarray(src[wr0:wr1, wc0:wc1])
        if win.dtype.kind == "f" and not np.all(np.isfinite(win)):
            raise ValueError("image contains NaN or infinite values")
        if win.dtype == np.float16:                        # neither numba nor map_coordinates take float16
            win = win.astype(np.float32)
        kernels = _backend()
        if kernels is not None and dtype != np.float16:
            kernels[4](win, wr0, wc0, H, W, x, status, out, C, np.issubdtype(dtype, np.integer),
                       float(_opaque(dtype)), add_alpha)
            return out, window
        ok = np.flatnonzero(status.reshape(-1) == 0)
        xo = x.reshape(-1, 2)[ok]
        # exact: the shift by an integer below the coordinate loses no bits
        coords = np.stack([((1.0 - xo[:, 1]) * H - 1.0) * 0.5 - wr0, ((xo[:, 0] + 1.0) * W - 1.0) * 0.5 - wc0])
        integer = np.issubdtype(dtype, np.integer)
        hi = _opaque(dtype)
        for c in range(C):  # a loop over the channels
            v = map_coordinates(win[:, :, c], coords, order=1, mode="nearest", output=np.float64)
            if integer:
                v = np.clip(np.rint(v), 0, hi)   # bilinear stays in range; this only guards rounding
            flat[ok, c] = v.astype(dtype)
        if add_alpha:
            flat[ok, C] = hi
    return out, window


def warp_image_to_file(image, out_path, source, target, kind="mean_value", model="poincare",
                       outside="keep", tile=1024, full_output=False):
    """Warp an image too large for memory, tile by tile, into a file; pixels as :func:`warp_image`.

    The input is read lazily: for each ``tile x tile`` block of the output,
    the block itself (for ``outside="keep"``) and the *preimage window*
    (the bounding box, plus one pixel, of the preimages ``f^-1(y)`` of the
    block's pixels in the target cage).  The window is at most the whole
    image; it is ``<= L * tile * sqrt(2) + 2`` pixels on a side where ``L``
    is the Euclidean Lipschitz constant of ``f^-1`` on the block (for the
    built-in cages ``L < 2``), so the memory used is bounded in ``tile``
    whatever the image's size: about ``30 tile^2`` bytes of work arrays,
    plus the window and the output block (for PNG output, the band of
    ``tile`` rows); measured: 8 MiB for a 4096 x 4096 RGB image with tiles
    of 512.  The output pixels are those of :func:`warp_image` on the same
    input, exactly.

    Parameters
    ----------
    image : str, path or ndarray
        A ``.npy`` file (memory-mapped, never loaded whole), an array (a
        ``numpy.memmap`` is read window by window), or an image file that
        Pillow reads (PNG, TIFF, ...: Pillow decodes such files whole, so
        for inputs larger than memory use ``.npy``).  Shape ``(H, W)`` or
        ``(H, W, C)`` as for :func:`warp_image`.
    out_path : str or path
        ``.npy`` (written through a memory map) or ``.png`` (8- or 16-bit,
        streamed: one band of ``tile`` rows in memory at a time).
    source, target, kind, model, outside
        As in :func:`warp_image`.
    tile : int
        Side of the blocks (>= 16).
    full_output : bool
        Also return a summary dict: pixels inverted, not invertible,
        outside, and the largest preimage window read ``(rows, cols)``.

    Returns
    -------
    pathlib.Path
        ``out_path``; with ``full_output`` also the summary.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> img = checkerboard_image(64)
    >>> P, Q = example_cages()
    >>> out = warp_image_to_file(img, d / "warped.npy", P, Q, tile=32)
    >>> bool((np.load(out) == warp_image(img, P, Q)).all())
    True
    """
    from pathlib import Path

    from ._validate import check_int

    tile = check_int(tile, "tile", minimum=16)
    outside = check_choice(outside, "outside", OUTSIDE_CHOICES)
    src = _open_image_lazily(image)
    f = CageDeformation(source, target, kind=kind, model=model)
    H, W = src.shape[:2]
    src3 = src if src.ndim == 3 else src.reshape(H, W, 1)
    C = src3.shape[2]
    Cout = C + 1 if (outside == "transparent" and C in (1, 3)) else C
    out_shape = (H, W) if (src.ndim == 2 and Cout == 1) else (H, W, Cout)
    out_path = Path(out_path)
    suffix = out_path.suffix.lower()
    if suffix == ".npy":
        out = np.lib.format.open_memmap(out_path, mode="w+", dtype=src.dtype, shape=out_shape)
        writer = None
    elif suffix == ".png":
        writer = _PngWriter(out_path, H, W, Cout, src.dtype)
        out = None
    else:
        raise ValueError(f"out_path must end in .npy or .png; got {str(out_path)!r}")
    counts = {"inverted": 0, "not_invertible": 0, "outside": 0, "max_window": (0, 0)}
    try:
        for r0 in range(0, H, tile):  # a loop over bands of tiles
            r1 = min(H, r0 + tile)
            band = None if writer is None else np.empty((r1 - r0, W, Cout), dtype=src.dtype)
            for c0 in range(0, W, tile):  # a loop over the tiles of a band
                c1 = min(W, c0 + tile)
                x, status, _it, _z2 = _invert_block(f, H, W, r0, r1, c0, c1)
                blk, (wr0, wr1, wc0, wc1) = _render_block(src3, H, W, r0, c0, x, status, outside)
                ok = status == 0
                counts["inverted"] += int(ok.sum())
                counts["outside"] += int((status == _OUTSIDE).sum())
                counts["not_invertible"] += int((~ok & (status != _OUTSIDE)).sum())
                mw = counts["max_window"]
                counts["max_window"] = (max(mw[0], wr1 - wr0), max(mw[1], wc1 - wc0))
                if writer is None:
                    out[r0:r1, c0:c1] = blk.reshape((r1 - r0, c1 - c0) + out_shape[2:])
                else:
                    band[:, c0:c1] = blk
                del x, status, _it, _z2, blk, ok        # before the next tile's arrays are made
            if writer is not None:
                writer.write_rows(band)
        if writer is not None:
            writer.close()
        else:
            out.flush()
    finally:
        if writer is not None:
            writer.file.close()
        del out
    if counts["not_invertible"]:
        warnings.warn(NotInvertibleWarning(
            f"{counts['not_invertible']} pixel(s) inside the target cage could not be inverted and were "
            f"treated as outside"), stacklevel=2)
    return (out_path, counts) if full_output else out_path


def _open_image_lazily(image):
    """The input of warp_image_to_file as an array (memory-mapped for .npy), checked without reading it all."""
    from pathlib import Path

    if isinstance(image, (str, Path)):
        path = Path(image)
        if not path.is_file():
            raise ValueError(f"image: no such file {str(path)!r}")
        if path.suffix.lower() == ".npy":
            try:
                arr = np.load(path, mmap_mode="r")
            except ValueError as e:
                raise ValueError(f"image: {path} is not a .npy array file ({e})") from None
        else:
            from PIL import Image, UnidentifiedImageError
            try:
                with Image.open(path) as im:
                    if im.mode not in ("L", "LA", "RGB", "RGBA", "I;16"):
                        im = im.convert("RGBA" if "A" in im.mode or "transparency" in im.info else "RGB")
                    arr = np.array(im)
            except UnidentifiedImageError:
                raise ValueError(f"image: {path} is not .npy nor an image Pillow can read") from None
    elif isinstance(image, np.ndarray):
        arr = image
    else:
        raise TypeError(f"image must be a path or a NumPy array; got {type(image).__name__}")
    if arr.ndim not in (2, 3) or (arr.ndim == 3 and arr.shape[2] not in (1, 2, 3, 4)):
        raise ValueError(f"image must have shape (H, W) or (H, W, C) with C in 1..4; got shape {arr.shape}")
    if arr.shape[0] < 2 or arr.shape[1] < 2:
        raise ValueError(f"image must be at least 2 x 2 pixels; got shape {arr.shape}")
    if arr.dtype.type not in _IMAGE_DTYPES:
        raise ValueError(f"image must have dtype uint8, uint16, float16, float32 or float64; got {arr.dtype}")
    return arr


class _PngWriter:
    """A PNG file written band by band (filter type 0, one zlib stream), without holding the image."""

    _COLOR = (None, 0, 4, 2, 6)             # PNG colour type by channel count

    def __init__(self, path, H, W, C, dtype):
        import zlib

        if np.dtype(dtype) not in (np.dtype(np.uint8), np.dtype(np.uint16)):
            raise ValueError(f"out_path: PNG holds 8- or 16-bit integer pixels; got dtype {np.dtype(dtype)} "
                             "(write .npy instead)")
        self.depth = 8 * np.dtype(dtype).itemsize
        self.W, self.C = W, C
        self.file = open(path, "wb")  # noqa: SIM115 - closed by close() or the caller's finally
        self.file.write(b"\x89PNG\r\n\x1a\n")
        self._chunk(b"IHDR", np.array([W, H], dtype=">u4").tobytes()
                    + bytes([self.depth, self._COLOR[C], 0, 0, 0]))
        self.z = zlib.compressobj(6)

    def _chunk(self, kind, data):
        import zlib

        self.file.write(np.array([len(data)], dtype=">u4").tobytes() + kind + data
                        + np.array([zlib.crc32(kind + data)], dtype=">u4").tobytes())

    def write_rows(self, rows):
        for lo in range(0, rows.shape[0], 64):  # a loop over groups of rows, to keep the copies small
            part = rows[lo:lo + 64]
            k = part.shape[0]
            raw = part.reshape(k, self.W * self.C).astype(">u2" if self.depth == 16 else np.uint8)
            buf = np.zeros((k, 1 + raw.shape[1] * raw.itemsize), dtype=np.uint8)  # filter byte 0 per row
            buf[:, 1:] = raw.view(np.uint8).reshape(k, -1)
            data = self.z.compress(buf.tobytes())
            if data:
                self._chunk(b"IDAT", data)

    def close(self):
        self._chunk(b"IDAT", self.z.flush())
        self._chunk(b"IEND", b"")
        self.file.close()


# --------------------------------------------------------------------------
# built-in picture and cages (CLI, demo)

def example_cages():
    """The built-in source and target cages of ``hyperbary deform``: a Fig. 7-like octagon pair.

    The source is a regular geodesic octagon; the target pulls two vertices
    outwards, pushes two in and twists the rest, so the deformation is easy
    to see on :func:`checkerboard_image`.

    Returns
    -------
    source, target : ndarray, shape (8, 2)

    Examples
    --------
    >>> P, Q = example_cages()
    >>> P.shape, Q.shape
    ((8, 2), (8, 2))
    """
    t = np.arange(8) * (np.pi / 4) + np.pi / 8
    P = 0.72 * np.c_[np.cos(t), np.sin(t)]
    r = np.array([0.90, 0.62, 0.80, 0.55, 0.88, 0.70, 0.60, 0.78])
    tq = t + np.array([0.20, -0.05, 0.15, 0.0, -0.20, 0.10, 0.0, -0.15])
    Q = r[:, None] * np.c_[np.cos(tq), np.sin(tq)]
    return P, Q


def checkerboard_image(size=512):
    """The built-in picture: a hyperbolic checkerboard with a face drawn on it.

    The squares are cells of Fermi coordinates about the horizontal diameter
    (arc length along it, and signed distance from it, in steps of 0.5), so
    they shrink towards the rim as hyperbolic squares do; the face is a
    disk of Euclidean radius 0.42 around the centre.  Outside the unit disk
    the picture is white.

    Parameters
    ----------
    size : int
        Width and height in pixels (>= 8).

    Returns
    -------
    ndarray, shape (size, size, 3), dtype uint8

    Examples
    --------
    >>> img = checkerboard_image(64)
    >>> img.shape, img.dtype
    ((64, 64, 3), dtype('uint8'))
    """
    from ._validate import check_int

    size = check_int(size, "size", minimum=8)
    ss = 2                                           # 2 x 2 supersampling
    u = _pixel_centres(size * ss, size * ss)
    s = one_minus_norm2(u)
    rgb = np.ones(u.shape[:2] + (3,))
    inside = s > 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        X, Y, Z = 2 * u[..., 0] / s, 2 * u[..., 1] / s, (2 - s) / s
        a = np.arctanh(X / Z)                         # along the diameter
        b = np.arcsinh(Y)                             # distance from it
    step = 0.5
    parity = ((np.floor(a / step) + np.floor(b / step)) % 2 == 0)[..., None]
    light, dark = np.array([0.93, 0.90, 0.82]), np.array([0.35, 0.47, 0.62])
    # near the rim the squares get smaller than a pixel: fade them to their mean
    cell_px = step * 0.5 * np.where(inside, s, 0.0) * 0.5 * size    # ds_euclid = ds_hyp (1 - |u|^2) / 2
    fade = np.clip((cell_px - 1.0) / 2.0, 0.0, 1.0)[..., None]
    board = np.where(parity, light, dark) * fade + 0.5 * (light + dark) * (1.0 - fade)
    rgb[inside] = board[inside]
    # the face
    c = u - np.array([0.0, 0.02])
    rc = np.hypot(c[..., 0], c[..., 1])
    ang = np.arctan2(c[..., 1], c[..., 0])
    rgb[rc < 0.42] = (0.98, 0.80, 0.20)
    rgb[(rc >= 0.40) & (rc < 0.44)] = (0.25, 0.12, 0.05)
    for ex in (-0.15, 0.15):  # two eyes
        rgb[np.hypot(u[..., 0] - ex, u[..., 1] - 0.17) < 0.065] = (0.10, 0.10, 0.12)
        rgb[np.hypot(u[..., 0] - ex + 0.02, u[..., 1] - 0.19) < 0.02] = (1.0, 1.0, 1.0)
    smile = (rc > 0.20) & (rc < 0.27) & (ang < -0.35) & (ang > -np.pi + 0.35)
    rgb[smile] = (0.75, 0.10, 0.15)
    rgb[np.hypot(u[..., 0], u[..., 1] + 0.01) < 0.04] = (0.90, 0.45, 0.15)   # nose
    rgb[~inside] = 1.0
    rgb = rgb.reshape(size, ss, size, ss, 3).mean(axis=(1, 3))
    return np.rint(rgb * 255).astype(np.uint8)
