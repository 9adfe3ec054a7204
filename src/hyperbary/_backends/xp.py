"""The coordinate families for arrays of any array-API library (PyTorch, CuPy,
JAX, array-api-strict, ...), through ``array-api-compat``.

Results come back in the caller's library, on the caller's device, in the
input's floating dtype, and are differentiable where the library is (PyTorch
autograd with respect to the query points *and* the polygon's vertices, so
cages can be fitted by optimisation).  The arithmetic mirrors the NumPy path
(:mod:`hyperbary.planar`, :mod:`hyperbary.coordinates`) operation for
operation, with masks (``where``) in place of in-place fix-ups.  Validation of
the (small) polygon is done on a NumPy copy by the same checks as everywhere.
"""

from __future__ import annotations

import numpy as np

from .._tolerances import HYPERBOLOID_TOL, MVC_CANCELLATION_TOL, ON_EDGE_TOL, VERTEX_TOL
from .._validate import DIM

__all__ = ["namespace", "is_numpy", "is_dask", "to_numpy", "dask_map_points", "one_minus_norm2", "device"]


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


def _one_minus_norm2(u, xp):
    x, y = xp.abs(u[..., 0]), xp.abs(u[..., 1])
    big, small = xp.maximum(x, y), xp.minimum(x, y)
    split = 134217729.0 if u.dtype == xp.float64 else 4097.0     # 2^27 + 1, or 2^12 + 1 in float32

    def two_square(a):
        p = a * a
        c = split * a
        hi = c - (c - a)
        lo = a - hi
        return p, ((hi * hi - p) + 2.0 * hi * lo) + lo * lo

    pb, eb = two_square(big)
    ps, es = two_square(small)
    return ((1.0 - pb) - ps) - (eb + es)


def _to_disk(a, model, xp):
    if model == "poincare":
        return a, _one_minus_norm2(a, xp)
    if model == "hyperboloid":
        zp1 = 1.0 + a[..., 2]
        return a[..., :2] / zp1[..., None], 2.0 / zp1
    q = xp.sqrt(_one_minus_norm2(a, xp))      # klein
    return a / (1.0 + q)[..., None], 2.0 * q / (1.0 + q)


def _check_points(X, model, xp):
    if not bool(xp.all(xp.isfinite(X))):
        raise ValueError("points contains NaN or infinite values")
    if model in ("poincare", "klein"):
        bad = int(xp.sum(xp.astype(_one_minus_norm2(X, xp) <= 0.0, xp.int64)))
        if bad:
            raise ValueError(f"points must lie strictly inside the unit disk (|u| < 1) for model={model!r}; "
                             f"{bad} point(s) are on or outside the unit circle")
    elif model == "hyperboloid":
        x, y, z = X[..., 0], X[..., 1], X[..., 2]
        if bool(xp.any(z <= 0.0)):
            raise ValueError("points must lie on the upper sheet of the hyperboloid (z > 0, time coordinate last)")
        if bool(xp.any(xp.abs(x * x + y * y - z * z + 1.0) > HYPERBOLOID_TOL * (1.0 + z * z))):
            raise ValueError(f"points must lie on the hyperboloid x^2 + y^2 - z^2 = -1 to relative tolerance "
                             f"{HYPERBOLOID_TOL:g}")


def _planar(d, kind, xp, eps_scale):
    """Normalized planar coordinates from offsets d = p_i - x, shape (..., n, 2)."""
    n = d.shape[-2]
    dx, dy = d[..., 0], d[..., 1]
    r = xp.sqrt(dx * dx + dy * dy)
    dxn, dyn = xp.roll(dx, -1, axis=-1), xp.roll(dy, -1, axis=-1)
    X = dx * dyn - dy * dxn
    D = dx * dxn + dy * dyn
    rn = xp.roll(r, -1, axis=-1)
    at_vertex = r <= (VERTEX_TOL * eps_scale) * xp.max(r, axis=-1, keepdims=True)
    on_edge = (xp.abs(X) <= (ON_EDGE_TOL * eps_scale) * (r + rn) * xp.max(r, axis=-1, keepdims=True)) & (D < 0.0)
    special = xp.any(at_vertex | on_edge, axis=-1, keepdims=True)
    one = xp.ones_like(r)
    # keep the masked-out branches finite, so that gradients through where() stay clean
    Xs = xp.where(special, one, X)
    rs = xp.where(special, one, r)
    if kind == "mean_value":
        rr = rs * xp.roll(rs, -1, axis=-1)
        pos = D >= 0.0
        t = xp.where(pos, Xs / xp.where(pos, rr + D, one), (rr - D) / xp.where(pos, one, Xs))
        w = (xp.roll(t, 1, axis=-1) + t) / rs
    elif kind == "wachspress":
        e = xp.roll(d, -1, axis=-2) - d
        ep = xp.roll(e, 1, axis=-2)
        C = ep[..., 0] * e[..., 1] - ep[..., 1] * e[..., 0]
        w = C / (xp.roll(Xs, 1, axis=-1) * Xs)
    else:
        r2 = rs * rs
        w = ((xp.roll(r2, 1, axis=-1) - xp.roll(D, 1, axis=-1)) / xp.roll(Xs, 1, axis=-1)
             + (xp.roll(r2, -1, axis=-1) - D) / Xs)
    tot = xp.sum(w, axis=-1, keepdims=True)
    if kind == "mean_value":
        bad = ~(xp.abs(tot) > MVC_CANCELLATION_TOL * xp.sum(xp.abs(w), axis=-1, keepdims=True)) & ~special
    else:
        sigma = xp.sign(xp.sum(X, axis=-1, keepdims=True))
        bad = xp.any((X * sigma < 0.0) & ~on_edge, axis=-1, keepdims=True) & ~special
    lam = w / xp.where(bad | special, xp.ones_like(tot), tot)
    # boundary: Lagrange vector at a vertex, else 1-D coordinates on the first edge found
    idx = xp.arange(n, device=_device(d))
    iv = xp.argmin(xp.where(at_vertex, r, xp.full_like(r, float("inf"))), axis=-1, keepdims=True)
    has_v = xp.any(at_vertex, axis=-1, keepdims=True)
    lag = xp.astype(idx == iv, r.dtype)
    ie = xp.argmax(xp.astype(on_edge, xp.int8), axis=-1, keepdims=True)
    first = xp.astype(idx == ie, r.dtype)
    ab = xp.where(special, r + rn, one)
    seg = first * rn / ab + xp.roll(first * r / ab, 1, axis=-1)
    bnd = xp.where(has_v, lag, seg)
    lam = xp.where(special, bnd, lam)
    return xp.where(bad, xp.full_like(lam, float("nan")), lam)


def _device(x):
    compat = _compat()
    return compat.device(x)


def coordinates(points, polygon, kind, model, convex, check_polygon, check_planar_polygon):
    """The coordinate family ``kind`` for array-API inputs (see the module docstring)."""
    xp = namespace(points, polygon)
    compat = _compat()
    X = points if compat.is_array_api_obj(points) and not compat.is_numpy_array(points) else None
    P = polygon if compat.is_array_api_obj(polygon) and not compat.is_numpy_array(polygon) else None
    ref = X if X is not None else P
    dev = _device(ref)
    if X is None:
        X = xp.asarray(np.asarray(points, dtype=np.float64), device=dev)
    if P is None:
        P = xp.asarray(np.asarray(polygon, dtype=np.float64), device=dev)
    dtype = xp.result_type(X, P)
    if not xp.isdtype(dtype, "real floating"):
        dtype = xp.float64
    X, P = xp.astype(X, dtype), xp.astype(P, dtype)
    d = DIM[model]
    if X.ndim < 1 or X.shape[-1] != d:
        raise ValueError(f"points must have shape (..., {d}); got shape {tuple(X.shape)}")
    # the polygon is small: validate a NumPy copy with the common checks
    Pn = to_numpy(P).astype(np.float64)
    if model == "euclidean":
        check_planar_polygon(Pn, "polygon", convex)
    else:
        check_polygon(Pn, model, convex)
    _check_points(X, model, xp)
    eps_scale = float(np.finfo(np.float32).eps / np.finfo(np.float64).eps) if dtype == xp.float32 else 1.0
    lead = tuple(X.shape[:-1])
    Xf = xp.reshape(X, (-1, d))
    if model == "euclidean":
        return xp.reshape(_planar(P[None, ...] - Xf[:, None, :], kind, xp, eps_scale), lead + (P.shape[0],))
    u, s = _to_disk(Xf, model, xp)
    Z, S = _to_disk(P, model, xp)
    dx = Z[None, :, 0] - u[:, None, 0]
    dy = Z[None, :, 1] - u[:, None, 1]
    ux, uy, sc = u[:, None, 0], u[:, None, 1], s[:, None]
    dd = dx * dx + dy * dy
    ssc = S[None, :] * sc
    m = dd + ssc
    re = sc - (ux * dx + uy * dy)
    im = uy * dx - ux * dy
    g = 2.0 / (m + dd)
    k = xp.stack([(dx * re + dy * im) * g, (dy * re - dx * im) * g], axis=-1)
    sw = ssc / m
    lam = _planar(k, kind, xp, eps_scale) * (sw / (2.0 - sw))
    if model == "poincare":
        lam = lam * (sc / S[None, :])
    elif model == "klein":
        lam = lam * ((2.0 - S[None, :]) / S[None, :]) * (sc / (2.0 - sc))
    return xp.reshape(lam, lead + (P.shape[0],))


def reconstruct(coords, polygon):
    xp = namespace(coords, polygon)
    c = xp.asarray(coords)
    P = xp.asarray(polygon, device=_device(c)) if not hasattr(polygon, "__array_namespace__") else polygon
    return xp.squeeze(xp.matmul(c[..., None, :], P), axis=-2)


# public seams for the applications (deform's array-API path)
#: ``1 - |u|^2`` of points ``u (..., 2)`` in namespace ``xp``, squares split exactly.
one_minus_norm2 = _one_minus_norm2
#: The device of an array of any array-API library.
device = _device
