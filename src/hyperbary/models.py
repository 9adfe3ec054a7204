"""The four models of the hyperbolic plane, and exact conversions between them.

Conventions
-----------
* ``"hyperboloid"``: points ``(x, y, z)`` of the upper sheet of
  ``x**2 + y**2 - z**2 = -1``, ``z > 0``.  The time-like coordinate is **last**,
  as in Bensad & Ikemakhen (2022).  geomstats and geoopt put it *first*; reorder
  with ``X[..., [1, 2, 0]]`` when exchanging data with them.
* ``"poincare"``: the Poincare disk ``|u| < 1``, metric ``4|du|^2 / (1-|u|^2)^2``.
* ``"klein"``: the Beltrami-Klein disk ``k = (x, y) / z``; geodesics are chords.
* ``"halfplane"``: the upper half-plane ``y > 0``, reached from the disk by the
  Cayley map ``w = i (1 + u) / (1 - u)`` (so the disk's centre goes to ``i``).
* ``"euclidean"``: the flat plane, for the planar coordinate families.

Every conversion goes through the Poincare disk together with the quantity
``s = 1 - |u|**2`` computed *without* cancellation (from ``z`` on the
hyperboloid, from ``sqrt(1 - |k|**2)`` in Klein, by exact splitting in the
disk), which keeps all digits for points within 1e-9 of the rim.
"""

from __future__ import annotations

import numpy as np

from ._backends import formulas
from ._validate import (
    ALL_MODELS,
    HYPERBOLIC_MODELS,
    SPHERE_MODEL,
    as_float_array,
    as_model_points,
    check_model,
    check_representable,
    one_minus_norm2,
)

__all__ = ["MODELS", "convert", "lorentz_inner", "distance", "SPHERE_MODEL", "GEOMETRIES", "sphere_distance"]

#: Names of the supported models, hyperbolic ones first.
MODELS = ALL_MODELS

#: The models of each geometry (curvature -1, 0, +1).  ``"sphere"`` (unit
#: vectors of R^3) is kept out of :data:`MODELS`, whose models all convert
#: into one another (or are the plane): no map of the sphere to the hyperbolic
#: plane is an isometry.
GEOMETRIES = {"hyperbolic": HYPERBOLIC_MODELS, "euclidean": ("euclidean",), "spherical": (SPHERE_MODEL,)}


def lorentz_inner(x, y):
    """Lorentz product ``<x, y> = x1 y1 + x2 y2 - x3 y3`` over the last axis.

    Parameters
    ----------
    x, y : array_like, shape (..., 3)
        Broadcastable arrays of vectors of R^3 (time coordinate last).

    Returns
    -------
    ndarray, shape (...)

    Examples
    --------
    >>> lorentz_inner([0.0, 0.0, 1.0], [0.0, 0.0, 1.0])
    np.float64(-1.0)
    """
    x = as_float_array(x, "x", finite=False)
    y = as_float_array(y, "y", finite=False)
    if x.shape[-1:] != (3,) or y.shape[-1:] != (3,):
        raise ValueError(f"lorentz_inner expects vectors of shape (..., 3); got {x.shape} and {y.shape}")
    return x[..., 0] * y[..., 0] + x[..., 1] * y[..., 1] - x[..., 2] * y[..., 2]


# --------------------------------------------------------------------------
# Internal hub: the disk, with s = 1 - |u|^2 carried along.

def to_disk(a, model):
    """Return ``(u, s)``: Poincare points and ``1 - |u|^2`` (accurate)."""
    if model in ("poincare", "hyperboloid", "klein"):
        return formulas.to_disk(a, model)
    if model == "halfplane":
        X, Y = a[..., 0], a[..., 1]
        den = X * X + (Y + 1.0) ** 2
        u = np.stack([(X * X + Y * Y - 1.0) / den, -2.0 * X / den], axis=-1)
        return u, 4.0 * Y / den
    raise ValueError(f"model {model!r} is not a hyperbolic model")


def from_disk(u, s, model):
    """Inverse of :func:`to_disk`."""
    if model == "poincare":
        return u
    if model == "hyperboloid":
        return np.concatenate([2.0 * u / s[..., None], ((2.0 - s) / s)[..., None]], axis=-1)
    if model == "klein":
        return 2.0 * u / (2.0 - s)[..., None]
    if model == "halfplane":
        x, y = u[..., 0], u[..., 1]
        den = (1.0 - x) ** 2 + y * y
        return np.stack([-2.0 * y / den, s / den], axis=-1)
    raise ValueError(f"model {model!r} is not a hyperbolic model")


def convert(points, source, target):
    """Convert points between the hyperbolic models.

    Parameters
    ----------
    points : array_like, shape (..., d)
        ``d = 3`` for ``"hyperboloid"``, 2 for the other models.
    source, target : {"hyperboloid", "poincare", "klein", "halfplane"}

    Returns
    -------
    ndarray, shape (..., d_target)

    Raises
    ------
    ValueError
        If a point is outside ``source``'s domain (on or outside the unit
        circle, off the hyperboloid's upper sheet, below the real axis), a
        model name is unknown, or a point is too near the rim to be written in
        the Klein model (``1 - |u| < ~1e-8`` in the disk: float64 rounds its
        Klein image onto the circle; the disk keeps such points accurately).

    Examples
    --------
    >>> convert([0.5, 0.0], "poincare", "klein")
    array([0.8, 0. ])
    >>> convert([0.0, 0.0], "poincare", "halfplane")
    array([0., 1.])
    >>> convert([[0.6, 0.0, 1.1661903789690602]], "hyperboloid", "poincare").round(6)
    array([[0.27699, 0.     ]])
    """
    for model, name in ((source, "source"), (target, "target")):
        if model == SPHERE_MODEL:
            raise ValueError(
                f"{name}='sphere' cannot be converted to or from the hyperbolic models: the sphere has "
                "curvature +1 and the hyperbolic plane -1 (different geometries, no isometry between them)")
    check_model(source, "source", HYPERBOLIC_MODELS)
    check_model(target, "target", HYPERBOLIC_MODELS)
    a = as_model_points(points, "points", source)
    if source == target:
        return a.copy()
    u, s = to_disk(a, source)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        out = from_disk(u, s, target)
    if target == "klein" and np.any(~(one_minus_norm2(out) > 0.0)) and np.all(one_minus_norm2(u) > 0.0):
        raise ValueError(
            "points are too close to the rim for the Klein model in float64 (1 - |k| would round to 0); "
            "keep them in the Poincare disk, which represents them accurately")
    return check_representable(out, "points", target)


def distance(a, b, model="poincare"):
    """Hyperbolic distance (curvature -1) between broadcastable arrays of points.

    Computed as ``2 asinh(|u - w| / sqrt((1-|u|^2)(1-|w|^2)))`` in the disk
    (an exact rewriting of eq. (2)), which keeps full relative accuracy for
    nearby points and for points near the rim.  ``model="euclidean"`` gives
    the Euclidean distance, ``model="sphere"`` the great-circle distance
    (:func:`sphere_distance`).

    Parameters
    ----------
    a, b : array_like, shape (..., d)
    model : str, one of :data:`MODELS`

    Returns
    -------
    ndarray, shape (...)

    Examples
    --------
    >>> float(distance([0.0, 0.0], [np.tanh(0.5), 0.0]))   # d = 2 artanh |u|
    1.0
    >>> float(distance([0, 0, 1], [np.sinh(2.0), 0, np.cosh(2.0)], model="hyperboloid"))
    2.0
    """
    if model == SPHERE_MODEL:
        return sphere_distance(a, b)
    check_model(model)
    a = as_model_points(a, "a", model)
    b = as_model_points(b, "b", model)
    if model == "euclidean":
        d = a - b
        return np.hypot(d[..., 0], d[..., 1])
    if model == "halfplane":
        d = a - b
        return 2.0 * np.arcsinh(np.hypot(d[..., 0], d[..., 1]) / (2.0 * np.sqrt(a[..., 1] * b[..., 1])))
    ua, sa = to_disk(a, model)
    ub, sb = to_disk(b, model)
    return disk_distance(ua, sa, ub, sb)


def disk_distance(ua, sa, ub, sb):
    """Distance between disk points given with their ``1 - |u|^2``."""
    d = ua - ub
    return 2.0 * np.arcsinh(np.hypot(d[..., 0], d[..., 1]) / np.sqrt(sa * sb))


def sphere_distance(a, b):
    """Great-circle distance (curvature +1) between broadcastable arrays of unit vectors.

    ``atan2(|a x b|, a . b)``: full relative accuracy for nearby points (where
    ``arccos(a . b)`` keeps only ~8 digits of 1e-8) and for nearly antipodal
    ones (where ``arcsin |a x b|`` loses them); only the directions enter.

    Parameters
    ----------
    a, b : array_like, shape (..., 3)
        Points of the unit sphere (``| |x|^2 - 1 | <= 1e-9``).

    Returns
    -------
    ndarray, shape (...)
        In ``[0, pi]``.

    Examples
    --------
    >>> float(sphere_distance([0.0, 0.0, 1.0], [np.sin(1e-9), 0.0, np.cos(1e-9)]))
    1e-09
    >>> float(sphere_distance([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0])) == np.pi
    True
    """
    a = as_model_points(a, "a", SPHERE_MODEL)
    b = as_model_points(b, "b", SPHERE_MODEL)
    c = np.cross(a, b)
    return np.arctan2(np.sqrt((c * c).sum(axis=-1)), (a * b).sum(axis=-1))
