"""Barycentric coordinates in a geodesic triangle (Section 4): three expressions.

* ``"cramer"`` (eq. 3): ``phi`` solves ``[v1 v2 v3] phi = v`` in R^3, by
  triple products.  Valid for every point of H^2 (negative outside).
* ``"sinh"`` (Prop. 4.1): ``phi_i = sinh(eps_i) / sinh(eps_i + mu_i)``, with
  ``mu_i = d(v, v_i)`` and ``eps_i = d(v, q_i)``, ``q_i`` the foot of the
  cevian from ``v_i`` through ``v`` on the opposite edge.  On an edge
  ``[v_1, v_2]`` of length ``c`` this is Remark 4.1.3,
  ``v = sinh(d(v, v_2))/sinh(c) v_1 + sinh(d(v_1, v))/sinh(c) v_2``, which
  the paper prints wrongly: its weight of ``v_1``, ``sinh(c - d(v_2, v))``,
  equals the weight of ``v_2`` and does not reproduce ``v``.  The code
  implements the corrected form (``/work/shared/spec/formulas.md``, errata).
* ``"area"`` (Prop. 4.2): ``phi_1 = sin(A_1/2) cosh(mu_2/2) cosh(mu_3/2) /
  (sin(A/2) cosh(b/2) cosh(c/2))`` and cyclically, the areas from the side
  lengths by the hyperbolic L'Huilier formula
  ``tan(A/4)^2 = tanh(s/2) tanh((s-a)/2) tanh((s-b)/2) tanh((s-c)/2)``.

The last two are stated for points of the (closed) triangle; outside it they
raise.  Away from the edges all three agree to rounding (1e-15).  Near an
edge the area form does not: the sub-triangle opposite the vertex is a
sliver, ``s - a`` cancels in L'Huilier's product, and about half the digits
go.  Measured against a 50-digit reference (the triangle of the example
below, a point at hyperbolic distance ``delta`` from an edge), its error is
6e-13 at ``delta = 1e-4``, 8e-11 at 1e-6 and 7e-9 at 1e-8 (below that the
sliver's area rounds to 0 and the error is about ``delta`` itself), while
``"cramer"`` and ``"sinh"`` stay within 3e-16.  Near a vertex all three stay
within 1e-15.  Use ``"cramer"`` (the default) for accuracy.

Every expression is written once, per point and without branches, in
:mod:`hyperbary._backends.triangle_kernels` (the sinh and cosh of each distance
in closed form, no transcendental function per point); NumPy runs it on arrays,
and with the numba backend (:func:`hyperbary.set_backend`) one compiled kernel
runs it, model conversion and checks fused, on every core.
"""

from __future__ import annotations

import numpy as np

from ._backends import triangle_kernels as _tk
from ._tolerances import VERTEX_TOL
from ._validate import DIM, as_float_array, as_model_points, blocks, check_choice, check_in_model, check_model
from .models import disk_distance

__all__ = ["triangle_coordinates"]

_METHODS = ("cramer", "sinh", "area")


def _area(a, b, c):
    """Hyperbolic triangle area from its side lengths (L'Huilier), with transcendental
    functions: the reference for the algebraic form of the kernels (tests)."""
    s = 0.5 * (a + b + c)
    prod = np.tanh(s / 2) * np.tanh((s - a) / 2) * np.tanh((s - b) / 2) * np.tanh((s - c) / 2)
    return 4.0 * np.arctan(np.sqrt(np.maximum(prod, 0.0)))   # rounding can make prod slightly < 0


def _triangle_constants(T, model):
    """The constants of the kernels' formulas for the validated model triangle ``T (3, d)``;
    raises if it is degenerate."""
    ux, uy, S, _ = _tk.to_disk(T, model)
    Z = np.stack([ux, uy], axis=-1)
    # every expression is invariant under isometries (the coordinates of eq. 9 are linear):
    # evaluate them in the frame where the triangle's first vertex is the apex, where a small
    # or thin triangle is not a difference of large nearly parallel vectors
    kx, ky, rk, zT = _tk.frame(ux, uy, S, Z[0, 0], Z[0, 1], S[0])
    K = np.stack([kx, ky], axis=-1)
    e1, e2 = K[1] - K[0], K[2] - K[0]
    area2 = e1[0] * e2[1] - e1[1] * e2[0]
    size2 = max(float(e1 @ e1), float(e2 @ e2), float((K[2] - K[1]) @ (K[2] - K[1])))
    j, k = [1, 2, 0], [2, 0, 1]
    sides = disk_distance(Z[j], S[j], Z[k], S[k])                   # side i: opposite vertex i
    # scale-relative: a triangle of circumradius 5e-8 is small, not degenerate
    if not abs(area2) > 1e-12 * size2 or np.any(sides <= 1e-14):
        raise ValueError("triangle is degenerate (collinear or repeated vertices)")
    g, h, e = _tk.half_functions(Z[j, 0], Z[j, 1], Z[k, 0], Z[k, 1], 1.0 / (S[j] * S[k]))
    return _tk.constants(Z, S, K, area2, zT, h / e, g, np.sinh(VERTEX_TOL * float(sides.max())))


def _check_out(out, shape, points):
    if not isinstance(out, np.ndarray):
        raise TypeError(f"out must be a NumPy array; got {type(out).__name__}")
    if out.dtype != np.float64:
        raise TypeError(f"out must have dtype float64; got {out.dtype}")
    if out.shape != shape:
        raise ValueError(f"out must have shape {shape} (points.shape[:-1] + (3,)); got {out.shape}")
    if not out.flags.c_contiguous or not out.flags.writeable:
        raise ValueError("out must be a writeable C-contiguous array")
    if isinstance(points, np.ndarray) and np.may_share_memory(out, points):
        raise ValueError("out must not overlap points")
    return out


def _numpy_rows(flat, C, method, model, out):
    """The NumPy path: the kernels' formulas on blocks of points; returns the number of
    points outside the triangle (Cramer coordinate < -OUTSIDE_TOL)."""
    code = _tk.MODEL_ID[model]
    outside = 0
    for lo, hi in blocks(len(flat)):
        ux, uy, s, w = _tk.to_disk(flat[lo:hi].astype(np.float64, copy=False), model)
        kx, ky, rv, zv = _tk.frame(ux, uy, s, C.cx, C.cy, C.sc)
        lam = _tk.cramer(kx, ky, zv, C)
        if method != "cramer":
            outside += int(np.count_nonzero((np.stack(lam, axis=-1) < -_tk.OUTSIDE_TOL).any(axis=-1)))
            with np.errstate(divide="ignore", invalid="ignore"):     # at a vertex: replaced
                lam = _tk.sinh_method(kx, ky, rv, C) if method == "sinh" else _tk.area_method(ux, uy, s, C)
        for i, li in enumerate(_tk.rescale(*lam, w, code, C)):
            out[lo:hi, i] = li
    return outside


def triangle_coordinates(points, triangle, method="cramer", model="hyperboloid", *, out=None):
    """Barycentric coordinates of points in a geodesic triangle.

    Parameters
    ----------
    points : array_like, shape (..., d)
    triangle : array_like, shape (3, d)
    method : {"cramer", "sinh", "area"}
        Eq. (3), Prop. 4.1, Prop. 4.2 (see the module docstring: ``"area"``
        loses about half its digits within ~1e-8 of an edge).
    model : {"hyperboloid", "poincare", "klein"}
        Model of the inputs; the coordinates are that model's (Poincare:
        eq. 15; Klein: ``lambda_i z_i / z``).
    out : ndarray, shape (..., 3), optional
        Keyword only: a float64 C-contiguous array of shape
        ``points.shape[:-1] + (3,)``, not overlapping ``points``, to write the
        coordinates into (and return).  Its contents are unspecified when the
        call raises.

    Returns
    -------
    ndarray, shape (..., 3)

    Raises
    ------
    ValueError
        Bad shapes or domains, a degenerate triangle, or (``"sinh"``,
        ``"area"``) a point outside the triangle.
    TypeError
        ``out`` not a float64 NumPy array.

    Examples
    --------
    >>> from hyperbary import convert
    >>> T = convert([[0.5, 0.0], [-0.25, 0.4], [-0.25, -0.4]], "poincare", "hyperboloid")
    >>> v = convert([0.05, 0.1], "poincare", "hyperboloid")
    >>> [bool(np.allclose(triangle_coordinates(v, T, m), triangle_coordinates(v, T)))
    ...  for m in ("sinh", "area")]
    [True, True]
    >>> buf = np.empty(3)
    >>> triangle_coordinates(v, T, out=buf) is buf
    True
    """
    check_choice(method, "method", _METHODS)
    check_model(model, "model", ("hyperboloid", "poincare", "klein"))
    T = as_float_array(triangle, "triangle", last_dim=DIM[model], ndim=2)
    if T.shape[0] != 3:
        raise ValueError(f"triangle must have shape (3, {DIM[model]}); got {T.shape}")
    T = as_model_points(T, "triangle", model)
    try:
        C = _triangle_constants(T, model)
    except ValueError:
        as_model_points(points, "points", model)        # bad points are named first, as they were
        raise
    compiled = _tk.available()                # hyperbary.set_backend() decides
    X = as_float_array(points, "points", last_dim=DIM[model], convert=False, finite=not compiled)
    shape = X.shape[:-1] + (3,)
    out = np.empty(shape) if out is None else _check_out(out, shape, points)
    flat, rows = X.reshape(-1, X.shape[-1]), out.reshape(-1, 3)
    if compiled:
        bad_finite, bad_domain, outside = _tk.triangle_kernel(
            np.ascontiguousarray(flat, dtype=np.float64), C, method, model, rows)
        if bad_finite or bad_domain:      # the NumPy path's check raises its message
            as_model_points(X, "points", model)
            raise RuntimeError("the compiled kernel and check_in_model disagree on the domain")  # pragma: no cover
    else:
        check_in_model(X, "points", model)
        outside = _numpy_rows(flat, C, method, model, rows)
    if method != "cramer" and outside:
        raise ValueError(f"points must lie in the triangle for method={method!r} "
                         f"({outside} outside); use method='cramer'")
    return out
