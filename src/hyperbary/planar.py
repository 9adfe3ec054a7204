"""Planar generalized barycentric coordinates (Section 5.1 of the paper).

Mean value (Floater 2003), Wachspress and discrete harmonic coordinates of
points with respect to a planar polygon, vectorized over the points, with the
boundary handled as in CGAL: at a vertex the Lagrange (unit) vector, on an
edge the 1-D (segment) coordinates.  These are the ``model="euclidean"``
case of :func:`hyperbary.barycentric_coordinates`, and the planar building
block that the hyperbolic families lift through the gnomonic projection.

Conventions: ``r_i = |p_i - x|``, ``X_i = cross(p_i - x, p_{i+1} - x)`` (twice
the signed area ``A_i``), ``D_i = (p_i - x) . (p_{i+1} - x)``.
"""

from __future__ import annotations

import numpy as np

from ._backends.formulas import KINDS, planar_offset_rounding, planar_weights
from ._tolerances import (BLOCK_ELEMS, CLOSE_PAIRS_SWEEP_LIMIT, CONVEXITY_TOL, PROPER_TURN_SINE, REPEATED_VERTEX_TOL,
                          TRIANGLE_PROPER_AREA)
from ._validate import as_float_array

__all__ = [
    "KINDS",
    "planar_coordinates",
    "coordinates_from_offsets",
    "polygon_self_intersections",
    "polygon_signed_area",
    "is_convex_polygon",
]


def coordinates_from_offsets(d, kind):
    """Normalized coordinates of x from the offsets ``d = p_i - x``, shape (m, n, 2).

    :func:`hyperbary._backends.formulas.planar_weights` on NumPy arrays.  No
    validation: the polygon must already be known to be simple (and strictly
    convex for Wachspress and discrete harmonic).  Queries outside a convex
    polygon get NaN for Wachspress and discrete harmonic.
    """
    return planar_weights(d, kind)


def planar_coordinates(points, polygon, kind="mean_value"):
    """Planar barycentric coordinates of ``points`` w.r.t. ``polygon``, no checks.

    This is the planar function that the hyperbolic families lift; it
    broadcasts one polygon per query: ``points (..., 2)`` against
    ``polygon (..., n, 2)``.  Use :func:`hyperbary.barycentric_coordinates`
    with ``model="euclidean"`` for the validated public entry point.

    Returns
    -------
    ndarray, shape (..., n)

    Examples
    --------
    >>> sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    >>> planar_coordinates([0.5, 0.5], sq, "wachspress")
    array([0.25, 0.25, 0.25, 0.25])
    >>> planar_coordinates([0.5, 0.0], sq, "mean_value")         # on an edge
    array([0.5, 0.5, 0. , 0. ])
    """
    x = np.asarray(points, dtype=np.float64)
    P = np.asarray(polygon, dtype=np.float64)
    n = P.shape[-2]
    shape = np.broadcast_shapes(x.shape[:-1], P.shape[:-2])
    x = np.broadcast_to(x, shape + (2,)).reshape(-1, 2)
    P = np.broadcast_to(P, shape + (n, 2))
    P = P.reshape(-1, n, 2) if P.ndim > 2 else P
    m = x.shape[0]
    out = np.empty((m, n))
    block = max(1, BLOCK_ELEMS // n)
    for lo in range(0, m, block):  # blocks of points, each fully vectorized
        hi = min(m, lo + block)
        Pb = P[lo:hi] if P.ndim == 3 else P
        xb = x[lo:hi, None, :]
        out[lo:hi] = planar_weights(Pb - xb, kind, delta=planar_offset_rounding(Pb, xb))
    return out.reshape(shape + (n,))


def polygon_signed_area(polygon):
    """Signed area of a planar polygon ``(..., n, 2)`` (positive if counter-clockwise).

    Examples
    --------
    >>> float(polygon_signed_area([[0, 0], [1, 0], [0, 1]]))
    0.5
    """
    P = as_float_array(polygon, "polygon", last_dim=2, min_ndim=2, shape_desc="(..., n, 2)")
    Q = np.roll(P, -1, axis=-2)
    return 0.5 * (P[..., 0] * Q[..., 1] - P[..., 1] * Q[..., 0]).sum(axis=-1)


def _orient(a, b, c):
    """cross(b - a, c - a) and its scale |b - a| |c - a|."""
    u, v = b - a, c - a
    cr = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    return cr, np.hypot(u[..., 0], u[..., 1]) * np.hypot(v[..., 0], v[..., 1])


def _box_overlapping_pairs(A, B):
    """Pairs ``i < j`` of segments ``[A_i, B_i]`` whose bounding boxes overlap.

    A sweep along x (sort, then ``searchsorted``) enumerates only the pairs
    whose x-ranges overlap, so the cost is O(n log n + pairs) instead of
    O(n^2); the y-ranges then filter them.  The boxes are padded a little, so
    that no pair the exact tests below could flag is missed.
    """
    lo, hi = np.minimum(A, B), np.maximum(A, B)
    pad = 1e-12 * max(1.0, float(np.abs(A).max(initial=0.0)))
    lo, hi = lo - pad, hi + pad
    order = np.argsort(lo[:, 0], kind="stable")
    lox, hix = lo[order, 0], hi[order, 0]
    end = np.searchsorted(lox, hix, side="right")           # sorted segments k < end[a] start before a ends
    start = np.arange(len(order)) + 1
    counts = np.maximum(end - start, 0)
    a = np.repeat(np.arange(len(order)), counts)
    offs = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    b = np.repeat(start, counts) + offs
    ia, ib = order[a], order[b]
    keep = (lo[ia, 1] <= hi[ib, 1]) & (lo[ib, 1] <= hi[ia, 1])
    i, j = np.minimum(ia, ib)[keep], np.maximum(ia, ib)[keep]
    srt = np.lexsort((j, i))
    return i[srt], j[srt]


def _folds(P, ne, closed):
    """The pairs ``(i, j)``, ``i < j``, of adjacent edges of the polyline ``P`` (``ne``
    edges) that fold back onto each other at their shared vertex (a turn of ~180 degrees:
    cross product within CONVEXITY_TOL of the edges' lengths, positive dot product), sorted."""
    n = len(P)
    k = np.arange(n) if closed else np.arange(1, ne)        # the shared vertices
    u = P[k - 1] - P[k]
    v = P[(k + 1) % n] - P[k]
    cr = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    dt = u[:, 0] * v[:, 0] + u[:, 1] * v[:, 1]
    fold = (np.abs(cr) <= CONVEXITY_TOL * (np.hypot(u[:, 0], u[:, 1]) * np.hypot(v[:, 0], v[:, 1]))) & (dt > 0)
    k = k[fold]
    if not len(k):
        return k, k
    # vertex k joins edges k - 1 and k; vertex 0 of a closed polyline edges 0 and ne - 1
    pairs = np.unique(np.stack([np.where(k > 0, k - 1, 0), np.where(k > 0, k, ne - 1)], axis=1), axis=0)
    return pairs[:, 0], pairs[:, 1]


def polygon_self_intersections(polygon, closed=True):
    """Pairs ``(i, j)``, ``i < j``, of edges of a planar polyline that cross or touch.

    Edge ``i`` joins vertices ``i`` and ``i + 1`` (cyclically when ``closed``).
    Adjacent edges count when they fold back onto each other.  Intersections
    of the straight edges, so in the Klein model this is exact for geodesic
    polygons.

    Returns
    -------
    ndarray of int, shape (k, 2)

    Examples
    --------
    >>> bowtie = [[0, 0], [1, 1], [1, 0], [0, 1]]
    >>> polygon_self_intersections(bowtie)
    array([[0, 2]])
    """
    P = as_float_array(polygon, "polygon", last_dim=2, ndim=2, shape_desc="(n, 2)")
    n = len(P)
    ne = n if closed else n - 1
    A, B = P[:ne], np.roll(P, -1, axis=0)[:ne]
    i, j = _box_overlapping_pairs(A, B)
    adjacent = (j == i + 1) | (closed & (i == 0) & (j == ne - 1))
    # adjacent edges share a vertex (their boxes always overlap, so every adjacent pair is a
    # candidate): they intersect only if they fold back onto each other, a test of the
    # shared vertex alone, taken on the vertex arrays; the crossing tests below run on the
    # other candidate pairs only (few: in a polygon of edges of similar lengths, about none)
    ia, ja = _folds(P, ne, closed)
    i, j = i[~adjacent], j[~adjacent]
    if not len(i):              # no other candidates (the usual polygon): the folds decide
        return np.stack([ia, ja], axis=1)
    a, b, c, d = A[i], B[i], A[j], B[j]
    o1, s1 = _orient(a, b, c)
    o2, s2 = _orient(a, b, d)
    o3, s3 = _orient(c, d, a)
    o4, s4 = _orient(c, d, b)
    z1, z2 = np.abs(o1) <= CONVEXITY_TOL * s1, np.abs(o2) <= CONVEXITY_TOL * s2
    z3, z4 = np.abs(o3) <= CONVEXITY_TOL * s3, np.abs(o4) <= CONVEXITY_TOL * s4
    proper = (o1 * o2 < 0) & (o3 * o4 < 0) & ~(z1 | z2 | z3 | z4)

    def _on_segment(p, q, x, zero):
        lo, hi = np.minimum(p, q), np.maximum(p, q)
        return zero & np.all((x >= lo - 1e-15) & (x <= hi + 1e-15), axis=-1)

    touch = (_on_segment(a, b, c, z1) | _on_segment(a, b, d, z2)
             | _on_segment(c, d, a, z3) | _on_segment(c, d, b, z4))
    hit = proper | touch
    hi_, hj = np.concatenate([ia, i[hit]]), np.concatenate([ja, j[hit]])
    srt = np.lexsort((hj, hi_))
    return np.stack([hi_[srt], hj[srt]], axis=1)


def is_convex_polygon(polygon, strict=True):
    """Whether a planar polygon ``(n, 2)`` is simple and convex (either orientation).

    ``strict`` also refuses three consecutive collinear vertices.

    Examples
    --------
    >>> is_convex_polygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    True
    >>> is_convex_polygon([[0, 0], [2, 0], [1, 0.2], [1, 2]])
    False
    """
    P = np.asarray(polygon, dtype=np.float64)
    return _convex_turns(P, strict) and len(polygon_self_intersections(P)) == 0


def _convex_turns(P, strict=True):
    """The turn test of :func:`is_convex_polygon`: every turn one way (and none flat when
    ``strict``).  With no self-intersection, that is convexity."""
    prev, nxt = np.roll(P, 1, axis=0), np.roll(P, -1, axis=0)
    cr, sc = _orient(prev, P, nxt)
    flat = np.abs(cr) <= CONVEXITY_TOL * sc
    if strict and flat.any():
        return False
    sg = np.sign(cr[~flat])
    return bool(np.all(sg > 0) or np.all(sg < 0))


def _proper_convex(P):
    """Whether the polygon ``P (n, 2)`` is proved simple and strictly convex by its turns
    alone: every turn one way with a sine above PROPER_TURN_SINE, summing to one full turn
    (each turn's angle in (0, pi), so the sum is 2 pi k; k = 1 is a convex polygon, k >= 2
    a star).  The self-intersection sweep, most of a check's time, is then not needed."""
    u = P - np.roll(P, 1, axis=0)
    v = np.roll(P, -1, axis=0) - P
    cr = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    margin = PROPER_TURN_SINE * (np.hypot(u[:, 0], u[:, 1]) * np.hypot(v[:, 0], v[:, 1]))
    if not ((cr > margin).all() or (cr < -margin).all()):
        return False
    turning = np.arctan2(cr, u[:, 0] * v[:, 0] + u[:, 1] * v[:, 1]).sum()
    return abs(abs(turning) - 2.0 * np.pi) < np.pi


def check_planar_polygon(polygon, name="polygon", convex=False):
    """Validate a planar polygon (n, 2): n >= 3, finite, distinct vertices, simple, convex if asked."""
    P = as_float_array(polygon, name, last_dim=2, ndim=2, shape_desc="(n, 2)")
    check_polygon_shape(P, name)
    diam = np.ptp(P, axis=0).max()
    i, j = close_pairs(P, REPEATED_VERTEX_TOL * diam)
    if diam == 0 or len(i):
        if diam == 0:
            i, j = np.array([0]), np.array([1])
        k = np.argmin(np.hypot(*(P[i] - P[j]).T))
        raise ValueError(f"{name} has repeated vertices ({min(i[k], j[k])} and {max(i[k], j[k])})")
    check_simple_and_convex(P, name, convex)
    return P


def close_pairs(P, radius):
    """Pairs ``(i, j)``, ``i < j``, of points of ``P (n, k)`` at most ``radius`` apart
    (Euclidean, ``|P_i - P_j|^2 <= radius^2``), sorted, in O(n log n): the repeated-vertex
    checks.

    A sweep along one coordinate (sort, then ``searchsorted``; the coordinate where it meets
    the fewest candidates) lists the pairs within ``radius`` along it, and the distance
    decides; where that sweep would
    meet more than ``CLOSE_PAIRS_SWEEP_LIMIT`` candidates per point (many points on one
    line across it), a k-d tree finds the pairs instead."""
    P = np.asarray(P, dtype=np.float64)
    n = len(P)
    r = float(radius)
    if n < 2:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    best = None
    for axis in range(P.shape[1]):         # the axis that meets the fewest candidates
        order = np.argsort(P[:, axis], kind="stable")
        xs = P[order, axis]
        counts = np.searchsorted(xs, xs + r, side="right") - np.arange(1, n + 1)
        total = int(counts.sum())
        if best is None or total < best[0]:
            best = (total, order, counts)
        if total < n:                       # fewer than one per point: not worth another sort
            break
    total, order, counts = best
    if total > CLOSE_PAIRS_SWEEP_LIMIT * n:
        from scipy.spatial import cKDTree

        pairs = cKDTree(P).query_pairs(r, output_type="ndarray")
        i, j = pairs[:, 0], pairs[:, 1]
    else:
        a = np.repeat(np.arange(n), counts)
        b = a + 1 + (np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts))
        ia, ib = order[a], order[b]
        diff = P[ia] - P[ib]
        keep = (diff * diff).sum(axis=1) <= r * r
        i, j = np.minimum(ia, ib)[keep], np.maximum(ia, ib)[keep]
    srt = np.lexsort((j, i))
    return i[srt], j[srt]


def check_polygon_shape(P, name):
    if P.ndim != 2 or P.shape[0] < 3:
        raise ValueError(f"{name} must have shape (n, d) with n >= 3 vertices; got shape {P.shape}")


def check_simple_and_convex(P2, name, convex):
    """P2: the polygon as a planar (Klein-frame) polygon."""
    if len(P2) == 3:
        # a triangle whose area is far above the tests' 1e-15 (relative to its edges) is
        # simple and strictly convex: no need for the general sweep (most of a triangle's check)
        e1, e2, e3 = P2[1] - P2[0], P2[2] - P2[0], P2[2] - P2[1]
        size2 = max(float(e1 @ e1), float(e2 @ e2), float(e3 @ e3))
        if abs(float(e1[0] * e2[1] - e1[1] * e2[0])) > TRIANGLE_PROPER_AREA * size2:
            return
    if _proper_convex(P2):
        return
    hits = polygon_self_intersections(P2)
    if len(hits):
        i, j = hits[0]
        raise ValueError(f"{name} is self-intersecting (edges {i} and {j} cross); a simple polygon is expected")
    if convex and not _convex_turns(P2, strict=True):       # simple: the turns decide
        raise ValueError(
            f"{name} must be strictly convex for this coordinate family "
            f"(geodesically convex, i.e. a convex polygon in the Klein model); use kind='mean_value' "
            f"for non-convex polygons")
