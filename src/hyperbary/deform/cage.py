"""The cage deformation ``f`` (:class:`CageDeformation`): validation and the forward map.

The map has one evaluation per kind of input: host (NumPy) arrays go to
:func:`hyperbary.deform.forward.evaluate` (the compiled kernel or its NumPy
statement, by the backend switch); arrays of other array-API libraries
(PyTorch, ...) go through :func:`hyperbary.barycentric_coordinates` in their own
namespace, so that gradients flow; dask arrays are mapped chunk by chunk.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._backends import xp as _array_api
from .._backends.deform_kernels import DeformCage, make_cage
from .._tolerances import DEFORM_BOX_MARGIN
from .._validate import as_float_array, as_model_points, check_choice, one_minus_norm2
from ..coordinates import barycentric_coordinates, check_polygon
from ..coordinates import check_sphere_polygon
from .._backends.formulas import sphere_frame
from .._validate import SPHERE_MODEL
from ..geodesics import geodesic
from ..planar import KINDS
from .forward import evaluate, in_polygon
from .inverse import InverseReport, InverseStatus, newton
from .sphere import sphere_newton

__all__ = ["CageDeformation", "PreparedCages", "DEFORM_MODELS", "interpolated_cages", "map_through_coordinates"]

#: The values of ``model`` of :class:`CageDeformation`.
DEFORM_MODELS = ("poincare", "hyperboloid")


@dataclass(frozen=True)
class PreparedCages:
    """The read-only arrays the kernels of a :class:`CageDeformation` use.

    Attributes
    ----------
    forward : DeformCage
        ``f``: coordinates w.r.t. ``P`` applied to ``Q``.
    backward : DeformCage
        The backward map (coordinates w.r.t. ``Q`` applied to ``P``), the inverse's start.
    klein_target : ndarray, shape (n, 2)
        Klein images of ``Q`` (its geodesic edges are their chords).
    target_box : ndarray, shape (4,)
        ``(xmin, xmax, ymin, ymax)`` of a box holding ``Q``.
    """

    forward: DeformCage
    backward: DeformCage
    klein_target: np.ndarray
    target_box: np.ndarray

    @classmethod
    def make(cls, P, SP, Q, SQ, kind, model):
        klein = 2.0 * Q / (2.0 - SQ)[:, None]
        # each geodesic edge lies in the triangle of its ends and the origin (it bows
        # towards the origin and meets the rays to its ends only there)
        lo = np.minimum(Q.min(axis=0), 0.0) - DEFORM_BOX_MARGIN
        hi = np.maximum(Q.max(axis=0), 0.0) + DEFORM_BOX_MARGIN
        return cls(make_cage(P, SP, Q, SQ, kind, model), make_cage(Q, SQ, P, SP, kind, model),
                   klein, np.array([lo[0], hi[0], lo[1], hi[1]]))


def _host_cages(source, target, convex):
    """The cages checked, as read-only host arrays with their ``1 - |u|^2``."""
    P, SP = check_polygon(source, "poincare", convex=convex, name="source")
    Q, SQ = check_polygon(target, "poincare", convex=convex, name="target")
    if len(P) != len(Q):
        raise ValueError(f"source and target must have the same number of vertices; "
                         f"got {len(P)} (source) and {len(Q)} (target)")
    P, Q = P.copy(), Q.copy()
    for a in (P, Q, SP, SQ):
        a.setflags(write=False)
    return P, SP, Q, SQ


def _xp_inputs(points, src, tgt):
    """Points and cages in the namespace, device and floating dtype of the foreign ones among them."""
    foreign = [a for a in (points, src, tgt) if not _array_api.is_numpy(a)]
    xp = _array_api.namespace(*foreign)
    dev = _array_api.device(foreign[0])
    dtype = xp.result_type(*foreign)             # NumPy data takes the foreign arrays' dtype
    if not xp.isdtype(dtype, "real floating"):
        dtype = xp.float64
    arrays = (a if not _array_api.is_numpy(a) else xp.asarray(np.array(a, dtype=np.float64), device=dev)
              for a in (points, src, tgt))
    return (xp, *(xp.astype(a, dtype) for a in arrays))


def map_through_coordinates(u, P, Q, kind, model, xp=np):
    """f at points ``u (m, 2)`` of the cages ``P``, ``Q`` through :func:`hyperbary.barycentric_coordinates`.

    In the array namespace ``xp`` of the arrays (NumPy or any array-API
    library: differentiable there); the statement of ``f`` that the kernels
    of :func:`hyperbary.deform.forward.evaluate` are checked against.
    Points whose image leaves the disk are not masked here.
    """
    om2 = _array_api.one_minus_norm2
    if model == "poincare":
        return barycentric_coordinates(u, P, kind=kind, model="poincare") @ Q
    s, SP, SQ = om2(u, xp), om2(P, xp), om2(Q, xp)
    X = xp.concat([2.0 * u / s[:, None], ((2.0 - s) / s)[:, None]], axis=1)
    Pt = xp.concat([2.0 * P / SP[:, None], ((2.0 - SP) / SP)[:, None]], axis=1)
    lam = barycentric_coordinates(X, Pt, kind=kind, model="hyperboloid")
    # as forward.combine: f = a / (N + b), N^2 = lam^T G lam (positive terms)
    c = lam / SQ
    a = 2.0 * (c @ Q)
    b = xp.sum(c * (2.0 - SQ), axis=-1)
    dq = Q[:, None, :] - Q[None, :, :]
    G = 1.0 + 2.0 * (dq[..., 0] ** 2 + dq[..., 1] ** 2) / (SQ[:, None] * SQ[None, :])
    N2 = xp.sum((lam @ G) * lam, axis=-1)
    good = (N2 > 0.0) & (b > 0.0)
    one = xp.ones_like(N2)
    N = xp.sqrt(xp.where(good, N2, one))
    return xp.where(good[:, None], a / (N + xp.where(good, b, one))[:, None], xp.full_like(a, float("nan")))


class CageDeformation:
    """The cage deformation ``f`` taking the source cage ``P`` to the target cage ``Q``.

    Parameters
    ----------
    source, target : array_like, shape (n, 2)
        Simple geodesic polygons of the Poincare disk with the same ``n >= 3``
        (pixel coordinates: convert with :func:`disk_from_pixels`).
        Wachspress and discrete harmonic coordinates need both convex.
    kind : {"mean_value", "wachspress", "discrete_harmonic"}
    model : {"poincare", "hyperboloid", "sphere"}
        ``"poincare"``: ``f(u) = sum_i phi_i(u; P) q_i`` (the paper's map).
        ``"hyperboloid"``: ``f(v) = normalize(sum_i lambda_i(v; P) Q~_i)`` on
        H^2, isometry-equivariant (see the module docstring).  Points are
        disk points in both.  ``"sphere"``: cages and points are unit vectors
        of R^3 (shape ``(n, 3)``, ``(..., 3)``) and ``f(v) = normalize(sum_i
        lambda_i(v; P) q_i)`` with the spherical coordinates, rotation-equivariant;
        ``inverse`` by Newton's method in the tangent plane (great-circle
        distance ``d(f(x), y) <= 1e-10``).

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
        if model == SPHERE_MODEL:
            self._init_sphere(source, target)
            return
        self.model = check_choice(model, "model", DEFORM_MODELS)
        # arrays of other array-API libraries (PyTorch, ...) are kept for __call__, so that
        # gradients flow to the cage; the checks and the host paths use NumPy copies
        self._foreign = tuple(None if _array_api.is_numpy(a) else a for a in (source, target))
        source, target = (a if f is None else _array_api.to_numpy(a)
                          for a, f in zip((source, target), self._foreign))
        P, SP, Q, SQ = _host_cages(source, target, convex=kind != "mean_value")
        self.source, self.target = P, Q
        #: The arrays of the kernels (:class:`PreparedCages`).
        self.prepared = PreparedCages.make(P, SP, Q, SQ, self.kind, self.model)

    def __repr__(self):
        return (f"CageDeformation(n={len(self.source)}, kind={self.kind!r}, model={self.model!r})")

    # ----------------------------------------------------------------------
    # the sphere (curvature +1): f(v) = normalize(sum_i lambda_i(v; P) q_i), forward map only

    def _init_sphere(self, source, target):
        self.model = SPHERE_MODEL
        self._foreign = tuple(None if _array_api.is_numpy(a) else a for a in (source, target))
        source, target = (a if f is None else _array_api.to_numpy(a)
                          for a, f in zip((source, target), self._foreign))
        convex = self.kind != "mean_value"
        P = check_sphere_polygon(source, convex, name="source").copy()
        Q, m = check_sphere_polygon(target, convex, name="target", return_centre=True)
        Q = Q.copy()
        if len(P) != len(Q):
            raise ValueError(f"source and target must have the same number of vertices; "
                             f"got {len(P)} (source) and {len(Q)} (target)")
        for a in (P, Q):
            a.setflags(write=False)
        self.source, self.target = P, Q
        self.prepared = None               # no compiled kernels of their own: the coordinates' paths
        # the gnomonic chart of the target's hemisphere (great circles: lines), for contains_target
        self._chart = (m,) + sphere_frame(m)
        self._target_chart = self._to_chart(Q)

    def _call_sphere(self, points):
        """``normalize(sum_i lambda_i(v; P) q_i)`` on any path of the coordinates; NaN where the
        coordinates are (outside P for Wachspress / discrete harmonic, beyond the construction's
        domain) and where the combination vanishes."""
        if _array_api.is_dask(points):
            return _array_api.dask_map_points(self._call_sphere, points, 3)
        if _array_api.is_numpy(points) and all(a is None for a in self._foreign):
            v = as_model_points(points, "points", SPHERE_MODEL)
            f = barycentric_coordinates(v.reshape(-1, 3), self.source, self.kind, SPHERE_MODEL) @ self.target
            with np.errstate(invalid="ignore", divide="ignore"):
                f = f / np.linalg.norm(f, axis=1, keepdims=True)
            return f.reshape(v.shape)
        src = self.source if self._foreign[0] is None else self._foreign[0]
        tgt = self.target if self._foreign[1] is None else self._foreign[1]
        xp, v, P, Q = _xp_inputs(points, src, tgt)
        if v.ndim < 1 or v.shape[-1] != 3:
            raise ValueError(f"points must have shape (..., 3); got shape {tuple(v.shape)}")
        lead = tuple(v.shape[:-1])
        f = barycentric_coordinates(xp.reshape(v, (-1, 3)), P, self.kind, SPHERE_MODEL) @ Q
        n = xp.sqrt(xp.sum(f * f, axis=-1, keepdims=True))
        f = f / xp.where(n > 0.0, n, xp.full_like(n, float("nan")))
        return xp.reshape(f, lead + (3,))

    def _to_chart(self, v):
        """Gnomonic chart coordinates ``(e1 . v, e2 . v) / <m, v>`` (NaN where ``<m, v> <= 0``)."""
        m, e1, e2 = self._chart
        a = v @ m
        with np.errstate(divide="ignore", invalid="ignore"):
            k = np.stack([v @ e1, v @ e2], axis=-1) / np.where(a > 0, a, np.nan)[:, None]
        return k

    def _sphere_inverse_flat(self, y):
        """:meth:`inverse_flat` on the sphere (:func:`hyperbary.deform.sphere.sphere_newton`)."""
        m = len(y)
        status = np.full(m, InverseStatus.OUTSIDE, dtype=np.int64)
        x = np.full((m, 3), np.nan)
        it = np.zeros(m, dtype=np.int64)
        res = np.full(m, np.nan)
        idx = np.flatnonzero(self.contains_target(y)) if m else np.zeros(0, dtype=np.int64)
        if len(idx):
            yq = y[idx]
            with np.errstate(invalid="ignore", divide="ignore"):
                x0 = barycentric_coordinates(yq, self.target, self.kind, SPHERE_MODEL) @ self.source
                x0 = x0 / np.linalg.norm(x0, axis=1, keepdims=True)
            x[idx], status[idx], it[idx], res[idx] = sphere_newton(self._call_sphere, yq, x0)
        return x, InverseReport.from_status(status, it, res)

    def __call__(self, points):
        """Images ``f(points)``, shape ``(..., 2)``.

        ``points`` may be an array of any array-API library (PyTorch,
        array-api-strict, ...; through ``array-api-compat``): the result is of
        the same library, on the same device, in its floating dtype, and
        differentiable (PyTorch autograd) with respect to the points and to
        the cages when those were given as such arrays (computed from
        :func:`hyperbary.barycentric_coordinates`).  A dask array gives a
        lazy dask array, computed chunk by chunk.
        """
        if self.model == SPHERE_MODEL:
            return self._call_sphere(points)
        if _array_api.is_dask(points):
            return _array_api.dask_map_points(self._call_numpy, points, 2)
        if not _array_api.is_numpy(points) or any(a is not None for a in self._foreign):
            return self._call_xp(points)
        return self._call_numpy(points)

    def _call_xp(self, points):
        src = self.source if self._foreign[0] is None else self._foreign[0]
        tgt = self.target if self._foreign[1] is None else self._foreign[1]
        xp, u, P, Q = _xp_inputs(points, src, tgt)
        if u.ndim < 1 or u.shape[-1] != 2:
            raise ValueError(f"points must have shape (..., 2); got shape {tuple(u.shape)}")
        lead = tuple(u.shape[:-1])
        f = map_through_coordinates(xp.reshape(u, (-1, 2)), P, Q, self.kind, self.model, xp)
        off = ~(_array_api.one_minus_norm2(f, xp) > 0.0)
        f = xp.where(off[:, None], xp.full_like(f, float("nan")), f)
        return xp.reshape(f, lead + (2,))

    def _call_numpy(self, points):
        u = as_model_points(points, "points", "poincare")
        f = evaluate(u.reshape(-1, 2), self.prepared.forward)
        with np.errstate(invalid="ignore"):
            f[~(one_minus_norm2(f) > 0.0)] = np.nan
        return f.reshape(u.shape)

    def contains_target(self, points):
        """Whether disk points ``(..., 2)`` lie in the target cage ``Q`` (boundary included);
        unit vectors ``(..., 3)`` for ``model="sphere"``.

        Returns
        -------
        ndarray of bool, shape (...)
        """
        if self.model == SPHERE_MODEL:
            v = as_model_points(points, "points", SPHERE_MODEL)
            k = self._to_chart(v.reshape(-1, 3))
            inside = np.zeros(len(k), dtype=bool)
            seen = np.isfinite(k).all(axis=1)
            inside[seen] = in_polygon(k[seen], self._target_chart)
            return inside.reshape(v.shape[:-1])
        u = as_model_points(points, "points", "poincare")
        return self._in_target(u.reshape(-1, 2)).reshape(u.shape[:-1])

    def _in_target(self, u):
        """Crossing number on the Klein images (geodesic edges are chords), boundary included."""
        u = np.ascontiguousarray(u, dtype=np.float64)
        s = one_minus_norm2(u)
        return in_polygon(2.0 * u / (2.0 - s)[:, None], self.prepared.klein_target)

    def inverse(self, points, errors="raise", full_output=False):
        """The exact inverse ``f^-1`` on the target cage ``Q``.

        Newton's method on ``f`` (Jacobian analytic with numba, by forward
        differences without, with backtracking so that every step decreases
        the residual), started from
        the backward map ``sum_i phi_i(y; Q) p_i`` (its hyperboloid analogue
        for ``model="hyperboloid"``), until ``d(f(x), y) <= 1e-10`` in the
        disk's hyperbolic metric.  For ``model="sphere"`` the points are unit
        vectors ``(..., 3)`` and Newton's method runs in the tangent plane
        (:mod:`hyperbary.deform.sphere`) until the great-circle distance
        ``d(f(x), y) <= 1e-10``.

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
        dim = 3 if self.model == SPHERE_MODEL else 2
        y = as_model_points(points, "points", SPHERE_MODEL if dim == 3 else "poincare")
        lead = y.shape[:-1]
        x, rep = self.inverse_flat(y.reshape(-1, dim))
        if errors == "raise" and not rep.converged.all():
            raise ValueError(
                f"points: {rep.n_points - int(rep.converged.sum())} of {rep.n_points} point(s) cannot be "
                f"inverted ({rep.n_outside} outside the target cage, {rep.n_failed} where Newton's method "
                f"did not converge); pass errors='nan' to get NaN there")
        x = x.reshape(lead + (dim,))
        if not full_output:
            return x
        return x, rep.reshape(lead)

    def inverse_flat(self, y):
        """:meth:`inverse` of checked disk points ``y (m, 2)``, errors as NaN, with its report."""
        if self.model == SPHERE_MODEL:
            return self._sphere_inverse_flat(y)
        m = len(y)
        status = np.full(m, InverseStatus.OUTSIDE, dtype=np.int64)
        idx = np.flatnonzero(self._in_target(y))
        x = np.full((m, 2), np.nan)
        it = np.zeros(m, dtype=np.int64)
        res = np.full(m, np.nan)
        if len(idx):
            yq = y[idx]
            x0 = evaluate(yq, self.prepared.backward)
            x[idx], status[idx], it[idx], res[idx] = newton(yq, x0, self.prepared.forward)
        return x, InverseReport.from_status(status, it, res)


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
