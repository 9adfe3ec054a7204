"""The formulas of the coordinates, stated once for any array namespace ``xp``.

NumPy (``xp=numpy``, the default) and every array-API library (PyTorch, CuPy,
JAX, array-api-strict, through ``array-api-compat``) run the same statements:

* :func:`one_minus_norm2`: ``1 - |u|^2`` from exactly split squares (Dekker);
* :func:`to_disk`: model points to Poincare points with that quantity;
* :func:`gnomonic`: the disk polygon seen from a query through the gnomonic
  projection, in the frame where the query is 0 (the Moebius identity form);
* :func:`scale_from_hat`: the model's coordinates from the planar ones there;
* :func:`planar_weights`: the normalized planar coordinates of the three
  families with their vertex, edge, outside and cancellation cases.

Only the boundary and NaN fix-ups differ by namespace: NumPy writes them in
place on the few rows concerned (fast), other libraries select with
``where`` and keep the masked-out branches finite (so that gradients through
``where`` stay clean).  The numba kernels in :mod:`hyperbary._backends.kernels`
are the scalar statement of the same formulas; tests/test_backends.py holds
every path to the same results.
"""

from __future__ import annotations

import contextlib

import numpy as np

from .._tolerances import (FRAME_ROUNDING_UNITS, INPUT_ROUNDING_UNITS, MVC_CANCELLATION_TOL, MVC_ERROR_TOL,
                           ON_EDGE_TOL, SPHERE_DH_CANCELLATION_TOL, SPHERE_DH_LIMIT_COS, VERTEX_TOL)

__all__ = ["one_minus_norm2", "to_disk", "gnomonic", "scale_from_hat", "planar_weights", "KINDS",
           "SPLIT64", "SPLIT32",
           "offset_rounding", "planar_offset_rounding", "EPS64"]

#: The coordinate families, in the order of the paper.
KINDS = ("mean_value", "wachspress", "discrete_harmonic")

#: Dekker's splitting constants: 2^27 + 1 for float64, 2^12 + 1 for float32.
SPLIT64 = 134217729.0

#: float64's unit roundoff times 2 (numpy.finfo(float).eps).
EPS64 = 2.220446049250313e-16
SPLIT32 = 4097.0


def _two_square(a, split):
    """``a*a = p + e`` exactly (for ``|a| < 2**996`` in float64)."""
    p = a * a
    c = split * a
    hi = c - (c - a)
    lo = a - hi
    return p, ((hi * hi - p) + 2.0 * hi * lo) + lo * lo


def one_minus_norm2(u, xp=np):
    """``1 - |u|^2`` over the last axis (length 2), to a few ulps even when
    ``|u|`` is within 1e-16 of 1.

    Each square is split exactly (Dekker), so that the cancellation in
    ``1 - x^2 - y^2`` happens between exact quantities.  NumPy input is taken
    as float64; other namespaces keep their floating dtype (float32 uses its
    own splitting constant).

    Parameters
    ----------
    u : array, shape (..., 2)
    xp : array namespace, default numpy

    Returns
    -------
    array, shape (...)

    Examples
    --------
    >>> x = 1 - 2.0 ** -40
    >>> bool(one_minus_norm2([x, 0.0]) == 2.0 ** -39 - 2.0 ** -80)     # exact
    True
    >>> bool(1 - x * x == 2.0 ** -39)                                  # the naive form drops 2^-80
    True
    """
    if xp is np:
        u = np.asarray(u, dtype=np.float64)
        split = SPLIT64
    else:
        split = SPLIT32 if u.dtype == xp.float32 else SPLIT64
    x, y = xp.abs(u[..., 0]), xp.abs(u[..., 1])
    big, small = xp.maximum(x, y), xp.minimum(x, y)
    if xp is np:
        with np.errstate(over="ignore", invalid="ignore"):    # huge |u|: NaN or -inf, "outside"
            pb, eb = _two_square(big, split)
            ps, es = _two_square(small, split)
            return ((1.0 - pb) - ps) - (eb + es)
    pb, eb = _two_square(big, split)
    ps, es = _two_square(small, split)
    # pb >= 0.5 whenever the result is small, so both subtractions are exact
    # (Sterbenz) exactly where cancellation would otherwise hurt.
    return ((1.0 - pb) - ps) - (eb + es)


def to_disk(a, model, xp=np):
    """``(u, s)``: Poincare points of the model points ``a`` and ``s = 1 - |u|^2``,
    without cancellation (from ``z`` on the hyperboloid, from
    ``sqrt(1 - |k|^2)`` in Klein, by exact splitting in the disk).

    ``model`` is one of ``"poincare"``, ``"hyperboloid"``, ``"klein"``.

    Examples
    --------
    >>> u, s = to_disk(np.array([[0.0, 0.0, 1.0]]), "hyperboloid")
    >>> u, s
    (array([[0., 0.]]), array([1.]))
    """
    if model == "poincare":
        return a, one_minus_norm2(a, xp)
    if model == "hyperboloid":
        zp1 = 1.0 + a[..., 2]
        return a[..., :2] / zp1[..., None], 2.0 / zp1
    q = xp.sqrt(one_minus_norm2(a, xp))                                  # klein
    return a / (1.0 + q)[..., None], 2.0 * q / (1.0 + q)


def gnomonic(Z, S, u, s, xp=np):
    """The gnomonic image of disk points ``Z`` seen from ``u``, in the frame where ``u`` is 0.

    That image is the Klein image ``k = 2 w / (1 + |w|^2)`` of ``w``, the
    Moebius translate of ``Z`` taking ``u`` to 0, written with one division as
    ``k = 2 delta conj(1 - conj(u) Z) c``, ``c = 1 / (|1 - conj(u) Z|^2 + |delta|^2)``,
    ``delta = Z - u``, and ``|1 - conj(u) Z|^2 = |delta|^2 + S s`` (a sum of
    positive terms: no cancellation near the rim).  ``S``, ``s`` are the
    ``1 - |.|^2`` of ``Z`` and ``u``; ``1 / cosh(theta) = S s c``.

    Parameters
    ----------
    Z : array, shape (..., 2)
    S : array, shape (...)
    u : array, shape (..., 2)
    s : array, shape (...)
        Broadcast against each other; no checks.

    Returns
    -------
    k : array, shape (..., 2)
    c : array, shape (...)

    Examples
    --------
    >>> k, c = gnomonic(np.array([0.5, 0.0]), np.array(0.75), np.zeros(2), np.array(1.0))
    >>> k, float(c)                   # from the centre: the Klein point 2u / (1 + |u|^2)
    (array([0.8, 0. ]), 0.8)
    """
    dx = Z[..., 0] - u[..., 0]
    dy = Z[..., 1] - u[..., 1]
    ux, uy = u[..., 0], u[..., 1]
    dd = dx * dx + dy * dy
    c = 1.0 / ((dd + S * s) + dd)
    re = s - (ux * dx + uy * dy)
    im = uy * dx - ux * dy
    g = 2.0 * c
    return xp.stack([(dx * re + dy * im) * g, (dy * re - dx * im) * g], axis=-1), c


def scale_from_hat(lam_hat, c, s, S, model):
    """Model coordinates ``(m, n)`` from the planar ones at the query frame.

    ``c (m, n)`` from :func:`gnomonic`, ``s (m,)`` and ``S (n,)`` the
    ``1 - |.|^2`` of the queries and of the polygon (in the disk).
    """
    if model == "hyperboloid":
        return lam_hat * ((S * s[:, None]) * c)                    # lambda_hat / cosh(theta)
    if model == "poincare":
        return lam_hat * ((s * s)[:, None] * c)                    # eq. (15)
    return lam_hat * ((s * s)[:, None] * c) * ((2.0 - S) * (1.0 / (2.0 - s))[:, None])   # klein


def _roll(a, shift, xp):
    return xp.roll(a, shift, axis=-1)


def _half_tangents(r, X, D, xp):
    """tan(alpha_i / 2), alpha_i the signed angle at x from d_i to d_{i+1}, in the form
    without cancellation on each side of alpha = pi/2."""
    rr = r * _roll(r, -1, xp)
    pos = D >= 0.0
    return xp.where(pos, X, rr - D) / xp.where(pos, rr + D, X)


def _mean_value(d, r, X, D, xp):
    t = _half_tangents(r, X, D, xp)
    return (_roll(t, 1, xp) + t) / r


def _wachspress(d, r, X, D, xp):
    e = xp.roll(d, -1, axis=-2) - d                    # p_{i+1} - p_i
    ep = xp.roll(e, 1, axis=-2)                        # p_i - p_{i-1}
    C = ep[..., 0] * e[..., 1] - ep[..., 1] * e[..., 0]  # twice the area of (p_{i-1}, p_i, p_{i+1})
    return C / (_roll(X, 1, xp) * X)


def _discrete_harmonic(d, r, X, D, xp):
    r2 = r * r
    a = (_roll(r2, 1, xp) - _roll(D, 1, xp)) / _roll(X, 1, xp)      # cot at p_{i-1}
    b = (_roll(r2, -1, xp) - D) / X                                # cot at p_{i+1}
    return a + b


_WEIGHTS = {"mean_value": _mean_value, "wachspress": _wachspress, "discrete_harmonic": _discrete_harmonic}


def _boundary(at_vertex, on_edge, r, rn, xp):
    """Lagrange vector at the nearest vertex, else 1-D coordinates on the first edge found."""
    n = r.shape[-1]
    idx = xp.arange(n, device=_device(r, xp))
    iv = xp.argmin(xp.where(at_vertex, r, xp.full_like(r, float("inf"))), axis=-1, keepdims=True)
    lagrange = xp.astype(idx == iv, r.dtype)
    ie = xp.argmax(xp.astype(on_edge, xp.int8), axis=-1, keepdims=True)
    first = xp.astype(idx == ie, r.dtype)
    ab = r + rn
    ab = xp.where(ab > 0.0, ab, xp.ones_like(ab))        # rows with no edge case: keep finite
    segment = first * (rn / ab) + _roll(first * (r / ab), 1, xp)
    return xp.where(xp.any(at_vertex, axis=-1, keepdims=True), lagrange, segment)


def _device(x, xp):
    if xp is np:
        return None
    import array_api_compat
    return array_api_compat.device(x)


def _terms(d, xp):
    """r, X, D (see planar_weights); a function of its own, so that its temporaries die
    before the weights' (NumPy: measurably faster)."""
    dx, dy = d[..., 0], d[..., 1]
    dxn, dyn = _roll(dx, -1, xp), _roll(dy, -1, xp)
    r2 = dx * dx + dy * dy
    if xp is np:
        r = np.sqrt(r2)
    else:
        # sqrt's derivative is infinite at 0 (a query at a vertex): take the root of a
        # positive stand-in there, so that autograd through where() stays finite
        pos = r2 > 0.0
        r = xp.where(pos, xp.sqrt(xp.where(pos, r2, xp.ones_like(r2))), xp.zeros_like(r2))
    return r, dx * dyn - dy * dxn, dx * dxn + dy * dyn


def offset_rounding(Z, u, s, c, xp=np, eps_scale=1.0):
    """Rounding of the inputs as seen in the query's gnomonic frame, shape (m, n).

    The query ``u`` (``s = 1 - |u|^2``) and a vertex ``Z_i`` are known to
    ``eps |.|`` in the disk; the frame stretches a displacement at ``u`` by
    ``2 / s`` and one at ``Z_i`` by at most ``2 s c_i`` (``c`` from
    :func:`gnomonic`).
    """
    eps = INPUT_ROUNDING_UNITS * EPS64 * eps_scale
    nu = xp.sqrt(u[..., 0] * u[..., 0] + u[..., 1] * u[..., 1])
    nz = xp.sqrt(Z[..., 0] * Z[..., 0] + Z[..., 1] * Z[..., 1])
    return (2.0 * eps) * (nu / s + nz * (s * c))


def planar_offset_rounding(P, x, xp=np, eps_scale=1.0):
    """Rounding of the inputs in the planar frame: ``eps (|x| + |p_i|)``, shape (m, n)."""
    eps = INPUT_ROUNDING_UNITS * EPS64 * eps_scale
    nx = xp.sqrt(x[..., 0] * x[..., 0] + x[..., 1] * x[..., 1])
    nP = xp.sqrt(P[..., 0] * P[..., 0] + P[..., 1] * P[..., 1])
    return eps * (nx + nP)


def _mvc_error_bound(t, w, r, rn, xp, eps):
    """First-order bound on ``sum_i |error of lambda_i| / sum_i |lambda_i|`` of mean value coordinates.

    ``t_j = tan(alpha_j / 2)`` enters ``w_j`` and ``w_{j+1}`` (through ``1 / r``);
    with ``lambda = w / W`` its sensitivity, summed over i, is ``G_j`` below
    (computed exactly, not by the triangle inequality, so that the large but
    harmless errors of ``t`` near an edge, common to both of its weights,
    cancel as they do in ``lambda``).  The angles are taken as rounded to
    FRAME_ROUNDING_UNITS ulps, the weights and the sum as rounded once each.
    """
    W = xp.sum(w, axis=-1, keepdims=True)
    aW = xp.abs(W)
    lam = w / W
    alam = xp.abs(lam)
    L = xp.sum(alam, axis=-1, keepdims=True)
    b = 1.0 / r + 1.0 / rn
    lamn = _roll(lam, -1, xp)
    rest = xp.maximum(L - alam - _roll(alam, -1, xp), xp.zeros_like(L))
    G = (xp.abs(1.0 / r - lam * b) + xp.abs(1.0 / rn - lamn * b) + b * rest) / aW
    et = (0.5 * FRAME_ROUNDING_UNITS * eps) * (1.0 + t * t) + (2.0 * eps) * xp.abs(t)
    n = w.shape[-1]
    return xp.sum(et * G, axis=-1, keepdims=True) / L + (n + 2.0) * eps * L


def _cases(r, X, D, delta, xp, eps_scale):
    """The vertex and edge cases of :func:`planar_weights` (its conventions):
    ``rn, EX, |X|, lost, at_vertex, on_edge, special``."""
    eps = EPS64 * eps_scale
    rn = _roll(r, -1, xp)
    EX = (FRAME_ROUNDING_UNITS * eps) * (r * rn) + delta * rn + _roll(delta, -1, xp) * r
    scale = xp.max(r, axis=-1, keepdims=True)
    blur = r <= 2.0 * delta
    # the inputs' rounding reaches two vertices: nothing about the query is resolved
    lost = xp.sum(xp.astype(blur, xp.int32), axis=-1, keepdims=True) >= 2
    at_vertex = ((r <= (VERTEX_TOL * eps_scale) * scale) | blur) & ~lost
    # distance from x to the edge's line, |X| / |e| (|e| <= r + rn), against the frame's
    # size, or within the rounding of X
    aX = xp.abs(X)
    on_edge = ((aX <= (ON_EDGE_TOL * eps_scale) * (r + rn) * scale) | (aX <= EX)) & (D < 0.0) & ~lost
    special = xp.any(at_vertex | on_edge, axis=-1, keepdims=True)
    return rn, EX, aX, lost, at_vertex, on_edge, special


def _outside(X, D, aX, EX, xp):
    """Outside a convex polygon (rows, keepdims): two ``X_i`` of opposite signs beyond their
    rounding ``EX``, or one within it while ``D_i >= 0`` (beyond a vertex on an edge's line)."""
    definite = aX > EX
    pos = xp.any(definite & (X > 0.0), axis=-1, keepdims=True)
    neg = xp.any(definite & (X < 0.0), axis=-1, keepdims=True)
    beyond = xp.any(~definite & (D >= 0.0), axis=-1, keepdims=True)
    return (pos & neg) | beyond


def planar_weights(d, kind, xp=np, eps_scale=1.0, delta=None):
    """Normalized planar coordinates of x from the offsets ``d = p_i - x``, shape (..., n, 2).

    Conventions: ``r_i = |d_i|``, ``X_i = cross(d_i, d_{i+1})`` (twice the
    signed area), ``D_i = d_i . d_{i+1}``.  ``delta`` (shape (..., n), default
    0) is the uncertainty of the offsets from the rounding of the inputs
    (:func:`offset_rounding`, :func:`planar_offset_rounding`); ``E_i =
    FRAME_ROUNDING_UNITS eps r_i r_{i+1} + delta_i r_{i+1} + delta_{i+1} r_i``
    bounds the error of ``X_i``.

    * at a vertex (``r_i <= VERTEX_TOL max r`` or ``r_i <= 2 delta_i``): the
      Lagrange vector; NaN where ``r_i <= 2 delta_i`` for two vertices or more
      (the rounding of the inputs is as large as the polygon: nothing resolved);
    * on an edge (``|X_i| <= max(E_i, ON_EDGE_TOL (r_i + r_{i+1}) max r)`` and
      ``D_i < 0``): the 1-D coordinates;
    * Wachspress and discrete harmonic: NaN outside, i.e. where two ``X_i``
      have opposite signs beyond ``E_i``, or one is within ``E_i`` of 0 while
      ``D_i >= 0`` (beyond a vertex on an edge's line); no orientation is
      needed, so no cancelling sum decides;
    * mean value: NaN where the first-order bound on the rounding error of
      the coordinates (:func:`_mvc_error_bound`) exceeds ``MVC_ERROR_TOL``.

    No validation: the polygon must already be known to be simple (and
    strictly convex for Wachspress and discrete harmonic).  ``eps_scale``
    scales the tolerances to the dtype (float32: eps32/eps64).

    Returns
    -------
    array, shape (..., n)

    Examples
    --------
    >>> sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    >>> planar_weights(sq[None] - np.array([[0.5, 0.25]])[:, None], "wachspress")
    array([[0.375, 0.375, 0.125, 0.125]])
    """
    numpy = xp is np
    eps = EPS64 * eps_scale
    r, X, D = _terms(d, xp)
    if delta is None:
        delta = xp.zeros_like(r)
    rn, EX, aX, lost, at_vertex, on_edge, special = _cases(r, X, D, delta, xp, eps_scale)
    if numpy:
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if kind == "mean_value":
                t = _half_tangents(r, X, D, xp)
                w = (_roll(t, 1, xp) + t) / r
            else:
                w = _WEIGHTS[kind](d, r, X, D, xp)
            tot = xp.sum(w, axis=-1, keepdims=True)
            lam = w / tot
    else:
        one = xp.ones_like(r)               # the masked-out branches stay finite
        rs, Xs = xp.where(special, one, r), xp.where(special, one, X)
        if kind == "mean_value":
            t = _half_tangents(rs, Xs, D, xp)     # X = 0 divides only where D < 0: an edge
            w = (_roll(t, 1, xp) + t) / rs
        else:
            Xs = xp.where(aX <= EX, one, Xs)
            w = _WEIGHTS[kind](d, rs, Xs, D, xp)
        tot = xp.sum(w, axis=-1, keepdims=True)
    if kind == "mean_value":
        rb = r if numpy else rs
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            bound = _mvc_error_bound(t, w, rb, _roll(rb, -1, xp), xp, eps)
            # float32 (eps_scale > 1): the same share of its digits, half of them
            bad = (~(bound <= MVC_ERROR_TOL * eps_scale ** 0.5) & ~special) | lost
    else:
        bad = (_outside(X, D, aX, EX, xp) & ~special) | lost
    if numpy:
        lam[bad[..., 0]] = np.nan
        sp = special[..., 0]
        if sp.any():
            lam[sp] = _boundary(at_vertex[sp], on_edge[sp], r[sp], rn[sp], xp)
        return lam
    lam = w / xp.where(bad | special, xp.ones_like(tot), tot)
    lam = xp.where(special, _boundary(at_vertex, on_edge, r, rn, xp), lam)
    return xp.where(bad, xp.full_like(lam, float("nan")), lam)


# --------------------------------------------------------------------------
# The sphere (curvature +1): eq. (9) with cos for cosh (Langer, Belyaev & Seidel 2006).
# The planar weights above are taken at the gnomonic image, in the frame where the
# query is the pole; the numba kernel's sphere branch is the scalar statement.

__all__ += ["sphere_frame", "sphere_gnomonic"]


def sphere_frame(v, xp=np):
    """An orthonormal tangent frame ``(e1, e2)`` at the directions ``v (..., 3)``.

    The branch-free basis of Duff et al. (*Building an orthonormal basis,
    revisited*, JCGT 2017) of ``vh = v / |v|``: the rows of a rotation taking
    ``vh`` to the pole, right-handed (``e1 x e2 = vh``), accurate to a few ulps
    for every direction (no cancellation: ``sign + z >= 1``).

    Returns
    -------
    e1, e2 : array, shape (..., 3)

    Examples
    --------
    >>> e1, e2 = sphere_frame(np.array([0.0, 0.0, 2.0]))
    >>> e1 + 0.0, e2 + 0.0
    (array([1., 0., 0.]), array([0., 1., 0.]))
    """
    nv = xp.sqrt(xp.sum(v * v, axis=-1))
    x, y, z = v[..., 0] / nv, v[..., 1] / nv, v[..., 2] / nv
    sign = xp.where(z >= 0.0, xp.ones_like(z), -xp.ones_like(z))
    a = -1.0 / (sign + z)
    b = x * y * a
    e1 = xp.stack([1.0 + sign * x * x * a, sign * b, -sign * x], axis=-1)
    e2 = xp.stack([b, sign + y * y * a, -y], axis=-1)
    return e1, e2


def sphere_gnomonic(V, v, xp=np):
    """The gnomonic image of the vertices ``V`` seen from ``v``, in the frame where ``v`` is the pole.

    Seen from the direction ``vh = v / |v|``, the vertex ``v_i`` projects to
    ``v_i / <vh, v_i>`` on the tangent plane at ``vh``; its offset from
    ``vh`` in the frame of :func:`sphere_frame` is
    ``d_i = (e1 . delta_i, e2 . delta_i) / <vh, v_i>`` with ``delta_i = v_i - v``:
    the difference of nearby inputs is exact (Sterbenz), and ``e1, e2`` are
    orthogonal to ``v``, so the offsets keep their relative accuracy for
    polygons of any size, 1e-8 radians included (the textbook ``v_i / <v, v_i>
    - v`` loses ``log10(1 / size)`` digits).  Only directions enter: points
    off the unit sphere by a rounding defect lose nothing.

    The coordinates are then ``lambda_i = lambda_hat_i * q_i`` with ``q_i =
    |v|^2 / <v, v_i>`` (so ``sum lambda_i v_i = v`` for the point as given:
    ``1 / cos(theta_i)`` on the unit sphere).  ``visible`` is where
    ``<v, v_i> > 0``: the construction needs every vertex in the open
    hemisphere centred at ``v``; elsewhere ``d`` and ``q`` are set finite
    (1.0), and the caller sets NaN on rows with a vertex not visible.

    Parameters
    ----------
    V : array, shape (..., n, 3)
    v : array, shape (..., 1, 3)
        Broadcast against each other; no checks.

    Returns
    -------
    d : array, shape (..., n, 2)
    q : array, shape (..., n)
    visible : array of bool, shape (..., n)

    Examples
    --------
    >>> V = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]) / np.sqrt(2.0)
    >>> d, q, vis = sphere_gnomonic(V, np.array([[0.0, 0.0, 1.0]]))
    >>> d.round(12) + 0.0                        # tan(45 deg) along e1, e2
    array([[1., 0.],
           [0., 1.]])
    >>> bool(np.allclose(q, np.sqrt(2.0)))       # 1 / cos(45 deg)
    True
    """
    dot = xp.sum(V * v, axis=-1)
    nv2 = xp.sum(v * v, axis=-1)
    visible = dot > 0.0
    dot = xp.where(visible, dot, xp.ones_like(dot))
    g = xp.sqrt(nv2) / dot                           # 1 / <vh, v_i>
    d = _tangent_projection(V - v, v, xp) * g[..., None]
    return d, nv2 / dot, visible


def _tangent_projection(delta, v, xp):
    """``(e1 . delta_i, e2 . delta_i)`` in the frame at ``v (..., 1, 3)``: one batched product."""
    e1, e2 = sphere_frame(v, xp)
    E = xp.stack([e1[..., 0, :], e2[..., 0, :]], axis=-1)      # (..., 3, 2)
    return xp.matmul(delta, E)


def sphere_tangent(V, v, xp=np):
    """The vertices ``V (..., n, 3)`` seen from ``v (..., 1, 3)``, undivided: ``t_i = (e1 . delta_i,
    e2 . delta_i)`` in the frame of :func:`sphere_frame`, with ``dot_i = <v, v_i>`` and ``|v|^2``.

    ``t_i`` points along the geodesic from ``v`` to ``v_i`` for every vertex,
    also those 90 degrees or more away, where the gnomonic image (``t_i /
    <vh, v_i>``) is undefined or reversed.  Mean value coordinates depend on
    the images only through these directions and ``1 / |image|``, which is why
    :func:`sphere_mean_value` extends them to the whole sphere.

    Returns
    -------
    t : array, shape (..., n, 2)
    dot : array, shape (..., n)
    nv2 : array, shape (..., 1)
    """
    t = _tangent_projection(V - v, v, xp)
    return t, xp.sum(V * v, axis=-1), xp.sum(v * v, axis=-1)


def sphere_mean_value(t, dot, nv2, xp=np, eps_scale=1.0):
    """Spherical mean value coordinates from :func:`sphere_tangent`'s quantities.

    With ``w_i = (tan(alpha_{i-1} / 2) + tan(alpha_i / 2)) / sin(theta_i)``
    (angles at ``v`` between the geodesics to the vertices), ``sum w_i t_i = 0``
    in the tangent plane, hence ``sum w_i v_i = (sum w_i cos(theta_i)) v`` and
    ``lambda_i = w_i / sum_j w_j cos(theta_j)``.  The planar mean value
    coordinates of the origin w.r.t. the ``t_i`` are ``w`` normalized (same
    angles, ``|t_i| = sin(theta_i)``), so this is
    ``lambda_i = lambda_hat_i |v|^2 / sum_j lambda_hat_j <v, v_j>``: where every
    vertex is within 90 degrees, exactly eq. (9) with cos for cosh (the gnomonic
    construction); beyond, its continuation (Langer et al.'s formula).  On an
    edge this gives the sin weights, at a vertex the unit vector.  NaN where
    ``sum_j lambda_hat_j <v, v_j>`` cancels below ``MVC_CANCELLATION_TOL`` of
    its terms (the coordinates' poles, far from the polygon).
    """
    lam_hat = planar_weights(t, "mean_value", xp, eps_scale)
    terms = lam_hat * dot
    den = xp.sum(terms, axis=-1, keepdims=True)
    ok = xp.abs(den) > MVC_CANCELLATION_TOL * xp.sum(xp.abs(terms), axis=-1, keepdims=True)
    if xp is np:
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = lam_hat * (nv2 / den)
        lam[~ok[..., 0]] = np.nan
        return lam
    lam = lam_hat * (nv2 / xp.where(ok, den, xp.ones_like(den)))
    return xp.where(ok, lam, xp.full_like(lam, float("nan")))


__all__ += ["sphere_tangent", "sphere_mean_value"]


def sphere_chart_offsets(V, v, m, xp=np):
    """Offsets ``p_i - p`` of the gnomonic images in the fixed chart of the direction ``m``.

    ``p = v / <m, v>``, ``p_i = v_i / <m, v_i>`` on the tangent plane at the unit
    vector ``m (3,)`` (the polygon's hemisphere centre), in the frame of
    :func:`sphere_frame` at ``m``:
    ``e . (p_i - p) = (a e . delta_i - <m, delta_i> e . v) / (a a_i)`` with
    ``a = <m, v>``, ``a_i = <m, v_i>`` and the exact ``delta_i = v_i - v``, so
    that small polygons keep their digits.  Wachspress coordinates are
    projectively invariant: the planar ones of ``p`` w.r.t. the ``p_i``, times
    ``a / a_i``, are those of the per-query construction wherever that is
    defined, and they exist wherever ``a > 0`` (the whole polygon, however wide).

    Parameters
    ----------
    V : array, shape (..., n, 3)
    v : array, shape (..., 1, 3)
    m : array, shape (3,)

    Returns
    -------
    d : array, shape (..., n, 2)
    scale : array, shape (..., n)
        ``a / a_i`` (``lambda_i = kappa_i * scale_i``), 1.0 where ``a <= 0``.
    seen : array of bool, shape (..., 1)
        ``a > 0``.
    """
    e1, e2 = sphere_frame(m, xp)
    E = xp.stack([e1, e2, m], axis=-1)             # (3, 3): one product for the three projections
    proj = xp.matmul(V - v, E)                     # (..., n, 3): e1, e2, m . delta_i
    a = xp.sum(v * m, axis=-1)                     # (..., 1)
    ai = xp.sum(V * m, axis=-1)                    # (..., n), as a: a = a_i exactly at a vertex
    seen = a > 0.0
    a = xp.where(seen, a, xp.ones_like(a))
    # the offsets from reciprocals of the query's and the vertices' heights; the scale a
    # quotient (exactly 1 at a vertex, where a = a_i)
    iai = 1.0 / ai
    g = (1.0 / a) * iai
    ve = xp.matmul(v, E)                           # (..., 1, 3)
    md = proj[..., 2]
    d = xp.stack([(a * proj[..., 0] - md * ve[..., 0]) * g,
                  (a * proj[..., 1] - md * ve[..., 1]) * g], axis=-1)
    return d, a / ai, seen


__all__ += ["sphere_chart_offsets"]


def sphere_discrete_harmonic(t, dot, nv2, xp=np, eps_scale=1.0):
    """Spherical discrete harmonic coordinates from :func:`sphere_tangent`'s quantities,
    defined beyond 90 degrees too (the rational continuation of eq. (9)).

    With ``c_j = <v, v_j>``, ``s_j^2 = |t_j|^2``, ``X_j = t_j x t_{j+1}`` (=
    ``det(v, v_j, v_{j+1})``) and ``P_j = t_j . t_{j+1}``, the gnomonic images
    ``p_j = t_j / c_j`` give the planar weights ``w_i = a_{i-1} + b_i`` with the
    cotangents (signed) of the triangle ``(0, p_j, p_{j+1})`` at its two vertices
    other than 0::

        a_j = (s_j^2 c_{j+1} / c_j - P_j) / X_j          (at p_j)
        b_j = (s_{j+1}^2 c_j / c_{j+1} - P_j) / X_j      (at p_{j+1})

    and ``lambda_i = w_i |v|^2 / (c_i sum_j w_j)``: where every ``c_j > 0``,
    exactly the gnomonic construction (eq. (9) with cos for cosh); the same
    rational function of ``t, c`` where some ``c_j <= 0``.  Where the smallest
    ``|c_k| <= SPHERE_DH_LIMIT_COS`` the weights and their sum are multiplied by
    ``c_k``, cancelled symbolically, so ``c_k = 0`` gives the limit
    (``lambda`` is then a combination of ``v_{k-1}, v_k, v_{k+1}`` only).
    Where two ``c_j`` are 0 exactly the continuation has no limit (its value
    depends on the direction of approach): NaN.  The continuation has poles
    inside polygons wider than 90 degrees (curves where ``sum_j w_j = 0``):
    NaN where that sum cancels below ``SPHERE_DH_CANCELLATION_TOL`` of its
    terms.  Vertices, edges (the sin weights) and outside (NaN: the signs of
    ``X_j``, i.e. of ``det(v, v_j, v_{j+1})``, against the polygon's
    orientation, which excludes its antipode) follow :func:`planar_weights`'s
    conventions on the ``t_j``.

    Parameters
    ----------
    t : array, shape (..., n, 2)
    dot : array, shape (..., n)
    nv2 : array, shape (..., 1)

    Returns
    -------
    array, shape (..., n)

    Examples
    --------
    >>> P = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]])     # an octant: its vertices 90 degrees apart
    >>> v = np.array([[0.0, 0.6, 0.8]])                          # on an edge: the sin weights
    >>> sphere_discrete_harmonic(*sphere_tangent(P[None], v[:, None])).round(12) + 0.0
    array([[0. , 0.6, 0.8]])
    >>> t = np.arange(4) * np.pi / 2                             # a square of angular radius 1.2
    >>> P = np.c_[np.sin(1.2) * np.cos(t), np.sin(1.2) * np.sin(t), np.full(4, np.cos(1.2))]
    >>> v = np.array([[0.8, 0.0, 0.6]])                          # inside; <v, v_2> < 0
    >>> lam = sphere_discrete_harmonic(*sphere_tangent(P[None], v[:, None]))
    >>> lam.round(6) + 0.0
    array([[ 1.309545, -0.052467,  0.451212, -0.052467]])
    >>> bool(np.allclose(lam @ P, v, rtol=0, atol=1e-15))
    True
    """
    numpy = xp is np
    r, X, D = _terms(t, xp)
    rn, EX, aX, lost, at_vertex, on_edge, special = _cases(r, X, D, xp.zeros_like(r), xp, eps_scale)
    c = dot
    # the signs of det(v, v_j, v_{j+1}) agree inside the polygon AND inside its antipode: the
    # polygon's orientation, sum_j det(v_{j-1}, v_j, v_{j+1}) (no cancellation: one sign),
    # tells them apart
    tp, tn = xp.roll(t, 1, axis=-2), xp.roll(t, -1, axis=-2)
    E = tp[..., 0] * tn[..., 1] - tp[..., 1] * tn[..., 0]
    O = xp.sum(_roll(c, 1, xp) * X - c * E + _roll(c, -1, xp) * _roll(X, 1, xp), axis=-1, keepdims=True)
    antipode = xp.any((aX > EX) & (X * O <= 0.0), axis=-1, keepdims=True)
    bad = ((_outside(X, D, aX, EX, xp) | antipode) & ~special) | lost
    one = xp.ones_like(r)
    zero = xp.zeros_like(r)
    # the factor cancelled: the smallest |c_k|, where it is at most SPHERE_DH_LIMIT_COS (exact
    # algebra either way: the threshold only picks the form evaluated)
    ac = xp.abs(c)
    idx = xp.arange(c.shape[-1], device=_device(c, xp))
    small = (idx == xp.argmin(ac, axis=-1, keepdims=True)) & (ac <= SPHERE_DH_LIMIT_COS)
    # two exact zeros: a point of indeterminacy of the continuation (no limit)
    zeros = xp.sum(xp.astype(c == 0.0, xp.int32), axis=-1, keepdims=True)
    bad = bad | ((zeros >= 2) & ~special)
    sigma = xp.where(xp.any(small, axis=-1, keepdims=True), xp.sum(xp.where(small, c, zero), axis=-1, keepdims=True),
                     xp.ones_like(nv2))            # the cancelled factor c_k (1 where none)
    cs = xp.where(small | (c == 0.0), one, c)      # divisors (finite in the masked branches)
    q = xp.where(small, one, sigma / cs)           # sigma / c_j, 1 at k
    Xs = xp.where(special | (aX <= EX), one, X)    # X = 0 only on a special or outside row
    r2 = r * r
    r2n, cn, qn, csn = _roll(r2, -1, xp), _roll(c, -1, xp), _roll(q, -1, xp), _roll(cs, -1, xp)
    sD = sigma * D
    # (NumPy: the masked-out divisions of the rows that are NaN or special stay quiet)
    with (np.errstate(divide="ignore", invalid="ignore", over="ignore") if numpy else contextlib.nullcontext()):
        a = (r2 * cn * q - sD) / Xs                    # sigma a_j
        b = (r2n * c * qn - sD) / Xs                   # sigma b_j
        w = _roll(a, 1, xp) + b                        # sigma w_i
        num = w / cs
        # at k itself w_k / c_k: its unscaled weight (no 1 / c_k in it; c_{k+-1} are not 0)
        if not numpy or small.any():
            wk = ((_roll(r2, 1, xp) * c / _roll(cs, 1, xp) - _roll(D, 1, xp)) / _roll(Xs, 1, xp)
                  + (r2n * c / csn - D) / Xs)
            num = xp.where(small, wk, num)
        tot = xp.sum(w, axis=-1, keepdims=True)
        ok = xp.abs(tot) > SPHERE_DH_CANCELLATION_TOL * xp.sum(xp.abs(w), axis=-1, keepdims=True)
        bad = bad | (~ok & ~special)
        lam = num * (nv2 / xp.where(ok, tot, xp.ones_like(tot)))
        if numpy:
            # vertex and edge rows (few): the planar cases on t, normalised as mean value's (the
            # sin weights), written in place
            sp = special[..., 0]
            if sp.any():
                mu = _boundary(at_vertex[sp], on_edge[sp], r[sp], rn[sp], xp)
                mden = xp.sum(mu * c[sp], axis=-1, keepdims=True)
                lam[sp] = mu * (nv2[sp] / mden)
                bad[sp] = ~(mden > 0.0)             # the antipode of a vertex or of an edge
            lam[bad[..., 0]] = np.nan
            return lam
        mu = _boundary(at_vertex, on_edge, r, rn, xp)
        mden = xp.sum(mu * c, axis=-1, keepdims=True)
        bad = bad | (special & ~(mden > 0.0))
        ones = xp.ones_like(tot)
        lam = xp.where(special, mu * (nv2 / xp.where(special & (mden > 0.0), mden, ones)), lam)
    return xp.where(bad, xp.full_like(lam, float("nan")), lam)


__all__ += ["sphere_discrete_harmonic"]
