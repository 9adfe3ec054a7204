"""Hyperbolic mesh parameterization into the Poincare disk (Section 7.1, Fig. 8).

A disk-like triangle mesh is laid out in the hyperbolic plane by a Tutte-type
linear system: the boundary loop is placed on a hyperbolic circle or a
regular geodesic polygon, and every interior vertex is made a combination of
its neighbours with positive weights,

    z_i = sum_j lambda_ij z_j   (i interior),   i.e.   (I - Lambda_II) z_I = Lambda_IB z_B.

Two ways of solving it:

``method="poincare"``
    The paper's system (20), in Poincare coordinates, with weights whose row
    sums are <= 1 (the paper's weights are < 1).  The interior points are
    Euclidean-convex combinations in the disk; geodesics of the disk are
    circular arcs, so nothing guarantees that the geodesic triangles do not
    overlap (a hyperbolic square's edges bow inward).
``method="klein"`` (default)
    The same kind of system in the Klein model with the rows normalized to 1.
    Geodesics of the Klein disk are chords, so a geodesically convex boundary
    is a convex Euclidean polygon and Tutte-Floater's theorem (Floater 2003)
    guarantees that the geodesic triangles tile the target without flips.
    The result is converted back to Poincare coordinates.

Boundary vertices are placed by arc length: the fraction of the mesh
boundary's length from the loop's first vertex becomes the same fraction of
hyperbolic length along the target curve.
"""

from __future__ import annotations

import functools
import warnings
import weakref
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ._tolerances import (
    PARAM_CONVEX_TOL,
    PARAM_DEGENERATE_AREA_TOL,
    PARAM_ITER_MAXITER,
    PARAM_ITER_RTOL,
    PARAM_MAX_RADIUS,
    PARAM_RESIDUAL_TOL,
    PARAM_T_RANGE,
)
from ._validate import as_float_array, check_choice, check_int, check_real, one_minus_norm2
from .geodesics import geodesic
from .meshio import DiskMesh, _next_half_edges, _topology, checked_faces, validated_disk_mesh
from .models import distance, from_disk, to_disk

__all__ = [
    "WEIGHT_KINDS",
    "BOUNDARY_KINDS",
    "METHODS",
    "SOLVERS",
    "available_solvers",
    "boundary_loop",
    "tutte_weights",
    "boundary_positions",
    "parameterize",
    "TutteSolver",
    "ParameterizationQuality",
    "parameterization_quality",
    "disk_surface",
]

#: Weight families of :func:`tutte_weights`.
WEIGHT_KINDS = ("paper", "mean_value", "uniform", "cotan")
#: Named target boundaries of :func:`parameterize`.
BOUNDARY_KINDS = ("circle", "square", "polygon")
#: Linear systems of :func:`parameterize`.
METHODS = ("klein", "poincare")
#: Linear solvers of :class:`TutteSolver` (see :func:`available_solvers`).
SOLVERS = ("auto", "superlu", "pardiso", "amg")
#: Default hyperbolic radius of the target circle / circumradius of the polygon.
DEFAULT_RADIUS = 2.0


# --------------------------------------------------------------------------
# Topology

def boundary_loop(F):
    """The ordered boundary loop of a disk-like triangle mesh.

    The loop follows the faces' orientation (the mesh is on its left), so it
    runs counterclockwise when the faces do, and starts at the smallest
    boundary vertex index.

    Parameters
    ----------
    F : array_like, shape (m, 3), int

    Returns
    -------
    ndarray, shape (L,), int64

    Raises
    ------
    ValueError
        If the faces do not form a disk: repeated or negative indices,
        non-manifold edges or vertices, inconsistent orientation, several
        components, no boundary (closed mesh) or several boundary loops.

    Examples
    --------
    >>> boundary_loop([[0, 1, 2], [0, 2, 3]]).tolist()
    [0, 1, 2, 3]
    """
    F = checked_faces(F)
    loop, _, _ = _topology(F, int(F.max()) + 1)
    return loop


# --------------------------------------------------------------------------
# Weights

def _corner_geometry(V, F, with_angle=False):
    """Per corner (f, c) at vertex F[f, c]: the angle (if asked, else None),
    tan of half the angle, the cotangent, and the lengths to the next and the
    previous vertex, each of shape (m, 3)."""
    P0, P1, P2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    d = np.stack([P1 - P0, P2 - P1, P0 - P2], axis=1)         # edge c runs F[c] -> F[c+1]
    L = np.sqrt(np.einsum("fci,fci->fc", d, d))
    cr = np.linalg.norm(np.cross(d[:, 0], d[:, 1]), axis=-1)   # twice the area, same at every corner
    dm = np.roll(d, 1, axis=1)                                # edge c-1 runs F[c-1] -> F[c]
    dot = -np.einsum("fci,fci->fc", d, dm)                    # (next - here) . (prev - here)
    l1, l2 = L, np.roll(L, 1, axis=1)
    if np.any(cr <= 0.0):
        bad = np.flatnonzero(cr <= 0.0)
        raise ValueError(f"the mesh has {len(bad)} degenerate (zero-area) face(s) (first: face {bad[0]} "
                         f"= {F[bad[0]].tolist()}); Tutte weights are undefined there")
    crc = cr[:, None]
    angle = np.arctan2(np.broadcast_to(crc, dot.shape), dot) if with_angle else None
    tan_half = crc / (l1 * l2 + dot)              # = sin/(1 + cos), exact for all angles < pi
    cot = dot / crc
    return angle, tan_half, cot, l1, l2


def _half_edges(mesh):
    """Half-edges leaving interior vertices: (h, a[h], b[h], g) with g the
    corner at a[h] of the twin's face (the half-edge a[h] -> previous neighbour)."""
    a = mesh.F.reshape(-1)
    nxt = _next_half_edges(len(mesh.F))
    interior = np.zeros(mesh.n, dtype=bool)
    interior[mesh.interior] = True
    h = np.flatnonzero(interior[a])
    nh = nxt[h]
    return h, a[h], a[nh], nxt[mesh.twin[h]]


def _paper_weights(n, angle, tan_half, l1, l2, he, t):
    """lambda_ij = lambda_hat_ij / c_ij on the half-edges leaving interior vertices."""
    h, i, j, g = he
    ang, th, la, lb = angle.reshape(-1), tan_half.reshape(-1), l1.reshape(-1), l2.reshape(-1)
    theta_sum = np.bincount(i, weights=ang[h], minlength=n)
    scale = 2.0 * np.pi / theta_sum[i]            # Floater's geodesic polar map at i
    tf, tg = ang[h] * scale, ang[g] * scale
    lij, lik, lil = la[h], lb[h], la[g]
    A_f = 0.5 * lij * lik * np.sin(tf)            # area(v_i, v_j, v_j+1), flattened
    A_g = 0.5 * lil * lij * np.sin(tg)            # area(v_i, v_j-1, v_j), flattened
    A_kl = 0.5 * lil * lik * np.sin(tf + tg)
    C = A_f + A_g - A_kl                          # area(v_j-1, v_j, v_j+1), flattened
    c = 1.0 + t * np.abs(C) / (np.abs(A_f) + np.abs(A_g))
    w_hat = (th[h] + th[g]) / lij                 # mean value, Floater (2003)
    row_sum = np.bincount(i, weights=w_hat, minlength=n)
    return w_hat / row_sum[i] / c


def tutte_weights(V, F, kind="mean_value", t=1e-3):
    """Sparse Tutte weights ``W[i, j]`` of the interior vertices' 1-rings.

    ``"mean_value"``
        Floater's (2003) mean value weights
        ``w_ij = (tan(delta_ij / 2) + tan(gamma_ij / 2)) / |v_j - v_i|``, with
        the 3-D angles at ``v_i`` of the two triangles on edge ``ij``; rows
        normalized to 1.  Always positive.
    ``"uniform"``
        ``1 / deg(i)``.
    ``"cotan"``
        ``(cot alpha_ij + cot beta_ij) / 2``, the angles opposite the edge;
        rows normalized to 1.  **May be negative** (at obtuse angles): then
        no embedding is guaranteed and :func:`parameterize` warns and
        reports the flipped triangles.
    ``"paper"``
        The paper's weights (Section 7.1), ``lambda_ij = lambda_hat_ij / c_ij``
        with ``lambda_hat`` the normalized mean value weights above and
        ``c_ij = 1 + t C_ij / (A_ij + A_ij-1)``, ``A_ij = area(v_i, v_j, v_j+1)``,
        ``C_ij = area(v_j, v_j-1, v_j+1)``.  The areas are taken in the
        1-ring's local flattening (Floater's geodesic polar map: lengths kept,
        angles at ``v_i`` scaled to sum to 2 pi), since a "signed area" of a
        3-D ring is undefined; they are taken **unsigned**, so that every
        ``c_ij >= 1`` and every row sums to strictly less than 1, as (18)
        requires (signed areas could push a row above 1 at a reflex ring
        vertex).

    Parameters
    ----------
    V : array_like, shape (n, 3), float
    F : array_like, shape (m, 3), int
        A disk-like mesh (checked).
    kind : {"paper", "mean_value", "uniform", "cotan"}
    t : float
        The paper's parameter, in [1e-5, 1e-1]; used by ``"paper"`` only.

    Returns
    -------
    scipy.sparse.csr_matrix, shape (n, n)
        Rows of boundary and unreferenced vertices are empty (their positions
        are prescribed or ignored).

    Examples
    --------
    >>> V, F = disk_surface(200)
    >>> W = tutte_weights(V, F, "paper")
    >>> rows = W.sum(axis=1).A1[W.getnnz(axis=1) > 0]
    >>> bool(np.all(rows < 1.0)), bool(np.all(rows > 0.99))
    (True, True)
    """
    check_choice(kind, "kind", WEIGHT_KINDS)
    t = check_real(t, "t", lo=PARAM_T_RANGE[0], hi=PARAM_T_RANGE[1])
    mesh = validated_disk_mesh(V, F)
    return _weights(mesh, kind, t)


def _weight_entries(mesh, kind, t):
    """The weights as entries ``(i, j, w)``, one per half-edge leaving an
    interior vertex; rows normalized to 1 except for ``"paper"`` (< 1)."""
    n = mesh.n
    he = _half_edges(mesh)
    h, i, j, g = he
    if kind == "uniform":
        data = np.ones(len(h))
    else:
        angle, tan_half, cot, l1, l2 = _corner_geometry(mesh.V, mesh.F, with_angle=kind == "paper")
        if kind == "paper":
            return i, j, _paper_weights(n, angle, tan_half, l1, l2, he, t)
        if kind == "mean_value":
            # tan(half the angle at i) over |v_j - v_i|, from both faces on the edge
            th = tan_half.reshape(-1)
            data = th[h] / l1.reshape(-1)[h] + th[g] / l2.reshape(-1)[g]
        else:  # cotan: the corners opposite the edge in both faces
            ct = cot.reshape(-1)
            nxt = _next_half_edges(len(mesh.F))
            prv = nxt[nxt]
            data = 0.5 * (ct[prv[h]] + ct[prv[mesh.twin[h]]])
    return i, j, _normalized_entries(n, i, data)


def _normalized_entries(n, i, w):
    """``w`` divided by its row sums (rows given by ``i``); refuses sums <= 0."""
    s = np.bincount(i, weights=w, minlength=n)
    if np.any(s[i] <= 0.0):
        bad = np.unique(i[s[i] <= 0.0])
        raise ValueError(f"{len(bad)} vertex(es) have weights summing to <= 0 (first: vertex {bad[0]}); "
                         "the Tutte system is undefined there (use positive weights, e.g. 'mean_value')")
    return w / s[i]


def _weights(mesh, kind, t):
    i, j, w = _weight_entries(mesh, kind, t)
    return sp.csr_matrix((w, (i, j)), shape=(mesh.n, mesh.n))


# --------------------------------------------------------------------------
# Boundary

def _check_radius(radius):
    return check_real(radius, "radius", lo=0.0, hi=PARAM_MAX_RADIUS, lo_open=True)


def _arc_fractions(V, loop):
    """Fraction of the boundary's length at each loop vertex, starting at 0."""
    P = V[loop]
    seg = np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)
    total = seg.sum()
    if not total > 0.0:
        raise ValueError("the mesh boundary has zero length; cannot place it on a curve")
    return np.r_[0.0, np.cumsum(seg)[:-1]] / total


def _boundary_positions(V, loop, boundary, radius, sides):
    if not isinstance(boundary, str):
        B = as_float_array(boundary, "boundary", last_dim=2, ndim=2)
        if B.shape[0] != len(loop):
            raise ValueError(f"boundary positions must have shape ({len(loop)}, 2), one point per boundary "
                             f"vertex in the order of boundary_loop(F); got shape {B.shape}")
        if np.any(one_minus_norm2(B) <= 0.0):
            bad = int(np.count_nonzero(one_minus_norm2(B) <= 0.0))
            raise ValueError(f"boundary positions must lie strictly inside the unit disk; {bad} do not")
        return B.copy()
    check_choice(boundary, "boundary", BOUNDARY_KINDS)
    R = _check_radius(radius)
    rho = np.tanh(R / 2.0)
    s = _arc_fractions(V, loop)
    if boundary == "circle":
        if sides is not None:
            raise ValueError("sides is only used with boundary='polygon'")
        ang = 2.0 * np.pi * s
        return rho * np.column_stack([np.cos(ang), np.sin(ang)])
    if boundary == "square":
        if sides not in (None, 4):
            raise ValueError(f"boundary='square' has 4 sides; got sides={sides!r}")
        k = 4
    else:
        if sides is None:
            raise ValueError("boundary='polygon' needs sides=k (an integer >= 3)")
        k = check_int(sides, "sides", minimum=3)
    L = len(loop)
    if L < k:
        raise ValueError(f"the boundary has {L} vertices; a {k}-sided polygon needs at least {k}")
    # corners: the boundary vertices nearest to the fractions 0, 1/k, ..., (k-1)/k
    target = np.arange(k) / k
    ext = np.r_[s, 1.0]
    j = np.clip(np.searchsorted(ext, target), 1, L)
    corner = np.where(np.abs(ext[j] - target) < np.abs(ext[j - 1] - target), j, j - 1)
    corner[0] = 0
    if np.any(np.diff(corner) <= 0) or corner[-1] >= L:
        raise ValueError(f"the boundary's {L} vertices are too few or too unevenly spaced to put "
                         f"{k} polygon corners on distinct vertices")
    ang = 2.0 * np.pi * np.arange(k) / k
    Q = rho * np.column_stack([np.cos(ang), np.sin(ang)])   # regular polygon, circumradius R
    side = np.searchsorted(corner, np.arange(L), side="right") - 1
    s0 = s[corner[side]]
    s1 = np.r_[s[corner[1:]], 1.0][side]
    tau = (s - s0) / (s1 - s0)
    # hyperbolic arc length along each side is proportional to tau
    P = geodesic(Q[side], Q[(side + 1) % k], tau)
    P[corner] = Q
    return P


def boundary_positions(V, F, boundary="circle", radius=DEFAULT_RADIUS, sides=None):
    """Positions in the Poincare disk of the boundary loop's vertices.

    The fraction of the mesh boundary's (Euclidean) length from the loop's
    first vertex becomes the same fraction of hyperbolic length along the
    target curve.

    Parameters
    ----------
    V : array_like, shape (n, 3), float
    F : array_like, shape (m, 3), int
    boundary : {"circle", "square", "polygon"} or array_like, shape (L, 2)
        ``"circle"``: the hyperbolic circle of hyperbolic radius ``radius``
        about 0 (Euclidean radius ``tanh(radius / 2)``).  ``"square"`` and
        ``"polygon"`` (with ``sides=k``): the regular geodesic polygon of
        circumradius ``radius`` with a corner on the positive x-axis; its
        corners sit at the boundary vertices nearest to the fractions
        0, 1/k, ... of the boundary's length, its edges are geodesics.  An
        array gives the positions directly (one per vertex of
        :func:`boundary_loop`, in its order, strictly inside D).
    radius : float
        Hyperbolic radius, in (0, 30].
    sides : int, optional
        Number of sides for ``boundary="polygon"``.

    Returns
    -------
    ndarray, shape (L, 2)

    Examples
    --------
    >>> V, F = disk_surface(100)
    >>> B = boundary_positions(V, F, "circle", radius=2.0)
    >>> bool(np.allclose(np.hypot(*B.T), np.tanh(1.0)))
    True
    """
    mesh = validated_disk_mesh(V, F)
    return _boundary_positions(mesh.V, mesh.loop, boundary, radius, sides)


def _klein_convexity(K):
    """True if the closed polygon K (L, 2) turns left (weakly) at every vertex."""
    d1 = K - np.roll(K, 1, axis=0)
    d2 = np.roll(K, -1, axis=0) - K
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    scale = np.linalg.norm(d1, axis=1) * np.linalg.norm(d2, axis=1)
    winding = np.sum(np.arctan2(cross, np.einsum("ij,ij->i", d1, d2)))
    return bool(np.all(cross >= -PARAM_CONVEX_TOL * scale) and abs(winding - 2 * np.pi) < 1e-6)


# --------------------------------------------------------------------------
# Linear solvers of the Tutte system

class _SuperLU:
    """SciPy's SuperLU (always available).  The Tutte matrix is an M-matrix
    for positive weights: no pivoting is needed."""

    name = "superlu"

    def __init__(self, M):
        self._lu = spla.splu(M.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                             options={"SymmetricMode": True})

    def solve(self, b, x0=None):
        return self._lu.solve(b)


class _Pardiso:
    """Intel MKL PARDISO through ``pypardiso`` (optional: ``hyperbary[solvers]``):
    nested-dissection ordering and a multithreaded factorization."""

    name = "pardiso"

    def __init__(self, M):
        import pypardiso

        _solver_works("pardiso")                            # locates MKL once
        s = pypardiso.PyPardisoSolver(mtype=11)            # real, nonsymmetric
        # our own parameters (iparm(1) = 1): METIS ordering, pivot perturbation
        # 1e-13, scaling and matching on, and iterative refinement only where a
        # pivot was perturbed (never, for an M-matrix)
        for k, v in {1: 1, 2: 2, 8: 0, 10: 13, 11: 1, 13: 1}.items():
            s.iparm[k - 1] = v
        self._A = M.tocsr()
        self._A.sort_indices()
        s.factorize(self._A)
        self._s = s
        weakref.finalize(self, s.free_memory, True)         # MKL's memory is not Python's

    def solve(self, b, x0=None):
        return np.ascontiguousarray(self._s.solve(self._A, np.asfortranarray(b)))


class _AMG:
    """Classical (Ruge-Stuben) algebraic multigrid from ``pyamg`` (optional:
    ``hyperbary[solvers]``) as the preconditioner of BiCGSTAB, one column at a
    time, to the relative residual ``PARAM_ITER_RTOL``; warm-started from
    ``x0`` when given.  Not converging raises RuntimeError."""

    name = "amg"

    def __init__(self, M):
        import pyamg

        self._M = M.tocsr()
        ml = pyamg.ruge_stuben_solver(self._M, coarse_solver="splu")
        self._P = ml.aspreconditioner(cycle="V")
        self.iterations = []

    def solve(self, b, x0=None):
        X = np.empty_like(b)
        its = []
        for k in range(b.shape[1]):
            count = [0]

            def tick(_xk, count=count):
                count[0] += 1

            guess = None if x0 is None else x0[:, k]
            x, info = spla.bicgstab(self._M, b[:, k], x0=guess, M=self._P, rtol=PARAM_ITER_RTOL,
                                    atol=0.0, maxiter=PARAM_ITER_MAXITER, callback=tick)
            if info != 0:
                why = f"not converged after {PARAM_ITER_MAXITER} iterations" if info > 0 else "breakdown"
                raise RuntimeError(f"the AMG-BiCGSTAB solve of the Tutte system failed ({why}) for column "
                                   f"{k}; use solver='superlu' or 'pardiso' (negative weights?)")
            X[:, k] = x
            its.append(count[0])
        self.iterations = its
        return X


_BACKENDS = {"superlu": _SuperLU, "pardiso": _Pardiso, "amg": _AMG}


@functools.lru_cache(maxsize=None)
def _solver_works(name):
    try:
        if name == "pardiso":
            import os

            import pypardiso

            s = pypardiso.PyPardisoSolver()                 # finds MKL's runtime or raises
            # pypardiso looks for libmkl_rt by a recursive glob of sys.prefix
            # (over a second) on every PyPardisoSolver(); tell it where it is
            # through its own variable, unless the user already did
            os.environ.setdefault("PYPARDISO_MKL_RT", s.libmkl._name)
        elif name == "amg":
            import pyamg  # noqa: F401
    except Exception:  # ImportError, OSError of a broken MKL, ...
        return False
    return True


def available_solvers():
    """The linear solvers of the Tutte system that work here, best first.

    ``"pardiso"`` (MKL PARDISO, from the optional ``pypardiso``) and
    ``"amg"`` (algebraic multigrid + BiCGSTAB, from the optional ``pyamg``)
    are detected; ``"superlu"`` (SciPy) is always there.  ``solver="auto"``
    takes PARDISO for systems of at least ``AUTO_PARDISO_MIN_INTERIOR``
    interior vertices when it is installed, else SuperLU.

    Returns
    -------
    tuple of str

    Examples
    --------
    >>> "superlu" in available_solvers()
    True
    """
    return tuple(name for name in ("pardiso", "superlu", "amg") if name == "superlu" or _solver_works(name))


#: ``solver="auto"`` takes PARDISO from this many interior vertices on; below,
#: its fixed costs (threads, METIS) make SciPy's SuperLU as fast or faster.
AUTO_PARDISO_MIN_INTERIOR = 150_000


def _chosen_solver(solver, size=None):
    """The backend for ``solver``; ``"auto"`` is resolved once ``size`` (the
    number of interior vertices) is known."""
    check_choice(solver, "solver", SOLVERS)
    if solver == "auto":
        if size is None:
            return "auto"
        return "pardiso" if size >= AUTO_PARDISO_MIN_INTERIOR and _solver_works("pardiso") else "superlu"
    if not _solver_works(solver):
        raise ValueError(f"solver={solver!r} is not installed here (pip install 'hyperbary[solvers]'); "
                         f"available: {', '.join(available_solvers())}")
    return solver


# --------------------------------------------------------------------------
# The solver

def _poincare_to_klein(u):
    u, s = to_disk(np.asarray(u, dtype=np.float64), "poincare")
    return from_disk(u, s, "klein")


def _klein_to_poincare(k):
    return to_disk(np.asarray(k, dtype=np.float64), "klein")[0]


class TutteSolver:
    """A hyperbolic Tutte system of one mesh, factored once, solved for any
    boundary.

    Parameters
    ----------
    V : array_like, shape (n, 3), float
    F : array_like, shape (m, 3), int
        A disk-like mesh (checked by :func:`hyperbary.meshio.validated_disk_mesh`).
    weights : {"mean_value", "paper", "uniform", "cotan"} or sparse (n, n)
        Weight kind (see :func:`tutte_weights`) or a weight matrix of your
        own (only the rows of interior vertices are used).
    method : {"klein", "poincare"}
        ``"klein"`` normalizes the rows to 1 and solves in Klein coordinates
        (embedding guaranteed for a geodesically convex boundary and
        positive weights); ``"poincare"`` solves the paper's system (20) as
        it stands, which needs row sums <= 1.
    t : float
        Parameter of the ``"paper"`` weights.
    solver : {"auto", "superlu", "pardiso", "amg"}
        The linear solver (see :func:`available_solvers`): ``"superlu"``
        (SciPy's sparse LU, always there), ``"pardiso"`` (MKL PARDISO, the
        fastest direct solver, optional), ``"amg"`` (multigrid-preconditioned
        BiCGSTAB to a relative residual of 1e-13, the least memory, optional;
        raises RuntimeError if it does not converge).  ``"auto"``: PARDISO if
        installed and the mesh is large, else SuperLU.  All agree to about 1e-10 in UV.  Every
        solve is checked (relative residual <= 1e-10) or raises RuntimeError.

    Attributes
    ----------
    mesh : hyperbary.meshio.DiskMesh
    loop : ndarray, shape (L,)
        The boundary loop; :meth:`solve` takes boundary positions in its order.
    W : scipy.sparse.csr_matrix, shape (n, n)
        The weights in use (after the normalization of ``"klein"``).
    negative_weights : int
        How many weights are negative (possible with ``"cotan"``).
    solver : str
        The linear solver in use (``"auto"`` resolved).

    Examples
    --------
    >>> V, F = disk_surface(300)
    >>> solver = TutteSolver(V, F)
    >>> UV1 = solver.solve("circle", radius=2.0)
    >>> UV2 = solver.solve("square", radius=2.0)          # same factorization
    >>> bool(np.all(np.hypot(*UV1.T) < 1)), UV2.shape
    (True, (271, 2))
    >>> UV3 = TutteSolver(V, F, solver="superlu").solve("circle", radius=2.0)
    >>> bool(np.abs(UV3 - UV1).max() < 1e-10)
    True
    """

    def __init__(self, V, F, weights="mean_value", method="klein", t=1e-3, solver="auto"):
        self.method = check_choice(method, "method", METHODS)
        self._requested_solver = _chosen_solver(solver)
        self.mesh = V if isinstance(V, DiskMesh) and F is None else validated_disk_mesh(V, F)
        self.loop = self.mesh.loop
        self.set_weights(weights, t=t)

    @classmethod
    def from_mesh(cls, mesh, weights="mean_value", method="klein", t=1e-3, solver="auto"):
        """The solver of an already checked :class:`~hyperbary.meshio.DiskMesh`
        (no second check), e.g. ``TutteSolver.from_mesh(validated_disk_mesh(V, F))``."""
        if not isinstance(mesh, DiskMesh):
            raise TypeError(f"mesh must be a DiskMesh (from validated_disk_mesh); got {type(mesh).__name__}")
        return cls(mesh, None, weights=weights, method=method, t=t, solver=solver)

    @property
    def n(self):
        return self.mesh.n

    @property
    def W(self):
        if self._W is None:
            i, j, w = self._entries
            self._W = sp.csr_matrix((w, (i, j)), shape=(self.n, self.n))
        return self._W

    def set_weights(self, weights, t=1e-3):
        """Use new weights (a kind name or an (n, n) sparse matrix) and factor
        the system again.  Returns ``self``."""
        mesh = self.mesh
        n = mesh.n
        if isinstance(weights, str):
            check_choice(weights, "weights", WEIGHT_KINDS)
            t = check_real(t, "t", lo=PARAM_T_RANGE[0], hi=PARAM_T_RANGE[1])
            i, j, w = _weight_entries(mesh, weights, t)
            normalized = weights != "paper"
            self.kind = weights
        else:
            if not sp.issparse(weights) and not isinstance(weights, np.ndarray):
                raise TypeError("weights must be a kind name or an (n, n) sparse matrix; "
                                f"got {type(weights).__name__}")
            W = sp.coo_matrix(weights, dtype=np.float64)
            if W.shape != (n, n):
                raise ValueError(f"weights must have shape ({n}, {n}); got {W.shape}")
            W.sum_duplicates()
            if not np.all(np.isfinite(W.data)):
                raise ValueError("weights contain NaN or infinite values")
            interior = np.zeros(n, dtype=bool)
            interior[mesh.interior] = True
            keep = interior[W.row] & (W.row != W.col) & (W.data != 0.0)
            i, j, w = W.row[keep].astype(np.int64), W.col[keep].astype(np.int64), W.data[keep]
            normalized = False
            self.kind = "custom"
        if self.method == "klein":
            if not normalized:
                w = _normalized_entries(n, i, w)
        else:
            s = np.bincount(i, weights=w, minlength=n)
            if np.any(s > 1.0 + 1e-12):
                bad = np.flatnonzero(s > 1.0 + 1e-12)
                raise ValueError(f"method='poincare' needs weights whose rows sum to <= 1 (condition (18)); "
                                 f"{len(bad)} row(s) sum to more (largest {s.max():.6g})")
        self._entries = (i, j, w)
        self._W = None
        self.negative_weights = int(np.count_nonzero(w < 0))
        if self.negative_weights:
            warnings.warn(
                f"{self.negative_weights} of the {self.kind} weights are negative (obtuse angles): "
                "no embedding is guaranteed; check the flipped triangles "
                "(parameterization_quality)", UserWarning, stacklevel=2)
        # the system (I - W_II) x_I = W_IB x_B, assembled from the entries
        k, L = len(mesh.interior), len(self.loop)
        pos = np.full(n, -1, dtype=np.int64)
        pos[mesh.interior] = np.arange(k)
        bpos = np.full(n, -1, dtype=np.int64)
        bpos[self.loop] = np.arange(L)
        ri, cj = pos[i], pos[j]
        inner = cj >= 0
        on_b = ~inner & (bpos[j] >= 0)                     # columns of unreferenced vertices: dropped
        diag = np.arange(k)
        self._M = sp.csr_matrix((np.r_[-w[inner], np.ones(k)], (np.r_[ri[inner], diag], np.r_[cj[inner], diag])),
                                shape=(k, k))
        self._W_IB = sp.csr_matrix((w[on_b], (ri[on_b], bpos[j[on_b]])), shape=(k, L))
        self._lu = None
        self._x_last = None
        self.solver = _chosen_solver(self._requested_solver, k)
        if k:
            self._lu = _BACKENDS[self.solver](self._M)
        return self

    def boundary_positions(self, boundary="circle", radius=DEFAULT_RADIUS, sides=None):
        """Positions (L, 2) in D of the boundary loop (see :func:`boundary_positions`)."""
        return _boundary_positions(self.mesh.V, self.loop, boundary, radius, sides)

    def solve(self, boundary="circle", radius=DEFAULT_RADIUS, sides=None):
        """Solve for the interior, given the boundary.

        Parameters
        ----------
        boundary, radius, sides
            As in :func:`boundary_positions` (a name, or an (L, 2) array of
            positions in D in the order of :attr:`loop`).

        Returns
        -------
        ndarray, shape (n, 2)
            Poincare coordinates; the boundary rows are exactly the given
            positions; rows of unreferenced vertices are NaN.

        Raises
        ------
        RuntimeError
            If the linear solve fails its residual check (or, for
            ``solver="amg"``, does not converge).
        """
        B = self.boundary_positions(boundary, radius, sides)
        if self.method == "klein":
            XB = _poincare_to_klein(B)
            if not isinstance(boundary, str) and not _klein_convexity(XB):
                warnings.warn("the boundary positions do not form a geodesically convex polygon "
                              "(counterclockwise): no embedding is guaranteed", UserWarning, stacklevel=2)
        else:
            XB = B
        UV = np.full((self.n, 2), np.nan)
        UV[self.loop] = B
        if self._lu is not None:
            rhs = np.ascontiguousarray(self._W_IB @ XB)
            XI = self._lu.solve(rhs, x0=self._x_last)
            # Frobenius norms without BLAS (whose threads wake slowly for small arrays)
            scale = np.sqrt(np.einsum("ij,ij->", rhs, rhs))
            r = rhs - self._M @ XI
            res = np.sqrt(np.einsum("ij,ij->", r, r))
            if not np.all(np.isfinite(XI)) or res > PARAM_RESIDUAL_TOL * max(scale, np.finfo(float).tiny):
                raise RuntimeError(f"the {self.solver} solve of the Tutte system failed its check (relative "
                                   f"residual {res / scale if scale else res:.3g} > {PARAM_RESIDUAL_TOL:g})")
            self._x_last = XI
            if self.method == "klein":
                if np.any(one_minus_norm2(XI) <= 0.0):
                    raise ValueError("the Klein solution left the disk (weights or boundary invalid)")
                XI = _klein_to_poincare(XI)
            elif np.any(one_minus_norm2(XI) <= 0.0):
                raise ValueError("the Poincare solution left the disk (weights or boundary invalid)")
            UV[self.mesh.interior] = XI
        return UV


def parameterize(V, F, boundary="circle", radius=DEFAULT_RADIUS, weights="mean_value",
                 method="klein", t=1e-3, sides=None, solver="auto"):
    """Hyperbolic parameterization of a disk-like mesh into the Poincare disk.

    Parameters
    ----------
    V : array_like, shape (n, 3), float
    F : array_like, shape (m, 3), int
        A disk-like triangle mesh (refused otherwise, with the reason).
    boundary : {"circle", "square", "polygon"} or array_like, shape (L, 2)
        Target of the boundary loop (see :func:`boundary_positions`).
    radius : float
        Hyperbolic radius of the circle / circumradius of the polygon.
    weights : {"mean_value", "paper", "uniform", "cotan"} or sparse (n, n)
    method : {"klein", "poincare"}
        ``"klein"``: Tutte-Floater in the Klein model (guaranteed embedding
        for a convex geodesic boundary and positive weights); ``"poincare"``:
        the paper's system (20) in Poincare coordinates.
    t : float
        Parameter of the ``"paper"`` weights, in [1e-5, 1e-1].
    sides : int, optional
        For ``boundary="polygon"``.
    solver : {"auto", "superlu", "pardiso", "amg"}
        The linear solver (see :class:`TutteSolver`, :func:`available_solvers`).

    Returns
    -------
    ndarray, shape (n, 2)
        Texture coordinates in the Poincare disk; NaN rows for vertices that
        no face uses (reported with a UserWarning).

    Raises
    ------
    ValueError, TypeError
        For a mesh that is not a disk, and other bad arguments.
    RuntimeError
        If the linear solve fails (see :class:`TutteSolver`).

    Warns
    -----
    UserWarning
        For unreferenced vertices; for negative weights (``"cotan"``), with
        the number of flipped triangles; for an ``boundary`` array that is
        not geodesically convex (``method="klein"``: no guarantee).

    Examples
    --------
    >>> V, F = disk_surface(300)
    >>> UV = parameterize(V, F, boundary="square")
    >>> parameterization_quality(V, F, UV).flipped
    0
    """
    solver = TutteSolver(V, F, weights=weights, method=method, t=t, solver=solver)
    if len(solver.mesh.unreferenced):
        warnings.warn(f"ignored {len(solver.mesh.unreferenced)} unreferenced vertex(es) (no face uses "
                      f"them; first: {int(solver.mesh.unreferenced[0])}); their rows of UV are NaN",
                      UserWarning, stacklevel=2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # reported below with the flip count
        UV = solver.solve(boundary, radius, sides)
    if not isinstance(boundary, str) and method == "klein" \
            and not _klein_convexity(_poincare_to_klein(UV[solver.loop])):
        warnings.warn("the boundary positions do not form a geodesically convex polygon "
                      "(counterclockwise): no embedding is guaranteed", UserWarning, stacklevel=2)
    if solver.negative_weights:
        q = _quality(solver.mesh, UV)
        warnings.warn(f"{solver.negative_weights} {solver.kind} weights are negative: no embedding "
                      f"guarantee; the result has {q.flipped} flipped and {q.degenerate} degenerate "
                      "triangle(s)", UserWarning, stacklevel=2)
    return UV


# --------------------------------------------------------------------------
# Quality

@dataclass(frozen=True)
class ParameterizationQuality:
    """How good a parameterization is.

    Attributes
    ----------
    faces : int
    flipped : int
        Geodesic triangles with negative orientation.
    degenerate : int
        Geodesic triangles with hyperbolic area below
        ``PARAM_DEGENERATE_AREA_TOL`` times the mean (either orientation).
    area_distortion : tuple (min, median, max)
        Per face, (hyperbolic area / total) / (3-D area / total); 1 is ideal.
    conformal_distortion : tuple (min, median, max)
        Per face, sigma_1 / sigma_2 of the piecewise-linear map from the
        3-D triangle to the disk triangle (>= 1; 1 is conformal).  The disk
        is a conformal model, so this is the hyperbolic angle distortion.
    boundary_error : float or None
        Largest hyperbolic distance from a boundary vertex to its target
        position (when a target was given).
    hyperbolic_area : float
        Total hyperbolic area of the image.
    """

    faces: int
    flipped: int
    degenerate: int
    area_distortion: tuple
    conformal_distortion: tuple
    boundary_error: float | None
    hyperbolic_area: float

    def lines(self):
        """The figures as printable lines."""
        ad, cd = self.area_distortion, self.conformal_distortion
        out = [
            f"faces                {self.faces}",
            f"flipped triangles    {self.flipped}",
            f"degenerate triangles {self.degenerate}",
            f"hyperbolic area      {self.hyperbolic_area:.6g}",
            f"area distortion      min {ad[0]:.4g}  median {ad[1]:.4g}  max {ad[2]:.4g}",
            f"conformal distortion min {cd[0]:.4g}  median {cd[1]:.4g}  max {cd[2]:.4g}",
        ]
        if self.boundary_error is not None:
            out.append(f"boundary error       {self.boundary_error:.3g} (hyperbolic distance)")
        return out

    def __str__(self):
        return "\n".join(self.lines())


def _signed_hyperbolic_areas(U):
    """Signed areas of the geodesic triangles with Poincare vertices U (m, 3, 2).

    On the hyperboloid, tan(A/2) = det[X1 X2 X3] / (1 + cosh a + cosh b + cosh c)
    (the hyperbolic analogue of Van Oosterom-Strackee); the sign of the
    determinant is the orientation of the (straight) Klein triangle.
    """
    u, s = to_disk(U, "poincare")
    X = from_disk(u, s, "hyperboloid")                  # (m, 3, 3)
    det = np.linalg.det(X)
    ch = lambda p, q: 1.0 + 2.0 * np.sum((U[:, p] - U[:, q]) ** 2, axis=-1) / (s[:, p] * s[:, q])  # noqa: E731
    den = 1.0 + ch(0, 1) + ch(1, 2) + ch(2, 0)
    return 2.0 * np.arctan2(det, den)


def _stats(x):
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return (float("nan"),) * 3
    return (float(np.min(x)), float(np.median(x)), float(np.max(x)))


def parameterization_quality(V, F, UV, boundary=None, radius=DEFAULT_RADIUS, sides=None):
    """Flips, degeneracies and distortion of a parameterization into D.

    Parameters
    ----------
    V : array_like, shape (n, 3), float
    F : array_like, shape (m, 3), int
    UV : array_like, shape (n, 2)
        Poincare coordinates (rows of unreferenced vertices are ignored).
    boundary, radius, sides : optional
        The intended boundary (as in :func:`parameterize`); when given, the
        boundary error is measured against it.

    Returns
    -------
    ParameterizationQuality

    Examples
    --------
    >>> V, F = disk_surface(300)
    >>> q = parameterization_quality(V, F, parameterize(V, F), boundary="circle")
    >>> q.flipped, q.degenerate, q.boundary_error < 1e-12
    (0, 0, True)
    """
    return _quality(validated_disk_mesh(V, F), UV, boundary, radius, sides)


def _quality(mesh, UV, boundary=None, radius=DEFAULT_RADIUS, sides=None):
    """:func:`parameterization_quality` of an already checked DiskMesh."""
    V, F = mesh.V, mesh.F
    UV = np.asarray(UV, dtype=np.float64)
    if UV.shape != (mesh.n, 2):
        raise ValueError(f"UV must have shape ({mesh.n}, 2); got {UV.shape}")
    used = np.unique(F)
    if not np.all(np.isfinite(UV[used])):
        raise ValueError("UV has NaN or infinite rows for vertices that faces use")
    if np.any(one_minus_norm2(UV[used]) <= 0.0):
        raise ValueError("UV must lie strictly inside the unit disk (Poincare coordinates)")
    U = UV[F]
    A_h = _signed_hyperbolic_areas(U)
    P = V[F]
    n3 = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    A_3 = 0.5 * np.linalg.norm(n3, axis=1)
    mean_abs = np.mean(np.abs(A_h))
    degenerate = np.abs(A_h) <= PARAM_DEGENERATE_AREA_TOL * mean_abs
    flipped = (A_h < 0) & ~degenerate
    with np.errstate(divide="ignore", invalid="ignore"):
        area_ratio = (A_h / A_h.sum()) / (A_3 / A_3.sum())
        # affine map from the 3-D triangle (in its own plane) to the disk triangle
        e1 = P[:, 1] - P[:, 0]
        e2 = P[:, 2] - P[:, 0]
        l1 = np.linalg.norm(e1, axis=1)
        x2 = np.einsum("ij,ij->i", e2, e1) / l1
        y2 = 2.0 * A_3 / l1
        d1 = U[:, 1] - U[:, 0]
        d2 = U[:, 2] - U[:, 0]
        # J [l1 x2; 0 y2] = [d1 d2]  ->  J = [d1, (d2 - x2 d1 / l1) / y2] columnwise
        c1 = d1 / l1[:, None]
        c2 = (d2 - x2[:, None] * c1) / y2[:, None]
        # singular values of [[a, b], [c, d]] without cancellation: sigma = Q +- R
        a_, b_, c_, d_ = c1[:, 0], c2[:, 0], c1[:, 1], c2[:, 1]
        Q = np.hypot(0.5 * (a_ + d_), 0.5 * (c_ - b_))
        R = np.hypot(0.5 * (a_ - d_), 0.5 * (c_ + b_))
        conformal = (Q + R) / np.abs(Q - R)
    b_err = None
    if boundary is not None:
        target = _boundary_positions(V, mesh.loop, boundary, radius, sides)
        b_err = float(np.max(distance(UV[mesh.loop], target)))
    return ParameterizationQuality(
        faces=len(F), flipped=int(flipped.sum()), degenerate=int(degenerate.sum()),
        area_distortion=_stats(area_ratio), conformal_distortion=_stats(conformal),
        boundary_error=b_err, hyperbolic_area=float(A_h.sum()))


# --------------------------------------------------------------------------
# A built-in surface

def disk_surface(n_vertices=3000):
    """A curved disk-like surface: a cup with a five-lobed wavy rim.

    A hexagonal triangle lattice is mapped radially onto the unit disk (its
    hexagonal rings become circles) and lifted to
    ``z = 0.8 r^2 + 0.25 r^3 cos(5 phi) - 0.35 exp(-r^2 / 0.08)``: a
    non-developable surface with a dimple, so the distortion of a map can be
    seen.  Built vectorized; about ``n_vertices`` vertices (``3 N (N + 1) + 1``
    exactly).

    Parameters
    ----------
    n_vertices : int
        Approximate number of vertices (>= 7).

    Returns
    -------
    V : ndarray, shape (n, 3)
    F : ndarray, shape (m, 3), int64, counterclockwise seen from above

    Examples
    --------
    >>> V, F = disk_surface(100)
    >>> V.shape, F.shape
    ((91, 3), (150, 3))
    """
    n_vertices = check_int(n_vertices, "n_vertices", minimum=7)
    N = max(1, int(round((-3.0 + np.sqrt(9.0 + 12.0 * (n_vertices - 1))) / 6.0)))
    r = np.arange(-N, N + 1)
    I, J = np.meshgrid(r, r, indexing="ij")
    valid = np.abs(I + J) <= N
    index = np.full(I.shape, -1, dtype=np.int64)
    index[valid] = np.arange(int(valid.sum()))
    i, j = I[valid], J[valid]
    x = i + 0.5 * j
    y = (np.sqrt(3.0) / 2.0) * j
    hexnorm = np.maximum(np.maximum(np.abs(i), np.abs(j)), np.abs(i + j)) / N
    rr = np.hypot(x, y)
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(rr > 0, hexnorm / rr, 0.0)
    x, y = x * f, y * f
    rad = np.hypot(x, y)
    phi = np.arctan2(y, x)
    z = 0.8 * rad ** 2 + 0.25 * rad ** 3 * np.cos(5.0 * phi) - 0.35 * np.exp(-rad ** 2 / 0.08)
    V = np.column_stack([x, y, z])
    a = index[:-1, :-1]
    b = index[1:, :-1]
    c = index[:-1, 1:]
    d = index[1:, 1:]
    up = np.stack([a, b, c], axis=-1).reshape(-1, 3)
    down = np.stack([b, d, c], axis=-1).reshape(-1, 3)
    F = np.concatenate([up, down])
    F = F[np.all(F >= 0, axis=1)]
    return V, F
