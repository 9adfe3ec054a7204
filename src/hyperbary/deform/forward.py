"""The map ``f`` of a prepared cage at disk points: NumPy, or the compiled kernel.

The one evaluation of ``f`` per backend on host arrays: :func:`evaluate`
runs the compiled kernel when the backend switch says numba
(:func:`hyperbary.get_backend`), the NumPy statement below otherwise; both
follow the core's rim-accurate evaluation (Moebius translation of the cage to
the query, planar coordinates of the Klein image there).
"""

from __future__ import annotations

import numpy as np

from .._backends import KIND_CODE, MODEL_CODE, deform_kernels
from .._backends.formulas import gnomonic, offset_rounding, planar_weights
from .._tolerances import DEFORM_BLOCK, DEFORM_EDGE_REL
from .._validate import one_minus_norm2

__all__ = ["evaluate", "evaluate_numpy", "combine", "in_polygon"]

_POINCARE = MODEL_CODE["poincare"]
_KIND_NAME = {code: name for name, code in KIND_CODE.items()}


def combine(lam, s, cage):
    """f from the hyperbolic coordinates ``lam (m, n)`` (w.r.t. ``cage.A``) of points with ``1-|u|^2 = s``.

    ``cage`` is a :class:`hyperbary._backends.deform_kernels.DeformCage`.
    """
    if cage.model == _POINCARE:                              # phi = s / S_i * lambda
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


def evaluate_numpy(x, cage):
    """f at disk points ``x (m, 2)`` in NumPy, in blocks; NaN where undefined."""
    m = len(x)
    out = np.empty((m, 2))
    kind = _KIND_NAME[cage.kind]
    for lo in range(0, m, DEFORM_BLOCK):  # blocks of points, each vectorized
        xb = x[lo:lo + DEFORM_BLOCK]
        sb = one_minus_norm2(xb)
        k, c = gnomonic(cage.A[None], cage.SA[None], xb[:, None], sb[:, None])
        delta = offset_rounding(cage.A[None], xb[:, None], sb[:, None], c)
        lam = planar_weights(k, kind, delta=delta) * ((cage.SA * sb[:, None]) * c)   # lambda_hat / cosh(theta)
        out[lo:lo + DEFORM_BLOCK] = combine(lam, sb, cage)
    return out


def evaluate(x, cage):
    """f at disk points ``x (m, 2)``; NaN where undefined (the image may leave the disk).

    Examples
    --------
    >>> from hyperbary._backends.deform_kernels import make_cage
    >>> Z = 0.5 * np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    >>> S = 1.0 - (Z ** 2).sum(axis=1)
    >>> evaluate(Z, make_cage(Z, S, Z, S, "mean_value", "poincare")).round(12) + 0.0
    array([[ 0.5,  0. ],
           [ 0. ,  0.5],
           [-0.5,  0. ]])
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    kernels = deform_kernels.active()
    if kernels is None:
        return evaluate_numpy(x, cage)
    f = np.empty((len(x), 2))
    if len(x):
        kernels.batch(x, cage, f)
    return f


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
        edge |= (np.abs(cross) <= DEFORM_EDGE_REL * le2) & (along >= 0.0) & (along <= le2)
        straddle = (ay > py) != (by > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            xint = ax + (py - ay) * ex / ey
        inside ^= straddle & (px < xint)
    return inside | edge


def in_polygon(k, K):
    """Whether planar points ``k (m, 2)`` lie in the polygon ``K (n, 2)``, boundary included.

    Crossing number; a point within ``DEFORM_EDGE_REL`` edge lengths of an
    edge counts as on it.

    Examples
    --------
    >>> in_polygon(np.array([[0.1, 0.1], [2.0, 0.0], [0.5, 0.0]]), np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]))
    array([ True, False,  True])
    """
    k = np.ascontiguousarray(k, dtype=np.float64)
    kernels = deform_kernels.active()
    if kernels is None:
        return _in_polygon_numpy(k, K)
    out = np.empty(len(k), dtype=bool)
    if len(k):
        kernels.in_polygon(k, np.ascontiguousarray(K, dtype=np.float64), out)
    return out
