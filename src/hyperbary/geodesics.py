"""Geodesics of the hyperbolic plane in every model."""

from __future__ import annotations

import numpy as np

from ._validate import SPHERE_MODEL, as_float_array, as_model_points, check_model, check_representable
from .models import disk_distance, from_disk, sphere_distance, to_disk

__all__ = ["geodesic", "geodesic_polyline"]


def geodesic(a, b, t, model="poincare"):
    """Points ``gamma(t)`` of the geodesic with ``gamma(0) = a`` and ``gamma(1) = b``.

    ``t`` is the fraction of the hyperbolic length (values outside [0, 1]
    extrapolate along the same geodesic).  On the hyperboloid this is the
    sinh interpolation ``sinh((1-t)d)/sinh(d) a + sinh(td)/sinh(d) b``; in the
    disk models the geodesic through 0 is a diameter, so ``a`` is moved to 0
    by a Moebius translation, the ray is followed and the result moved back.
    ``model="euclidean"`` interpolates linearly.

    Parameters
    ----------
    a, b : array_like, shape (..., d)
    t : float or array_like, shape (...)
        Broadcast against the leading shape of ``a`` and ``b``.
    model : str
        One of :data:`hyperbary.MODELS`, or ``"sphere"``: the great circle
        (slerp ``sin((1-t)d)/sin(d) a + sin(td)/sin(d) b``, ``d < pi``).

    Returns
    -------
    ndarray, shape (broadcast of ``t``, ``a[..., 0]``, ``b[..., 0]``) + (d,)

    Examples
    --------
    >>> geodesic([0.0, 0.0], [np.tanh(1.0), 0.0], 0.5).round(12)   # half of length 2
    array([0.46211716, 0.        ])
    >>> geodesic([0, 0], [0.5, 0], np.array([0.0, 1.0])).round(12) + 0.0
    array([[0. , 0. ],
           [0.5, 0. ]])
    """
    if model == SPHERE_MODEL:
        return _slerp(a, b, t)
    check_model(model)
    a = as_model_points(a, "a", model)
    b = as_model_points(b, "b", model)
    t = as_float_array(t, "t", min_ndim=0)
    shape = np.broadcast_shapes(t.shape, a.shape[:-1], b.shape[:-1])
    dim = a.shape[-1]
    a = np.broadcast_to(a, shape + (dim,))
    b = np.broadcast_to(b, shape + (dim,))
    t = np.broadcast_to(t, shape)
    if model == "euclidean":
        return (1.0 - t)[..., None] * a + t[..., None] * b
    ua, sa = to_disk(a, model)
    ub, sb = to_disk(b, model)
    d = disk_distance(ua, sa, ub, sb)
    if model == "hyperboloid":
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            sd = np.sinh(d)
            ca = np.where(d > 1e-8, np.sinh((1.0 - t) * d) / sd, 1.0 - t)
            cb = np.where(d > 1e-8, np.sinh(t * d) / sd, t)
        with np.errstate(over="ignore", invalid="ignore"):
            out = ca[..., None] * a + cb[..., None] * b
        return check_representable(out, "geodesic", model)
    za = ua[..., 0] + 1j * ua[..., 1]
    zb = ub[..., 0] + 1j * ub[..., 1]
    delta = zb - za
    # 1 - conj(za) zb without cancellation near the rim
    den = sa + np.conj(za) * (za - zb)
    w = delta / den
    r = np.abs(w)
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(r > 0, np.tanh(t * 0.5 * d) / r, t)
    wt = w * scale
    z = (wt + za) / (1.0 + np.conj(za) * wt)
    u = np.stack([z.real, z.imag], axis=-1)
    # 1 - |z|^2 from the Moebius identity, exact in exact arithmetic
    st = sa * (1.0 - np.abs(wt)) * (1.0 + np.abs(wt)) / np.abs(1.0 + np.conj(za) * wt) ** 2
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        out = from_disk(u, st, model)
    if model in ("poincare", "klein"):
        check_representable(u, "geodesic", "poincare")
    return check_representable(out, "geodesic", model)


def geodesic_polyline(a, b, n=64, model="poincare"):
    """``n`` points along the geodesic segment from ``a`` to ``b`` (for drawing).

    Parameters
    ----------
    a, b : array_like, shape (d,)

    Returns
    -------
    ndarray, shape (n, d)

    Examples
    --------
    >>> geodesic_polyline([0.0, 0.0], [0.5, 0.0], n=3)[:, 0].round(6)
    array([0.      , 0.267949, 0.5     ])
    """
    ts = np.linspace(0.0, 1.0, int(n))
    return geodesic(np.asarray(a, dtype=float)[None], np.asarray(b, dtype=float)[None], ts, model=model)


def _slerp(a, b, t):
    """The great circle from ``a`` to ``b`` on the unit sphere (see :func:`geodesic`)."""
    a = as_model_points(a, "a", SPHERE_MODEL)
    b = as_model_points(b, "b", SPHERE_MODEL)
    t = as_float_array(t, "t", min_ndim=0)
    d = sphere_distance(a, b)
    if np.any(d >= np.pi - 1e-8):
        raise ValueError("a and b must not be antipodal for model='sphere' (the great circle through them "
                         "is not unique); got a pair within 1e-8 of antipodal")
    shape = np.broadcast_shapes(t.shape, a.shape[:-1], b.shape[:-1])
    a = np.broadcast_to(a, shape + (3,))
    b = np.broadcast_to(b, shape + (3,))
    t = np.broadcast_to(t, shape)
    d = np.broadcast_to(d, shape)
    with np.errstate(invalid="ignore", divide="ignore"):
        sd = np.sin(d)
        ca = np.where(d > 1e-8, np.sin((1.0 - t) * d) / sd, 1.0 - t)
        cb = np.where(d > 1e-8, np.sin(t * d) / sd, t)
    return ca[..., None] * a + cb[..., None] * b
