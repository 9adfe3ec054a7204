"""The inverse of a cage deformation: Newton's method, its status codes and its report.

Newton's method is stated twice, once per backend: vectorized over the points
in NumPy (:func:`newton_numpy`, Jacobian by forward differences) and point by
point in the compiled kernel (``_py_solve`` of
:mod:`hyperbary._backends.deform_kernels`, Jacobian analytic), the same
algorithm: the Jacobian is reused while the residual is below
``DEFORM_JAC_REUSE`` (recomputed if a reused one fails to give a decrease),
and each step is halved until the residual decreases.  Both report an
:class:`InverseStatus` per point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._backends import deform_kernels
from .._backends.deform_kernels import InverseStatus, NewtonOptions
from .._tolerances import (
    DEFORM_FD_STEP,
    DEFORM_INVERSE_TOL,
    DEFORM_JAC_REUSE,
    DEFORM_MAX_HALVINGS,
    DEFORM_MAX_NEWTON_STEPS,
)
from .._validate import one_minus_norm2
from .forward import evaluate_numpy

__all__ = ["InverseStatus", "InverseReport", "NotInvertibleWarning", "newton", "newton_numpy",
           "newton_options", "residual_from_z2"]


class NotInvertibleWarning(UserWarning):
    """Some pixels inside the target cage have no preimage that Newton's method could find."""


@dataclass(frozen=True)
class InverseReport:
    """What :meth:`CageDeformation.inverse` (or :func:`warp_image`) could invert.

    The arrays have the points' leading shape.

    Attributes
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
    status : ndarray of int8 or None
        The :class:`InverseStatus` of each point (``converged`` is
        ``status == CONVERGED``, ``outside`` is ``status == OUTSIDE``).
    """

    converged: np.ndarray
    outside: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    status: np.ndarray = None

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

    @classmethod
    def from_status(cls, status, iterations, residual):
        """The report of per-point :class:`InverseStatus` codes."""
        status = np.asarray(status)
        return cls(status == InverseStatus.CONVERGED, status == InverseStatus.OUTSIDE,
                   np.asarray(iterations, dtype=np.int64), residual, status)

    def reshape(self, shape):
        """The report with every array reshaped to ``shape``."""
        return InverseReport(*(None if a is None else a.reshape(shape) for a in
                               (self.converged, self.outside, self.iterations, self.residual, self.status)))


def newton_options(tol=DEFORM_INVERSE_TOL):
    """Newton's settings for the hyperbolic tolerance ``tol`` (squared half-sinh thresholds).

    Examples
    --------
    >>> newton_options(1e-10).maxit
    40
    """
    return NewtonOptions(np.sinh(0.5 * tol) ** 2, np.sinh(0.5 * DEFORM_JAC_REUSE) ** 2,
                         DEFORM_MAX_NEWTON_STEPS, DEFORM_MAX_HALVINGS)


def residual_from_z2(z2):
    """The hyperbolic distance ``d`` of ``z2 = sinh^2(d / 2)``."""
    return 2.0 * np.arcsinh(np.sqrt(z2))


def _z2(f, y, sy):
    """sinh^2(d(f, y) / 2) = |f - y|^2 / ((1-|f|^2)(1-|y|^2)); inf where f is undefined or off the disk."""
    sf = one_minus_norm2(f)
    with np.errstate(invalid="ignore"):
        good = sf > 0.0
        d = f - y
        z = (d[:, 0] ** 2 + d[:, 1] ** 2) / np.where(good, sf * sy, 1.0)
    return np.where(good, z, np.inf)


def newton(y, x0, cage, tol=DEFORM_INVERSE_TOL):
    """Solve f(x) = y for all points ``y (m, 2)`` from the starts ``x0 (m, 2)``.

    ``cage`` is the forward :class:`~hyperbary._backends.deform_kernels.DeformCage`.
    Returns ``x`` (NaN where it failed), the :class:`InverseStatus` codes,
    iterations and residual (the hyperbolic distance ``d(f(x), y)``).
    """
    y = np.ascontiguousarray(y, dtype=np.float64)
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    opts = newton_options(tol)
    kernels = deform_kernels.active()
    m = len(y)
    if kernels is None:
        x, z2, it, status = newton_numpy(y, x0, cage, opts)
    else:
        x, z2, it, status = np.empty((m, 2)), np.empty(m), np.empty(m, np.int64), np.empty(m, np.int64)
        if m:
            kernels.newton(y, x0, cage, opts, x, z2, it, status)
    x[status != InverseStatus.CONVERGED] = np.nan
    return x, status, it, residual_from_z2(z2)


def _jacobian_numpy(x, f, cage):
    h = DEFORM_FD_STEP * one_minus_norm2(x)
    J = np.empty((len(x), 2, 2))
    for k in range(2):  # the two coordinate directions
        xh = x.copy()
        xh[:, k] += h
        J[:, :, k] = (evaluate_numpy(xh, cage) - f) / h[:, None]
    return J


def newton_numpy(y, x0, cage, opts):
    """The algorithm of the kernel's ``_py_solve``, vectorized over the points (a loop over iterations).

    Returns ``x``, ``sinh^2(residual / 2)``, iterations and :class:`InverseStatus` codes.
    """
    z2tol, z2reuse, maxit, maxhalv = opts
    m = len(y)
    sy = one_minus_norm2(y)
    x = x0.copy()
    it = np.zeros(m, dtype=np.int64)
    status = np.full(m, InverseStatus.CONVERGED, dtype=np.int64)
    z2 = np.full(m, np.inf)
    f = np.full((m, 2), np.nan)
    J = np.zeros((m, 2, 2))
    have_j = np.zeros(m, dtype=bool)
    good = np.isfinite(x).all(axis=1)
    good[good] = one_minus_norm2(x[good]) > 0.0
    gi = np.flatnonzero(good)
    f[gi] = evaluate_numpy(x[gi], cage)
    z2[gi] = _z2(f[gi], y[gi], sy[gi])
    status[~np.isfinite(z2)] = InverseStatus.BAD_START
    active = np.flatnonzero((status == InverseStatus.CONVERGED) & (z2 > z2tol))
    while len(active):  # a loop over iterations, all points at once
        out = it[active] >= maxit
        status[active[out]] = InverseStatus.MAX_ITERATIONS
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
        for _h in range(maxhalv):  # step halving, on the points not yet improved
            if not len(pending):
                break
            pts = active[pending]
            xs = x[pts] + t[pending, None] * step[pending]
            zs = np.full(len(pending), np.inf)
            fs = np.full((len(pending), 2), np.nan)
            inside = one_minus_norm2(xs) > 0.0
            if inside.any():
                fs[inside] = evaluate_numpy(xs[inside], cage)
                zs[inside] = _z2(fs[inside], y[pts[inside]], sy[pts[inside]])
            better = zs < z2[pts]
            b = pts[better]
            x[b], f[b], z2[b] = xs[better], fs[better], zs[better]
            ok[pending[better]] = True
            pending = pending[~better]
            t[pending] *= 0.5
        stalled = ~ok & fresh
        status[active[stalled]] = InverseStatus.STALLED
        have_j[active[~ok & ~fresh]] = False          # retry with a fresh Jacobian
        active = active[~stalled & (z2[active] > z2tol)]
    return x, z2, it, status
