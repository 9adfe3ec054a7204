"""The coordinate families for arrays of any array-API library (PyTorch, CuPy,
JAX, array-api-strict, ...), through ``array-api-compat``.

Results come back in the caller's library, on the caller's device, in the
input's floating dtype, and are differentiable where the library is (PyTorch
autograd with respect to the query points *and* the polygon's vertices, so
cages can be fitted by optimisation).  The arithmetic is the NumPy path's: both call
:mod:`hyperbary._backends.formulas`, which selects with masks (``where``) here
where NumPy fixes up in place.  The points are checked on their device by the
checks of :mod:`hyperbary._validate` (same messages); the (small) polygon is
validated on a NumPy copy by the same checks as everywhere.
"""

from __future__ import annotations

import numpy as np

from .._tolerances import BLOCK_ELEMS
from .._validate import DIM, check_finite, check_in_model
from .formulas import (gnomonic, offset_rounding, one_minus_norm2, planar_offset_rounding, planar_weights,
                       scale_from_hat, to_disk)
from .formulas import (sphere_chart_offsets, sphere_discrete_harmonic, sphere_gnomonic, sphere_mean_value,
                       sphere_tangent)

__all__ = ["namespace", "is_numpy", "is_dask", "to_numpy", "dask_map_points", "device", "coordinates",
           "reconstruct", "one_minus_norm2"]


def is_dask(x):
    """Whether ``x`` is a dask array (without importing dask when it is not)."""
    mod = type(x).__module__
    return mod.startswith("dask.") and type(x).__name__ == "Array"


def dask_map_points(fn, points, n_out, dtype=np.float64):
    """Apply ``fn(block (k..., d)) -> (k..., n_out)`` lazily to a dask array of points, chunk by chunk.

    The last axis is made a single chunk; errors surface when the result is computed.
    """
    pts = points.rechunk({points.ndim - 1: -1})
    return pts.map_blocks(fn, dtype=dtype, chunks=pts.chunks[:-1] + ((n_out,),))


def _compat():
    try:
        import array_api_compat
    except ImportError:  # only needed for non-NumPy arrays
        return None
    return array_api_compat


def is_numpy(*arrays):
    """Whether every argument is a NumPy array or plain Python data."""
    compat = _compat()
    for a in arrays:
        if isinstance(a, np.ndarray) or np.isscalar(a) or isinstance(a, (list, tuple)):
            continue
        if compat is None:
            if hasattr(a, "__array_namespace__") or type(a).__module__.split(".")[0] in ("torch", "jax", "cupy"):
                raise TypeError(f"arrays of type {type(a).__module__}.{type(a).__name__} need the package "
                                "array-api-compat: pip install array-api-compat")
            continue
        if not compat.is_numpy_array(a) and compat.is_array_api_obj(a):
            return False
    return True


def namespace(*arrays):
    """The array-API namespace shared by the non-NumPy arguments."""
    compat = _compat()
    xs = [a for a in arrays if compat.is_array_api_obj(a) and not compat.is_numpy_array(a)]
    return compat.array_namespace(*xs)


def to_numpy(x):
    """A NumPy copy of an array of any array-API library (detached, on the host)."""
    compat = _compat()
    if hasattr(x, "detach"):
        x = x.detach()
    if compat is not None and not compat.is_numpy_array(x):
        try:
            x = compat.to_device(x, "cpu")
        except (ValueError, TypeError, AttributeError, NotImplementedError):
            pass
        try:
            return np.from_dlpack(x)
        except (TypeError, RuntimeError, BufferError, AttributeError):
            pass
    return np.asarray(x)


# deform's array-API path calls these two (kept until it imports the public names)
_one_minus_norm2 = one_minus_norm2


def device(x):
    """The device of an array of any array-API library."""
    return _compat().device(x)


_device = device


def coordinates(points, polygon, kind, model, convex, check_polygon, check_planar_polygon):
    """The coordinate family ``kind`` for array-API inputs (see the module docstring)."""
    xp = namespace(points, polygon)
    compat = _compat()
    X = points if compat.is_array_api_obj(points) and not compat.is_numpy_array(points) else None
    P = polygon if compat.is_array_api_obj(polygon) and not compat.is_numpy_array(polygon) else None
    ref = X if X is not None else P
    dev = device(ref)
    if X is None:
        X = xp.asarray(np.asarray(points, dtype=np.float64), device=dev)
    if P is None:
        P = xp.asarray(np.asarray(polygon, dtype=np.float64), device=dev)
    for a, nm in ((X, "points"), (P, "polygon")):
        if xp.isdtype(a.dtype, "complex floating"):
            raise TypeError(f"{nm} must be real; got complex dtype {a.dtype}")   # as NumPy: never a silent cast
    dtype = xp.result_type(X, P)
    if not xp.isdtype(dtype, "real floating"):
        dtype = xp.float64
    X, P = xp.astype(X, dtype), xp.astype(P, dtype)
    # the polygon is small: validate a NumPy copy with the common checks
    Pn = to_numpy(P).astype(np.float64)
    if model == "euclidean":
        check_planar_polygon(Pn, "polygon", convex)
    else:
        _, centre = check_polygon(Pn, model, convex)
    d = DIM[model]
    if X.ndim < 1 or X.shape[-1] != d:
        raise ValueError(f"points must have shape (..., {d}); got shape {tuple(X.shape)}")
    check_finite(X, "points", xp)
    check_in_model(X, "points", model, xp)
    eps_scale = float(np.finfo(np.float32).eps / np.finfo(np.float64).eps) if dtype == xp.float32 else 1.0
    lead = tuple(X.shape[:-1])
    Xf = xp.reshape(X, (-1, d))
    n = P.shape[0]
    Z, S = (None, None) if model in ("euclidean", "sphere") else to_disk(P, model, xp)

    def block(Xb):
        if model == "euclidean":
            delta = planar_offset_rounding(P[None, ...], Xb[:, None, :], xp, eps_scale)
            return planar_weights(P[None, ...] - Xb[:, None, :], kind, xp, eps_scale, delta)
        if model == "sphere" and kind == "mean_value":
            t, dot, nv2 = sphere_tangent(P[None, ...], Xb[:, None, :], xp)
            return sphere_mean_value(t, dot, nv2, xp, eps_scale)
        if model == "sphere" and kind == "discrete_harmonic":
            t, dot, nv2 = sphere_tangent(P[None, ...], Xb[:, None, :], xp)
            return sphere_discrete_harmonic(t, dot, nv2, xp, eps_scale)
        if model == "sphere" and kind == "wachspress":
            mc = xp.asarray(centre, dtype=dtype, device=dev)
            k, scale, seen = sphere_chart_offsets(P[None, ...], Xb[:, None, :], mc, xp)
            lam = planar_weights(k, kind, xp, eps_scale) * scale
            return xp.where(seen, lam, xp.full_like(lam, float("nan")))
        if model == "sphere":
            k, q, visible = sphere_gnomonic(P[None, ...], Xb[:, None, :], xp)
            lam = planar_weights(k, kind, xp, eps_scale) * q
            seen = xp.all(visible, axis=-1, keepdims=True)
            return xp.where(seen, lam, xp.full_like(lam, float("nan")))
        u, s = to_disk(Xb, model, xp)
        k, c = gnomonic(Z[None, ...], S[None, ...], u[:, None, :], s[:, None], xp)
        delta = offset_rounding(Z[None, ...], u[:, None, :], s[:, None], c, xp, eps_scale)
        return scale_from_hat(planar_weights(k, kind, xp, eps_scale, delta), c, s, S, model)

    # blocks of points, as on the NumPy path: the (rows, n) temporaries (and autograd's saved
    # tensors) stay bounded per block instead of ~2 KB per point at once
    m = Xf.shape[0]
    rows = max(1, BLOCK_ELEMS // n)
    parts = [block(Xf[lo:min(m, lo + rows), ...]) for lo in range(0, m, rows)] or [block(Xf)]
    lam = parts[0] if len(parts) == 1 else xp.concat(parts, axis=0)
    return xp.reshape(lam, lead + (n,))


def reconstruct(coords, polygon):
    """``coords @ polygon`` for arrays of any array-API library."""
    xp = namespace(coords, polygon)
    c = xp.asarray(coords)
    P = xp.asarray(polygon, device=device(c)) if not hasattr(polygon, "__array_namespace__") else polygon
    return xp.squeeze(xp.matmul(c[..., None, :], P), axis=-2)
