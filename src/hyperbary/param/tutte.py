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

import warnings

import numpy as np
import scipy.sparse as sp

from .._backends import mesh_kernels
from .._tolerances import PARAM_CONVEX_TOL, PARAM_RESIDUAL_TOL, PARAM_ROW_SUM_TOL, PARAM_T_RANGE, PARAM_WINDING_TOL
from .._validate import check_choice, check_real, one_minus_norm2
from ..mesh import DiskMesh, validated_disk_mesh
from ..models import from_disk, to_disk
from .boundary import DEFAULT_RADIUS, loop_positions
from .quality import quality_of
from ..linalg import linear_solver, resolve_solver
from .weights import (WEIGHT_KINDS, matrix_entries, mean_value_system, normalized_entries, numpy_weight_entries,
                      system_entries, system_positions)

__all__ = ["METHODS", "TutteSolver", "parameterize"]

#: Linear systems of :func:`parameterize`.
METHODS = ("klein", "poincare")


def _klein_convexity(K):
    """True if the closed polygon K (L, 2) turns left (weakly) at every vertex."""
    d1 = K - np.roll(K, 1, axis=0)
    d2 = np.roll(K, -1, axis=0) - K
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    scale = np.linalg.norm(d1, axis=1) * np.linalg.norm(d2, axis=1)
    winding = np.sum(np.arctan2(cross, np.einsum("ij,ij->i", d1, d2)))
    return bool(np.all(cross >= -PARAM_CONVEX_TOL * scale) and abs(winding - 2 * np.pi) < PARAM_WINDING_TOL)


def _poincare_to_klein(u):
    u, s = to_disk(np.asarray(u, dtype=np.float64), "poincare")
    return from_disk(u, s, "klein")


def _klein_to_poincare(k):
    return to_disk(np.asarray(k, dtype=np.float64), "klein")[0]


def _csr_system(mesh, mp, mi, md, bp, bi, bd):
    """``M`` (k, k) and ``W_IB`` (k, L) of their CSR arrays."""
    k, L = len(mesh.interior), len(mesh.loop)
    return sp.csr_matrix((md, mi, mp), shape=(k, k)), sp.csr_matrix((bd, bi, bp), shape=(k, L))


def _tutte_system(mesh, i, j, w):
    """The system ``(I - W_II) x_I = W_IB x_B`` of the weights ``(i, j, w)`` (no
    repeated ``(i, j)``): ``M`` (k, k) and ``W_IB`` (k, L) in CSR with sorted
    indices, rows in the order of ``mesh.interior``, columns of ``W_IB`` in the
    order of ``mesh.loop``; weights to unreferenced vertices are dropped."""
    k, L = len(mesh.interior), len(mesh.loop)
    pos, bpos = system_positions(mesh)
    kernels = mesh_kernels.active(len(mesh.F))
    if kernels is not None:               # straight into CSR
        return _csr_system(mesh, *kernels.tutte_csr(k, i, j, w, pos, bpos))
    ri, cj = pos[i], pos[j]
    inner = cj >= 0
    on_b = ~inner & (bpos[j] >= 0)                     # columns of unreferenced vertices: dropped
    diag = np.arange(k)
    M = sp.csr_matrix((np.r_[-w[inner], np.ones(k)], (np.r_[ri[inner], diag], np.r_[cj[inner], diag])),
                      shape=(k, k))
    return M, sp.csr_matrix((w[on_b], (ri[on_b], bpos[j[on_b]])), shape=(k, L))


class TutteSolver:
    """A hyperbolic Tutte system of one mesh, factored once, solved for any
    boundary.

    Parameters
    ----------
    V : array_like, shape (n, 3), float
    F : array_like, shape (m, 3), int
        A disk-like mesh (checked by :func:`hyperbary.mesh.validated_disk_mesh`).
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
    mesh : hyperbary.mesh.DiskMesh
    loop : ndarray, shape (L,)
        The boundary loop; :meth:`solve` takes boundary positions in its order.
    W : scipy.sparse.csr_matrix, shape (n, n)
        The weights in use (after the normalization of ``"klein"``).
    negative_weights : int
        How many weights are negative (possible with ``"cotan"``).
    solver : str
        The linear solver in use (``"auto"`` resolved).
    linear_solver : hyperbary.linalg.LinearSolver or None
        Its factorization (None when there are no interior vertices).

    Examples
    --------
    >>> from hyperbary.data import disk_surface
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
        self._requested_solver = resolve_solver(solver)
        self.mesh = V if isinstance(V, DiskMesh) and F is None else validated_disk_mesh(V, F)
        self.loop = self.mesh.loop
        self.set_weights(weights, t=t)

    @classmethod
    def from_mesh(cls, mesh, weights="mean_value", method="klein", t=1e-3, solver="auto"):
        """The solver of an already checked :class:`~hyperbary.mesh.DiskMesh`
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
            if self._entries is None:             # the system was made without them
                M, W = self._M, self._W_IB
                self._entries = system_entries(self.mesh, M.indptr, M.indices, M.data, W.indptr, W.indices, W.data)
            i, j, w = self._entries
            self._W = sp.csr_matrix((w, (i, j)), shape=(self.n, self.n))
        return self._W

    def set_weights(self, weights, t=1e-3):
        """Use new weights (a kind name or an (n, n) sparse matrix) and factor
        the system again.  Returns ``self``."""
        mesh = self.mesh
        n = mesh.n
        system = None
        if isinstance(weights, str):
            check_choice(weights, "weights", WEIGHT_KINDS)
            t = check_real(t, "t", lo=PARAM_T_RANGE[0], hi=PARAM_T_RANGE[1])
            self.kind = weights
            if weights == "mean_value":   # rows normalized to 1: the system of either method
                system = mean_value_system(mesh)
            if system is None:        # the other kinds; mean value where the kernels are off or refuse the mesh
                i, j, w = numpy_weight_entries(mesh, weights, t)
            normalized = weights != "paper"
        else:
            i, j, w = matrix_entries(mesh, weights)
            normalized = False
            self.kind = "custom"
        if system is not None:
            *csr, self.negative_weights = system
            self._entries = None
            self._M, self._W_IB = _csr_system(mesh, *csr)
        else:
            if self.method == "klein":
                if not normalized:
                    w = normalized_entries(n, i, w)
            else:
                s = np.bincount(i, weights=w, minlength=n)
                if np.any(s > 1.0 + PARAM_ROW_SUM_TOL):
                    bad = np.flatnonzero(s > 1.0 + PARAM_ROW_SUM_TOL)
                    raise ValueError(f"method='poincare' needs weights whose rows sum to <= 1 (condition (18)); "
                                     f"{len(bad)} row(s) sum to more (largest {s.max():.6g})")
            self._entries = (i, j, w)
            self.negative_weights = int(np.count_nonzero(w < 0))
            self._M, self._W_IB = _tutte_system(mesh, i, j, w)
        self._W = None
        if self.negative_weights:
            warnings.warn(
                f"{self.negative_weights} of the {self.kind} weights are negative (obtuse angles): "
                "no embedding is guaranteed; check the flipped triangles "
                "(parameterization_quality)", UserWarning, stacklevel=2)
        k = self._M.shape[0]
        self.linear_solver = None
        self._x_last = None
        self.solver = resolve_solver(self._requested_solver, k)
        if k:
            self.linear_solver = linear_solver(self.solver, self._M)
        return self

    def boundary_positions(self, boundary="circle", radius=DEFAULT_RADIUS, sides=None):
        """Positions (L, 2) in D of the boundary loop (see :func:`boundary_positions`)."""
        return loop_positions(self.mesh.V, self.loop, boundary, radius, sides)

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
        kernels = mesh_kernels.active(len(self.mesh.F))
        if self.linear_solver is not None and kernels is not None:
            self._solve_compiled(kernels, XB, UV)
        elif self.linear_solver is not None:
            rhs = np.ascontiguousarray(self._W_IB @ XB)
            XI = self.linear_solver.solve(rhs, x0=self._x_last)
            # Frobenius norms without BLAS (whose threads wake slowly for small arrays)
            scale = np.sqrt(np.einsum("ij,ij->", rhs, rhs))
            r = rhs - self._M @ XI
            res = np.sqrt(np.einsum("ij,ij->", r, r))
            self._check_residual(res, scale, np.all(np.isfinite(XI)))
            self._x_last = XI
            if self.method == "klein":
                om = one_minus_norm2(XI)
                if np.any(om <= 0.0):
                    raise self._outside_error()
                q = np.sqrt(om)                       # to_disk(XI, "klein"), its 1 - |k|^2 reused
                XI = XI / (1.0 + q)[:, None]
            elif np.any(one_minus_norm2(XI) <= 0.0):
                raise self._outside_error()
            UV[self.mesh.interior] = XI
        return UV

    def _check_residual(self, res, scale, finite):
        """Raise RuntimeError unless the solution is ``finite`` and its residual norm
        ``res`` is within PARAM_RESIDUAL_TOL of the right-hand side's norm ``scale``."""
        if not finite or res > PARAM_RESIDUAL_TOL * max(scale, np.finfo(float).tiny):
            raise RuntimeError(f"the {self.solver} solve of the Tutte system failed its check (relative "
                               f"residual {res / scale if scale else res:.3g} > {PARAM_RESIDUAL_TOL:g})")

    def _outside_error(self):
        """The ValueError of a solution that left the unit disk."""
        model = "Klein" if self.method == "klein" else "Poincare"
        return ValueError(f"the {model} solution left the disk (weights or boundary invalid)")

    def _solve_compiled(self, kernels, XB, UV):
        """:meth:`solve`'s right-hand side, check and placing of the interior in compiled
        passes (the same bits of ``UV``; no (k, 2) temporaries): into ``UV``."""
        M, W = self._M, self._W_IB
        rhs = kernels.tutte_rhs(W.indptr, W.indices, W.data, np.ascontiguousarray(XB, dtype=np.float64),
                                np.empty((M.shape[0], 2), order="F"))
        XI = self.linear_solver.solve(rhs, x0=self._x_last)
        XI = np.ascontiguousarray(XI)
        res2, scale2, nonfinite, outside = kernels.tutte_finish(M.indptr, M.indices, M.data, rhs, XI,
                                                                self.mesh.interior, self.method == "klein", UV)
        self._check_residual(np.sqrt(res2), np.sqrt(scale2), not nonfinite)
        self._x_last = XI
        if outside:
            raise self._outside_error()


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
        the number of flipped triangles; for ``method="poincare"`` whose
        result has flipped triangles, with their number (positive weights
        guarantee nothing there: a square boundary of radius 8 flips 64 of
        the 486 triangles of ``disk_surface(300)``); for a ``boundary``
        array that is not geodesically convex (``method="klein"``: no
        guarantee).

    Examples
    --------
    >>> from hyperbary.data import disk_surface
    >>> from hyperbary.param import parameterization_quality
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
        q = quality_of(solver.mesh, UV)
        warnings.warn(f"{solver.negative_weights} {solver.kind} weights are negative: no embedding "
                      f"guarantee; the result has {q.flipped} flipped and {q.degenerate} degenerate "
                      "triangle(s)", UserWarning, stacklevel=2)
    elif method == "poincare":
        # the paper's system makes Euclidean combinations in the disk, where geodesics bow:
        # positive weights guarantee nothing there, so count what happened
        q = quality_of(solver.mesh, UV)
        if q.flipped:
            warnings.warn(f"method='poincare' (the paper's system (20)) flipped {q.flipped} of the {q.faces} "
                          "triangles (geodesic triangles overlap); method='klein' guarantees an embedding "
                          "for a convex boundary", UserWarning, stacklevel=2)
    return UV
