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
"""

from __future__ import annotations

import numpy as np

from ._validate import as_float_array, as_model_points, check_choice, check_model, DIM
from ._tolerances import VERTEX_TOL
from .isometries import disk_translate
from .models import disk_distance, from_disk, to_disk

__all__ = ["triangle_coordinates"]

_METHODS = ("cramer", "sinh", "area")


def _dist(a, b):
    ua, sa = to_disk(a, "hyperboloid")
    ub, sb = to_disk(b, "hyperboloid")
    return disk_distance(ua, sa, ub, sb)


def _cramer(v, T):
    v1, v2, v3 = T
    c = np.cross(np.stack([v2, v3, v1]), np.stack([v3, v1, v2]))   # rows: v2xv3, v3xv1, v1xv2
    det = float(v1 @ c[0])
    return v @ c.T / det


def _cramer_klein(kv, K, area2, zv, zT):
    """Eq. (3) solved in the Klein frame: with ``k = (x, y) / z`` the system
    ``sum lambda_i v_i = v`` is the planar one ``sum kappa_i k_i = k``, ``sum kappa_i = 1``,
    ``kappa_i = lambda_i z_i / z``; Cramer's rule on the offsets ``k_i - k`` (each cross
    product of accurate differences)."""
    d = K - kv[..., None, :]                                  # (..., 3, 2)
    dn, dnn = np.roll(d, -1, axis=-2), np.roll(d, -2, axis=-2)
    kappa = (dn[..., 0] * dnn[..., 1] - dn[..., 1] * dnn[..., 0]) / area2
    return kappa * zv[..., None] / zT


def _sinh(v, T):
    mu = np.stack([_dist(v, T[i]) for i in range(3)], axis=-1)   # three vertices, not points
    phi = np.empty(v.shape[:-1] + (3,))
    for i in range(3):
        a, b = T[(i + 1) % 3], T[(i + 2) % 3]
        line = np.cross(np.cross(T[i], v), np.cross(a, b))        # cevian meets opposite edge
        nrm = np.sqrt(np.maximum(-(line[..., 0] ** 2 + line[..., 1] ** 2 - line[..., 2] ** 2), 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            q = line / (np.sign(line[..., 2]) * nrm)[..., None]
            eps = _dist(v, np.where(np.isfinite(q), q, v))
            phi[..., i] = np.sinh(eps) / np.sinh(eps + mu[..., i])
    side = max(float(_dist(T[i], T[(i + 1) % 3])) for i in range(3))
    at_vertex = mu <= VERTEX_TOL * side            # relative: a tiny triangle has tiny distances
    rows = at_vertex.any(axis=-1)
    phi[rows] = at_vertex[rows].astype(float)
    return phi


def _area(a, b, c):
    """Hyperbolic triangle area from its side lengths (L'Huilier)."""
    s = 0.5 * (a + b + c)
    prod = np.tanh(s / 2) * np.tanh((s - a) / 2) * np.tanh((s - b) / 2) * np.tanh((s - c) / 2)
    return 4.0 * np.arctan(np.sqrt(np.maximum(prod, 0.0)))   # rounding can make prod slightly < 0


def _area_method(v, T):
    mu = [_dist(v, T[i]) for i in range(3)]
    side = [_dist(T[(i + 1) % 3], T[(i + 2) % 3]) for i in range(3)]   # side opposite v_i
    A = _area(*side)
    phi = np.empty(v.shape[:-1] + (3,))
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        Ai = _area(side[i], mu[j], mu[k])
        phi[..., i] = (np.sin(Ai / 2) * np.cosh(mu[j] / 2) * np.cosh(mu[k] / 2)
                       / (np.sin(A / 2) * np.cosh(side[j] / 2) * np.cosh(side[k] / 2)))
    return phi


def triangle_coordinates(points, triangle, method="cramer", model="hyperboloid"):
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

    Returns
    -------
    ndarray, shape (..., 3)

    Raises
    ------
    ValueError
        Bad shapes or domains, a degenerate triangle, or (``"sinh"``,
        ``"area"``) a point outside the triangle.

    Examples
    --------
    >>> from hyperbary import convert
    >>> T = convert([[0.5, 0.0], [-0.25, 0.4], [-0.25, -0.4]], "poincare", "hyperboloid")
    >>> v = convert([0.05, 0.1], "poincare", "hyperboloid")
    >>> [bool(np.allclose(triangle_coordinates(v, T, m), triangle_coordinates(v, T)))
    ...  for m in ("sinh", "area")]
    [True, True]
    """
    check_choice(method, "method", _METHODS)
    check_model(model, "model", ("hyperboloid", "poincare", "klein"))
    T = as_float_array(triangle, "triangle", last_dim=DIM[model], ndim=2)
    if T.shape[0] != 3:
        raise ValueError(f"triangle must have shape (3, {DIM[model]}); got {T.shape}")
    T = as_model_points(T, "triangle", model)
    X = as_model_points(points, "points", model)
    u, s = to_disk(X, model)
    Z, S = to_disk(T, model)
    # every expression is invariant under isometries (the coordinates of eq. 9 are linear):
    # evaluate them in the frame where the triangle's first vertex is the apex, where a small
    # or thin triangle is not a difference of large nearly parallel vectors
    w, sw = disk_translate(u, s, Z[0], S[0])
    W, SW = disk_translate(Z, S, Z[0], S[0])
    v = from_disk(w, sw, "hyperboloid")
    Th = from_disk(W, SW, "hyperboloid")
    K, kv = 2.0 * W / (2.0 - SW)[:, None], 2.0 * w / (2.0 - sw)[..., None]       # the Klein frame
    e1, e2 = K[1] - K[0], K[2] - K[0]
    area2 = e1[0] * e2[1] - e1[1] * e2[0]
    size2 = max(float(e1 @ e1), float(e2 @ e2), float((K[2] - K[1]) @ (K[2] - K[1])))
    # scale-relative: a triangle of circumradius 5e-8 is small, not degenerate
    if not abs(area2) > 1e-12 * size2 or np.any(_dist(Th, np.roll(Th, 1, 0)) <= 1e-14):
        raise ValueError("triangle is degenerate (collinear or repeated vertices)")
    lam = _cramer_klein(kv, K, area2, v[..., 2], Th[:, 2])
    if method != "cramer":
        if np.any(lam < -1e-12):
            raise ValueError(f"points must lie in the triangle for method={method!r} "
                             f"({int(np.count_nonzero((lam < -1e-12).any(-1)))} outside); use method='cramer'")
        # (L'Huilier's sqrt of a near-zero product on an edge is better fed the original frame's
        # distances, which keep an edge point's zero area exactly)
        lam = _sinh(v, Th) if method == "sinh" else _area_method(from_disk(u, s, "hyperboloid"),
                                                                 from_disk(Z, S, "hyperboloid"))
    if model == "poincare":
        return lam * s[..., None] / S
    if model == "klein":
        return lam * ((2.0 - S) / S) * (s / (2.0 - s))[..., None]
    return lam
