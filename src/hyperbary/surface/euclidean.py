"""The Euclidean discrete conformal metric of a triangle mesh (vertex scaling).

Springborn, Schroeder, Pinkall, *Conformal equivalence of triangle meshes*
(SIGGRAPH 2008): the lengths

    l~_ij = exp((u_i + u_j) / 2) l_ij,   i.e.  lt_ij = lambda_ij + u_i + u_j,  lambda = 2 log l,

are a flat metric with prescribed angle sums Theta_v exactly at the critical
point of the convex energy (SSP eq. (5), written per triangle with angles a_k
opposite the edge of log-length lt_k, Lobachevsky's function L)

    E(u) = sum_T sum_k [ a_k lt_k + 2 L(a_k) - (pi / 2) lt_k ] + sum_v Theta_v u_v,

    dE/du_v = Theta_v - (angle sum at v),
    d2E/du_i du_j = -(cot a_k + cot a_l) / 2   (edge ij, opposite angles a_k, a_l),

the Hessian being the cotangent Laplacian of the current metric.  Where a
triangle violates the triangle inequality its angles are (pi, 0, 0), which
continues E as a C^1 convex function (SSP section 4; Bobenko, Pinkall,
Springborn 2015): Newton's method with a backtracking line search on E is
globally convergent on a fixed triangulation when a solution exists.  Where
triangles degenerate, the triangulation is kept intrinsically Delaunay for the
current metric (a_k + a_l <= pi on every edge) by edge flips with Ptolemy's
relation x_kl x_ij = x_ki x_lj + x_il x_jk (x = exp(lambda / 2)), which
commutes with vertex scaling (Gillespie, Springborn, Crane, *Discrete
conformal equivalence of polyhedral surfaces*, SIGGRAPH 2021).  The function
minimised is E on the Delaunay triangulation of each point (convex and C^1
over Penner coordinates, Springborn 2020): the line search makes each trial
point Delaunay (on a copy) before it compares energies, and an accepted step
keeps the trial's triangulation.

Vertices are either free (their angle sum is driven to Theta) or fixed
(Dirichlet: their u stays as given).  With no fixed vertex on a closed mesh
the scale is a free gauge: the first free vertex is held at its initial value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .._backends import get_backend, numba_module
from .._tolerances import EUCLIDEAN_REFACTOR_FLIP_FRACTION, METRIC_PCG_REFACTOR_FRACTION, METRIC_PCG_RTOL
from ..linalg import SingularMatrixError
# the inexact Newton of the hyperbolic metric (factorization by the shared solvers, CG
# preconditioned by the last one, the fixed cost model): one implementation for both
from .metric import _Factor, _flip_edge, _pcg, _solver


__all__ = ["EuclideanMetric", "euclidean_metric", "euclidean_triangle_angles", "half_edge_twins", "dual_tree",
           "layout_faces"]

#: Default stopping tolerance: max |angle sum - Theta| over free vertices (radians).
EUCLIDEAN_ANGLE_TOL = 1e-11
#: An edge is flipped when a_k + a_l > pi + this (co-circular quads do not flip back and forth).
EUCLIDEAN_DELAUNAY_TOL = 1e-10
#: Armijo constant of the line search; the line search gives up below MIN_STEP.
ARMIJO_C = 1e-4
MIN_STEP = 1e-10
#: Newton steps are shortened to at most this change of any u before the line search.
MAX_STEP = 8.0
#: Below this angle error the energy difference is taken from the trapezoid rule on the
#: directional derivative (exact for a quadratic; E's own differences drown in rounding).
QUADRATIC_REGIME_ERR = 1e-4

_PI = math.pi
_NEXT = np.array([1, 2, 0])
_PREV = np.array([2, 0, 1])

_FLIP_COMPILED = None      # the numba flip kernel, built on first use on the numba backend


def _flip_compiled():
    """The compiled flip kernel, or None on the NumPy backend (:func:`hyperbary.set_backend`)."""
    global _FLIP_COMPILED, _corner_angle, _opposite_angle, _has_edge, _flip_edge
    if get_backend() != "numba":
        return None
    if _FLIP_COMPILED is None:
        nb = numba_module()
        jit = nb.njit(cache=True, nogil=True)
        # the kernel calls these by their global names: bind the compiled versions first
        _corner_angle = nb.njit(cache=True, nogil=True, inline="always")(_corner_angle)
        _opposite_angle, _has_edge = jit(_opposite_angle), jit(_has_edge)
        _flip_edge = nb.njit(cache=True, nogil=True, inline="always")(_flip_edge)
        _FLIP_COMPILED = jit(_flip_kernel)
    return _FLIP_COMPILED


@dataclass(frozen=True)
class EuclideanMetric:
    """A flat metric with prescribed angle sums on a (possibly flipped) triangulation.

    Attributes
    ----------
    faces : (m', 3) int64
        The triangulation the metric lives on (the input faces, same rows and
        order, when ``flips == 0``).
    log_lengths : (m', 3) float64
        ``lt = 2 log l~`` of the edge opposite each corner.
    log_scale : (n,) float64
        The scale factors u.
    angles : (m', 3) float64
        Corner angles of the flat triangles.
    iterations, flips : int
    angle_error : float
        Max over free vertices of ``|angle sum - Theta|``.
    converged : bool
        ``angle_error <= tol`` and no triangle degenerate.
    history : tuple of dict
        Per Newton iteration: ``angle_error`` before the step, ``step``, ``flips``,
        ``factored``, ``cg`` (preconditioned CG steps), ``energy`` (E on the Delaunay
        triangulation before the step; NaN in the quadratic regime, where it is not
        evaluated), ``singular`` (the Hessian was
        singular to the solver, :class:`hyperbary.linalg.SingularMatrixError`: the step
        was steepest descent).
    """

    faces: np.ndarray
    log_lengths: np.ndarray
    log_scale: np.ndarray
    angles: np.ndarray
    iterations: int
    angle_error: float
    converged: bool
    flips: int
    history: tuple = field(default=())


def _angles_from_lengths(lt):
    """Corner angles of flat triangles from log-lengths lt = 2 log l (m, 3).

    Half-angle form tan(a/2) = sqrt((a-b+c)(a+b-c) / ((a+b+c)(b+c-a))),
    lengths scaled by the largest of the triangle (no overflow for any u).
    Returns (angles, tan(a/2), degenerate); degenerate triangles get
    (pi, 0, 0), pi opposite the longest side, and t = 0 (no Hessian term).
    """
    l = np.exp(0.5 * (lt - lt.max(axis=1, keepdims=True)))
    a, b, c = l, l[:, _NEXT], l[:, _PREV]
    p, q, s, d = a - b + c, a + b - c, a + b + c, b + c - a
    bad = ((p <= 0) | (q <= 0) | (d <= 0)).any(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.sqrt(np.maximum(p, 0) * np.maximum(q, 0)) / np.sqrt(s * np.maximum(d, 0))
        ang = 2.0 * np.arctan(t)
    if bad.any():
        fix = np.zeros((int(bad.sum()), 3))
        np.put_along_axis(fix, np.argmax(lt[bad], axis=1)[:, None], _PI, axis=1)
        ang[bad] = fix
        t[bad] = 0.0
    return ang, t, bad


def euclidean_triangle_angles(lengths):
    """Corner angles of flat triangles from side lengths (side k opposite corner k).

    Half-angle tangents with ``arctan`` (no ``arccos`` of +-1); where the
    triangle inequality fails or holds with equality the angles are the
    degenerate limit (pi opposite the longest side, 0 elsewhere).

    Parameters
    ----------
    lengths : (..., 3) array_like of positive floats

    Returns
    -------
    (..., 3) ndarray

    Examples
    --------
    >>> import numpy as np
    >>> a = euclidean_triangle_angles([3.0, 4.0, 5.0])
    >>> bool(np.isclose(a[2], np.pi / 2)), bool(np.isclose(a.sum(), np.pi))
    (True, True)
    >>> euclidean_triangle_angles([3.0, 1.0, 1.0]).tolist()
    [3.141592653589793, 0.0, 0.0]
    """
    L = np.asarray(lengths, dtype=np.float64)
    if L.ndim < 1 or L.shape[-1] != 3:
        raise ValueError(f"lengths must have shape (..., 3); got shape {L.shape}")
    if not np.isfinite(L).all() or (L <= 0).any():
        raise ValueError("lengths must be finite and positive")
    return _angles_from_lengths(2.0 * np.log(L.reshape(-1, 3)))[0].reshape(L.shape)


# Lobachevsky's function L(x) = Cl2(2x)/2, Clausen series (as in metric.py; own copy: no
# private names across modules).
def _clausen_coefficients(count=30):
    from fractions import Fraction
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


def _lobachevsky(x):
    t = 2.0 * np.asarray(x, dtype=np.float64)
    t = t - 2.0 * _PI * np.floor(t / (2.0 * _PI) + 0.5)
    t2 = t * t
    acc = np.zeros_like(t)
    for c in _CL2[::-1]:
        acc = acc * t2 + c
    safe = np.where(t == 0.0, 1.0, t)
    return np.where(t == 0.0, 0.0, 0.5 * (t - t * np.log(np.abs(safe)) + acc * t2 * t))


# ---------------------------------------------------------------------------
# Intrinsic Delaunay flips (scalar kernel, compiled by numba when present)
# ---------------------------------------------------------------------------

def _corner_angle(la, lb, lc):
    """Angle opposite the side of log-length la (lt = 2 log l); -1 if degenerate."""
    mx = max(la, lb, lc)
    a = math.exp(0.5 * (la - mx))
    b = math.exp(0.5 * (lb - mx))
    c = math.exp(0.5 * (lc - mx))
    p = a - b + c
    q = a + b - c
    d = b + c - a
    if p <= 0.0 or q <= 0.0 or d <= 0.0:
        return -1.0
    return 2.0 * math.atan(math.sqrt(p * q) / math.sqrt((a + b + c) * d))


def _opposite_angle(l_ij, l_jk, l_ki):
    """Angle at k opposite the edge ij in the triangle (i, j, k); pi / 0 when degenerate."""
    a = _corner_angle(l_ij, l_jk, l_ki)
    if a < 0.0:
        return _PI if (l_ij >= l_jk and l_ij >= l_ki) else 0.0
    return a


def _has_edge(faces, twin, f0, c0, target):
    """Whether vertex faces[f0, c0] already has an edge to ``target`` (one-ring walk both ways)."""
    for direction in range(2):
        f = f0
        c = c0
        for _ in range(1000000):
            if faces[f, (c + 1) % 3] == target or faces[f, (c + 2) % 3] == target:
                return True
            if direction == 0:
                h = twin[3 * f + (c + 2) % 3]
                if h < 0:
                    break
                f = h // 3
                c = (h % 3 + 2) % 3
            else:
                h = twin[3 * f + (c + 1) % 3]
                if h < 0:
                    break
                f = h // 3
                c = (h % 3 + 1) % 3
            if f == f0 and c == c0:
                return False
    return False


def _flip_kernel(faces, lam, twin, u, degree, boundary, queue, inqueue, qlen, tol, max_flips):
    """Flip queued edges until each is Delaunay (a_k + a_l <= pi + tol).

    Half-edge h = 3 f + k is the edge opposite corner k of face f (twin -1 on
    a boundary: never flipped).  Refused (counted): quads glued to
    themselves, new edges that are loops or already exist, and flips leaving
    a vertex in fewer than three triangles (a boundary vertex in fewer than
    two).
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
        l_ij = lam[f, k]
        l_jk = lam[f, k1]
        l_ki = lam[f, k2]
        l_il = lam[g, kk1]
        l_lj = lam[g, kk2]
        ui = u[vi]
        uj = u[vj]
        uk = u[vk]
        ul = u[vl]
        ak = _opposite_angle(l_ij + ui + uj, l_jk + uj + uk, l_ki + uk + ui)
        al = _opposite_angle(l_ij + ui + uj, l_il + ui + ul, l_lj + ul + uj)
        if ak + al <= _PI + tol:
            continue
        t_ki = twin[3 * f + k2]
        t_jk = twin[3 * f + k1]
        t_il = twin[3 * g + kk1]
        t_lj = twin[3 * g + kk2]
        if (degree[vi] <= (2 if boundary[vi] else 3) or degree[vj] <= (2 if boundary[vj] else 3)
                or f == g or vk == vl
                or t_ki // 3 == f or t_ki // 3 == g or t_jk // 3 == f or t_jk // 3 == g
                or t_il // 3 == f or t_il // 3 == g or t_lj // 3 == f or t_lj // 3 == g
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



def half_edge_twins(faces, n):
    """Half-edge twins (3m,) of an oriented manifold mesh, -1 on the boundary.

    Half-edge h = 3 f + k is the edge of face f opposite corner k, directed
    F[f, k+1] -> F[f, k+2]; its twin runs the other way.

    Examples
    --------
    >>> half_edge_twins(np.array([[0, 1, 2], [2, 1, 3]]), 4).tolist()
    [5, -1, -1, -1, -1, 0]
    """
    a = faces[:, [1, 2, 0]].ravel()
    b = faces[:, [2, 0, 1]].ravel()
    key = a * np.int64(n) + b
    rev = b * np.int64(n) + a
    order = np.argsort(key)
    pos = np.searchsorted(key[order], rev)
    pos = np.minimum(pos, len(key) - 1)
    twin = order[pos]
    ok = key[twin] == rev
    twin = np.where(ok, twin, -1)
    return twin


class _Triangulation:
    def __init__(self, faces, lam, n):
        self.faces = faces
        self.lam = lam
        self.twin = half_edge_twins(faces, n)
        self.degree = np.bincount(faces.ravel(), minlength=n).astype(np.int64)
        self.boundary = np.zeros(n, dtype=np.bool_)
        h = np.flatnonzero(self.twin < 0)
        self.boundary[faces[h // 3, (h % 3 + 1) % 3]] = True
        self.flips = 0
        self.refused = 0
        self.pattern = None

    def copy(self):
        """An independent copy (flips on it leave this one as it is)."""
        c = object.__new__(_Triangulation)
        c.__dict__.update(self.__dict__)
        c.faces, c.lam, c.twin, c.degree = self.faces.copy(), self.lam.copy(), self.twin.copy(), self.degree.copy()
        return c

    def log_lengths(self, u):
        return self.lam + u[self.faces[:, _NEXT]] + u[self.faces[:, _PREV]]

    def make_delaunay(self, u, ang):
        s = (ang + ang.ravel()[np.maximum(self.twin, 0)].reshape(ang.shape)).ravel()
        h = np.arange(len(self.twin))
        cand = np.flatnonzero((self.twin > h) & (s > _PI + EUCLIDEAN_DELAUNAY_TOL))
        if len(cand) == 0:
            return 0
        queue = np.zeros(len(self.twin), dtype=np.int64)
        queue[:len(cand)] = cand
        inqueue = np.zeros(len(self.twin), dtype=np.bool_)
        inqueue[cand] = True
        flips, refused = (_flip_compiled() or _flip_kernel)(self.faces, self.lam, self.twin, u, self.degree, self.boundary, queue, inqueue,
                                      len(cand), EUCLIDEAN_DELAUNAY_TOL, 50 * len(self.faces))
        self.flips += int(flips)
        self.refused += int(refused)
        if flips:
            self.pattern = None
        return int(flips)


def _hessian(tri, t, n):
    """(1/2) cotangent Laplacian of the metric; cot a = (1 - t^2) / (2 t), t = tan(a / 2)."""
    with np.errstate(divide="ignore"):
        w = np.where(t > 0, 0.25 * (1.0 - t * t) / np.where(t > 0, t, 1.0), 0.0)   # cot(a) / 2
    f = tri.faces
    i, j = f[:, _NEXT].ravel(), f[:, _PREV].ravel()
    w = w.ravel()
    rows = np.concatenate([i, j, i, j])
    cols = np.concatenate([j, i, i, j])
    vals = np.concatenate([-w, -w, w, w])
    return sp.csc_matrix((vals, (rows, cols)), shape=(n, n))


def _energy(tri, u, theta, lt, ang, fixed_mask):
    """E(u) on the current triangulation (module docstring) and a rounding scale."""
    per = ang * lt + 2.0 * _lobachevsky(ang) - 0.5 * _PI * lt
    vert = np.where(fixed_mask, 0.0, theta * u)
    return float(per.sum() + vert.sum()), float(np.abs(per).sum() + np.abs(vert).sum())


def euclidean_metric(F, log_lengths0, theta, *, fixed=None, initial=None, tol=EUCLIDEAN_ANGLE_TOL,
                     max_iter=100, flips=True, give_up=None):
    """Scale factors u making the vertex-scaled metric flat with angle sums ``theta``.

    Parameters
    ----------
    F : (m, 3) int array
        Faces of a closed, consistently oriented manifold triangle mesh (a
        disk is passed as the closed mesh with fixed boundary-side vertices
        and their faces left out of nothing: give the faces you want).
    log_lengths0 : (m, 3) float array
        lambda = 2 log l of the edge opposite each corner at u = 0.
    theta : (n,) float array
        Target angle sums (used at free vertices only).
    fixed : (n,) bool array, optional
        Vertices whose u is held at ``initial`` (Dirichlet).  Default: none;
        then the scale gauge holds the first vertex of F.
    initial : (n,) float array, optional
        Starting u (default 0).
    tol : float
        Stop when max ``|angle sum - theta|`` over free vertices <= tol.
    max_iter : int
    flips : bool
        Keep the triangulation intrinsically Delaunay (Ptolemy flips).
    give_up : float, optional
        Stop (not converged) as soon as the angle error exceeds ``give_up``
        times the initial one: Newton far from home (a caller with another
        start to try).

    Returns
    -------
    EuclideanMetric

    Examples
    --------
    A regular octahedron with cone angles pi at its poles and 3 pi / 2 at its
    four equator vertices (Gauss-Bonnet: the defects sum to 4 pi):

    >>> import numpy as np
    >>> F = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
    ...               [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    >>> theta = np.array([1.5 * np.pi] * 4 + [np.pi, np.pi])
    >>> res = euclidean_metric(F, np.zeros((8, 3)), theta)
    >>> bool(res.converged), bool(res.angle_error < 1e-11)
    (True, True)
    """
    F = np.asarray(F, dtype=np.int64)
    n = int(len(theta))
    lam = np.asarray(log_lengths0, dtype=np.float64).copy()
    theta = np.asarray(theta, dtype=np.float64)
    u = np.zeros(n) if initial is None else np.asarray(initial, dtype=np.float64).copy()
    fixed_mask = np.zeros(n, dtype=bool) if fixed is None else np.asarray(fixed, dtype=bool).copy()
    used = np.zeros(n, dtype=bool)
    used[F.ravel()] = True
    if not fixed_mask[used].any():
        fixed_mask[F[0, 0]] = True            # the scale gauge
    free = np.flatnonzero(used & ~fixed_mask)
    tri = _Triangulation(F.copy(), lam, n)
    which = _solver(len(free))
    factor = None
    history = []
    it = 0
    err = np.inf
    converged = False
    while True:
        lt = tri.log_lengths(u)
        ang, t, bad = _angles_from_lengths(lt)
        nflip = 0
        if flips:
            nflip = tri.make_delaunay(u, ang)
            if nflip:
                lt = tri.log_lengths(u)
                ang, t, bad = _angles_from_lengths(lt)
        g = theta - np.bincount(tri.faces.ravel(), weights=ang.ravel(), minlength=n)
        err = float(np.abs(g[free]).max()) if len(free) else 0.0
        if err <= tol:
            converged = not bad.any()
            break
        if it >= max_iter:
            break
        if it == 0:
            err0 = err
        elif give_up is not None and err > give_up * err0:
            break
        it += 1
        H = _hessian(tri, t, n)[free][:, free].tocsc()
        diag = H.diagonal()
        weak = diag <= 1e-14 * max(diag.max(), 1e-300)
        if weak.any():
            H = H + sp.diags(np.where(weak, max(diag.mean(), 1.0), 0.0), format="csc")
        rhs = -g[free]
        sol, cg_iters, budget = None, 0, 0
        if factor is not None and factor.cg_budget() >= 2:
            # Inexact Newton: the last factorization preconditions CG on the new
            # Hessian; eta ~ err keeps the convergence quadratic, ~ tol / err
            # suffices for the last step.
            budget = factor.cg_budget()
            eta = min(METRIC_PCG_RTOL, 0.1 * max(err, tol / err))
            sol, cg_iters = _pcg(H, rhs, factor, eta, budget)
        refactored = sol is None
        stale = not refactored and cg_iters > METRIC_PCG_REFACTOR_FRACTION * budget
        fallback = False
        if refactored:
            if factor is not None:
                factor.release()
            try:
                factor = _Factor(H, which)
                sol = factor.solve(rhs)
            except SingularMatrixError:      # singular (every backend says so alike): steepest descent
                factor = None
                sol = rhs
                fallback = True
        d = np.zeros(n)
        d[free] = sol
        big = np.abs(d).max()
        if big > MAX_STEP:
            d *= MAX_STEP / big
        slope = float(g @ d)
        if not slope < 0:
            d = np.zeros(n)
            d[free] = -g[free]
            slope = float(g @ d)
            stale = True              # not a Newton step: factor the next Hessian anew
        quadratic = err <= QUADRATIC_REGIME_ERR
        e0 = None if quadratic else _energy(tri, u, theta, lt, ang, fixed_mask)
        step = 1.0
        ok = False
        while step >= MIN_STEP:
            u1 = u + step * d
            # The function minimised is E on the Delaunay triangulation of each point (convex
            # and C^1 with the flips, Springborn 2020): the trial point is judged on its own
            # Delaunay triangulation, not on the current one.  E on a fixed triangulation
            # differs from it off the point where that triangulation is Delaunay, by either
            # sign (capped beetle.off: +5 to +19 after most accepted steps), and a line search
            # on it let Newton cycle with the true energy going up and down.
            trial = tri.copy() if flips else tri
            lt1 = trial.log_lengths(u1)
            ang1 = _angles_from_lengths(lt1)[0]
            if flips and trial.make_delaunay(u1, ang1):
                lt1 = trial.log_lengths(u1)
                ang1 = _angles_from_lengths(lt1)[0]
            de = np.nan
            if not quadratic:
                e1 = _energy(trial, u1, theta, lt1, ang1, fixed_mask)
                de = e1[0] - e0[0]
                if abs(de) <= 1e-13 * max(e0[1], e1[1]):
                    de = np.nan
            if not np.isfinite(de):
                g1 = theta - np.bincount(trial.faces.ravel(), weights=ang1.ravel(), minlength=n)
                de = 0.5 * step * (slope + float(g1[free] @ d[free]))
            if de <= ARMIJO_C * step * slope:
                ok = True
                break
            curv = de - slope * step
            shrink = -0.5 * slope * step / curv if curv > 0 else 0.5
            step *= min(0.5, max(0.1, shrink))
        history.append(dict(angle_error=err, step=step if ok else 0.0,
                            flips=nflip + (trial.flips - tri.flips if ok else 0),
                            factored=refactored, cg=cg_iters, singular=fallback,
                            energy=np.nan if e0 is None else e0[0]))
        if not ok:
            break
        many_flips = trial.flips - tri.flips > EUCLIDEAN_REFACTOR_FLIP_FRACTION * 1.5 * len(tri.faces)
        if (step < 1.0 or stale or many_flips) and factor is not None:
            factor.release()          # the next Hessian differs too much from the factored one
            factor = None
        u = u1
        tri = trial
    if factor is not None:
        factor.release()
    return EuclideanMetric(faces=tri.faces, log_lengths=lt, log_scale=u, angles=ang, iterations=it,
                           angle_error=err, converged=converged, flips=tri.flips, history=tuple(history))


# ---------------------------------------------------------------------------
# Layout in the plane across a dual spanning tree
# ---------------------------------------------------------------------------

def _third_point(P, Q, l_pr, l_qr):
    """The point R left of P -> Q with ``|PR|`` = l_pr, ``|QR|`` = l_qr (rows)."""
    e = Q - P
    c = np.hypot(e[:, 0], e[:, 1])
    x = (c * c + l_pr * l_pr - l_qr * l_qr) / (2.0 * c)
    y = np.sqrt(np.maximum(l_pr * l_pr - x * x, 0.0))
    ex = e / c[:, None]
    return P + x[:, None] * ex + y[:, None] * np.stack([-ex[:, 1], ex[:, 0]], axis=1)


def dual_tree(twin, cut=None, root=0):
    """BFS spanning tree of the dual graph across the half-edges not in ``cut``.

    Half-edge h = 3 f + k is the edge of face f opposite corner k; ``twin``
    (3m,) pairs them.  Returns (parent (m,), parent_half_edge (m,): the
    half-edge of f glued to the parent, depth (m,)); -1 at the root.
    Raises ValueError when the faces are not connected across the uncut edges.
    """
    from scipy.sparse import csgraph
    m = len(twin) // 3
    h = np.flatnonzero((twin >= 0) if cut is None else ((twin >= 0) & ~cut))
    G = sp.csr_matrix((np.ones(len(h)), (h // 3, twin[h] // 3)), shape=(m, m))
    order, pred = csgraph.breadth_first_order(G, root, directed=True, return_predecessors=True)
    if len(order) != m:
        raise ValueError("the faces are not connected across the uncut edges")
    parent = np.where(pred < 0, -1, pred).astype(np.int64)
    parent[root] = -1
    ph = np.full(m, -1, dtype=np.int64)
    hit = h[parent[h // 3] == twin[h] // 3]
    ph[hit // 3] = hit
    depth = csgraph.shortest_path(G, directed=True, unweighted=True, indices=root).astype(np.int64)
    return parent, ph, depth


def layout_faces(faces, log_lengths, twin, parent, parent_half_edge, depth):
    """Per-corner planar positions (m, 3, 2) of flat triangles glued across a dual tree.

    Each face is placed rigidly against its parent across the shared edge,
    one tree level at a time (vectorized over the faces of a level); the
    root face has corner 0 at the origin and corner 1 on +x.

    Parameters
    ----------
    faces : (m, 3) int
    log_lengths : (m, 3) float
        2 log of the length of the edge opposite each corner.
    twin : (3m,) int
        Half-edge twins (h = 3 f + k opposite corner k).
    parent, parent_half_edge, depth : (m,) int
        The dual tree (``dual_tree``).

    Returns
    -------
    (m, 3, 2) ndarray

    Examples
    --------
    >>> import numpy as np
    >>> F = np.array([[0, 1, 2], [2, 1, 3]])
    >>> lam = 2 * np.log(np.array([[np.sqrt(2), 1, 1], [1, 1, np.sqrt(2)]]))
    >>> tw = np.array([5, -1, -1, -1, -1, 0])
    >>> uv = layout_faces(F, lam, tw, *dual_tree(tw))
    >>> (np.round(uv[1], 12) + 0.0).tolist()
    [[0.0, 1.0], [1.0, 0.0], [1.0, 1.0]]
    """
    m = len(faces)
    top = float(log_lengths.max())
    L = np.exp(0.5 * (log_lengths - top))
    root = int(np.flatnonzero(parent < 0)[0])
    uv = np.full((m, 3, 2), np.nan)
    l = L[root]
    uv[root, 0] = (0.0, 0.0)
    uv[root, 1] = (l[2], 0.0)
    uv[root, 2] = _third_point(uv[root, 0][None], uv[root, 1][None], l[1:2], l[0:1])[0]
    order = np.argsort(depth, kind="stable")
    bounds = np.searchsorted(depth[order], np.arange(depth.max() + 2))
    for d in range(1, int(depth.max()) + 1):            # one step per tree level
        fs = order[bounds[d]:bounds[d + 1]]
        h = parent_half_edge[fs]
        k = h % 3
        t = twin[h]
        p, kk = t // 3, t % 3
        # the shared edge runs i -> j in f (corners k+1, k+2) and j -> i in the parent
        Pj = uv[p, (kk + 1) % 3]
        Pi = uv[p, (kk + 2) % 3]
        uv[fs, (k + 1) % 3] = Pi
        uv[fs, (k + 2) % 3] = Pj
        # corner k: |k i| = L[f, k+2], |k j| = L[f, k+1], left of i -> j
        uv[fs, k] = _third_point(Pi, Pj, L[fs, (k + 2) % 3], L[fs, (k + 1) % 3])
    return uv * math.exp(0.5 * top)
