"""The hyperbolic metric of a triangle mesh, by discrete conformal vertex scaling.

For a connected orientable triangle mesh with Euler characteristic chi < 0,
``hyperbolic_metric`` finds scale factors ``u`` such that the hyperbolic
triangles with edge lengths

    2 log sinh(l_ij / 2) = lambda_ij + u_i + u_j,   lambda_ij = 2 log |V_i - V_j|,

have angle sum 2 pi at every interior vertex and pi at every boundary vertex
(a hyperbolic surface with geodesic boundary).  This is the hyperbolic case of
Springborn, Schroeder, Pinkall, *Conformal equivalence of triangle meshes*
(SIGGRAPH 2008) and of Bobenko, Pinkall, Springborn, *Discrete conformal maps
and ideal hyperbolic polyhedra* (Geom. Topol. 2015): ``u`` minimises a convex
energy (below).  Newton's method alone stalls or breaks down when triangles
degenerate on the way; as in Gillespie, Springborn, Crane, *Discrete conformal
equivalence of polyhedral surfaces* (SIGGRAPH 2021), the triangulation is
kept Delaunay for the current metric by intrinsic edge flips with the
(hyperbolic) Ptolemy relation, which keeps the whole conformal class.

Notation used below (one triangle, corners 0, 1, 2 with angles a_k opposite
the edge with log-length lt_k = lambda_k + u_i + u_j; x_k = exp(lt_k / 2) =
sinh(l_k / 2))::

    b_k = (pi + a_k - a_{k+1} - a_{k+2}) / 2
    F(lt) = sum_k [ b_k lt_k + L(a_k) + L(b_k) ] + L((pi - a_0 - a_1 - a_2) / 2)

with Lobachevsky's function L(x) = -int_0^x log|2 sin t| dt.  dF/dlt_k = b_k,
so dF/du_i = b_j + b_k = pi - a_i at the triangle's corner i.  The energy

    E(u) = sum_v (Theta_v - pi deg(v)) u_v + sum_triangles F(lt) - pi sum_edges lambda_e

(deg: number of triangles at v; the last term is constant in u but makes E
one function across Ptolemy flips, see ``_energy_terms``)
has gradient Theta_v - (angle sum at v) and a Hessian (positive definite)
with, per corner k and its opposite edge ij, w = cot(b_k) / 2 and
t = tanh^2(l_k / 2):  H_ii += w (1 + t), H_jj += w (1 + t), H_ij += w (t - 1),
the hyperbolic cotangent Laplacian plus the positive diagonal 2 w t.  (Where
the triangulation is Delaunay, cot b_k + cot b_l >= 0 on every edge, so H is
a Laplacian with non-positive off-diagonal plus a positive diagonal.)  Where a
triangle violates the triangle inequality its angles are (pi, 0, 0), the pi
opposite the long side; F is then pi * lt_long, which continues F as a C^1
convex function (the convex extension), and the triangle adds nothing to H.

Flips only where needed (``flips="auto"``, the default): plain Newton on the
input triangulation converges on most meshes (fertility, halftunnel, the
genus-2 example, a disk with two small holes: 6 iterations, no flip), and the
metric then lives on F itself.  It cannot where a triangle degenerates on the
way (beetle.off: 10 boundary "ear" triangles, each the only triangle at a
boundary vertex whose angle must reach pi): at the first such iterate, or if
it does not converge, Newton starts again with flips.

Hyperbolic Delaunay condition, flips: see ``_delaunay_kernel``.  The
flipped triangulation is carried as a face array with per-face reference
log-lengths lambda (u = 0) and half-edge twins; lambda transforms by Ptolemy,
which commutes with vertex scaling, so it is valid at every u.  Newton steps
use the Hessian of the Delaunay triangulation at the current u; each trial
point of the line search is made Delaunay before its energy is compared.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .._backends import get_backend, numba_module
from .._tolerances import (
    METRIC_ANGLE_TOL,
    METRIC_ARMIJO_C,
    METRIC_AUTO_PARDISO_MIN_SIZE,
    METRIC_CONSTANT_MODE_MAX_ITER,
    METRIC_CONSTANT_MODE_TOL,
    METRIC_DELAUNAY_TOL,
    METRIC_ENERGY_ROUNDING_TOL,
    METRIC_MAX_FLIPS_PER_FACE,
    METRIC_MAX_NEWTON_STEP,
    METRIC_MIN_STEP,
    METRIC_FACTOR_COST_IN_SOLVES,
    METRIC_PCG_COST_FRACTION,
    METRIC_PCG_MAXITER,
    METRIC_PCG_REFACTOR_FRACTION,
    METRIC_PCG_RTOL,
    METRIC_QUADRATIC_REGIME_ERR,
    METRIC_SINGULAR_ROW_TOL,
)
from ..linalg import linear_solver, resolve_solver
from ..mesh import checked_faces, checked_vertices, mesh_topology, next_half_edges
from .topology import degenerate_triangles

__all__ = ["HyperbolicMetric", "hyperbolic_metric", "hyperbolic_triangle_angles"]

_COMPILED = None      # the numba kernels once built (compiled on first use, on the numba backend)


def _compiled():
    """The metric's compiled kernels (a dict), or None on the NumPy backend (the one switch,
    :func:`hyperbary.set_backend`).  Built on first use, so importing hyperbary does not
    import numba."""
    global _COMPILED, _angle_scalar, _beta_scalar, _has_edge, _lob_scalar, _flip_edge
    if get_backend() != "numba":
        return None
    if _COMPILED is None:
        nb = numba_module()
        jit = nb.njit(cache=True, nogil=True)
        inline = nb.njit(cache=True, nogil=True, inline="always")
        # the kernels call these by their global names: bind the compiled versions first
        _angle_scalar, _lob_scalar = inline(_angle_scalar), inline(_lob_scalar)
        _beta_scalar, _has_edge = jit(_beta_scalar), jit(_has_edge)
        _flip_edge = inline(_flip_edge)
        _COMPILED = dict(lobachevsky=jit(_lobachevsky_kernel), delaunay=jit(_delaunay_kernel),
                         geometry=jit(_geometry_kernel), face_energy=jit(_face_energy_kernel))
    return _COMPILED

_PI = math.pi
_NEXT = np.array([1, 2, 0])     # ang[:, _NEXT][:, k] is the angle at corner k+1
_PREV = np.array([2, 0, 1])


@dataclass(frozen=True)
class HyperbolicMetric:
    """A hyperbolic metric with geodesic boundary on a (flipped) triangulation.

    Attributes
    ----------
    faces : (m', 3) int64
        The triangulation the metric lives on; the input faces (same rows,
        same order) when ``flips == 0``; same vertex set, oriented like them.
    lengths : (m', 3) float64
        Hyperbolic length of the edge opposite corner k, i.e. of edge
        ``(faces[:, (k+1) % 3], faces[:, (k+2) % 3])``.
    log_scale : (n,) float64
        The scale factors u (NaN at vertices no face references).
    angles : (m', 3) float64
        Hyperbolic corner angles of the triangles with ``lengths``.
    is_boundary : (n,) bool
        Whether a vertex is on the mesh boundary.
    iterations : int
        Newton iterations performed.
    angle_error : float
        Max over vertices of |angle sum - target| (2 pi inside, pi on the boundary).
    converged : bool
        ``angle_error <= tol`` and no triangle is degenerate (every angle in
        (0, pi)).  Without flips, a boundary vertex in a single triangle can
        only reach angle pi in a degenerate triangle: not converged.
    flips : int
        Edge flips performed in all (0: ``faces`` is the input).
    history : tuple of dict
        Per Newton iteration: ``angle_error`` (before the step), ``step``
        (line-search step length taken; 0: the line search failed),
        ``flips`` (flips made before the step and at the accepted point),
        ``energy`` (before the step; NaN where the trapezoid rule replaced
        it), ``factored`` (whether the Hessian was factored; else CG
        preconditioned by the last factorization solved), ``cg`` (CG steps),
        ``refused`` (flips refused so far, see ``_delaunay_kernel``),
        ``plain`` (present and True for the iterations of a first run without
        flips under ``flips="auto"`` that was given up).
    """

    faces: np.ndarray
    lengths: np.ndarray
    log_scale: np.ndarray
    angles: np.ndarray
    is_boundary: np.ndarray
    iterations: int
    angle_error: float
    converged: bool
    flips: int
    history: tuple = field(default=())


# ---------------------------------------------------------------------------
# Triangle geometry
# ---------------------------------------------------------------------------

def _angles_from_x(x):
    """Corner angles of hyperbolic triangles given x_k = sinh(l_k / 2) (..., 3).

    Half-angle form: with A, B, C the half side lengths (A opposite the corner),
    tan^2(a/2) = (cosh l_a - cosh(l_b - l_c)) / (cosh(l_b + l_c) - cosh l_a)
               = (x_a + s)(x_a - s) / ((S - x_a)(S + x_a)),
    s = sinh(C - B) = (x_c - x_b)(x_c + x_b) / (x_c y_b + x_b y_c),
    S = sinh(B + C) = x_b y_c + y_b x_c,  y = cosh = sqrt(1 + x^2):
    products and sums of positive numbers except the factors that vanish when
    the triangle degenerates, so no digits are lost elsewhere; scaled by the
    largest x, nothing overflows while x does not (lengths up to ~1400).
    Returns (angles, degenerate mask).
    """
    # Everything is scaled by the largest x of the triangle, M (xh = x / M,
    # yh = y / M), so that nothing overflows (the products are ~ x^2).
    big = x.max(axis=-1, keepdims=True)
    xh = x / big
    yh = np.hypot(1.0 / big, xh)
    xa, xb, xc = xh, xh[..., _NEXT], xh[..., _PREV]
    yb, yc = yh[..., _NEXT], yh[..., _PREV]
    Sh = xb * yc + yb * xc                       # S / M^2
    sh = (xc - xb) * (xc + xb) / (Sh * big)      # s / M
    d1, d2 = xa + sh, xa - sh                    # d1 / M, d2 / M
    d3, d4 = big * Sh - xa, big * Sh + xa        # d3 / M, d4 / M
    bad = (d1 <= 0) | (d2 <= 0) | (d3 <= 0)
    with np.errstate(invalid="ignore"):
        num = np.sqrt(np.maximum(d1, 0.0)) * np.sqrt(np.maximum(d2, 0.0))
        den = np.sqrt(np.maximum(d3, 0.0)) * np.sqrt(d4)
        ang = 2.0 * np.arctan2(num, den)
    degenerate = bad.any(axis=-1)
    if degenerate.any():
        # Convention: (pi, 0, 0) with pi opposite the longest side.
        xd = x[degenerate]
        fix = np.zeros_like(xd)
        np.put_along_axis(fix, np.argmax(xd, axis=-1)[..., None], _PI, axis=-1)
        ang[degenerate] = fix
    return ang, degenerate


def hyperbolic_triangle_angles(lengths):
    """Corner angles of hyperbolic triangles (curvature -1) from side lengths.

    Parameters
    ----------
    lengths : (..., 3) array_like
        Positive side lengths; side k is opposite corner k.

    Returns
    -------
    (..., 3) ndarray
        The angle opposite each side.  Computed from half-angle tangents with
        ``arctan2`` (never ``arccos``), accurate for tiny and for long sides.
        Where the triangle inequality fails (or holds with equality) the
        angles are the degenerate limit: pi opposite the longest side, 0 at
        the two other corners (the convention of the convex extension of the
        conformal energy).

    Examples
    --------
    >>> import numpy as np
    >>> a = hyperbolic_triangle_angles([1.0, 1.0, 1.0])
    >>> bool(np.allclose(a, a[0])) and bool(a.sum() < np.pi)
    True
    >>> hyperbolic_triangle_angles([3.0, 1.0, 1.0]).tolist()
    [3.141592653589793, 0.0, 0.0]
    """
    a = np.asarray(lengths, dtype=np.float64)
    if a.ndim < 1 or a.shape[-1] != 3:
        raise ValueError(f"lengths must have shape (..., 3); got shape {a.shape}")
    if not np.isfinite(a).all() or (a <= 0).any():
        raise ValueError("lengths must be finite and positive")
    return _angles_from_x(np.sinh(0.5 * a))[0]


# Lobachevsky's function L(x) = Cl2(2x) / 2 via the Clausen series
# Cl2(t) = t - t log|t| + sum_k |B_2k| t^(2k+1) / (2k (2k+1)!), |t| <= pi
# (the terms shrink like (t / 2pi)^2, so 30 terms reach rounding at |t| = pi).
def _clausen_coefficients(count=30):
    from fractions import Fraction
    # Bernoulli numbers B_2k by the Akiyama-Tanigawa algorithm, exactly.
    nmax = 2 * count
    a = [Fraction(0)] * (nmax + 1)
    bern = []
    for m in range(nmax + 1):
        a[m] = Fraction(1, m + 1)
        for j in range(m, 0, -1):
            a[j - 1] = j * (a[j - 1] - a[j])
        bern.append(a[0])
    return np.array([float(abs(bern[2 * k]) / (2 * k * math.factorial(2 * k + 1))) for k in range(1, count + 1)])


_CL2 = _clausen_coefficients()


def _lobachevsky_kernel(x, coef, out):
    two_pi = 2.0 * math.pi
    for idx in range(x.shape[0]):
        t = 2.0 * x[idx]
        t = t - two_pi * math.floor(t / two_pi + 0.5)     # Cl2 is odd and 2 pi periodic
        if t == 0.0:
            out[idx] = 0.0
            continue
        t2 = t * t
        acc = 0.0
        for c in range(coef.shape[0] - 1, -1, -1):
            acc = acc * t2 + coef[c]
        out[idx] = 0.5 * (t - t * math.log(abs(t)) + acc * t2 * t)


def _lobachevsky_numpy(x, coef, out):
    t = 2.0 * x
    t = t - 2.0 * _PI * np.floor(t / (2.0 * _PI) + 0.5)
    t2 = t * t
    acc = np.zeros_like(t)
    for c in coef[::-1]:
        acc = acc * t2 + c
    safe = np.where(t == 0.0, 1.0, t)
    out[:] = np.where(t == 0.0, 0.0, 0.5 * (t - t * np.log(np.abs(safe)) + acc * t2 * t))


def _lobachevsky(x):
    """Lobachevsky's function L(x) = -int_0^x log|2 sin t| dt, elementwise."""
    x = np.asarray(x, dtype=np.float64)
    flat = np.ascontiguousarray(x).ravel()
    out = np.empty_like(flat)
    k = _compiled()
    (k["lobachevsky"] if k else _lobachevsky_numpy)(flat, _CL2, out)
    return out.reshape(x.shape)


# ---------------------------------------------------------------------------
# Combinatorics
# ---------------------------------------------------------------------------

def _opposite_twins(twin):
    """The twin table of :func:`hyperbary.mesh.mesh_topology` (half-edge
    ``3 f + c`` from corner c to c + 1) in this module's convention: half-edge
    ``3 f + k`` is the edge opposite corner k, i.e. mesh half-edge
    ``next(3 f + k)``, and mesh half-edge ``3 g + c`` is ``next(next(3 g + c))`` here."""
    nxt = next_half_edges(len(twin) // 3)
    t = twin[nxt]
    return np.where(t >= 0, nxt[nxt[np.maximum(t, 0)]], -1)


def _twins(faces, n):
    """Twins (3m,) int64 (-1: boundary) of half-edge h = 3 f + k, the edge
    opposite corner k of face f, directed faces[f, k+1] -> faces[f, k+2];
    ValueError where an edge or vertex is not manifold or the faces are not
    consistently oriented."""
    topo = mesh_topology(faces, n)
    topo.raise_if_not_manifold("surface")
    return _opposite_twins(topo.twin)


# ---------------------------------------------------------------------------
# Delaunay flips (scalar kernel; compiled with numba when present)
# ---------------------------------------------------------------------------

def _angle_scalar(xa, xb, xc):
    """One corner angle from x = sinh(l/2) of its opposite and adjacent sides
    (as ``_angles_from_x``, scaled by the largest x); -1 when the triangle is
    degenerate."""
    big = max(xa, xb, xc)
    xa = xa / big
    xb = xb / big
    xc = xc / big
    inv = 1.0 / big
    yb = math.hypot(inv, xb)
    yc = math.hypot(inv, xc)
    S = xb * yc + yb * xc
    s = (xc - xb) * (xc + xb) / (S * big)
    d1 = xa + s
    d2 = xa - s
    d3 = big * S - xa
    if d1 <= 0.0 or d2 <= 0.0 or d3 <= 0.0:
        return -1.0
    return 2.0 * math.atan2(math.sqrt(d1) * math.sqrt(d2), math.sqrt(d3) * math.sqrt(big * S + xa))


def _beta_scalar(lt0, lt1, lt2):
    """b_0 = (pi + a_0 - a_1 - a_2) / 2 of the triangle with log-lengths lt
    (lt0 opposite corner 0).  Degenerate triangles: b = pi for the longest
    side's corner, 0 for the others."""
    x0 = math.exp(0.5 * lt0)
    x1 = math.exp(0.5 * lt1)
    x2 = math.exp(0.5 * lt2)
    a0 = _angle_scalar(x0, x1, x2)
    a1 = _angle_scalar(x1, x2, x0)
    a2 = _angle_scalar(x2, x0, x1)
    if a0 < 0.0 or a1 < 0.0 or a2 < 0.0:
        if x0 >= x1 and x0 >= x2:
            return _PI
        return 0.0
    return 0.5 * (_PI + a0 - a1 - a2)


def _has_edge(faces, twin, f0, c0, target):
    """Whether vertex faces[f0, c0] has an edge to ``target`` (one-ring walk)."""
    for direction in range(2):
        f = f0
        c = c0
        for _ in range(100000):
            if faces[f, (c + 1) % 3] == target or faces[f, (c + 2) % 3] == target:
                return True
            if direction == 0:
                h = twin[3 * f + (c + 2) % 3]      # edge v -> faces[f, c+1]
                if h < 0:
                    break
                f = h // 3
                c = (h % 3 + 2) % 3
            else:
                h = twin[3 * f + (c + 1) % 3]      # edge faces[f, c+2] -> v
                if h < 0:
                    break
                f = h // 3
                c = (h % 3 + 1) % 3
            if f == f0 and c == c0:
                return False
    return False


def _flip_edge(faces, lam, twin, degree, queue, inqueue, head, count, f, g, vi, vj, vk, vl,
               l_ij, l_jk, l_ki, l_il, l_lj, t_jk, t_ki, t_il, t_lj):
    """Flip edge ij of faces f = (i, j, k) and g = (j, i, l) to kl, in place; return the queue's
    new length.  Shared by the hyperbolic and the Euclidean Delaunay flips: Ptolemy's relation
    has the same form in both log-length coordinates (lambda = 2 log sinh(l/2) here, 2 log l
    there), and so has the rewrite of faces, twins and degrees."""
    # Ptolemy, in logs: lambda_kl = 2 logaddexp((l_ki + l_lj)/2, (l_il + l_jk)/2) - l_ij.
    p = 0.5 * (l_ki + l_lj)
    q = 0.5 * (l_il + l_jk)
    mx = p if p > q else q
    l_kl = 2.0 * (mx + math.log(math.exp(p - mx) + math.exp(q - mx))) - l_ij
    # f <- (k, i, l), g <- (l, j, k); see the module docstring for the half-edge convention.
    faces[f, 0] = vk
    faces[f, 1] = vi
    faces[f, 2] = vl
    lam[f, 0] = l_il
    lam[f, 1] = l_kl
    lam[f, 2] = l_ki
    faces[g, 0] = vl
    faces[g, 1] = vj
    faces[g, 2] = vk
    lam[g, 0] = l_jk
    lam[g, 1] = l_kl
    lam[g, 2] = l_lj
    twin[3 * f] = t_il
    twin[3 * f + 1] = 3 * g + 1
    twin[3 * f + 2] = t_ki
    twin[3 * g] = t_jk
    twin[3 * g + 1] = 3 * f + 1
    twin[3 * g + 2] = t_lj
    if t_il >= 0:
        twin[t_il] = 3 * f
    if t_ki >= 0:
        twin[t_ki] = 3 * f + 2
    if t_jk >= 0:
        twin[t_jk] = 3 * g
    if t_lj >= 0:
        twin[t_lj] = 3 * g + 2
    degree[vi] -= 1
    degree[vj] -= 1
    degree[vk] += 1
    degree[vl] += 1
    # The quad's four sides may now fail the condition.
    m3 = twin.shape[0]
    for hh in (3 * f, 3 * f + 2, 3 * g, 3 * g + 2):
        if twin[hh] >= 0 and not inqueue[hh] and not inqueue[twin[hh]]:
            inqueue[hh] = True
            queue[(head + count) % m3] = hh
            count += 1
    return count


def _delaunay_kernel(faces, lam, twin, u, degree, boundary, queue, inqueue, qlen, tol, max_flips):
    """Flip queued edges until every queued edge is Delaunay.

    Hyperbolic Delaunay condition for the edge ij between triangles ijk and
    jil: the quadrilateral's angles at k and l sum to at most the four angles
    at i and j, a_k + a_l <= a_i + a_j + a'_i + a'_j (the circumscribed circle,
    horocycle or hypercycle of ijk does not contain l), i.e.
    b_k + b_l <= pi with b = (pi + a_opp - a_adj - a_adj') / 2; it is the
    condition cot b_k + cot b_l >= 0 on the Hessian's edge weight.  The flip
    replaces ij by kl with the Ptolemy relation in lambda (vertex scaling
    multiplies both sides by the same factor, so it holds at any u):
    x_kl x_ij = x_ki x_lj + x_il x_jk, x = exp(lambda / 2).

    Refused (left as they are, counted): flips whose quad is glued to itself,
    whose new edge k-l would be a loop (k == l) or would duplicate an existing
    edge k-l, and flips that would leave a boundary vertex in a single
    triangle (its angle could then reach the target pi only by degenerating)
    or an interior vertex in two.  ``degree`` (faces per vertex) is kept up
    to date.  Returns (flips, refused).
    """
    m3 = twin.shape[0]
    flips = 0
    refused = 0
    head = 0
    count = qlen
    while count > 0:
        h = queue[head]
        head = (head + 1) % m3
        count -= 1
        inqueue[h] = False
        t = twin[h]
        if t < 0:
            continue
        f = h // 3
        k = h % 3
        g = t // 3
        kk = t % 3
        k1 = (k + 1) % 3
        k2 = (k + 2) % 3
        kk1 = (kk + 1) % 3
        kk2 = (kk + 2) % 3
        vi = faces[f, k1]
        vj = faces[f, k2]
        vk = faces[f, k]
        vl = faces[g, kk]
        ui = u[vi]
        uj = u[vj]
        uk = u[vk]
        ul = u[vl]
        l_ij = lam[f, k]
        l_jk = lam[f, k1]
        l_ki = lam[f, k2]
        l_il = lam[g, kk1]
        l_lj = lam[g, kk2]
        bk = _beta_scalar(l_ij + ui + uj, l_jk + uj + uk, l_ki + uk + ui)
        bl = _beta_scalar(l_ij + ui + uj, l_il + ui + ul, l_lj + ul + uj)
        if bk + bl <= _PI + tol:
            continue
        t_ki = twin[3 * f + k2]
        t_jk = twin[3 * f + k1]
        t_il = twin[3 * g + kk1]
        t_lj = twin[3 * g + kk2]
        if (degree[vi] <= (2 if boundary[vi] else 3) or degree[vj] <= (2 if boundary[vj] else 3)
                or f == g or vk == vl or (t_ki >= 0 and (t_ki // 3 == f or t_ki // 3 == g))
                or (t_jk >= 0 and (t_jk // 3 == f or t_jk // 3 == g))
                or (t_il >= 0 and (t_il // 3 == f or t_il // 3 == g))
                or (t_lj >= 0 and (t_lj // 3 == f or t_lj // 3 == g))
                or _has_edge(faces, twin, f, k, vl)):
            refused += 1
            continue
        if flips >= max_flips:
            refused += 1
            break
        count = _flip_edge(faces, lam, twin, degree, queue, inqueue, head, count, f, g, vi, vj, vk, vl,
                           l_ij, l_jk, l_ki, l_il, l_lj, t_jk, t_ki, t_il, t_lj)
        flips += 1
    return flips, refused



def _lob_scalar(x, coef):
    t = 2.0 * x
    t = t - 2.0 * math.pi * math.floor(t / (2.0 * math.pi) + 0.5)
    if t == 0.0:
        return 0.0
    t2 = t * t
    acc = 0.0
    for c in range(coef.shape[0] - 1, -1, -1):
        acc = acc * t2 + coef[c]
    return 0.5 * (t - t * math.log(abs(t)) + acc * t2 * t)


def _geometry_kernel(faces, lam, u, lt, x, ang, deg):
    """Per face: log-lengths, x = exp(lt / 2), angles, degeneracy (one pass;
    the same formulas as ``_angles_from_x``)."""
    for f in range(faces.shape[0]):
        v0 = faces[f, 0]
        v1 = faces[f, 1]
        v2 = faces[f, 2]
        l0 = lam[f, 0] + u[v1] + u[v2]
        l1 = lam[f, 1] + u[v2] + u[v0]
        l2 = lam[f, 2] + u[v0] + u[v1]
        lt[f, 0] = l0
        lt[f, 1] = l1
        lt[f, 2] = l2
        x0 = math.exp(0.5 * l0)
        x1 = math.exp(0.5 * l1)
        x2 = math.exp(0.5 * l2)
        x[f, 0] = x0
        x[f, 1] = x1
        x[f, 2] = x2
        a0 = _angle_scalar(x0, x1, x2)
        a1 = _angle_scalar(x1, x2, x0)
        a2 = _angle_scalar(x2, x0, x1)
        if a0 < 0.0 or a1 < 0.0 or a2 < 0.0:
            deg[f] = True
            a0 = 0.0
            a1 = 0.0
            a2 = 0.0
            if x0 >= x1 and x0 >= x2:
                a0 = math.pi
            elif x1 >= x2:
                a1 = math.pi
            else:
                a2 = math.pi
        else:
            deg[f] = False
        ang[f, 0] = a0
        ang[f, 1] = a1
        ang[f, 2] = a2


def _face_energy_kernel(lt, ang, lam, twin, coef):
    """Sum over faces of F(lt) - pi * (edge share) * lambda, and of |terms|."""
    e = 0.0
    scale = 0.0
    for f in range(lt.shape[0]):
        a0 = ang[f, 0]
        a1 = ang[f, 1]
        a2 = ang[f, 2]
        t = _lob_scalar(0.5 * (math.pi - a0 - a1 - a2), coef)
        e += t
        scale += abs(t)
        for k in range(3):
            ak = ang[f, k]
            bk = 0.5 * (math.pi + ak - ang[f, (k + 1) % 3] - ang[f, (k + 2) % 3])
            t1 = bk * lt[f, k]
            t2 = _lob_scalar(ak, coef) + _lob_scalar(bk, coef)
            share = 1.0 if twin[3 * f + k] < 0 else 0.5
            t3 = -math.pi * share * lam[f, k]
            e += t1 + t2 + t3
            scale += abs(t1) + abs(t2) + abs(t3)
    return e, scale



class _Triangulation:
    """Mutable flipped triangulation: faces (m, 3), reference log-lengths lam
    (m, 3) (u = 0; lam[f, k] belongs to the edge opposite corner k), twins."""

    def __init__(self, faces, lam, twin, n, boundary):
        self.faces = faces
        self.lam = lam
        self.twin = twin
        self.boundary = boundary
        self.degree = np.bincount(faces.ravel(), minlength=n).astype(np.int64)
        self.flips = 0
        self.refused = 0
        self.pattern = None          # Hessian structure (_hessian_pattern), until a flip

    def copy(self):
        t = _Triangulation.__new__(_Triangulation)
        t.faces, t.lam, t.twin = self.faces.copy(), self.lam.copy(), self.twin.copy()
        t.boundary, t.degree, t.pattern = self.boundary, self.degree.copy(), self.pattern
        t.flips, t.refused = self.flips, self.refused
        return t

    def log_lengths(self, u):
        f = self.faces
        return self.lam + u[f[..., _NEXT]] + u[f[..., _PREV]]

    def geometry(self, u):
        """(lt, x, angles, degenerate) of the metric at u."""
        k = _compiled()
        if k:
            m = len(self.faces)
            lt, x, ang = np.empty((m, 3)), np.empty((m, 3)), np.empty((m, 3))
            degenerate = np.empty(m, dtype=np.bool_)
            k["geometry"](self.faces, self.lam, u, lt, x, ang, degenerate)
            return lt, x, ang, degenerate
        lt = self.log_lengths(u)
        x = np.exp(0.5 * lt)
        ang, degenerate = _angles_from_x(x)
        return lt, x, ang, degenerate

    def make_delaunay(self, u, ang=None):
        """Flip to the Delaunay triangulation of the metric at u; returns the
        number of flips.  Candidates are found vectorized; the kernel flips
        them and re-examines the neighbours of each flip."""
        if ang is None:
            ang = self.geometry(u)[2]
        beta = 0.5 * (_PI + ang - ang[..., _NEXT] - ang[..., _PREV]).ravel()
        h = np.arange(len(self.twin))
        t = self.twin
        cand = np.flatnonzero((t > h) & (beta + beta[np.maximum(t, 0)] > _PI + METRIC_DELAUNAY_TOL))
        if len(cand) == 0:
            return 0
        queue = np.zeros(len(t), dtype=np.int64)
        queue[:len(cand)] = cand
        inqueue = np.zeros(len(t), dtype=np.bool_)
        inqueue[cand] = True
        max_flips = METRIC_MAX_FLIPS_PER_FACE * len(self.faces)
        k = _compiled()
        flips, refused = (k["delaunay"] if k else _delaunay_kernel)(
            self.faces, self.lam, self.twin, u, self.degree, self.boundary, queue, inqueue, len(cand),
            METRIC_DELAUNAY_TOL, max_flips)
        self.flips += int(flips)
        self.refused += int(refused)
        if flips:
            self.pattern = None
        return int(flips)


# ---------------------------------------------------------------------------
# Energy, gradient, Hessian
# ---------------------------------------------------------------------------

def _energy_terms(tri, u, theta, geometry=None):
    """E(u) and the sum of |terms| (a scale for its rounding error).

    E = sum_v (Theta_v - pi deg(v)) u_v + sum_t F(lt_t) - pi sum_edges lambda_e.
    The last (u-independent) term makes E the same function on every
    triangulation linked by Ptolemy flips: at a co-circular quad, where the
    flip does not change the metric, sum_t F - pi deg.u changes by exactly
    pi (lambda_ij - lambda_kl) (checked in the tests).  So the energy is
    continuous along a path on which the Delaunay triangulation changes, and
    the line search can compare values across flips.
    """
    lt, _, ang, _ = tri.geometry(u) if geometry is None else geometry
    vert = (theta - _PI * tri.degree) * u
    k = _compiled()
    if k:
        e, scale = k["face_energy"](lt, ang, tri.lam, tri.twin, _CL2)
        return float(e + vert.sum()), float(scale + np.abs(vert).sum())
    beta = 0.5 * (_PI + ang - ang[:, _NEXT] - ang[:, _PREV])
    lin = beta * lt
    lob = _lobachevsky(ang) + _lobachevsky(beta)
    lob_face = _lobachevsky(0.5 * (_PI - ang.sum(axis=1)))
    edge = -_PI * np.where(tri.twin.reshape(-1, 3) < 0, 1.0, 0.5) * tri.lam
    e = vert.sum() + lin.sum() + lob.sum() + lob_face.sum() + edge.sum()
    scale = (np.abs(vert).sum() + np.abs(lin).sum() + np.abs(lob).sum() + np.abs(lob_face).sum()
             + np.abs(edge).sum())
    return float(e), float(scale)


def _gradient(tri, ang, theta, n):
    return theta - np.bincount(tri.faces.ravel(), weights=ang.ravel(), minlength=n)


def _hessian_pattern(faces, twin, n):
    """CSC structure of the Hessian of a triangulation, from its edges (the
    half-edge twins say which corners share one): (indices, indptr, edge of
    each corner, edge end points, positions of the diagonal and of both
    off-diagonal entries of every edge in the data array)."""
    h = np.arange(len(twin))
    rep = np.flatnonzero((twin < 0) | (twin > h))          # one half-edge per edge
    pos = np.empty(len(twin), dtype=np.int64)
    pos[rep] = np.arange(len(rep))
    edge_of = pos[np.where(twin < 0, h, np.minimum(h, twin))]
    fi, ki = rep // 3, rep % 3
    ei = faces[fi, (ki + 1) % 3]
    ej = faces[fi, (ki + 2) % 3]
    v = np.arange(n)
    rows = np.concatenate([v, ei, ej])
    cols = np.concatenate([v, ej, ei])
    order = np.argsort(cols * np.int64(n) + rows, kind="stable")   # column-major
    where = np.empty(len(order), dtype=np.int64)
    where[order] = np.arange(len(order))
    E = len(rep)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(cols, minlength=n), out=indptr[1:])
    return dict(indices=rows[order].astype(np.int32), indptr=indptr.astype(np.int32), edge_of=edge_of,
                n_edges=E, diag=where[:n], upper=where[n:n + E], lower=where[n + E:])


def _hessian(tri, x, ang, degenerate, n):
    """Sparse Hessian (module docstring) assembled from flat per-corner arrays
    into the CSC structure of the triangulation (kept until the next flip)."""
    if tri.pattern is None:
        tri.pattern = _hessian_pattern(tri.faces, tri.twin, n)
    p = tri.pattern
    # w = cot(b_k) / 2, cot b_k = tan((a_{k+1} + a_{k+2} - a_k) / 2); degenerate triangles add nothing.
    w = 0.5 * np.tan(0.5 * (ang[..., _NEXT] + ang[..., _PREV] - ang))
    w[degenerate] = 0.0
    r = x / np.hypot(1.0, x)
    tt = r * r                                      # tanh^2(l/2) = x^2 / (1 + x^2)
    d = (w * (1.0 + tt)).ravel()
    o = (w * (tt - 1.0)).ravel()
    f = tri.faces
    data = np.empty(n + 2 * p["n_edges"])
    data[p["diag"]] = (np.bincount(f[..., _NEXT].ravel(), weights=d, minlength=n)
                       + np.bincount(f[..., _PREV].ravel(), weights=d, minlength=n))
    off = np.bincount(p["edge_of"], weights=o, minlength=p["n_edges"])
    data[p["upper"]] = off
    data[p["lower"]] = off
    return sp.csc_matrix((data, p["indices"], p["indptr"]), shape=(n, n))


def _solver(size):
    """PARDISO (optional pypardiso) for large systems where it works, else SuperLU."""
    return resolve_solver("auto", size, pardiso_from=METRIC_AUTO_PARDISO_MIN_SIZE)


class _Factor:
    """A factorization of the (symmetric positive definite) Hessian by the
    shared linear solvers (:mod:`hyperbary.linalg`, ``spd=True``)."""

    def __init__(self, H, which):
        self._solver = linear_solver(which, H, spd=True)
        self._which = which

    def cg_budget(self):
        """How many preconditioned CG steps cost less than a new factorization
        (a fixed cost model, METRIC_FACTOR_COST_IN_SOLVES: no timing, so runs are reproducible)."""
        cost = METRIC_FACTOR_COST_IN_SOLVES.get(self._which, min(METRIC_FACTOR_COST_IN_SOLVES.values()))
        return int(min(METRIC_PCG_MAXITER, METRIC_PCG_COST_FRACTION * cost))

    def solve(self, b):
        return self._solver.solve(b)

    def release(self):
        self._solver.release()


def _pcg(H, b, factor, rtol, maxiter):
    """Conjugate gradients on H x = b preconditioned by ``factor``; (x, steps),
    x None when the relative residual did not reach ``rtol`` in ``maxiter``."""
    bnorm = np.linalg.norm(b)
    if bnorm == 0:
        return np.zeros_like(b), 0
    x = factor.solve(b)
    r = b - H @ x
    z = factor.solve(r)
    p = z.copy()
    rz = r @ z
    for k in range(maxiter + 1):
        if np.linalg.norm(r) <= rtol * bnorm:
            return x, k
        if k == maxiter:
            break
        Hp = H @ p
        pHp = p @ Hp
        if not pHp > 0:
            break
        a = rz / pHp
        x += a * p
        r -= a * Hp
        z = factor.solve(r)
        rz, rz_old = r @ z, rz
        p = z + (rz / rz_old) * p
    return None, maxiter


# ---------------------------------------------------------------------------
# Driver
# ---------------------------------------------------------------------------

def _check_input(V, F):
    """(V, F, lambda = log |e|^2 per edge opposite each corner, topology of F)."""
    Va = checked_vertices(V)
    if np.shape(V)[-1] != 3:
        # a planar (n, 2) mesh is no surface in space: say so rather than lift it
        raise ValueError(f"V must have shape (n, 3); got shape {np.shape(V)}")
    n = len(Va)
    Fa = checked_faces(F, n)
    l2, small = degenerate_triangles(Va, Fa)
    if (l2 == 0).any():
        f = int(np.argmax((l2 == 0).any(axis=1)))
        raise ValueError(f"F[{f}] = {Fa[f].tolist()} has a zero-length edge (coincident vertices); "
                         "the log-lengths need positive lengths")
    if small.any():
        f = int(np.argmax(small))
        raise ValueError(f"F[{f}] = {Fa[f].tolist()} is a degenerate triangle (zero area); "
                         "every input triangle must satisfy the triangle inequality strictly")
    topo = mesh_topology(Fa, n)
    topo.raise_if_not_manifold("surface")
    return Va, Fa, np.log(l2), topo          # lambda = 2 log |e| = log |e|^2


def _fit_constant_mode(tri, u, theta, used, chi):
    """u + c with c solving sum(gradient) = 0 (the total area is -2 pi chi),
    by Newton on c; d^2E/dc^2 = sum_corners cot(b_k) tanh^2(l_k/2) is summed
    directly, accurate even when the Hessian's constant mode drowns in
    rounding (all triangles tiny).  Steps are capped at METRIC_MAX_NEWTON_STEP."""
    n = len(u)
    target = METRIC_CONSTANT_MODE_TOL * 2.0 * _PI * abs(chi)
    for _ in range(METRIC_CONSTANT_MODE_MAX_ITER):
        with np.errstate(over="ignore", invalid="ignore"):
            lt, x, ang, degenerate = tri.geometry(u)
        if not np.isfinite(ang).all():
            break
        slope = float(_gradient(tri, ang, theta, n)[used].sum())
        if abs(slope) <= target:
            break
        w = np.tan(0.5 * (ang[..., _NEXT] + ang[..., _PREV] - ang))
        w[degenerate] = 0.0
        r = x / np.hypot(1.0, x)
        curv = 2.0 * float((w * r * r).sum())         # = 1^T H 1
        step = -slope / curv if curv > 0 else np.inf
        step = float(np.clip(step, -METRIC_MAX_NEWTON_STEP, METRIC_MAX_NEWTON_STEP))
        u = u + np.where(used, step, 0.0)
    return u


def _newton(tri, u, theta, used, tol, max_iter, flips, which, made, give_up_degenerate=False):
    """Newton's method with line search from u on ``tri`` (flipped to stay
    Delaunay when ``flips``); ``give_up_degenerate``: stop at the first
    iterate with a degenerate triangle; ``made``: a list that holds the last
    factorization (the caller releases it).  Returns (tri, u, geometry,
    iterations, angle error, converged, history)."""
    n = len(u)
    n_used = int(used.sum())
    history = []
    it = 0
    converged = False
    err = np.inf
    free = np.flatnonzero(used)
    factor = None
    stale = False
    geom = tri.geometry(u)
    energy = None            # (E, scale) at u on tri, once known
    while True:
        nflip = 0
        if flips:
            nflip = tri.make_delaunay(u, geom[2])
            if nflip:
                geom = tri.geometry(u)
                energy = None
        lt, x, ang, degenerate = geom
        g = _gradient(tri, ang, theta, n)
        err = float(np.abs(g[used]).max())
        if give_up_degenerate and degenerate.any():
            # flips="auto": a triangle degenerated without flips (the energy is
            # on its flat extension there): the caller redoes it with flips.
            break
        if err <= tol:
            # Degenerate triangles left at the target (a boundary vertex in a
            # single triangle without flips): no step can repair them.
            converged = not degenerate.any()
            break
        if it >= max_iter:
            break
        it += 1
        H = _hessian(tri, x, ang, degenerate, n)
        if n_used < n:
            H = H[free][:, free]
        diag = H.diagonal()
        weak = diag <= METRIC_SINGULAR_ROW_TOL * diag.max()
        if weak.any():
            # Every triangle at these vertices is degenerate, where the extended
            # energy is flat: a positive proxy makes the system solvable (the
            # line search keeps the step a descent step).
            H = H + sp.diags(np.where(weak, diag.mean(), 0.0), format="csc")
        rhs = -g[free]
        sol, cg_iters = None, 0
        if factor is not None and factor.cg_budget() >= 2:
            # Inexact Newton: the last factorization preconditions CG on the
            # new Hessian (on a 72k-vertex mesh, factoring costs ~40 SuperLU
            # or ~15 PARDISO triangular solves).
            # Relative residual eta: ~err keeps the convergence quadratic, ~tol/err
            # suffices for the last step (the next error is about eta * err).
            eta = min(METRIC_PCG_RTOL, 0.1 * max(err, tol / err))
            budget = factor.cg_budget()
            sol, cg_iters = _pcg(H, rhs, factor, eta, budget)
        refactored = sol is None
        if not refactored and cg_iters > METRIC_PCG_REFACTOR_FRACTION * budget:
            stale = True         # good enough now, but factor the next Hessian anew
        if refactored:
            factor = _Factor(H, which)
            made[:] = [factor]           # only the last is kept (for its release)
            sol = factor.solve(rhs)
        d = np.zeros(n)
        d[free] = sol
        big_step = np.abs(d).max()
        if big_step > METRIC_MAX_NEWTON_STEP:
            # Far from the solution (e.g. all lengths tiny: the Hessian is then
            # nearly singular along constants) the Newton step can be huge.
            d *= METRIC_MAX_NEWTON_STEP / big_step
        if not np.isfinite(d).all():
            history.append(dict(angle_error=err, step=0.0, flips=nflip, energy=np.nan,
                                factored=refactored, cg=cg_iters, refused=tri.refused))
            break
        # Near the solution E is quadratic to rounding along the step: the
        # trapezoid rule on E' decides the step and E itself is not evaluated.
        quadratic = err <= METRIC_QUADRATIC_REGIME_ERR
        if quadratic:
            e0, scale0 = energy if energy is not None else (np.nan, np.nan)
        else:
            e0, scale0 = energy if energy is not None else _energy_terms(tri, u, theta, geom)
        slope = float(g @ d)
        if not slope < 0:
            # Rounding made H indefinite (nearly singular along constants when
            # all triangles are tiny): fall back to steepest descent.
            d = -g * (METRIC_MAX_NEWTON_STEP / max(np.abs(g).max(), 1e-300) if np.abs(g).max() > METRIC_MAX_NEWTON_STEP else 1.0)
            slope = float(g @ d)
            factor = None
        step = 1.0
        ok = False
        while step >= METRIC_MIN_STEP:
            u1 = u + step * d
            # The energy at u1 is the one of the Delaunay triangulation there.
            tri1 = tri.copy() if flips else tri
            with np.errstate(over="ignore", invalid="ignore"):   # a too long step: rejected below
                geom1 = tri1.geometry(u1)
                finite = np.isfinite(geom1[1]).all()
                if finite and flips and tri1.make_delaunay(u1, geom1[2]):
                    geom1 = tri1.geometry(u1)
                if quadratic:
                    e1, scale1 = (np.nan, np.nan) if finite else (np.inf, np.inf)
                else:
                    e1, scale1 = _energy_terms(tri1, u1, theta, geom1) if finite else (np.inf, np.inf)
            de = e1 - e0
            if finite and (quadratic or abs(de) <= METRIC_ENERGY_ROUNDING_TOL * max(scale0, scale1)):
                # Energy differences are lost in rounding: use the trapezoid rule
                # on the directional derivative (exact for a quadratic).
                g1 = _gradient(tri1, geom1[2], theta, n)
                de = 0.5 * step * (slope + float(g1 @ d))
            if np.isfinite(de) and de <= METRIC_ARMIJO_C * step * slope:
                ok = True
                break
            # Minimiser of the quadratic through E(0), E'(0), E(step), kept in
            # [0.1, 0.5] * step (plain halving where E(step) is not finite).
            curvature = de - slope * step
            shrink = -0.5 * slope * step / curvature if np.isfinite(de) and curvature > 0 else 0.5
            step *= min(0.5, max(0.1, shrink))
        history.append(dict(angle_error=err, step=step if ok else 0.0,
                            flips=nflip + ((tri1.flips - tri.flips) if ok else 0), energy=e0,
                            factored=refactored, cg=cg_iters, refused=tri1.refused if ok else tri.refused))
        if not ok:
            break
        if step < 1.0 or stale:
            factor = None        # the next Hessian differs too much from the factored one
        stale = False
        u, tri, geom = u1, tri1, geom1
        energy = (e1, scale1) if np.isfinite(e1) else None

    return tri, u, geom, it, err, converged, history


def hyperbolic_metric(V, F, *, tol=METRIC_ANGLE_TOL, max_iter=200, initial=None, flips="auto"):
    """The discretely conformal hyperbolic metric with geodesic boundary.

    Newton's method with backtracking (Armijo) line search on the convex
    energy of the module docstring.  By default (``flips="auto"``) on the
    triangulation F itself; where that fails -- a triangle degenerates (e.g. a
    boundary vertex in a single triangle, which reaches the angle pi only by
    degenerating), or Newton does not converge -- it starts again with the
    triangulation kept Delaunay for the current metric (Ptolemy flips) before
    every step.

    Parameters
    ----------
    V : (n, 3) array_like of float
        Vertex positions (only the edge lengths are used).
    F : (m, 3) array_like of int
        Faces of a connected, oriented manifold mesh with Euler
        characteristic < 0 (closed genus >= 2, or with boundary).
    tol : float
        Stop when max |angle sum - target| <= tol (radians).
    max_iter : int
        Maximal number of Newton iterations.
    initial : (n,) array_like, optional
        Starting scale factors u; default: the constant u for which the
        mesh's triangles, taken as small hyperbolic triangles, have total
        area -2 pi chi.
    flips : {"auto", True, False}
        ``True``: keep the triangulation Delaunay by intrinsic flips from the
        start (needed where triangles degenerate on the way); ``False``:
        plain Newton on F; ``"auto"``: plain Newton on F, and flips only if
        that does not converge to a metric without degenerate triangles
        (the iterations of both runs are counted).

    Returns
    -------
    HyperbolicMetric
        ``converged`` is False when ``max_iter`` was reached (or the line
        search could not decrease the energy) first.

    Examples
    --------
    A disk with two holes (a pair of pants, chi = -1):

    >>> import numpy as np
    >>> from hyperbary.surface.examples import disk_with_holes
    >>> V, F = disk_with_holes(radius=0.05, h=0.15, ring_points=10)
    >>> res = hyperbolic_metric(V, F)
    >>> bool(res.converged), bool(res.angle_error < 1e-10)
    (True, True)
    >>> area = (np.pi - res.angles.sum(axis=1)).sum()     # Gauss-Bonnet: -2 pi chi
    >>> bool(abs(area - 2 * np.pi) < 1e-8)
    True
    """
    if not (flips == "auto" or isinstance(flips, (bool, np.bool_))):
        raise ValueError(f"flips must be 'auto', True or False; got {flips!r}")
    Va, Fa, l2log, topo = _check_input(V, F)
    n, m = len(Va), len(Fa)
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not tol > 0:
        raise ValueError(f"tol must be a positive number; got {tol!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 0:
        raise ValueError(f"max_iter must be a non-negative integer; got {max_iter!r}")
    twin = _opposite_twins(topo.twin)
    used = topo.referenced
    n_used = int(used.sum())
    chi = topo.euler_characteristic
    if chi >= 0:
        raise ValueError(f"the mesh must have Euler characteristic < 0 (genus >= 2, or with boundary and "
                         f"not a disk or annulus) for a hyperbolic metric; got chi = {chi}")
    if topo.n_components != 1:
        raise ValueError(f"the mesh must be connected; F has {topo.n_components} components")
    boundary = np.zeros(n, dtype=bool)
    for loop in topo.boundary_loops:
        boundary[loop] = True
    theta = np.where(boundary, _PI, 2.0 * _PI)
    theta[~used] = 0.0

    if initial is None:
        e = Va[Fa[..., _PREV]] - Va[Fa[..., _NEXT]]
        area = 0.5 * np.linalg.norm(np.cross(e[:, 0], e[:, 1]), axis=1).sum()
        # sinh(l/2) = |e| exp(u): small triangles have hyperbolic area ~ 4 exp(2u) * Euclidean area.
        u = np.full(n, 0.5 * math.log(-2.0 * _PI * chi / (4.0 * area)))
    else:
        u = np.asarray(initial, dtype=np.float64)
        if u.shape != (n,):
            raise ValueError(f"initial must have shape ({n},) (one scale factor per vertex); got shape {u.shape}")
        if not np.isfinite(u[used]).all():
            raise ValueError("initial contains NaN or infinite values at referenced vertices")
        u = u.copy()
    u[~used] = 0.0

    tri = _Triangulation(Fa.copy(), l2log, twin, n, boundary)
    which = _solver(n_used)
    u = _fit_constant_mode(tri, u, theta, used, chi)
    made = []
    try:
        if flips == "auto":
            # Plain Newton on F first (the layout then lives on F itself); flips
            # only where a triangle degenerates or Newton does not converge.
            plain = _newton(tri.copy(), u, theta, used, tol, max_iter, False, which, made, give_up_degenerate=True)
            if plain[5] or plain[3] >= max_iter:
                result, first = plain, ()          # converged, or no iterations left to redo it
            else:
                # From the start again, not from the last u of the failed run: it
                # is next to a degenerate configuration (beetle: 13 iterations
                # from the start, 15 from the u after one plain step).
                result = _newton(tri, u, theta, used, tol, max(0, max_iter - plain[3]), True, which, made)
                first = plain
        else:
            result, first = _newton(tri, u, theta, used, tol, max_iter, bool(flips), which, made), ()
    finally:
        if made:
            made[-1].release()       # PARDISO keeps the last factors otherwise (one instance per process)
    tri, u, geom, it, err, converged, history = result
    if first:
        it += first[3]
        history = [dict(h, flips=0, plain=True) for h in first[6]] + history
    lt, x, ang, degenerate = geom           # always the metric of (tri, u) here
    log_scale = u.copy()
    log_scale[~used] = np.nan
    return HyperbolicMetric(
        faces=tri.faces,
        lengths=2.0 * np.arcsinh(x),
        log_scale=log_scale,
        angles=ang,
        is_boundary=boundary,
        iterations=it,
        angle_error=err,
        converged=converged,
        flips=tri.flips,
        history=tuple(history),
    )
