"""The inverse of a cage deformation of the sphere (``CageDeformation(..., model="sphere")``).

Newton's method in the tangent plane: ``x`` moves as ``normalize(x + u1 e1 + u2 e2)``
in the frame ``(e1, e2)`` at ``x`` (:func:`hyperbary._backends.formulas.sphere_frame`),
the residual is ``f(x)`` in the frame at ``y`` (zero exactly when ``f(x) = y``
near ``y``), the Jacobian by forward differences (step ``DEFORM_FD_STEP``), and
every accepted step decreases the great-circle distance ``d(f(x), y)``
(backtracking).  Vectorized over the points; the start is the backward map
``normalize(sum_i lambda_i(y; Q) p_i)``.
"""

from __future__ import annotations

import numpy as np

from .._backends.deform_kernels import InverseStatus
from .._backends.formulas import sphere_frame
from .._tolerances import DEFORM_FD_STEP, DEFORM_INVERSE_TOL, DEFORM_MAX_HALVINGS, DEFORM_MAX_NEWTON_STEPS

__all__ = ["sphere_newton"]


def _normalize(x):
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def _distance(a, b):
    """Great-circle distance, inf where ``a`` is undefined (NaN)."""
    c = np.cross(a, b)
    d = np.arctan2(np.sqrt((c * c).sum(axis=-1)), (a * b).sum(axis=-1))
    return np.where(np.isfinite(d), d, np.inf)


def sphere_newton(f, y, x0):
    """Solve ``f(x) = y`` for unit vectors ``y (k, 3)`` from the starts ``x0 (k, 3)``.

    ``f`` maps ``(k, 3)`` unit vectors to ``(k, 3)`` (NaN where undefined).

    Returns
    -------
    x : ndarray, shape (k, 3)
        NaN where not converged.
    status : ndarray of int, shape (k,)
        :class:`hyperbary.deform.InverseStatus` codes.
    iterations : ndarray of int, shape (k,)
    residual : ndarray, shape (k,)
        ``d(f(x), y)`` in radians.
    """
    k = len(y)
    ey1, ey2 = sphere_frame(y)

    def evaluate(x, rows):
        with np.errstate(invalid="ignore"):
            fx = f(x)
        r = np.stack([(fx * ey1[rows]).sum(axis=-1), (fx * ey2[rows]).sum(axis=-1)], axis=-1)
        return r, _distance(fx, y[rows])

    x = np.array(x0, dtype=np.float64)
    status = np.full(k, InverseStatus.MAX_ITERATIONS, dtype=np.int64)
    iters = np.zeros(k, dtype=np.int64)
    active = np.isfinite(x).all(axis=1)
    status[~active] = InverseStatus.BAD_START
    r = np.full((k, 2), np.nan)
    d = np.full(k, np.inf)
    rows = np.flatnonzero(active)
    if len(rows):
        r[rows], d[rows] = evaluate(x[rows], rows)
    bad = active & ~np.isfinite(d)
    status[bad] = InverseStatus.BAD_START
    active &= ~bad
    h = DEFORM_FD_STEP
    for step in range(DEFORM_MAX_NEWTON_STEPS + 1):
        conv = active & (d <= DEFORM_INVERSE_TOL)
        status[conv] = InverseStatus.CONVERGED
        iters[conv] = step
        active &= ~conv
        if step == DEFORM_MAX_NEWTON_STEPS or not active.any():
            break
        a = np.flatnonzero(active)
        xa = x[a]
        e1, e2 = sphere_frame(xa)
        r1, _ = evaluate(_normalize(xa + h * e1), a)
        r2, _ = evaluate(_normalize(xa + h * e2), a)
        J00, J10 = (r1[:, 0] - r[a, 0]) / h, (r1[:, 1] - r[a, 1]) / h
        J01, J11 = (r2[:, 0] - r[a, 0]) / h, (r2[:, 1] - r[a, 1]) / h
        with np.errstate(divide="ignore", invalid="ignore"):
            det = J00 * J11 - J01 * J10
            u1 = -(J11 * r[a, 0] - J01 * r[a, 1]) / det
            u2 = -(-J10 * r[a, 0] + J00 * r[a, 1]) / det
        move = u1[:, None] * e1 + u2[:, None] * e2
        t = np.ones(len(a))
        pending = np.isfinite(move).all(axis=1)
        accepted = np.zeros(len(a), dtype=bool)
        for _ in range(DEFORM_MAX_HALVINGS):
            p = np.flatnonzero(pending)
            if not len(p):
                break
            xn = _normalize(xa[p] + t[p, None] * move[p])
            rn, dn = evaluate(xn, a[p])
            ok = dn < d[a[p]]
            q = a[p[ok]]
            x[q], r[q], d[q] = xn[ok], rn[ok], dn[ok]
            accepted[p[ok]] = True
            pending[p[ok]] = False
            t[p[~ok]] *= 0.5
        stalled = a[~accepted]
        status[stalled] = InverseStatus.STALLED
        iters[stalled] = step
        active[stalled] = False
    iters[active] = DEFORM_MAX_NEWTON_STEPS
    x[status != InverseStatus.CONVERGED] = np.nan
    d[~np.isfinite(d)] = np.nan
    return x, status, iters, d
