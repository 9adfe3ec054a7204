"""The formulas of :func:`hyperbary.triangle_coordinates`, stated once, per point, and run
either by NumPy (on arrays: the reference path) or compiled by numba (the ``[fast]`` extra)
into one parallel kernel: model conversion, domain checks, the Moebius frame, the
method's arithmetic and the model's rescaling in one pass over the points, each run of
128 rows through two loops whose values stay in L1 (:func:`_rows_split_py`: a loop for
each point's whole chain of divisions and square roots left the divider idle).

Each formula below is a function of scalars or arrays alike: it uses only arithmetic,
``np.sqrt``, ``np.abs`` and :func:`_where` (``np.where`` for NumPy, a scalar select when
compiled), with no branch on the data, so numba vectorises its loops.  :func:`_build`
compiles copies of these very functions (their code, with the compiled ``_where``), so
the compiled path and the NumPy path are one source; tests/test_triangle_kernels.py
holds them to each other.

numba is imported, and the kernel compiled (from numba's on-disk cache after the first
run), on first use only, following :func:`hyperbary.get_backend` exactly as
:mod:`hyperbary._backends.kernels` does: ``import hyperbary`` does not import numba.

The methods (see :mod:`hyperbary.triangle` for their statements):

* ``"cramer"``: eq. (3) in the Klein frame centred on the first vertex, from the
  offsets ``d_i = K_i - k`` (each cross product of accurate differences).
* ``"sinh"``: ``phi_i = sinh(eps_i) / sinh(eps_i + mu_i)``, the sum expanded by the
  addition theorem, with the sinh and cosh of a Klein distance
  ``cosh d(p, q) = (1 - p.q) / R``, ``sinh d(p, q) = sqrt(|p - q|^2 - (p x q)^2) / R``,
  ``R = sqrt((1 - |p|^2)(1 - |q|^2))`` (their common factor cancels: no sqrt of
  ``1 - |q|^2`` is taken).  The foot ``q_i`` of the cevian enters as ``k - q_i``, which
  is ``t_i d_i``, ``t_i = kappa_i / (1 - kappa_i)`` (``1 - kappa_i`` as the sum of the two
  others), parallel to ``d_i``: so ``sinh(eps_i) / sinh(mu_i) = |t_i| R_mu / R_eps``, and
  ``phi_i = rho_i / (rho_i cosh(mu_i) + cosh(eps_i))`` with that ratio ``rho_i`` and the two
  cosh from the Klein formula (no square root at all).
* ``"area"``: Prop. 4.2 with the areas from L'Huilier's formula, every half-angle and
  quarter-length function algebraic: ``h = sinh(d / 2) = |u - w| / sqrt(s_u s_w)`` in
  the disk, ``cosh(d / 2) = sqrt(1 + h^2)``, ``tanh(d / 4) = h / (1 + cosh(d / 2))``,
  the tanh of the half-perimeter terms by the addition theorem
  ``tanh(x + y + z) = (X + Y + Z + XYZ) / (1 + XY + YZ + ZX)``, and
  ``sin(A / 2) = 2 tan(A / 4) / (1 + tan(A / 4)^2)``.  The cancellation of ``s - a``
  on a sliver stays (it is the method's), in the numerator of the addition theorem.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import functools
import importlib
import os
import threading
import types
from collections import namedtuple

import numpy as np

from . import _choice_allows_numba, get_backend, kernels as _kernels, numba_module
from .._tolerances import (HYPERBOLOID_TOL, INPUT_ROUNDING_UNITS, MVC_CANCELLATION_TOL, MVC_ERROR_TOL,
                           POLYGON3_BLUR, POLYGON3_NEAR, POLYGON3_SINE, SMALL_POLYGON_MAX_VERTICES,
                           SMALL_POLYGON_SCALE, SMALL_POLYGON_SPHERE_COS, SMALL_POLYGON_SUB_ROWS,
                           SMALL_POLYGON_LOADED_MAX_VERTICES, SMALL_POLYGON_LOAD_RUN_ROWS,
                           SMALL_POLYGON_UNROLL, SMALL_POLYGON_WINDOW, SMALL_POLYGON_WINDOW_UNROLL,
                           SMALL_KERNEL_LEAST_PIECE, SPHERE_TOL, TRIANGLE_KERNEL_RUN_ROWS,
                           TRIANGLE_KERNEL_BLOCK_ROWS)
from .formulas import EPS64, SPLIT64

_EPSI = INPUT_ROUNDING_UNITS * EPS64        # the input rounding of the polygon kernel (kernels._EPSI)

__all__ = ["available", "compiled", "triangle_kernel", "METHOD_ID", "MODEL_ID", "constants",
           "Constants", "to_disk", "frame", "cramer", "sinh_method", "area_method", "rescale", "OUTSIDE_TOL",
           "Polygon3", "polygon3_constants", "polygon3_coordinates", "polygon3_kernel",
           "small_polygon_constants", "small_polygon_coordinates", "small_polygon_kernel",
           "chunked_polygon_constants", "chunked_polygon_coordinates", "chunked_polygon_kernel"]

METHOD_ID = {"cramer": 0, "sinh": 1, "area": 2}
MODEL_ID = {"hyperboloid": 1, "poincare": 2, "klein": 3}

#: A point is outside the triangle (refused by "sinh" and "area") when one of its
#: Cramer coordinates is below -OUTSIDE_TOL.
OUTSIDE_TOL = 1e-12

#: The triangle's constants (see :func:`constants`): a named tuple, whose fields numba
#: reads as scalars (no memory, no aliasing with the arrays).
Constants = namedtuple("Constants", [
    "cx", "cy", "sc",                                   # first vertex (disk), 1 - |c|^2: the frame
    "k0x", "k0y", "k1x", "k1y", "k2x", "k2y",           # the vertices' Klein images in the frame
    "f0", "f1", "f2",                                   # 1 / (area2 z_i) (Cramer)
    "is0", "is1", "is2",                                # 1 / S_i (Poincare rescaling)
    "kf0", "kf1", "kf2",                                # (2 - S_i) / S_i (Klein rescaling)
    "z0x", "z0y", "z1x", "z1y", "z2x", "z2y",           # the vertices in the disk
    "s0", "s1", "s2",                                   # S_i = 1 - |Z_i|^2
    "rk0", "rk1", "rk2",                                # sqrt(1 - |K_i|^2)
    "vt0", "vt1", "vt2",                                # (sinh(vertex tol) sqrt(1 - |K_i|^2))^2 (sinh)
    "sg",                                               # sign of area2: Cramer numerators > 0 inside
    "nb0", "nb1", "nb2",                                # 8 sinh(vertex tol) sqrt(1 - |K_i|^2) (sinh)
    "ta0", "ta1", "ta2",                                # tanh(a_i / 4), a_i opposite v_i (area)
    "ac0", "ac1", "ac2",                                # 1 / (sin(A / 2) cosh(b / 2) cosh(c / 2))
])


#: The constants of a polygon of three vertices for the polygon families
#: (:func:`polygon3_constants`): the vertices (disk, plane or sphere; unused
#: components 0), their ``1 - |z|^2`` (disk), the orientation and the sphere's centre.
Polygon3 = namedtuple("Polygon3", [
    "p0x", "p0y", "p0z", "p1x", "p1y", "p1z", "p2x", "p2y", "p2z",
    "S0", "S1", "S2",
    "b0", "b1", "b2",                                   # Klein: (1 + 1 / S_j)^2 (the rounding test)
    "sg",                                               # +1 counter-clockwise (seen from outside the sphere), -1 not
    "mx", "my", "mz",                                   # sphere: the hemisphere's centre
])


def _where(c, a, b):
    return np.where(c, a, b)


def _where_scalar(c, a, b):
    return a if c else b


def _u(k):
    """An index as it is (NumPy path; compiled: :func:`_u_scalar`)."""
    return k


def _u_scalar(k):
    """An index as unsigned: numba then indexes without its wraparound select for negative
    indices, which LLVM did not always remove in the longest loop bodies (and an address
    with a select in it keeps the loop from vectorising)."""
    return np.uint64(k)


# ---------------------------------------------------------------- the formulas, per point

def one_minus_norm2(x, y):
    """1 - x^2 - y^2 with exactly split squares (:func:`hyperbary._backends.formulas.one_minus_norm2`)."""
    ax, ay = np.abs(x), np.abs(y)
    big = _where(ax >= ay, ax, ay)
    small = _where(ax >= ay, ay, ax)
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


def to_disk_hyperboloid(x, y, z):
    """``(ux, uy, s)`` of hyperboloid points (three quotients: measured faster in the
    compiled "cramer" kernel than one reciprocal and three products)."""
    zp1 = 1.0 + z
    return x / zp1, y / zp1, 2.0 / zp1


def to_disk_klein(x, y, q):
    """``(ux, uy, s)`` of Klein points with ``q = sqrt(1 - |x|^2)`` (one reciprocal); ``q``
    is also the Klein rescaling factor ``s / (2 - s)`` (:func:`rescale`)."""
    r = 1.0 / (1.0 + q)
    return x * r, y * r, (2.0 * q) * r


def frame(ux, uy, s, cx, cy, sc):
    """Klein image ``(kx, ky)`` of the Moebius translate ``w`` taking ``c`` to 0 of the disk
    point ``u`` (:func:`hyperbary.isometries.disk_translate`), with ``sqrt(1 - |k|^2)`` and
    the hyperboloid height ``z`` of ``w``: with ``m = |u - c|^2 + s sc = |1 - conj(c) u|^2``,
    ``k = 2 (u - c) conj(1 - conj(c) u) / D``, ``sqrt(1 - |k|^2) = s sc / D``,
    ``z = D / (s sc)``, ``D = m + |u - c|^2`` (sums of positive terms; one division)."""
    dx = ux - cx
    dy = uy - cy
    dd = dx * dx + dy * dy
    ssc = s * sc
    D = (dd + ssc) + dd
    re = sc - (cx * dx + cy * dy)
    im = cy * dx - cx * dy
    r = 1.0 / (D * ssc)
    g = 2.0 * (ssc * r)
    return (dx * re + dy * im) * g, (dy * re - dx * im) * g, (ssc * ssc) * r, (D * D) * r


def cramer(kx, ky, zv, C):
    """Eq. (3) in the Klein frame: the offsets ``d_i = K_i - k`` and ``lambda_i``."""
    d0x, d0y = C.k0x - kx, C.k0y - ky
    d1x, d1y = C.k1x - kx, C.k1y - ky
    d2x, d2y = C.k2x - kx, C.k2y - ky
    k0 = d1x * d2y - d1y * d2x
    k1 = d2x * d0y - d2y * d0x
    k2 = d0x * d1y - d0y * d1x
    return k0 * (zv * C.f0), k1 * (zv * C.f1), k2 * (zv * C.f2)


def _sinh_one(kx, ky, rv, dx, dy, kn, an, rk):
    """Numerator and denominator of ``sinh(eps) / sinh(eps + mu)`` for one vertex (offset
    ``d``), both times ``an``, and ``(sinh(mu) R_mu)^2`` (for the vertex test).  With
    ``t = kn / an = kappa_i / (1 - kappa_i)`` (``kn``, ``an``: the Cramer numerator and
    the sum of the two others, oriented so that ``an > 0`` inside), ``k - q = t d``.
    The quotient is ``rho / (rho cosh(mu) + cosh(eps))`` with
    ``rho = sinh(eps) / sinh(mu) = |t| R_mu / R_eps`` (``k - q`` is parallel to ``d``),
    each cosh from the Klein formula; ``R_eps`` cancels, and so does ``an`` (no division)."""
    pv = rv * rv
    kd = kx * dx + ky * dy
    cm = pv - kd                                             # cosh(mu) R_mu = 1 - k.K_i
    ce = an * pv + kn * kd                                   # cosh(eps) R_eps an = (1 - k.q) an
    ak = np.abs(kn)
    # |d|^2 - (k x d)^2 = |d|^2 (1 - |k|^2) + (k.d)^2: a sum of positive terms
    return ak * (rv * rk), ak * cm + ce, (dx * dx + dy * dy) * pv + kd * kd


def sinh_quotients(kx, ky, rv, C):
    """Prop. 4.1 (module docstring) away from the vertices: the three quotients (one
    shared division: their denominators are products of bounded factors), the
    ``(sinh(mu_i) R_mu)^2`` of the vertex test, and ``near``: a cheap bound, false
    wherever that test is (``s_i <= vt_i pv`` gives ``|d_i| <= sinh(tol) rk_i``, so
    ``|k_j|, |k_k| < 2 |d_i|`` in the unit disk, and ``|k_j + k_k| < 4 sinh(tol) rk_i``:
    ``nb_i`` is twice that, for rounding)."""
    d0x, d0y = C.k0x - kx, C.k0y - ky
    d1x, d1y = C.k1x - kx, C.k1y - ky
    d2x, d2y = C.k2x - kx, C.k2y - ky
    k0 = (d1x * d2y - d1y * d2x) * C.sg      # the Cramer numerators, > 0 inside: only their ratios enter
    k1 = (d2x * d0y - d2y * d0x) * C.sg
    k2 = (d0x * d1y - d0y * d1x) * C.sg
    n0, e0, s0 = _sinh_one(kx, ky, rv, d0x, d0y, k0, k1 + k2, C.rk0)  # k1 + k2 = 1 - kappa_0, unlike
    n1, e1, s1 = _sinh_one(kx, ky, rv, d1x, d1y, k1, k2 + k0, C.rk1)  # area2 - k0 exact near v_0
    n2, e2, s2 = _sinh_one(kx, ky, rv, d2x, d2y, k2, k0 + k1, C.rk2)
    q = 1.0 / (e0 * (e1 * e2))
    p0, p1, p2 = n0 * (e1 * e2) * q, n1 * (e2 * e0) * q, n2 * (e0 * e1) * q
    near = (np.abs(k1 + k2) <= C.nb0) | (np.abs(k2 + k0) <= C.nb1) | (np.abs(k0 + k1) <= C.nb2)
    return p0, p1, p2, s0, s1, s2, near


def sinh_method(kx, ky, rv, C):
    """Prop. 4.1, the Lagrange vector at a vertex (within the vertex tolerance of the
    triangle's longest side: ``sinh(mu_i) <= sinh(tol)``)."""
    p0, p1, p2, s0, s1, s2, near = sinh_quotients(kx, ky, rv, C)
    pv = rv * rv
    v0 = s0 <= C.vt0 * pv                    # sinh(mu_i) <= sinh(tol), squared
    v1 = s1 <= C.vt1 * pv
    v2 = s2 <= C.vt2 * pv
    at = v0 | v1 | v2
    return (_where(at, _where(v0, 1.0, 0.0), p0), _where(at, _where(v1, 1.0, 0.0), p1),
            _where(at, _where(v2, 1.0, 0.0), p2))


def half_functions(ux, uy, zx, zy, inv_ss):
    """``cosh(d / 2)``, ``sinh(d / 2)`` and ``1 + cosh(d / 2)`` of the distance of two disk
    points (``inv_ss``: the inverse of the product of their ``1 - |.|^2``); ``tanh(d / 4)``
    is the quotient of the last two."""
    dx = ux - zx
    dy = uy - zy
    h2 = (dx * dx + dy * dy) * inv_ss               # sinh(d / 2)^2
    g = np.sqrt(1.0 + h2)
    return g, np.sqrt(h2), 1.0 + g


def sin_half_area_parts(x, hy, ey, hz, ez):
    """Numerator and denominator of ``sin(A / 2)`` of the triangle of sides ``a, b, c``
    from ``x = tanh(a / 4)``, ``tanh(b / 4) = hy / ey``, ``tanh(c / 4) = hz / ez``
    (L'Huilier; ``sin(A / 2) = 2 tan(A / 4) / (1 + tan(A / 4)^2)``).  The addition
    theorem for the four signs, ``tanh(+-a/4 +- b/4 +- c/4)``, has its numerator and
    denominator times ``ey ez``: the quotient is homogeneous, so no division is taken."""
    P = ey * ez
    A = hy * ez
    B = hz * ey
    H = hy * hz
    xP, xA, xB, xH = x * P, x * A, x * B, x * H
    n1, e1 = (xP + A + B) + xH, (P + xA + H) + xB
    n2, e2 = (-xP + A + B) - xH, (P - xA + H) - xB
    n3, e3 = (xP - A + B) - xH, (P - xA - H) + xB
    n4, e4 = (xP + A - B) - xH, (P + xA - H) - xB
    num = (n1 * n2) * (n3 * n4)
    den = (e1 * e2) * (e3 * e4)
    num = _where(num > 0.0, num, 0.0)          # rounding can make it slightly < 0
    return 2.0 * np.sqrt(num * den), den + num


def area_half_functions(ux, uy, s, C):
    """``cosh(d_i / 2)`` and ``sinh(d_i / 2)`` of the distances to the three vertices, six of
    the area method's nine square roots (:func:`area_from_half_functions` takes the rest)."""
    inv_s = 1.0 / s
    g0, h0, e0 = half_functions(ux, uy, C.z0x, C.z0y, inv_s * C.is0)
    g1, h1, e1 = half_functions(ux, uy, C.z1x, C.z1y, inv_s * C.is1)
    g2, h2, e2 = half_functions(ux, uy, C.z2x, C.z2y, inv_s * C.is2)
    return g0, h0, g1, h1, g2, h2


def area_from_half_functions(g0, h0, g1, h1, g2, h2, C):
    """Prop. 4.2 from the half functions of :func:`area_half_functions`: L'Huilier's three
    areas, their quotients sharing one division; ``tanh(mu_i / 4) = h_i / (1 + g_i)``
    enters L'Huilier unreduced."""
    e0 = 1.0 + g0                       # as half_functions forms it: the same bits
    e1 = 1.0 + g1
    e2 = 1.0 + g2
    a0, b0 = sin_half_area_parts(C.ta0, h1, e1, h2, e2)
    a1, b1 = sin_half_area_parts(C.ta1, h2, e2, h0, e0)
    a2, b2 = sin_half_area_parts(C.ta2, h0, e0, h1, e1)
    q = 1.0 / (b0 * (b1 * b2))
    return (a0 * (b1 * b2) * q * (g1 * g2) * C.ac0,
            a1 * (b2 * b0) * q * (g2 * g0) * C.ac1,
            a2 * (b0 * b1) * q * (g0 * g1) * C.ac2)


def area_method(ux, uy, s, C):
    """Prop. 4.2 (module docstring), in the frame of the inputs (an edge point's
    distances keep its sliver's zero area there); the compiled kernel runs its two halves
    as two loops (:func:`_rows_area_py`)."""
    g0, h0, g1, h1, g2, h2 = area_half_functions(ux, uy, s, C)
    return area_from_half_functions(g0, h0, g1, h1, g2, h2, C)


def rescale(l0, l1, l2, w, model, C):
    """The model's coordinates from the hyperboloid's (Poincare: eq. 15, ``w = s``; Klein:
    ``lambda_i z_i / z``, ``w = 1 / z = sqrt(1 - |x|^2)``, which is ``s / (2 - s)``)."""
    if model == 2:
        return l0 * (w * C.is0), l1 * (w * C.is1), l2 * (w * C.is2)
    if model == 3:
        return l0 * (w * C.kf0), l1 * (w * C.kf1), l2 * (w * C.kf2)
    return l0, l1, l2


def to_disk(X, model):
    """``(ux, uy, s, w)`` of the model points ``X (..., d)`` (the formulas above, on arrays;
    ``w`` the argument of :func:`rescale`)."""
    if model == "hyperboloid":
        ux, uy, s = to_disk_hyperboloid(X[..., 0], X[..., 1], X[..., 2])
        return ux, uy, s, s
    if model == "klein":
        q = np.sqrt(one_minus_norm2(X[..., 0], X[..., 1]))
        return (*to_disk_klein(X[..., 0], X[..., 1], q), q)
    s = one_minus_norm2(X[..., 0], X[..., 1])
    return X[..., 0], X[..., 1], s, s


def constants(Z, S, K, area2, zT, side_tanh4, side_cosh2, vertex_sinh):
    """The triangle's constants for the formulas above (one float64 vector).

    ``Z, S``: the vertices in the disk and ``1 - |Z|^2``; ``K``: their Klein images in the
    frame of the first vertex; ``area2`` the cross product of its edges; ``zT`` the
    hyperboloid heights there; ``side_tanh4``, ``side_cosh2``: ``tanh(a_i / 4)`` and
    ``cosh(a_i / 2)`` of the side opposite each vertex; ``vertex_sinh`` the sinh of the
    vertex tolerance."""
    a, b = sin_half_area_parts(side_tanh4[0], side_tanh4[1], 1.0, side_tanh4[2], 1.0)
    sa = a / b
    ac = 1.0 / (sa * np.roll(side_cosh2, -1) * np.roll(side_cosh2, -2))
    vals = [Z[0, 0], Z[0, 1], S[0], *K.ravel(), *(1.0 / (area2 * zT)), *(1.0 / S), *((2.0 - S) / S),
            *Z.ravel(), *S, *(1.0 / zT), *((vertex_sinh / zT) ** 2), np.sign(area2),
            *(8.0 * vertex_sinh / zT),
            *side_tanh4, *ac]
    return Constants(*map(float, vals))


# ---------------------------------------------------------------- polygons of three vertices
#
# For a triangle every polygon family (mean value, Wachspress, discrete harmonic, in
# every model, the sphere's included) is the unique barycentric coordinates: the
# gnomonic image of the query is the origin of a planar triangle, whose generalised
# coordinates are its linear ones, and eq. (9) turns them into the solution of
# sum lambda_i v_i = v.  So the compiled polygon path computes a triangle's
# coordinates in one pass, as below, and leaves to the polygon kernel's careful path
# only the rows that need its boundary values, NaN or error bounds (outside, at an edge
# or a vertex, bad input).

# The numerators: with the query as the origin of the gnomonic frame (the images k_j of
# formulas.gnomonic, formulas.sphere_gnomonic), the planar barycentric coordinates of
# the origin are lambda_hat_i = A_i / (A_0 + A_1 + A_2), A_i = k_j x k_k, and eq. (9)
# multiplies by 1 / cosh(theta_i).  In the disk k_j = 2 c_j m_j (m_j = delta_j
# conj(1 - conj(u) z_j), c_j = 1 / D_j): the c_j cancel, and the Poincare coordinates
# are lambda_i = s^2 M_i / sum_l M_l D_l, M_i = m_j x m_k; the hyperboloid's the same
# construction from the point as given (_coords_hyperboloid), the Klein ones the planar
# barycentric coordinates of the Klein point (_coords_klein); in the plane lambda_i = M_i / sum_l M_l with M_i = delta_j x delta_k; on the sphere
# lambda_i = |v|^2 E_i / sum_l E_l <v, v_l>, E_i = v . (delta_j x delta_k) (= |v| times the
# tangent frame's cross product).  One division per point, the query's own frame (the
# polygon path's accuracy), and the polygon path's boundary tests are implied by three
# cheaper ones with a wide margin (the ``routed`` flag of numerators_*; _tolerances.POLYGON3_SINE).

def _disk_image(zx, zy, S, ux, uy, s):
    """``m = delta conj(1 - conj(u) z)`` and ``D = |1 - conj(u) z|^2 + |delta|^2``
    (formulas.gnomonic's quantities without its division: ``k = 2 m / D``), ``m`` as ``s
    delta - u |delta|^2`` (``1 - conj(u) z = s - conj(u) delta``): four products a vertex
    instead of eight.  Its terms are at most 3 sqrt(2) times ``|m| = |delta| sqrt(|delta|^2
    + S s)`` (``s <= S + 2 |delta|``), so ``m`` keeps a relative error of a few ulps."""
    dx = zx - ux
    dy = zy - uy
    dd = dx * dx + dy * dy
    D = (dd + S * s) + dd
    return s * dx - ux * dd, s * dy - uy * dd, D


def _finite(q):
    return (q - q) == 0.0


def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


def _crosses(ax, ay, bx, by, cx, cy):
    """The cross products opposite each of three vectors: ``(b x c, c x a, a x b)``."""
    return _cross(bx, by, cx, cy), _cross(cx, cy, ax, ay), _cross(ax, ay, bx, by)


def _thin(M, a2, b2):
    """Whether the sine of the angle at the query between two images is at most
    POLYGON3_SINE (``M`` their cross product, ``a2``, ``b2`` their squared lengths)."""
    return M * M <= (POLYGON3_SINE * POLYGON3_SINE) * (a2 * b2)


def numerators_disk(ux, uy, s, C):
    """``(M_0, M_1, M_2, D_0, D_1, D_2, routed)`` of a disk query (``routed``: a boundary
    test of the polygon path might fire, or it is outside)."""
    m0x, m0y, D0 = _disk_image(C.p0x, C.p0y, C.S0, ux, uy, s)
    m1x, m1y, D1 = _disk_image(C.p1x, C.p1y, C.S1, ux, uy, s)
    m2x, m2y, D2 = _disk_image(C.p2x, C.p2y, C.S2, ux, uy, s)
    M0, M1, M2 = _crosses(m0x, m0y, m1x, m1y, m2x, m2y)
    routed = _routed_disk(m0x, m0y, m1x, m1y, m2x, m2y, D0, D1, D2, M0, M1, M2, s * s, 1.0, C)
    return M0, M1, M2, D0, D1, D2, routed


def _near_vertex(a, b, c):
    """Whether ``a`` (a squared distance) is within POLYGON3_NEAR of 0 relative to ``b`` or ``c``."""
    near = POLYGON3_NEAR * POLYGON3_NEAR
    return (a <= near * b) | (a <= near * c)


def _planar_numerators(x, y, C):
    """The offsets ``d_j = p_j - x`` as the cross products ``M_i = d_j x d_k`` (twice the
    signed areas opposite each vertex) and the squared lengths ``|d_j|^2``."""
    d0x, d0y = C.p0x - x, C.p0y - y
    d1x, d1y = C.p1x - x, C.p1y - y
    d2x, d2y = C.p2x - x, C.p2y - y
    return (*_crosses(d0x, d0y, d1x, d1y, d2x, d2y),
            d0x * d0x + d0y * d0y, d1x * d1x + d1y * d1y, d2x * d2x + d2y * d2y)


def numerators_plane(x, y, C):
    """``(M_0, M_1, M_2, routed)`` of a planar query."""
    M0, M1, M2, a0, a1, a2 = _planar_numerators(x, y, C)
    nx = x * x + y * y
    routed = (_thin(M0, a1, a2) | _thin(M1, a2, a0) | _thin(M2, a0, a1)
              | _near_vertex(a0, a1, a2) | _near_vertex(a1, a2, a0) | _near_vertex(a2, a0, a1)
              | _blur_plane(a0, nx, C.p0x, C.p0y) | _blur_plane(a1, nx, C.p1x, C.p1y)
              | _blur_plane(a2, nx, C.p2x, C.p2y)
              | (M0 * C.sg <= 0.0) | (M1 * C.sg <= 0.0) | (M2 * C.sg <= 0.0))
    return M0, M1, M2, routed


def _sphere_offset(px, py, pz, x, y, z):
    """``delta = v_j - v`` and ``<v, v_j>``."""
    return px - x, py - y, pz - z, (px * x + py * y) + pz * z


def _triple(x, y, z, ax, ay, az, bx, by, bz):
    """``v . (a x b)``."""
    return x * (ay * bz - az * by) + y * (az * bx - ax * bz) + z * (ax * by - ay * bx)


def numerators_sphere(x, y, z, C):
    """``(E_0, E_1, E_2, <v, v_0>, <v, v_1>, <v, v_2>, routed)`` of a query on the sphere
    (``routed`` also where a vertex is not within 90 degrees, or the centre is not)."""
    d0x, d0y, d0z, c0 = _sphere_offset(C.p0x, C.p0y, C.p0z, x, y, z)
    d1x, d1y, d1z, c1 = _sphere_offset(C.p1x, C.p1y, C.p1z, x, y, z)
    d2x, d2y, d2z, c2 = _sphere_offset(C.p2x, C.p2y, C.p2z, x, y, z)
    E0 = _triple(x, y, z, d1x, d1y, d1z, d2x, d2y, d2z)
    E1 = _triple(x, y, z, d2x, d2y, d2z, d0x, d0y, d0z)
    E2 = _triple(x, y, z, d0x, d0y, d0z, d1x, d1y, d1z)
    nv2 = (x * x + y * y) + z * z
    # |v|^2 |t_j|^2 (t_j: delta_j in the tangent plane; E_i = |v| t_j x t_k), for the
    # tests only; the images' squared lengths r_j^2 = t_j^2 |v|^2 / c_j^2 compare without division
    t0 = nv2 * ((d0x * d0x + d0y * d0y) + d0z * d0z) - ((d0x * x + d0y * y) + d0z * z) ** 2
    t1 = nv2 * ((d1x * d1x + d1y * d1y) + d1z * d1z) - ((d1x * x + d1y * y) + d1z * z) ** 2
    t2 = nv2 * ((d2x * d2x + d2y * d2y) + d2z * d2z) - ((d2x * x + d2y * y) + d2z * z) ** 2
    q0, q1, q2 = c0 * c0, c1 * c1, c2 * c2
    routed = (_thin(E0 * nv2, t1, t2 * nv2) | _thin(E1 * nv2, t2, t0 * nv2) | _thin(E2 * nv2, t0, t1 * nv2)
              | _near_vertex(t0 * q1 * q2, t1 * q0 * q2, t2 * q0 * q1)
              | _near_vertex(t1 * q0 * q2, t2 * q0 * q1, t0 * q1 * q2)
              | _near_vertex(t2 * q0 * q1, t0 * q1 * q2, t1 * q0 * q2)
              | (E0 * C.sg <= 0.0) | (E1 * C.sg <= 0.0) | (E2 * C.sg <= 0.0)
              | (c0 <= 0.0) | (c1 <= 0.0) | (c2 <= 0.0) | ((x * C.mx + y * C.my) + z * C.mz <= 0.0))
    return E0, E1, E2, c0, c1, c2, routed


def _hyperboloid_image(zx, zy, S, x, y, p):
    """:func:`_disk_image` of the disk point ``u = (x, y) / p`` (``p = 1 + z``, ``s = 2 / p``)
    without forming ``u``: ``m' = p^3 m`` and ``D' = p^2 D`` (``delta' = p delta``)."""
    dx = p * zx - x
    dy = p * zy - y
    dd = dx * dx + dy * dy
    D = (dd + S * (2.0 * p)) + dd
    re = 2.0 * p - (x * dx + y * dy)
    im = y * dx - x * dy
    return dx * re + dy * im, dy * re - dx * im, D


def _routed_disk(m0x, m0y, m1x, m1y, m2x, m2y, D0, D1, D2, M0, M1, M2, s2, g, C):
    """The disk's routing tests from the images, also of ``m' = g^3 m``, ``D' = g^2 D``,
    ``s2 = g^2 s^2`` (the hyperboloid's, ``g = 1 + z``; the disk's: ``g = 1``)."""
    a0, a1, a2 = m0x * m0x + m0y * m0y, m1x * m1x + m1y * m1y, m2x * m2x + m2y * m2y
    # the images' lengths r_j = 2 |m_j| / D_j compare as a_j (D_k D_l)^2; the input rounding
    # seen in the frame is T_j <= 2 eps (1 / s + s / D_j) (|u|, |z_j| < 1): r_j <= BLUR T_j
    # is a_j s^2 <= (BLUR eps)^2 (D_j + s^2)^2
    D12, D20, D01 = D1 * D2, D2 * D0, D0 * D1
    R0, R1, R2 = a0 * (D12 * D12), a1 * (D20 * D20), a2 * (D01 * D01)
    g2 = g * g
    blur = (POLYGON3_BLUR * _EPSI) ** 2 * (g2 * g2)      # a' s2 = g^8 a s^2, (D' + s2)^2 = g^4 (D + s^2)^2
    return (_thin(M0, a1, a2) | _thin(M1, a2, a0) | _thin(M2, a0, a1)
            | _near_vertex(R0, R1, R2) | _near_vertex(R1, R2, R0) | _near_vertex(R2, R0, R1)
            | (a0 * s2 <= blur * ((D0 + s2) * (D0 + s2))) | (a1 * s2 <= blur * ((D1 + s2) * (D1 + s2)))
            | (a2 * s2 <= blur * ((D2 + s2) * (D2 + s2)))
            | (M0 * C.sg <= 0.0) | (M1 * C.sg <= 0.0) | (M2 * C.sg <= 0.0))


def _coords_hyperboloid(x, y, z, C):
    """Hyperboloid points as they are (no conversion to the disk: its three quotients and
    their rounding go): with ``m' = p^3 m``, ``D' = p^2 D``,
    ``lambda_i = 2 S_i p M'_i / sum_l M'_l D'_l``.  The scale grows as ``p^8``: a point
    beyond ~88 from the centre overflows, and is left to the polygon kernel."""
    p = 1.0 + z
    m0x, m0y, D0 = _hyperboloid_image(C.p0x, C.p0y, C.S0, x, y, p)
    m1x, m1y, D1 = _hyperboloid_image(C.p1x, C.p1y, C.S1, x, y, p)
    m2x, m2y, D2 = _hyperboloid_image(C.p2x, C.p2y, C.S2, x, y, p)
    M0, M1, M2 = _crosses(m0x, m0y, m1x, m1y, m2x, m2y)
    den = (M0 * D0 + M1 * D1) + M2 * D2
    routed = _routed_disk(m0x, m0y, m1x, m1y, m2x, m2y, D0, D1, D2, M0, M1, M2, 4.0, p, C) | ~_finite(den)
    q = (2.0 * p) / den
    return (C.S0 * M0) * q, (C.S1 * M1) * q, (C.S2 * M2) * q, routed


def _coords_poincare(ux, uy, s, C):
    M0, M1, M2, D0, D1, D2, routed = numerators_disk(ux, uy, s, C)
    q = (s * s) / ((M0 * D0 + M1 * D1) + M2 * D2)
    return M0 * q, M1 * q, M2 * q, routed


def _coords_klein(x, y, q2, C):
    """Klein points as they are: a triangle's Klein coordinates are the planar barycentric
    coordinates of the point in the Klein triangle (``p`` fields: the Klein vertices).  The
    isometry taking ``x`` to 0 maps ``K_j`` to ``A d_j / w_j`` (``d_j = K_j - x``,
    ``w_j = 1 - x . K_j``, ``A`` linear with singular values 1 and ``q = sqrt(1 - |x|^2)``),
    so the polygon kernel's sines are at least ``q`` times the chart's, its lengths within
    ``q`` of ``|d_j| / w_j``: the routing tests take those bounds (squared, no square root)."""
    N0, N1, N2, a0, a1, a2 = _planar_numerators(x, y, C)
    w0 = 1.0 - (x * C.p0x + y * C.p0y)
    w1 = 1.0 - (x * C.p1x + y * C.p1y)
    w2 = 1.0 - (x * C.p2x + y * C.p2y)
    # frame length^2 >= q^2 a_j / w_j^2; compare q^2 a_j w_k^2 <= NEAR^2 a_k w_j^2
    W0, W1, W2 = (w1 * w2) ** 2, (w2 * w0) ** 2, (w0 * w1) ** 2
    # input rounding in the frame T_j <= 2 eps (1 / s + 1 / S_j), s >= q: below
    # q |d_j| / (BLUR w_j) where q^4 a_j > (2 BLUR eps)^2 w_j^2 (1 + 1 / S_j)^2
    blur = (2.0 * POLYGON3_BLUR * _EPSI) ** 2
    q4 = q2 * q2
    routed = (_thin(N0 * q2, a1 * q2, a2) | _thin(N1 * q2, a2 * q2, a0) | _thin(N2 * q2, a0 * q2, a1)
              | _near_vertex(q2 * (a0 * W0), a1 * W1, a2 * W2) | _near_vertex(q2 * (a1 * W1), a2 * W2, a0 * W0)
              | _near_vertex(q2 * (a2 * W2), a0 * W0, a1 * W1)
              | (q4 * a0 <= blur * (w0 * w0) * C.b0) | (q4 * a1 <= blur * (w1 * w1) * C.b1)
              | (q4 * a2 <= blur * (w2 * w2) * C.b2)
              | (N0 * C.sg <= 0.0) | (N1 * C.sg <= 0.0) | (N2 * C.sg <= 0.0))
    q = 1.0 / ((N0 + N1) + N2)
    return N0 * q, N1 * q, N2 * q, routed


def _coords_euclidean(x, y, s, C):
    M0, M1, M2, routed = numerators_plane(x, y, C)
    q = 1.0 / ((M0 + M1) + M2)
    return M0 * q, M1 * q, M2 * q, routed


def _coords_sphere(x, y, z, C):
    E0, E1, E2, c0, c1, c2, routed = numerators_sphere(x, y, z, C)
    q = ((x * x + y * y) + z * z) / ((E0 * c0 + E1 * c1) + E2 * c2)
    return E0 * q, E1 * q, E2 * q, routed


def polygon3_constants(Z, S, model, vertices=None):
    """:data:`Polygon3` of the validated polygon ``Z (3, d)`` of the polygon path, with the
    arguments of :func:`hyperbary._backends.kernels.coordinates_kernel` (disk vertices and
    ``S = 1 - |Z|^2``; ``"euclidean"``: the planar vertices, ``S`` unused; ``"sphere"``:
    the vertices on the sphere and ``S`` its hemisphere's centre); for ``"klein"`` also
    the polygon's ``vertices`` as given (the Klein formula takes them, not their disk
    images).  A degenerate triangle gets orientation 0: every row goes to the polygon kernel."""
    Z = np.asarray(Z, dtype=np.float64)
    P = np.zeros((3, 3))
    b = np.ones(3)
    if model == "sphere":
        P[:] = Z
        sg = np.sign(np.linalg.det(Z))
        m, S = np.asarray(S, dtype=np.float64), np.ones(3)
    else:
        if model == "euclidean":
            K, S = Z, np.ones(3)
        else:
            S = np.asarray(S, dtype=np.float64)
            K = 2.0 * Z / (2.0 - S)[:, None]            # Klein: geodesics straight, orientation kept
            if model == "klein":
                K = K if vertices is None else np.asarray(vertices, dtype=np.float64)
                b = (1.0 + 1.0 / S) ** 2
        P[:, :2] = K if model == "klein" else Z
        sg = np.sign(_cross(K[1, 0] - K[0, 0], K[1, 1] - K[0, 1], K[2, 0] - K[0, 0], K[2, 1] - K[0, 1]))
        m = np.zeros(3)
    return Polygon3(*map(float, [*P.ravel(), *S, *b, sg, *m]))


_LOAD = {"hyperboloid": "_load_hyperboloid_point", "poincare": "_load_poincare", "klein": "_load_klein_point",
         "euclidean": "_load_euclidean", "sphere": "_load_sphere"}
_COORDS = {"hyperboloid": "_coords_hyperboloid", "poincare": "_coords_poincare", "klein": "_coords_klein",
           "euclidean": "_coords_euclidean", "sphere": "_coords_sphere"}


def polygon3_coordinates(X, C, model):
    """The formulas of the compiled polygon path for a triangle, on arrays (NumPy): the
    coordinates of the raw model points ``X (m, d)`` and whether each row is settled
    (the others go to the polygon kernel).  The reference the kernel is held to."""
    X = np.ascontiguousarray(X, dtype=np.float64)
    g = globals()
    with np.errstate(all="ignore"):
        # the kernel's loaders, on index arrays
        a, b, c, w, fin, good = g[_LOAD[model]](X.reshape(-1), np.arange(len(X)))
        l0, l1, l2, routed = g[_COORDS[model]](a, b, c, C)
    return np.stack([l0, l1, l2], axis=-1), fin & good & ~routed


# ---------------------------------------------------------------- polygons of four vertices and more
#
# Past the triangle the three families differ, but each has a form without the gnomonic
# division.  With the images of _disk_image (the query at the origin, vertex j at
# k_j = 2 m_j / D_j), A_j = |m_j|^2 and, for the edge e from vertex e to e + 1,
# Mx_e = m_e x m_{e+1}, Md_e = m_e . m_{e+1} (so k_e x k_{e+1} = 4 Mx_e / (D_e D_{e+1})),
# the planar weights of formulas.planar_weights over D_j, P_j = w_j / D_j, are
#
#   mean value         (t_{j-1} + t_j) / (2 |m_j|),  t_e = tan(alpha_e / 2) from Mx_e, Md_e
#                      and |m_e| |m_{e+1}| (the two forms of formulas._half_tangents)
#   Wachspress         H_j / (Mx_{j-1} Mx_j), H_j = D_{j+1} Mx_{j-1} + D_{j-1} Mx_j - D_j Y_j,
#                      Y_j = m_{j-1} x m_{j+1} (times 1/4, which cancels; H_j from the
#                      differences of the images: _wachspress_numerators)
#   discrete harmonic  (A_{j-1} D_j - Md_{j-1} D_{j-1}) g_{j-1} + (A_{j+1} D_j - Md_j D_{j+1}) g_j,
#                      g_e = 1 / (D_e D_{e+1} Mx_e)
#
# each a function of vertex j and its two neighbours, and eq. (9) with eq. (15) makes the
# Poincare coordinates lambda_j = s^2 P_j / sum_l P_l D_l (the hyperboloid's times S_j / s,
# Klein's times (2 - S_j) / (2 - s)).  The plane is the same with m_j = p_j - x, D_j = 2 and
# s^2 = 2 (then k_j = m_j); the sphere too, with m_j the tangent part of v_j - v in a frame
# at the query whose uniform scale cancels (:func:`_small_sphere`), D_j = 2 <v, v_j> and
# s^2 = 2 |v|^2 (2-vectors: half the work per vertex of the triple products of 3-vectors
# it replaced, Wachspress 12-21 % faster).  Wachspress and discrete harmonic take 2 n + 1
# divisions per point (n of them for the routing's lengths) and no square root, mean value
# about 1.5 n + 1 and n (its half tangents, and 1 / (2 |m_j|) two vertices to a division, which its
# near-vertex test reads as the inverse lengths; its error bound multiplied through, with
# none), against the polygon kernel's 3-5
# per vertex; vectorised over the points, per point the work is ~3x smaller than the
# polygon kernel's (n = 8: 8-25 ns against 28-60, both cores).  Rows are left to the polygon
# kernel's careful path by the tests of polygons of three vertices (a sine at most
# POLYGON3_SINE between consecutive images, an image within POLYGON3_NEAR of the query
# relative to another, within POLYGON3_BLUR times the input rounding) and, per family, a
# consecutive pair of images turning against the polygon's orientation (Wachspress,
# discrete harmonic: outside, or a reflex vertex) or a mean value error bound
# (kernels._mvc_cheap_bound_py, from these t_e and r_j, tested as
# kernels._mvc_cheap_bound_within_py) above MVC_ERROR_TOL / 2.
#
# The statements loop over the vertices (``for j in range(_N)``, with ``_N`` and the tuples
# ``_ZERO``, ``_ONE``, ``_TWO`` of that length frozen per compiled copy) and keep every
# per-vertex quantity in a tuple (``_set``: a tuple with one item replaced).  Compiled with
# LLVM's full unrolling allowed past its default size (:func:`_unrolled`), each loop
# becomes straight-line code with every quantity in registers, and the loop over the
# points is vectorised (the polygon kernel's lanes, many arrays each, LLVM mostly cannot
# vectorise: a runtime overlap check per pair).  What it took, checked on LLVM's
# vectorisation remarks: the constants as tuples, not an array passed down the inlined
# calls; the images' lengths for the routing as quotients (a tuple of prefix products
# built in two loops kept one from unrolling); unsigned indices (:func:`_u_scalar`).
#
# Past SMALL_POLYGON_MAX_VERTICES the straight-line code would grow with n (a prototype at
# n = 16 took 60-75 s to compile): the same statements run over windows of K + 2 consecutive
# vertices (K = SMALL_POLYGON_WINDOW, :func:`chunked_polygon_constants`), of which the
# middle K are the window's own (``_OWN``: the reductions over vertices and edges skip the
# two neighbours, whose images only serve their weights).  A run of SMALL_POLYGON_SUB_ROWS
# rows goes through every window, the weights kept vertex-major and the sums (``part``)
# combined (:func:`_combined`); the model's finish then takes the whole polygon's sums.  The
# last window overlaps the one before when K does not divide n: the overlapped weights are
# written again, the same to the last bit or two (a weight reads its own vertex and its
# neighbours only; the mean value's paired divisions, :func:`_half_inverse`, pair by the
# window's position), and the counts (``_cnt``) keep the vertices already summed out of the
# sums.  A polygon of fewer than K vertices takes one window that goes round it more than
# once: its second turn's weights land in slots past n that are not read, and are not
# counted.  One kernel per family and model serves every n (n = 64: Wachspress and discrete
# harmonic 1.6-2.5x the polygon kernel, mean value 1.2-1.6x: a square root and two divisions
# per vertex, about 70 operations by count, a third of them the routing tests and the error
# bound's sums).

def _vertices(C):
    """The constants of :func:`small_polygon_constants` as the formulas read them, ``(px,
    py, pz, S, sg, mx, my, mz, ax, ay, az, cnt)`` (``a``: :func:`_centre_axis`): the
    per-vertex ones as tuples (values, in registers once the loops are unrolled); ``cnt[j]``:
    whether vertex ``j`` and its edge to ``j + 1`` enter the sums (``_OWN``; in a window of
    :func:`chunked_polygon_constants` also not counted by an earlier window)."""
    px, py, pz, S = _ZERO, _ZERO, _ZERO, _ZERO
    cnt = _OWN
    for j in range(_N):
        px, py = _set(px, j, C[j]), _set(py, j, C[_N + j])
        pz, S = _set(pz, j, C[2 * _N + j]), _set(S, j, C[3 * _N + j])
        if _WINDOW:
            cnt = _set(cnt, j, _OWN[j] & (C[4 * _N + _REST + j] > 0.5))
    r = 4 * _N
    ax, ay, az = _centre_axis(C[r + 1], C[r + 2], C[r + 3])      # once per polygon (or window), not per point
    return (px, py, pz, S, C[r], C[r + 1], C[r + 2], C[r + 3], ax, ay, az, cnt)


def _centre_axis(mx, my, mz):
    """A unit vector orthogonal to the hemisphere centre ``m`` (unit): the first vector of
    formulas.sphere_frame (Duff et al.) from ``m`` as given, for :func:`_small_sphere`'s
    frame, which needs it neither exactly unit nor exactly orthogonal; ``(1, 0, 0)`` off the
    sphere (``m = 0``)."""
    sign = 1.0 if mz >= 0.0 else -1.0
    a = -1.0 / (sign + mz)
    b = mx * my * a
    return 1.0 + sign * mx * mx * a, sign * b, -sign * mx


def _px(V, j):
    return V[0][j]


def _py(V, j):
    return V[1][j]


def _pz(V, j):
    return V[2][j]


def _pS(V, j):
    return V[3][j]


def _sg(V):
    return V[4]


def _centre(V):
    return V[5], V[6], V[7]


def _axis(V):
    return V[8], V[9], V[10]


def _cnt(V, j):
    return V[11][j]


def _set_py(t, j, v):
    """The tuple ``t`` with item ``j`` replaced by ``v`` (NumPy path; compiled:
    numba's ``tuple_setitem``)."""
    return t[:j] + (v,) + t[j + 1:]


def _prev(j):
    return j - 1 if j > 0 else _N - 1


def _next(j):
    return j + 1 if j + 1 < _N else 0


#: 1 / (POLYGON3_BLUR eps)^2, the constant of :func:`_blur_disk` on the query's side
_BLUR_INV2 = 1.0 / (POLYGON3_BLUR * _EPSI) ** 2


def _blur_disk(A, D, s):
    """Whether the image is within POLYGON3_BLUR times the input rounding of the query (as
    :func:`_routed_disk`: ``r_j <= BLUR T_j`` implies ``A_j s^2 <= (BLUR eps)^2 (D_j + s^2)^2``;
    the constant on the query's side, one product per vertex fewer)."""
    s2 = s * s
    return A * (s2 * _BLUR_INV2) <= (D + s2) * (D + s2)       # s2 * _BLUR_INV2: once per point


def _blur_plane(A, nx, px, py):
    """:func:`_blur_disk` in the plane (``nx = |x|^2``): the input rounding
    ``T_j = eps (|x| + |p_j|) <= eps sqrt(2 (|x|^2 + |p_j|^2))``."""
    return A <= 2.0 * (POLYGON3_BLUR * _EPSI) ** 2 * (nx + (px * px + py * py))


def _small_terms(mx, my, D):
    """``A_j = |m_j|^2``, the edges' cross and dot products ``Mx_e``, ``Md_e`` and the
    Wachspress numerators ``H_j`` of :func:`_wachspress_numerators` (unused by the other
    families, and dropped by the compiler there)."""
    A, Mx, Md = _ZERO, _ZERO, _ZERO
    for j in range(_N):
        k = _next(j)
        A = _set(A, j, mx[j] * mx[j] + my[j] * my[j])
        Mx = _set(Mx, j, _cross(mx[j], my[j], mx[k], my[k]))
        Md = _set(Md, j, mx[j] * mx[k] + my[j] * my[k])
    return A, Mx, Md, _wachspress_numerators(mx, my, D)


def _wachspress_numerators(mx, my, D):
    """``H_j = (D_{j+1} Mx_{j-1} + D_{j-1} Mx_j - D_j Y_j)``, ``Y_j = m_{j-1} x m_{j+1}``,
    as ``D_{j-1} D_j D_{j+1} (k_j - k_{j-1}) x (k_{j+1} - k_j)`` with ``k_j = m_j / D_j``:
    the differences of the images first (as formulas.planar_weights), whose rounding is
    relative to the edges; the three products summed lose more where the triangle of
    three consecutive images is thin (at n = 64, twice the error)."""
    kx, ky, H = _ZERO, _ZERO, _ZERO
    for j in range(_N):
        iD = 1.0 / D[j]                 # one division (the routing's quotient reuses it)
        kx, ky = _set(kx, j, mx[j] * iD), _set(ky, j, my[j] * iD)
    for j in range(_N):
        k, p = _next(j), _prev(j)
        c = _cross(kx[j] - kx[p], ky[j] - ky[p], kx[k] - kx[j], ky[k] - ky[j])
        H = _set(H, j, c * ((D[p] * D[j]) * D[k]))
    return H


def _small_thin(A, Mx):
    """Whether a sine between consecutive images is at most POLYGON3_SINE, over the
    polygon's own edges (``_OWN``)."""
    sine2 = POLYGON3_SINE * POLYGON3_SINE
    thin = False
    for j in range(_N):
        thin = thin | (_OWN[j] & (Mx[j] * Mx[j] <= sine2 * (A[j] * A[_next(j)])))
    return thin


def _small_lengths(A, D):
    """``(rmin, rmax)``, the least and largest ``A_j / D_j^2`` over the own vertices, a
    quarter of the images' squared lengths (:func:`_near` compares them)."""
    rmin, rmax = np.inf, 0.0
    for j in range(_N):
        iD = 1.0 / D[j]                 # the Wachspress numerators' quotient (one division for both)
        r = A[j] * (iD * iD)
        rmin = _where(_OWN[j] & (r < rmin), r, rmin)
        rmax = _where(_OWN[j] & (r > rmax), r, rmax)
    return rmin, rmax


def _near(rmin, rmax, ratio):
    """Near a vertex: the least image within POLYGON3_NEAR of the largest (NaN: near):
    ``ratio`` is POLYGON3_NEAR on lengths, its square on squared lengths (the statements'
    copies take no default arguments).  The test is the same on the inverse lengths (their
    least is the inverse of the largest length): ``rmin``, ``rmax`` may be the least and
    largest of either."""
    return ~(rmin > ratio * rmax)


def _small_against(Mx, C):
    """A consecutive pair of images turning against the orientation (Wachspress and discrete
    harmonic: outside, or on an edge's line; with no thin pair, the polygon kernel's sign
    tests are then definite and agree)."""
    against = False
    for j in range(_N):
        against = against | (_OWN[j] & (Mx[j] * _sg(C) <= 0.0))
    return against


def _half_tangent(X, D, rr):
    """tan(alpha / 2) from the cross and dot products and the product of the lengths
    (formulas._half_tangents: the form without cancellation on each side of 90 degrees)."""
    pos = D >= 0.0
    return _where(pos, X, rr - D) / _where(pos, rr + D, X)


# Each family returns ``(P, tot, fam, routed, near)``: the weights over D_j, ``tot = sum_l
# P_l D_l`` and ``fam``, the family's other sums, over the counted vertices (``_cnt``), the
# rows it routes on its own and the least and largest of a length its near-vertex test
# compares; ``_small_done_<family>`` takes the sums over the whole polygon (a window of
# :func:`chunked_polygon_constants` gives a part of them).

def _small_mean_value(H, D, B, A, Mx, Md, C):
    """The mean value weights (``fam``: the sum and the sum of moduli of the weights ``P_j
    B_j`` the cheap error bound is taken on, the sum of the ``|t_j|`` that bounds their angle
    errors (:func:`kernels._mvc_angle_errors_bound_py`), and the largest ``B_j / (2 |m_j|)``,
    the inverse of the images' least length: ``B = D`` the gnomonic images, ``B = 1`` the
    sphere's undivided tangent images; routed: a thin pair; the lengths: the least and
    largest inverse gnomonic lengths ``D_j / (2 |m_j|)``)."""
    nm, t, P = _ZERO, _ZERO, _ZERO
    for j in range(_N):
        nm = _set(nm, j, np.sqrt(A[j]))
    thin = False
    for j in range(_N):
        rr = nm[j] * nm[_next(j)]
        t = _set(t, j, _half_tangent(Mx[j], Md[j], rr))
        # :func:`_small_thin` on the lengths at hand: |sin| = |Mx| / (|m_j| |m_{j+1}|)
        thin = thin | (_OWN[j] & (np.abs(Mx[j]) <= POLYGON3_SINE * rr))
    wsum, atot, tsum, imax, tot = 0.0, 0.0, 0.0, 0.0, 0.0
    lo, hi = np.inf, 0.0
    for j in range(_N):
        h = _half_inverse(nm, j)           # 1 / (2 |m_j|): D_j times it is 1 / r_j
        il = D[j] * h                      # D_j / (2 |m_j|) = 1 / |k_j|: the near test without 1 / D_j
        lo = _where(_OWN[j] & (il < lo), il, lo)
        hi = _where(_OWN[j] & (il > hi), il, hi)
        Pj = (t[_prev(j)] + t[j]) * h
        P = _set(P, j, Pj)
        w = Pj * B[j]                      # the planar weight
        c = _cnt(C, j)
        wsum = wsum + _where(c, w, 0.0)
        atot = atot + _where(c, np.abs(w), 0.0)
        tsum = tsum + _where(c, np.abs(t[j]), 0.0)
        ij = B[j] * h
        imax = _where(_OWN[j] & (ij > imax), ij, imax)
        tot = tot + _where(c, Pj * D[j], 0.0)
    return P, tot, (wsum, atot, tsum, imax), thin, (lo, hi)


def _half_inverse(nm, j):
    """``1 / (2 |m_j|)``, the own vertices in consecutive pairs sharing one division: ``(|m_k|
    / 2) / (|m_j| |m_k|)`` for the pair's ``j, k`` (the product is the half tangent's), two
    roundings more than the quotient and, as it multiplies a weight's whole sum, no more
    than those in its error; an unpaired last vertex takes its own quotient."""
    first = 1 if _WINDOW else 0
    last = _N - 2 if _WINDOW else _N - 1
    if j < first or j > last:
        return 0.5 / nm[j]                 # a window's neighbour (its weight is not used)
    if (j - first) % 2 == 0:
        if j == last:
            return 0.5 / nm[j]
        return (0.5 * nm[j + 1]) * (1.0 / (nm[j] * nm[j + 1]))
    return (0.5 * nm[j - 1]) * (1.0 / (nm[j - 1] * nm[j]))


def _small_done_mean_value(part, n):
    """Near a vertex (:func:`_near`'s test on the inverse lengths), an image's length outside
    SMALL_POLYGON_SCALE (where the bound's products could over- or underflow), or the polygon
    kernel's cheap error bound does not prove the row accurate
    (:func:`kernels._mvc_cheap_bound_within_py`, with ``r_min = 1 / imax`` and the angle
    errors bounded from the sum of the ``|t_j|``)."""
    near = _near(part[5], part[6], POLYGON3_NEAR)                 # on the unsquared inverse lengths
    scaled = (part[6] <= SMALL_POLYGON_SCALE) & (part[5] >= 1.0 / SMALL_POLYGON_SCALE)
    escaled = _angle_errors_bound(part[3], n)
    return near | ~scaled | ~_cheap_bound_within(part[1], part[2], escaled, part[4], n)


def _small_wachspress(H, D, B, A, Mx, Md, C):
    """The Wachspress weights (routed: :func:`_small_against`, :func:`_small_thin`)."""
    g, P = _ZERO, _ZERO
    for j in range(_N):
        g = _set(g, j, 1.0 / Mx[j])
    tot = 0.0
    for j in range(_N):
        k, p = _next(j), _prev(j)
        Pj = H[j] * (g[p] * g[j])
        P = _set(P, j, Pj)
        tot = tot + _where(_cnt(C, j), Pj * D[j], 0.0)
    return P, tot, (0.0, 0.0, 0.0, 0.0), _small_against(Mx, C) | _small_thin(A, Mx), _small_lengths(A, D)


def _small_discrete_harmonic(H, D, B, A, Mx, Md, C):
    """The discrete harmonic weights (routed: :func:`_small_against`, :func:`_small_thin`)."""
    g, P = _ZERO, _ZERO
    for j in range(_N):
        g = _set(g, j, 1.0 / ((D[j] * D[_next(j)]) * Mx[j]))
    tot = 0.0
    for j in range(_N):
        k, p = _next(j), _prev(j)
        Pj = (A[p] * D[j] - Md[p] * D[p]) * g[p] + (A[k] * D[j] - Md[j] * D[k]) * g[j]
        P = _set(P, j, Pj)
        tot = tot + _where(_cnt(C, j), Pj * D[j], 0.0)
    return P, tot, (0.0, 0.0, 0.0, 0.0), _small_against(Mx, C) | _small_thin(A, Mx), _small_lengths(A, D)


def _small_done_near(part, n):
    """Near a vertex (Wachspress, discrete harmonic): :func:`_near` on the squared lengths."""
    return _near(part[5], part[6], POLYGON3_NEAR * POLYGON3_NEAR)


# The geometries: ``(P, part, routed)`` of the frozen family (``_small_kind``) at the point
# a loader gives, ``part = (tot, wsum, atot, tsum, imax, rmin, rmax)`` (the sums
# :func:`_combined` adds over windows).

def _small_disk(ux, uy, s, w, C):
    """At a disk query, with the disk's routing tests (those of :func:`_routed_disk`)."""
    mx, my, D = _ZERO, _ZERO, _ZERO
    for j in range(_N):
        a, b, d = _disk_image(_px(C, j), _py(C, j), _pS(C, j), ux, uy, s)
        mx, my, D = _set(mx, j, a), _set(my, j, b), _set(D, j, d)
    A, Mx, Md, H = _small_terms(mx, my, D)
    P, tot, fam, routed, (rmin, rmax) = _small_kind(H, D, D, A, Mx, Md, C)
    for j in range(_N):
        routed = routed | (_OWN[j] & _blur_disk(A[j], D[j], s))
    return P, (tot, fam[0], fam[1], fam[2], fam[3], rmin, rmax), routed


def _small_plane(x, y, s, w, C):
    """At a planar query (the plane's tests: :func:`numerators_plane`)."""
    mx, my = _ZERO, _ZERO
    for j in range(_N):
        mx, my = _set(mx, j, _px(C, j) - x), _set(my, j, _py(C, j) - y)
    A, Mx, Md, H = _small_terms(mx, my, _TWO)
    P, tot, fam, routed, (rmin, rmax) = _small_kind(H, _TWO, _TWO, A, Mx, Md, C)
    nx = x * x + y * y
    for j in range(_N):
        routed = routed | (_OWN[j] & _blur_plane(A[j], nx, _px(C, j), _py(C, j)))
    return P, (tot, fam[0], fam[1], fam[2], fam[3], rmin, rmax), routed


def _small_sphere(x, y, z, w, C):
    """On the sphere, in a tangent frame at ``v`` built without a division: ``e1 = |v| (v x
    a)``, ``e2 = (v . a) v - |v|^2 a`` (``a``: a unit axis orthogonal to the polygon's
    hemisphere centre, :func:`_centre_axis`), orthogonal to ``v`` and each other,
    right-handed and both of length ``|v|^2 |a| sin(v, a)`` for any ``a`` (at least
    SMALL_POLYGON_SPHERE_COS ``|v|^2`` on the rows settled here).  The images ``m_j = (e1 .
    delta_j, e2 . delta_j)`` (``delta_j = v_j - v``, exact where it is small) are the
    tangent parts of the ``delta_j`` times that length, a uniform scale the weights' ratios
    and the tests do not see, and ``D_j = 2 <v, v_j>`` (the gnomonic image is ``m_j / <v,
    v_j>`` up to the scale): from there the disk's statements.  The mean value bound on the
    undivided images (``B = 1``), as the polygon kernel's."""
    nv2 = (x * x + y * y) + z * z
    nv = np.sqrt(nv2)
    ax, ay, az = _axis(C)
    va = (x * ax + y * ay) + z * az
    e1x, e1y, e1z = nv * (y * az - z * ay), nv * (z * ax - x * az), nv * (x * ay - y * ax)
    e2x, e2y, e2z = va * x - nv2 * ax, va * y - nv2 * ay, va * z - nv2 * az
    mx, my, D, c = _ZERO, _ZERO, _ZERO, _ZERO
    for j in range(_N):
        a0, a1, a2, cj = _sphere_offset(_px(C, j), _py(C, j), _pz(C, j), x, y, z)
        mx = _set(mx, j, (a0 * e1x + a1 * e1y) + a2 * e1z)
        my = _set(my, j, (a0 * e2x + a1 * e2y) + a2 * e2z)
        c, D = _set(c, j, cj), _set(D, j, 2.0 * cj)
    A, Mx, Md, H = _small_terms(mx, my, D)
    P, tot, fam, routed, (rmin, rmax) = _small_kind(H, D, _ONE, A, Mx, Md, C)
    far = SMALL_POLYGON_SPHERE_COS * nv
    cx, cy, cz = _centre(C)
    routed = routed | ((x * cx + y * cy) + z * cz <= far)
    for j in range(_N):
        routed = routed | (_OWN[j] & (c[j] <= far))
    return P, (tot, fam[0], fam[1], fam[2], fam[3], rmin, rmax), routed


def _combined(a, b):
    """The ``part`` of two sets of vertices from theirs (sums, largest, least)."""
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], _where(b[4] > a[4], b[4], a[4]),
            _where(b[5] < a[5], b[5], a[5]), _where(b[6] > a[6], b[6], a[6]))


#: :func:`_combined`'s identity (the ``part`` of no vertex).
_NO_PART = (0.0, 0.0, 0.0, 0.0, 0.0, np.inf, 0.0)
#: Its length (the slots of :func:`_chunk_rows_py`).
_PARTS = len(_NO_PART)


# The models' finishes, ``(q, routed)``: ``lambda_j = (f_j P_j) q`` with the factor
# ``f_j`` of :func:`_small_factor`, from the loader's point and the whole polygon's ``part``.

def _small_finish_poincare(ux, uy, s, w, part, n):
    q = (s * s) / part[0]
    return q, _small_done(part, n) | ~_finite(q)


def _small_finish_hyperboloid(ux, uy, s, w, part, n):
    q = s / part[0]                               # lambda^P S_j / s
    return q, _small_done(part, n) | ~_finite(q)


def _small_finish_klein(ux, uy, s, w, part, n):
    q = (s * w) / part[0]                         # lambda^P (2 - S_j) / (2 - s), w = s / (2 - s)
    return q, _small_done(part, n) | ~_finite(q)


def _small_finish_euclidean(x, y, s, w, part, n):
    q = 2.0 / part[0]
    return q, _small_done(part, n) | ~_finite(q)


#: A bound on |D_j| / |v| = 2 |<v, v_j>| / |v| (vertices within SPHERE_TOL of the unit sphere), squared.
_SPHERE_D2 = 4.0 * (1.0 + SPHERE_TOL)


def _small_finish_sphere(x, y, z, w, part, n):
    """The polygon kernel's mean value cancellation test, ``|sum_j lambda_hat_j <v, v_j>| >
    MVC_CANCELLATION_TOL sum_j |lambda_hat_j <v, v_j>|``, implied by the stricter one on the
    sums at hand, ``|tot| > TOL 2 |v| (1 + SPHERE_TOL / 2) sum_j |P_j|`` (squared: no square
    root), at most 1 / SMALL_POLYGON_SPHERE_COS times stricter where a row is settled; for
    Wachspress and discrete harmonic (``sum_j |P_j|`` not summed: 0) a test of ``tot^2 > 0``
    (their terms have one sign where a row is settled)."""
    nv2 = (x * x + y * y) + z * z
    q = (2.0 * nv2) / part[0]                           # lambda_hat_j |v|^2 / <v, v_j>
    cancel = ~(part[0] * part[0] > (MVC_CANCELLATION_TOL * MVC_CANCELLATION_TOL * _SPHERE_D2) * nv2
               * (part[2] * part[2]))
    return q, _small_done(part, n) | ~_finite(q) | cancel


def _factor_one(S):
    return 1.0


def _factor_hyperboloid(S):
    return S


def _factor_klein(S):
    return 2.0 - S


def _small_coords(a, b, c, w, C):
    """The coordinates of one point and whether the row is left (the frozen ``_geometry``,
    ``_finish`` and ``_factor`` of a model)."""
    P, part, routed = _geometry(a, b, c, w, C)
    q, done = _finish(a, b, c, w, part, float(_N))
    lam = _ZERO
    for j in range(_N):
        lam = _set(lam, j, (_factor(_pS(C, j)) * P[j]) * q)
    return lam, routed | done


def _load_klein_disk(pts, i):
    """:func:`_load_klein` with the polygon kernel's conversion (three quotients, as
    formulas.to_disk): the disk point the careful path takes, to the last bit, so that the
    two paths differ by their formulas only, not by this conversion's rounding (which is
    eps |u| over the polygon's size)."""
    x, y, q2, _, fin, good = _load_klein_point(pts, i)
    q = np.sqrt(_where(good, q2, 1.0))
    return x / (1.0 + q), y / (1.0 + q), (2.0 * q) / (1.0 + q), q, fin, good


_LOAD_SMALL = {"hyperboloid": "_load_hyperboloid", "poincare": "_load_poincare", "klein": "_load_klein_disk",
               "euclidean": "_load_euclidean", "sphere": "_load_sphere"}
_GEOMETRY = {"hyperboloid": "_small_disk", "poincare": "_small_disk", "klein": "_small_disk",
             "euclidean": "_small_plane", "sphere": "_small_sphere"}
_FACTOR = {"hyperboloid": "_factor_hyperboloid", "klein": "_factor_klein"}


#: The polygon-wide constants after the vertices' rows: the orientation and the sphere's
#: hemisphere centre (zeros off the sphere).
_REST = 4


def _polygon_layout(Z, S, model):
    """The vertices' rows of :func:`small_polygon_constants` (``x``, ``y``, ``z``, ``1 -
    |z|^2``: an array ``(4, n)``) and ``(sg, mx, my, mz)``."""
    Z = np.asarray(Z, dtype=np.float64)
    n = len(Z)
    if model == "sphere":
        m = np.asarray(S, dtype=np.float64)
        area = float(np.sum(np.cross(Z, np.roll(Z, -1, axis=0)) @ m))
        return np.vstack([Z.T, np.ones(n)]), (float(np.sign(area)), *map(float, m))
    S = np.ones(n) if model == "euclidean" else np.asarray(S, dtype=np.float64)
    K = Z if model == "euclidean" else 2.0 * Z / (2.0 - S)[:, None]
    area2 = float(np.sum(K[:, 0] * np.roll(K[:, 1], -1) - K[:, 1] * np.roll(K[:, 0], -1)))
    return np.vstack([Z.T, np.zeros(n), S]), (float(np.sign(area2)),) + (0.0,) * (_REST - 1)


def small_polygon_constants(Z, S, model):
    """The constants of the validated polygon ``Z (n, d)`` of the polygon path, ``4 <= n <=
    SMALL_POLYGON_MAX_VERTICES`` (disk vertices and ``S = 1 - |Z|^2``; ``"euclidean"``:
    the planar vertices, ``S`` unused; ``"sphere"``: the vertices on the sphere and ``S``
    its hemisphere's centre), as one flat tuple of ``4 n + 4`` floats (numba passes it as
    one value, and caches kernels by its type): the vertices' ``x``,
    ``y``, ``z`` (zeros off the sphere), their ``1 - |z|^2`` (ones off the disk), the
    orientation, and the hemisphere centre (zeros off the sphere).  The orientation is the
    sign of the (Klein or planar) polygon's area, on the sphere of ``sum_j m . (v_j x
    v_{j+1})`` (counter-clockwise seen from outside: +1)."""
    n = len(Z)
    if not 4 <= n <= SMALL_POLYGON_MAX_VERTICES:
        raise ValueError(f"Z must have 4 to {SMALL_POLYGON_MAX_VERTICES} vertices; got {n}")
    rows, rest = _polygon_layout(Z, S, model)
    return tuple(map(float, rows.ravel())) + rest


def chunked_polygon_constants(Z, S, model):
    """The constants of a polygon of more than SMALL_POLYGON_MAX_VERTICES vertices (the
    arguments of :func:`small_polygon_constants`) for the windowed path: ``(Cw, F)``, ``Cw
    (ceil(n / K), 5 (K + 2) + 5)`` one window of K = SMALL_POLYGON_WINDOW per row (vertices
    ``b - 1 ... b + K`` modulo n of ``b = max(0, min(K c, n - K))``, in
    :func:`small_polygon_constants`' layout for ``K + 2`` vertices with the whole polygon's
    orientation and centre, then ``K + 2`` counts: 1 where the vertex, and its edge to the
    next, is the window's own and no earlier window's (nor, for ``n < K``, an earlier
    turn's), and ``b``), and ``F (n,)`` the model's factors ``f_j`` of the coordinates."""
    Z = np.asarray(Z, dtype=np.float64)
    n, k = len(Z), SMALL_POLYGON_WINDOW
    if n <= SMALL_POLYGON_MAX_VERTICES:
        raise ValueError(f"Z must have more than {SMALL_POLYGON_MAX_VERTICES} vertices; got {n}")
    rows, rest = _polygon_layout(Z, S, model)
    nw = -(-n // k)
    b = np.maximum(np.minimum(k * np.arange(nw), n - k), 0)
    at = b[:, None] - 1 + np.arange(k + 2)                           # (windows, K + 2) positions
    idx = at % n
    own = (np.arange(k + 2) >= 1) & (np.arange(k + 2) <= k)
    counted = own & (at >= k * np.arange(nw)[:, None]) & (at < n)
    Cw = np.concatenate([rows[:, idx].transpose(1, 0, 2).reshape(nw, -1), np.tile(rest, (nw, 1)),
                         counted.astype(np.float64), b[:, None].astype(np.float64)], axis=1)
    F = np.broadcast_to(globals()[_FACTOR.get(model, "_factor_one")](rows[3]), (n,)).astype(np.float64)
    return np.ascontiguousarray(Cw), F


#: The small-polygon formulas the family does not change, and those that call the family's
#: (``_small_kind``, bound per family: NumPy in :func:`small_polygon_coordinates`, numba in
#: :func:`_small_polygon_for`); every one reads ``_N`` and its tuples, so each has a copy per n.
_SMALL_FORMULAS = ("_vertices", "_px", "_py", "_pz", "_pS", "_sg", "_centre", "_centre_axis", "_axis", "_cnt",
                   "_prev", "_next",
                   "_small_terms", "_wachspress_numerators", "_small_thin", "_small_lengths", "_near", "_small_against",
                   "_half_tangent", "_half_inverse", "_small_mean_value",
                   "_small_wachspress", "_small_discrete_harmonic", "_small_done_mean_value", "_small_done_near",
                   "_combined", "_factor_one", "_factor_hyperboloid", "_factor_klein", "_part_at",
                   "_point_at")
_SMALL_PER_KIND = ("_small_disk", "_small_plane", "_small_sphere", "_small_finish_poincare",
                   "_small_finish_hyperboloid", "_small_finish_klein", "_small_finish_euclidean",
                   "_small_finish_sphere", "_small_coords")


def _sized(n, window=False):
    """The globals that size the small-polygon statements to ``n`` vertices (``window``:
    the ``n = K + 2`` vertices of a window, the first and last not its own)."""
    own = (False,) + (True,) * (n - 2) + (False,) if window else (True,) * n
    return {"_N": n, "_ZERO": (0.0,) * n, "_ONE": (1.0,) * n, "_TWO": (2.0,) * n, "_OWN": own,
            "_WINDOW": window}


def _bound(g, kind, model):
    """``g`` with the family and the model's statements frozen (each ``g[name]`` already a
    copy reading ``g``)."""
    g["_small_kind"] = g["_small_" + kind]
    # the tests on the sums over the whole polygon, the family's
    g["_small_done"] = g["_small_done_mean_value" if kind == "mean_value" else "_small_done_near"]
    g.update(_load=g[_LOAD_SMALL[model]], _geometry=g[_GEOMETRY[model]],
             _finish=g["_small_finish_" + model], _factor=g[_FACTOR.get(model, "_factor_one")])
    return g


def _numpy_statements(n, kind, model, window=False):
    g = dict(globals(), _angle_errors_bound=_kernels._mvc_angle_errors_bound_py,
             _cheap_bound_within=_kernels._mvc_cheap_bound_within_py,
             _set=_set_py, **_sized(n, window))
    for name in _SMALL_FORMULAS + _SMALL_PER_KIND:
        g[name] = types.FunctionType(globals()[name].__code__, g, name)
    return _bound(g, kind, model)


def small_polygon_coordinates(X, C, kind, model):
    """The formulas of the compiled small-polygon path, on arrays (NumPy): the coordinates
    of the raw model points ``X (m, d)`` and whether each row is settled (the others go to
    the polygon kernel).  The reference the kernel is held to."""
    X = np.ascontiguousarray(X, dtype=np.float64)
    g = _numpy_statements((len(C) - _REST) // 4, kind, model)
    with np.errstate(all="ignore"):
        a, b, c, w, fin, good = g["_load"](X.reshape(-1), np.arange(len(X)))
        lam, routed = g["_small_coords"](a, b, c, w, g["_vertices"](C))
    return np.stack(np.broadcast_arrays(*lam), axis=-1), fin & good & ~routed


def chunked_polygon_coordinates(X, C, kind, model):
    """:func:`small_polygon_coordinates` for a polygon of more than
    SMALL_POLYGON_MAX_VERTICES vertices (``C``: its :func:`chunked_polygon_constants`):
    the same statements over each window, their sums combined (:func:`_combined`), the
    finish on the whole polygon's.  The reference :func:`chunked_polygon_kernel` is held to."""
    X = np.ascontiguousarray(X, dtype=np.float64)
    Cw, F = C
    size = SMALL_POLYGON_WINDOW + 2               # a window's vertices
    g = _numpy_statements(size, kind, model, window=True)
    with np.errstate(all="ignore"):
        a, b, c, w, fin, good = g["_load"](X.reshape(-1), np.arange(len(X)))
        P = np.empty((len(X), len(F)))
        part, routed = _NO_PART, False
        for k in range(len(Cw)):
            V = g["_vertices"](Cw[k])
            Pk, pk, rk = g["_geometry"](a, b, c, w, V)
            base = int(Cw[k, -1])
            for j in range(1, min(size - 1, len(F) - base + 1)):    # n < K: the first turn's (as the kernel)
                P[:, base + j - 1] = Pk[j]
            part, routed = g["_combined"](part, pk), routed | rk
        q, done = g["_finish"](a, b, c, w, part, float(len(F)))
        lam = (F * P) * np.broadcast_to(q, (len(X),))[:, None]
    return lam, fin & good & ~(routed | done)


# ---------------------------------------------------------------- the compiled kernel

def _load_hyperboloid(pts, i):
    """Point ``i`` of the flat array: its disk image, whether it is finite, in the domain."""
    x, y, z, _, fin, good = _load_hyperboloid_point(pts, i)
    ux, uy, s = to_disk_hyperboloid(x, y, z)
    return ux, uy, s, s, fin, good


def _load_klein(pts, i):
    x, y, q2, _, fin, good = _load_klein_point(pts, i)
    q = np.sqrt(_where(good, q2, 1.0))
    ux, uy, s = to_disk_klein(x, y, q)
    return ux, uy, s, q, fin, good


def _load_poincare(pts, i):
    x, y = pts[_u(2 * i)], pts[_u(2 * i + 1)]
    fin = ((x - x) == 0.0) & ((y - y) == 0.0)
    s = one_minus_norm2(x, y)
    return x, y, s, s, fin, s > 0.0


def _load_klein_point(pts, i):
    """A Klein point as it is, with ``1 - |x|^2`` (the domain test)."""
    x, y = pts[_u(2 * i)], pts[_u(2 * i + 1)]
    fin = ((x - x) == 0.0) & ((y - y) == 0.0)
    q2 = one_minus_norm2(x, y)
    return x, y, q2, 1.0, fin, q2 > 0.0


def _load_hyperboloid_point(pts, i):
    """A hyperboloid point as it is, with the polygon kernel's domain test."""
    x, y, z = pts[_u(3 * i)], pts[_u(3 * i + 1)], pts[_u(3 * i + 2)]
    fin = ((x - x) == 0.0) & ((y - y) == 0.0) & ((z - z) == 0.0)
    good = (np.abs(x * x + y * y - z * z + 1.0) <= HYPERBOLOID_TOL * (1.0 + z * z)) & (z > 0.0)
    return x, y, z, 1.0, fin, good


def _load_euclidean(pts, i):
    """A planar point; every finite one is in the domain (``fin | True``: of ``fin``'s shape)."""
    x, y = pts[_u(2 * i)], pts[_u(2 * i + 1)]
    fin = ((x - x) == 0.0) & ((y - y) == 0.0)
    return x, y, 1.0, 1.0, fin, fin | True


def _load_sphere(pts, i):
    """The point itself, finite, within SPHERE_TOL of the unit sphere (as the polygon kernel)."""
    x, y, z = pts[_u(3 * i)], pts[_u(3 * i + 1)], pts[_u(3 * i + 2)]
    fin = ((x - x) == 0.0) & ((y - y) == 0.0) & ((z - z) == 0.0)
    return x, y, z, 1.0, fin, np.abs(((x * x + y * y) + z * z) - 1.0) <= SPHERE_TOL


def _outside(l0, l1, l2):
    return (l0 < -OUTSIDE_TOL) | (l1 < -OUTSIDE_TOL) | (l2 < -OUTSIDE_TOL)


# _method_*: the coordinates of one point, whether it is outside the triangle, and
# whether _exact_* must recompute it (the vertex test of "sinh", kept out of the hot loop)

def _method_cramer(ux, uy, s, C):
    kx, ky, rv, zv = frame(ux, uy, s, C.cx, C.cy, C.sc)
    l0, l1, l2 = cramer(kx, ky, zv, C)
    return l0, l1, l2, False, False


def _method_sinh(ux, uy, s, C):
    kx, ky, rv, zv = frame(ux, uy, s, C.cx, C.cy, C.sc)
    l0, l1, l2 = cramer(kx, ky, zv, C)
    p0, p1, p2, s0, s1, s2, near = sinh_quotients(kx, ky, rv, C)
    return p0, p1, p2, _outside(l0, l1, l2), near


def _exact_sinh(ux, uy, s, C):
    kx, ky, rv, zv = frame(ux, uy, s, C.cx, C.cy, C.sc)
    return sinh_method(kx, ky, rv, C)


def _no_near_rows_py(pts, C, out):
    """"cramer" flags no row near a vertex (:func:`_method_cramer`): nothing to rewrite, and
    no copy of :func:`_near_rows_py` compiled for it ("area": _rows_area_py)."""
    return None


def _rescale_hyperboloid(l0, l1, l2, w, C):
    return rescale(l0, l1, l2, w, 1, C)


def _rescale_poincare(l0, l1, l2, w, C):
    return rescale(l0, l1, l2, w, 2, C)


def _rescale_klein(l0, l1, l2, w, C):
    return rescale(l0, l1, l2, w, 3, C)


def _kernel_py(pts, C, out, counts):
    """Coordinates of the raw model points ``pts (m d,)`` into ``out (3 m,)`` (flat: constant
    strides), for the model and method bound to ``_load``, ``_method``, ``_rescale`` in the
    globals of each compiled copy (so that its loop has no branch, and numba vectorises it;
    the area method binds its own ``_rows``, :func:`_rows_area_py`).

    ``counts[b]`` gets, for block ``b``: non-finite points, points outside the model's
    domain (the hyperboloid's lower sheet included), points outside the triangle (Cramer
    coordinate < -OUTSIDE_TOL, counted for "sinh" and "area").  The caller raises from them."""
    m = out.shape[0] // 3
    nb = (m + _BLOCK - 1) // _BLOCK
    for b in _prange(nb):
        lo = b * _BLOCK
        hi = min(m, lo + _BLOCK)
        f, d, o = _rows(pts[lo * _DIM:hi * _DIM], C, out[3 * lo:3 * hi])
        counts[b, 0] = f
        counts[b, 1] = d
        counts[b, 2] = o


def _rows_py(pts, C, out):
    """The rows of one block of :func:`_kernel_py` and their three counts (a loop from 0 on
    slices, which LLVM vectorises: indices it can prove non-negative need no wraparound)."""
    bad_f = 0
    bad_d = 0
    bad_o = 0
    n_near = 0
    for i in range(out.shape[0] // 3):
        ux, uy, s, w, fin, good = _load(pts, i)
        l0, l1, l2, outside, near = _method(ux, uy, s, C)
        l0, l1, l2 = _rescale(l0, l1, l2, w, C)
        bad_f += _where(fin, 0, 1)
        bad_d += _where(good, 0, 1)
        bad_o += _where(outside, 1, 0)
        n_near += _where(near, 1, 0)
        out[3 * i] = l0
        out[3 * i + 1] = l1
        out[3 * i + 2] = l2
    if n_near:
        _near_rows(pts, C, out)
    return bad_f, bad_d, bad_o


def _rows_split_py(pts, C, out):
    """:func:`_rows_py` in two loops over runs of ``_RUN`` rows: the loads (model
    conversion, domain tests), then the method and the rescaling, the run's disk points and
    rescaling factors kept in ``T`` (in L1).  The same arithmetic; a loop of both kept each
    point's chain of divisions and square roots in one iteration, which the core did not
    overlap with the next one's (_tolerances.TRIANGLE_KERNEL_RUN_ROWS)."""
    bad_f = 0
    bad_d = 0
    bad_o = 0
    n_near = 0
    m = out.shape[0] // 3
    T = np.empty(4 * _RUN)
    for lo in range(0, m, _RUN):
        for j in range(min(_RUN, m - lo)):
            ux, uy, s, w, fin, good = _load(pts, _u(lo + j))
            bad_f += _where(fin, 0, 1)
            bad_d += _where(good, 0, 1)
            # the slots' distance, _RUN, is a constant: LLVM vectorises without overlap checks
            T[_u(j)] = ux
            T[_u(_RUN + j)] = uy
            T[_u(2 * _RUN + j)] = s
            T[_u(3 * _RUN + j)] = w
        for j in range(min(_RUN, m - lo)):
            l0, l1, l2, outside, near = _method(T[_u(j)], T[_u(_RUN + j)], T[_u(2 * _RUN + j)], C)
            l0, l1, l2 = _rescale(l0, l1, l2, T[_u(3 * _RUN + j)], C)
            bad_o += _where(outside, 1, 0)
            n_near += _where(near, 1, 0)
            i = lo + j
            out[_u(3 * i)] = l0
            out[_u(3 * i + 1)] = l1
            out[_u(3 * i + 2)] = l2
    if n_near:
        _near_rows(pts, C, out)
    return bad_f, bad_d, bad_o


def _near_rows_py(pts, C, out):
    """The rows of a block that ``_method`` flags ``near`` (rare: within ~1e-13 of a vertex),
    rewritten with the full statement, ``_exact``."""
    for i in range(out.shape[0] // 3):
        ux, uy, s, w, fin, good = _load(pts, i)
        l0, l1, l2, outside, near = _method(ux, uy, s, C)
        if near:
            l0, l1, l2 = _exact(ux, uy, s, C)
            l0, l1, l2 = _rescale(l0, l1, l2, w, C)
            out[3 * i] = l0
            out[3 * i + 1] = l1
            out[3 * i + 2] = l2


def _rows_area_py(pts, C, out):
    """:func:`_rows_py` for the area method, the same arithmetic in two loops over runs of
    ``_RUN`` rows: the loads and the six square roots of :func:`area_half_functions`, then
    the outside test and :func:`area_from_half_functions` (the run's half functions, model
    points and rescaling factors kept in ``T``, in L1).  One loop of both kept the divider
    idle while L'Huilier's ~150 operations waited on its square roots: the split is 16-25 %
    faster (_tolerances.TRIANGLE_KERNEL_RUN_ROWS).  No row is flagged for _exact."""
    bad_f = 0
    bad_d = 0
    bad_o = 0
    m = out.shape[0] // 3
    T = np.empty(10 * _RUN)
    for lo in range(0, m, _RUN):
        for j in range(min(_RUN, m - lo)):
            ux, uy, s, w, fin, good = _load(pts, _u(lo + j))
            g0, h0, g1, h1, g2, h2 = area_half_functions(ux, uy, s, C)
            bad_f += _where(fin, 0, 1)
            bad_d += _where(good, 0, 1)
            # the slots' distance, _RUN, is a constant: LLVM vectorises without overlap checks
            T[_u(j)] = g0
            T[_u(_RUN + j)] = h0
            T[_u(2 * _RUN + j)] = g1
            T[_u(3 * _RUN + j)] = h1
            T[_u(4 * _RUN + j)] = g2
            T[_u(5 * _RUN + j)] = h2
            T[_u(6 * _RUN + j)] = ux
            T[_u(7 * _RUN + j)] = uy
            T[_u(8 * _RUN + j)] = s
            T[_u(9 * _RUN + j)] = w
        for j in range(min(_RUN, m - lo)):
            ux, uy, s = T[_u(6 * _RUN + j)], T[_u(7 * _RUN + j)], T[_u(8 * _RUN + j)]
            kx, ky, rv, zv = frame(ux, uy, s, C.cx, C.cy, C.sc)
            l0, l1, l2 = cramer(kx, ky, zv, C)
            bad_o += _where(_outside(l0, l1, l2), 1, 0)
            l0, l1, l2 = area_from_half_functions(T[_u(j)], T[_u(_RUN + j)], T[_u(2 * _RUN + j)],
                                                  T[_u(3 * _RUN + j)], T[_u(4 * _RUN + j)],
                                                  T[_u(5 * _RUN + j)], C)
            l0, l1, l2 = _rescale(l0, l1, l2, T[_u(9 * _RUN + j)], C)
            i = lo + j
            out[_u(3 * i)] = l0
            out[_u(3 * i + 1)] = l1
            out[_u(3 * i + 2)] = l2
    return bad_f, bad_d, bad_o


def _small_kernel_py(flat, C, oflat, flags, counts, b0, b1):
    """Polygon coordinates of a triangle or a small polygon (``_N`` = 3 vertices:
    :func:`polygon3_coordinates`; 4 to SMALL_POLYGON_MAX_VERTICES:
    :func:`small_polygon_coordinates`; more: :func:`chunked_polygon_coordinates`) of the
    raw model points ``flat (m d,)`` into ``oflat (m n,)``, for the rows function bound to
    ``_rows`` (with its model, and family).
    ``flags[i]`` gets 0 where the formula settled the row, ``LEFT`` where it leaves it to
    :func:`_careful_pass_py`; ``counts[b, 0]`` and ``counts[b, 4]`` the rows of block ``b``
    settled and left; the blocks ``b0 <= b < b1`` only (:func:`_run_small` runs ranges of
    them on Python threads: the kernel releases the GIL, and a numba parallel loop here
    took a third of each kernel's compile time, paid again for every n, family and model)."""
    m = flags.shape[0]
    n = oflat.shape[0] // m                 # _N, or the polygon's vertices on the windowed path
    for b in range(b0, b1):
        lo = b * _BLOCK
        hi = min(m, lo + _BLOCK)
        left = _rows(flat[lo * _DIM:hi * _DIM], C, oflat[n * lo:n * hi], flags[lo:hi])
        for k in range(5):
            counts[b, k] = 0
        counts[b, 0] = hi - lo - left
        counts[b, 4] = left


LEFT = 1        # flags of :func:`_small_kernel_py`: a row for the careful path


def _careful_pass_py(pts, Z, S, kind, model, out, flags, counts):
    """The rows :func:`_small_kernel_py` left (``flags == LEFT``) through the polygon kernel's
    careful path (``_careful_rows`` of :mod:`hyperbary._backends.kernels`, with ``Z, S,
    kind, model`` as there), which sets their ``flags`` as that kernel does (1 non-finite,
    2 outside the domain, 3 below the upper sheet, plus ``CAREFUL`` = 4) and adds to
    ``counts[b, f]`` the rows of block ``b`` with flag ``f``.  One compiled function for
    every small kernel: linked into each of them, the careful path doubled their compile
    time."""
    m = flags.shape[0]
    nb = (m + _BLOCK - 1) // _BLOCK
    for b in _prange(nb):
        lo = b * _BLOCK
        hi = min(m, lo + _BLOCK)
        if counts[b, 4]:
            _careful_rows(pts, lo, hi, flags[lo:hi], Z, S, kind, model, out, flags, counts[b])


def _small_rows_py(pts, C, out, care):
    K = _vertices(C)
    n_care = 0
    for i in range(care.shape[0]):
        a, b, c, w, fin, good = _load(pts, i)
        lam, routed = _coords(a, b, c, w, K)
        ok = fin & good & (not routed)
        for j in range(_N):
            out[_u(_N * i + j)] = lam[j]
        care[_u(i)] = _where(ok, 0, LEFT)
        n_care += _where(ok, 0, 1)
    return n_care


def _small_rows_loaded_py(pts, C, out, care):
    """:func:`_small_rows_py` in two loops over runs of SMALL_POLYGON_LOAD_RUN_ROWS rows:
    the loads, then the formulas, the run's loaded points and their flags kept in ``T``
    (in L1).  The same arithmetic; for Klein polygons of a few vertices, whose conversion to
    the disk (a square root and three quotients) heads each point's chain
    (_tolerances.SMALL_POLYGON_LOADED_MAX_VERTICES)."""
    K = _vertices(C)
    m = care.shape[0]
    T = np.empty(5 * _LOAD_RUN)
    n_care = 0
    for lo in range(0, m, _LOAD_RUN):
        r = min(m - lo, _LOAD_RUN)
        for t in range(r):
            a, b, c, w, fin, good = _load(pts, lo + t)
            # the slots' distance, _LOAD_RUN, is a constant: LLVM vectorises without overlap checks
            T[_u(t)] = a
            T[_u(_LOAD_RUN + t)] = b
            T[_u(2 * _LOAD_RUN + t)] = c
            T[_u(3 * _LOAD_RUN + t)] = w
            T[_u(4 * _LOAD_RUN + t)] = _where(fin & good, 1.0, 0.0)
        for t in range(r):
            lam, routed = _coords(T[_u(t)], T[_u(_LOAD_RUN + t)], T[_u(2 * _LOAD_RUN + t)],
                                  T[_u(3 * _LOAD_RUN + t)], K)
            ok = (T[_u(4 * _LOAD_RUN + t)] > 0.0) & (not routed)
            i = lo + t
            for j in range(_N):
                out[_u(_N * i + j)] = lam[j]
            care[_u(i)] = _where(ok, 0, LEFT)
            n_care += _where(ok, 0, 1)
    return n_care


def _chunk_rows_py(pts, C, out, care):
    """:func:`_small_rows_py` on the windowed path (``C = (Cw, F)``, the
    :func:`chunked_polygon_constants`): the rows in runs of SMALL_POLYGON_SUB_ROWS, each run
    through every window in turn (the loop over its points vectorised, as the small path's),
    the weights kept vertex-major in ``w`` and each row's ``part``, routing and loaded point
    in ``acc`` (both in L1: one slot of SMALL_POLYGON_SUB_ROWS per quantity, so that LLVM
    knows the slots apart), then the finish on the whole polygon's sums, written row by row.
    The point is loaded once per run (the Klein and hyperboloid loaders take a square root
    or divisions: once per window, they cost Klein a third of its time at n = 64)."""
    Cw, F = C
    n = F.shape[0]
    m = care.shape[0]
    w = np.empty(max(n, _N - 2) * _SUB)       # n < K: a window's own beyond n go to slots unread
    acc = np.empty((_PARTS + 5) * _SUB)
    n_care = 0
    for lo in range(0, m, _SUB):
        r = min(m - lo, _SUB)
        for t in range(r):
            for k in range(_PARTS):
                acc[_u(k * _SUB + t)] = _NO_PART[k]
            a, b, cc, ww, fin, good = _load(pts, lo + t)
            acc[_u(_PARTS * _SUB + t)] = _where(fin & good, 0.0, 1.0)
            acc[_u((_PARTS + 1) * _SUB + t)] = a
            acc[_u((_PARTS + 2) * _SUB + t)] = b
            acc[_u((_PARTS + 3) * _SUB + t)] = cc
            acc[_u((_PARTS + 4) * _SUB + t)] = ww
        for c in range(Cw.shape[0]):
            K = _vertices(Cw[c])          # tuples: an array read in the loop below kept it scalar
            base = int(Cw[c, 5 * _N + _REST])
            for t in range(r):
                a, b, cc, ww = _point_at(acc, t)
                P, part, routed = _geometry(a, b, cc, ww, K)
                for j in range(1, _N - 1):
                    w[_u((base + j - 1) * _SUB + t)] = P[j]
                new = _combined(_part_at(acc, t), part)
                for k in range(_PARTS):
                    acc[_u(k * _SUB + t)] = new[k]
                acc[_u(_PARTS * _SUB + t)] = _where(routed, 1.0, acc[_u(_PARTS * _SUB + t)])
        for t in range(r):
            a, b, cc, ww = _point_at(acc, t)
            q, done = _finish(a, b, cc, ww, _part_at(acc, t), float(n))
            ok = (not (acc[_u(_PARTS * _SUB + t)] > 0.0)) & (not done)
            i = lo + t
            for j in range(n):
                out[_u(n * i + j)] = (F[j] * w[_u(j * _SUB + t)]) * q
            care[_u(i)] = _where(ok, 0, LEFT)
            n_care += _where(ok, 0, 1)
    return n_care


def _part_at(acc, t):
    """Row ``t``'s ``part`` in the slots of :func:`_chunk_rows_py`'s ``acc``."""
    return (acc[_u(t)], acc[_u(_SUB + t)], acc[_u(2 * _SUB + t)], acc[_u(3 * _SUB + t)],
            acc[_u(4 * _SUB + t)], acc[_u(5 * _SUB + t)], acc[_u(6 * _SUB + t)])


def _point_at(acc, t):
    """Row ``t``'s loaded point in the slots of :func:`_chunk_rows_py`'s ``acc``."""
    return (acc[_u((_PARTS + 1) * _SUB + t)], acc[_u((_PARTS + 2) * _SUB + t)], acc[_u((_PARTS + 3) * _SUB + t)],
            acc[_u((_PARTS + 4) * _SUB + t)])


def _polygon3_rows_py(pts, C, out, care):
    n_care = 0
    for i in range(care.shape[0]):
        a, b, c, w, fin, good = _load(pts, i)
        l0, l1, l2, routed = _coords(a, b, c, C)
        ok = fin & good & (not routed)
        out[3 * i] = l0
        out[3 * i + 1] = l1
        out[3 * i + 2] = l2
        care[i] = _where(ok, 0, LEFT)
        n_care += _where(ok, 0, 1)
    return n_care


_BLOCK = TRIANGLE_KERNEL_BLOCK_ROWS
_SUB = SMALL_POLYGON_SUB_ROWS
_LOAD_RUN = SMALL_POLYGON_LOAD_RUN_ROWS
_RUN = TRIANGLE_KERNEL_RUN_ROWS
_prange = range
_compiled = {}          # (method, model) codes -> compiled kernel, compiled on first use
_numba_globals = None
_built = False
_FORMULAS = ("one_minus_norm2", "to_disk_hyperboloid", "to_disk_klein", "frame", "cramer", "_sinh_one",
             "sinh_quotients", "sinh_method", "half_functions", "sin_half_area_parts", "area_half_functions",
             "area_from_half_functions", "area_method", "rescale",
             "_load_hyperboloid", "_load_klein", "_load_poincare", "_outside", "_method_cramer", "_method_sinh",
             "_exact_sinh", "_rescale_hyperboloid", "_rescale_poincare",
             "_rescale_klein", "_load_klein_point", "_load_hyperboloid_point", "_load_euclidean", "_load_sphere",
             "_disk_image", "_finite", "_blur_disk", "_blur_plane", "_cross", "_crosses", "_thin", "numerators_disk",
             "_near_vertex", "_planar_numerators", "_hyperboloid_image", "_routed_disk", "numerators_plane",
             "_sphere_offset", "_triple", "numerators_sphere", "_coords_hyperboloid", "_coords_poincare",
             "_coords_klein", "_coords_euclidean", "_coords_sphere", "_load_klein_disk")


def compiled():
    """Whether the kernel is compiled; compiles it on the first call where the backend
    allows numba and numba imports."""
    if not _built and _choice_allows_numba() and numba_module() is not None:
        _build(numba_module())
    return _built


def available():
    """Whether the compiled kernel is in use (numba installed and chosen)."""
    return get_backend() == "numba" and compiled()


def _build(numba):
    """Compile copies of the formulas (their code, with the scalar ``_where``) and the kernel."""
    global _numba_globals, _built
    g = dict(globals())
    g["_where"] = numba.njit(inline="always")(_where_scalar)
    g["_u"] = numba.njit(inline="always")(_u_scalar)
    g["_prange"] = numba.prange
    g["_set"] = importlib.import_module("numba.cpython.unsafe.tuple").tuple_setitem
    _kernels.compiled()
    g["_cheap_bound_within"] = _kernels._mvc_cheap_bound_within
    g["_angle_errors_bound"] = _kernels._mvc_angle_errors_bound
    for name in _FORMULAS:
        fn = globals()[name]
        g[name] = numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")(
            types.FunctionType(fn.__code__, g, name, fn.__defaults__))
    _numba_globals = g
    _built = True


def _copy(fn, g, name, parallel=False):
    """A compiled copy of ``fn`` reading its globals from ``g`` (what it calls frozen there),
    under its own name, so that numba's cache keeps the copies apart."""
    c = types.FunctionType(fn.__code__, g, name, None)
    c.__qualname__ = name
    return numba_module().njit(parallel=parallel, cache=True, nogil=True, error_model="numpy")(c)


def _kernel_for(method, model):
    """The compiled kernel of one method and model (a copy of :func:`_kernel_py` with them
    frozen)."""
    key = (METHOD_ID[method], MODEL_ID[model])
    if key not in _compiled:
        rows, g = _rows_for(method, model)
        g["_rows"] = _copy(rows, g, f"_rows_{method}_{model}")
        _compiled[key] = _copy(_kernel_py, g, f"_kernel_{method}_{model}", parallel=True)
    return _compiled[key]


def _rows_for(method, model):
    """The rows function of one method and model and the globals its compiled copy reads
    (what :func:`_kernel_for` binds; tests compile it afresh to read its assembly)."""
    g = dict(_numba_globals, _DIM=3 if model == "hyperboloid" else 2, _load=_numba_globals["_load_" + model],
             _rescale=_numba_globals["_rescale_" + model])
    if method == "area":                # its own rows: the method's two halves in two loops
        return _rows_area_py, g
    g.update(_method=_numba_globals["_method_" + method], _exact=_numba_globals["_exact_sinh"])
    near = _near_rows_py if method == "sinh" else _no_near_rows_py
    g["_near_rows"] = _copy(near, g, f"_near_rows_{method}_{model}")
    # Poincare's load is a few operations: two loops cost its "cramer" 10 %
    return (_rows_py if (method, model) == ("cramer", "poincare") else _rows_split_py), g


def triangle_kernel(points, C, method, model, out):
    """Run the compiled kernel: ``out (m, 3)`` filled from the raw ``points (m, d)``;
    returns the counts (non-finite, outside the domain, outside the triangle)."""
    if not compiled():
        raise ImportError("the compiled kernels need numba: pip install 'hyperbary[fast]' "
                          "(and a backend other than 'numpy')")
    m = points.shape[0]
    counts = np.zeros(((m + _BLOCK - 1) // _BLOCK, 3), dtype=np.int64)
    if m:
        with np.errstate(all="ignore"):
            _kernel_for(method, model)(points.reshape(-1), C, out.reshape(-1), counts)
    return counts.sum(axis=0)


def _polygon3_for(model):
    """The compiled polygon-of-three kernel of one model (a copy of
    :func:`_small_kernel_py` with its loader and formula frozen)."""
    key = ("polygon3", model)
    if key not in _compiled:
        _kernels.compiled()
        g = dict(_numba_globals, _DIM=3 if model in ("hyperboloid", "sphere") else 2,
                 _load=_numba_globals[_LOAD[model]], _coords=_numba_globals[_COORDS[model]])
        g.update(_N=3, _rows=_copy(_polygon3_rows_py, g, f"_polygon3_rows_{model}"))
        _compiled[key] = _copy(_small_kernel_py, g, f"_polygon3_kernel_{model}")
    return _compiled[key]


def polygon3_kernel(points, C, Z, S, kind, model, out):
    """Polygon coordinates of the triangle ``Z`` (the arguments of
    :func:`hyperbary._backends.kernels.coordinates_kernel`; ``C`` its
    :func:`polygon3_constants`) at the raw float64 C-contiguous ``points (m, d)``, into
    ``out (m, 3)``: the triangle formula where it settles the row, the polygon kernel's
    careful path elsewhere.  Returns ``(flags, counts)`` as that kernel does (``counts``:
    rows with flag 0..3) and the number of rows the careful path took."""
    return _run_small(lambda: _polygon3_for(model), points, C, Z, S, kind, model, out)


def _run_small(kernel, points, C, Z, S, kind, model, out, compiling=contextlib.nullcontext):
    """Run the compiled small-polygon kernel that ``kernel()`` returns (compiling it on
    first use, inside ``compiling()``); ``(flags, counts, left)`` as :func:`polygon3_kernel`
    documents."""
    if not compiled():
        raise ImportError("the compiled kernels need numba: pip install 'hyperbary[fast]' "
                          "(and a backend other than 'numpy')")
    m = points.shape[0]
    flags = np.empty(m, dtype=np.uint8)
    nb = (m + _BLOCK - 1) // _BLOCK
    counts = np.zeros((nb, 5), dtype=np.int64)
    if m:
        k = kernel()
        run = functools.partial(k, points.reshape(-1), C, out.reshape(-1), flags, counts)
        with np.errstate(all="ignore"):
            # the first call compiles the kernel, or loads it from numba's cache
            with contextlib.nullcontext() if k.signatures else compiling():
                run_blocks(run, nb, numba_module().get_num_threads())
            if counts[:, 4].any():
                _careful_pass()(points, _kernels.polygon_argument(Z), _kernels.polygon_argument(S),
                                _kernels.KIND_ID[kind], _kernels.MODEL_ID[model], out, flags, counts)
    total = counts.sum(axis=0)
    return flags, total[:4], int(total[4])


def guided_pieces(nb, workers, least=SMALL_KERNEL_LEAST_PIECE):
    """The ranges ``(lo, hi)`` of blocks, in order, that :func:`run_blocks` deals out: each
    a ``1 / (2 workers)`` share of the blocks still left (OpenMP's guided schedule), at
    least ``least`` blocks, the last one what remains.

    Examples
    --------
    >>> guided_pieces(20, 2, least=2)
    [(0, 5), (5, 9), (9, 12), (12, 14), (14, 16), (16, 18), (18, 20)]
    """
    pieces = []
    lo = 0
    while lo < nb:
        hi = min(nb, lo + max(least, -(-(nb - lo) // (2 * workers))))
        pieces.append((lo, hi))
        lo = hi
    return pieces


def run_blocks(run, nb, workers):
    """Call ``run(lo, hi)`` over the blocks ``0 <= b < nb`` in the ranges of
    :func:`guided_pieces`, on ``workers`` threads (this one and ``workers - 1`` of the
    pool) that each take the next range when done with theirs.

    Why not one half each: the two vCPUs of this project's VM are not always equally fast
    (the cause is not established); with halves a call waited for the slower, up to 2-4x
    its usual time (a triangle's mean value coordinates at 2e6 points: 10 ms on one half,
    40 ms on the other), with these ranges the faster thread takes more of them.  A helper
    still queued when the ranges are done (the pool busy) is cancelled, not waited for.
    ``run`` must release the GIL (the compiled kernels do)."""
    pieces = guided_pieces(nb, max(1, workers))
    if workers < 2 or len(pieces) < 2:
        run(0, nb)
        return
    lock = threading.Lock()
    todo = iter(pieces)

    def work():
        while True:
            with lock:
                piece = next(todo, None)
            if piece is None:
                return
            run(*piece)

    helpers = [_threads().submit(work) for _ in range(min(workers, len(pieces)) - 1)]
    try:
        work()
    finally:
        for h in helpers:
            if not h.cancel():
                h.result()


_pool = (None, None)        # (process id, executor)


def _threads():
    """The threads the small kernels run on (as many as numba's, made on first use, and made
    again in a forked child, where the parent's threads do not exist)."""
    global _pool
    if _pool[0] != os.getpid():
        _pool = os.getpid(), concurrent.futures.ThreadPoolExecutor(numba_module().config.NUMBA_NUM_THREADS,
                                                                   thread_name_prefix="hyperbary")
    return _pool[1]


def _careful_pass():
    """The compiled :func:`_careful_pass_py` (one for every small kernel)."""
    if "careful" not in _compiled:
        _kernels.compiled()
        g = dict(_numba_globals, _careful_rows=_kernels._careful_rows)
        _compiled["careful"] = _copy(_careful_pass_py, g, "_careful_pass", parallel=True)
    return _compiled["careful"]


def _small_polygon_for(n, kind, model):
    """The compiled kernel of polygons of ``n`` vertices, one family and model (copies of
    :func:`_small_kernel_py` and of the small-polygon formulas, with ``n`` and the family
    frozen)."""
    key = ("small", n, kind, model)
    if key not in _compiled:
        g = _compiled_statements(n, kind, model)
        g["_rows"] = _copy(_small_rows_for(n, model), g, f"_small_rows_{n}_{kind}_{model}")
        _compiled[key] = _copy(_small_kernel_py, g, f"_small_kernel_{n}_{kind}_{model}")
    return _compiled[key]


def _small_rows_for(n, model):
    """The rows function of the small-polygon kernel of ``n`` vertices in ``model``: two
    loops for a Klein polygon of up to SMALL_POLYGON_LOADED_MAX_VERTICES vertices
    (:func:`_small_rows_loaded_py`), one otherwise (:func:`_small_rows_py`)."""
    if model == "klein" and n <= SMALL_POLYGON_LOADED_MAX_VERTICES:
        return _small_rows_loaded_py
    return _small_rows_py


def _chunked_polygon_for(kind, model):
    """The compiled kernel of the windowed path, one family and model (copies of
    :func:`_small_kernel_py`, :func:`_chunk_rows_py` and the formulas for windows of
    SMALL_POLYGON_WINDOW + 2 vertices)."""
    key = ("chunked", kind, model)
    if key not in _compiled:
        n = SMALL_POLYGON_WINDOW + 2
        g = _compiled_statements(n, kind, model, window=True)
        g["_rows"] = _copy(_chunk_rows_py, g, f"_chunk_rows_{kind}_{model}")
        _compiled[key] = _copy(_small_kernel_py, g, f"_chunk_kernel_{kind}_{model}")
    return _compiled[key]


def _compiled_statements(n, kind, model, window=False):
    """The globals of a small-polygon kernel: compiled copies of the formulas for ``n``
    vertices (a window's, with ``window``), the family and model frozen."""
    g = dict(_numba_globals, **_sized(n, window), _DIM=3 if model in ("hyperboloid", "sphere") else 2)
    njit = numba_module().njit
    tag = f"{n}w" if window else n
    for name in _SMALL_FORMULAS + _SMALL_PER_KIND:
        c = types.FunctionType(globals()[name].__code__, g, name, None)
        c.__qualname__ = f"{name}_{tag}_{kind}_{model}"
        g[name] = njit(cache=True, nogil=True, inline="always", error_model="numpy")(c)
    g = _bound(g, kind, model)
    g["_coords"] = g["_small_coords"]
    return g


@contextlib.contextmanager
def _unrolled(threshold=SMALL_POLYGON_UNROLL):
    """LLVM's full unrolling allowed up to ``threshold`` (its default at -O3: 300) while the
    block is compiled: the small-polygon statements' loops over the vertices must become
    straight-line code for the loop over the points to be vectorised (without it, n = 8
    runs 10x slower).  The option is LLVM's, process-wide; it is restored after, to numba's
    -O3 default."""
    llvm = importlib.import_module("llvmlite.binding")
    llvm.set_option("", f"-unroll-threshold={threshold}")
    try:
        yield
    finally:
        llvm.set_option("", "-unroll-threshold=300")


def small_polygon_kernel(points, C, Z, S, kind, model, out):
    """:func:`polygon3_kernel` for a polygon of 4 to SMALL_POLYGON_MAX_VERTICES vertices
    (``C``: its :func:`small_polygon_constants`)."""
    n = (len(C) - _REST) // 4
    return _run_small(lambda: _small_polygon_for(n, kind, model), points, C, Z, S, kind, model, out,
                      compiling=_unrolled)


def chunked_polygon_kernel(points, C, Z, S, kind, model, out):
    """:func:`polygon3_kernel` for a polygon of more than SMALL_POLYGON_MAX_VERTICES
    vertices (``C``: its :func:`chunked_polygon_constants`)."""
    return _run_small(lambda: _chunked_polygon_for(kind, model), points, C, Z, S, kind, model, out,
                      compiling=lambda: _unrolled(SMALL_POLYGON_WINDOW_UNROLL))
