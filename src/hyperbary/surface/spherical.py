"""Genus 0: a discrete conformal map of a closed triangle mesh onto the unit sphere.

Scheme (vertex at infinity, stereographic projection).  Inversion in a
sphere centred at a point p multiplies every chord by a vertex factor,
``|x' - y'|`` = r^2 ``|x - y|`` / (``|x - p|`` ``|y - p|``), and stereographic projection
from a point of S^2 is such an inversion restricted to the sphere.  So
vertex positions p_i on S^2 whose chordal lengths are discretely conformal
to the mesh (l~_ij = exp((u_i + u_j) / 2) l_ij, Springborn, Schroeder,
Pinkall 2008; Bobenko, Pinkall, Springborn 2015) are, projected from the
position of one vertex v (sent to the north pole N), planar points whose
distances are again a vertex scaling of l on the mesh minus the star of v.
Conversely, with q = stereographic image, ``|p_i - N|`` = 2 / sqrt(1 + ``|q_i|``^2)
and ``|p_i - p_j|`` = 2 ``|q_i - q_j|`` / (sqrt(1 + ``|q_i|``^2) sqrt(1 + ``|q_j|``^2)), the
edges i-v are also vertex-scaled exactly when exp(u_i / 2) l_iv is the same
for every neighbour i of v.  Hence (SSP 2008, section 5, "maps to the
sphere"):

1. remove the star of a vertex v (default: the most regular star that works,
   ``_star_irregularity``),
2. solve the flat metric on the remaining disk with angle sums 2 pi at the
   interior vertices and the Dirichlet condition u_i = -2 log l_iv on the
   link of v (a strictly convex problem: unique solution),
3. lay it out in the plane across a dual spanning tree,
4. carry it to S^2 by inverse stereographic projection, v to N,
5. normalise by the Moebius transformation of the ball that moves the
   vertices' centroid to the origin: Newton iteration on the centroid
   condition, each step the hyperbolic translation x -> phi_a(x) of the
   Poincare ball with a = (2 (I - M))^{-1} c (c the centroid, M the mean of
   x x^T; the linearisation of the centroid of phi_a(x) at a = 0 is
   c - 2 (I - M) a), shortened to ``|a|`` <= 0.5.  This is the conformal
   centring of Springborn (and of Baden, Crane, Kazhdan, *Moebius
   registration*, SGP 2018), here with equal vertex weights.

6. untangle F where the conformal positions invert a triangle of it (below).

What is then exact (to rounding), on the conformal positions: every vertex
on S^2; the chordal lengths are a vertex scaling of the mesh's lengths on
the triangulation the metric lives on (on F itself when no flip was needed:
the length cross-ratio of every edge is that of V); the geodesic triangles of
that triangulation tile S^2 once (signed area 4 pi, angle sums 2 pi).

Untangling F.  Where the metric needed intrinsic flips, a triangle of F
whose edge was flipped away can come out inverted on the sphere (bunny.off's
F[6890], a 145 degree sliver: its apex is pushed across its long edge).  No
per-vertex map with F's own connectivity is then both exactly conformal and
an embedding: the Dirichlet problem on F itself (no flips) has no solution
(its extended convex energy, Bobenko, Pinkall, Springborn 2015, is
minimised with a triangle degenerate: 4 of them on bunny.off; the tests
check it).  So the result departs
from the conformal positions, locally and by a stated amount:

- the inner vertices are those of the inverted triangles (k = 1), grown by
  one ring at a time (k = 2, 3, ...) until it works; the patch is their
  faces, with any region it encloses (so it is a union of disks);
- the inner vertices are re-placed by the Tutte map with Floater's mean value
  weights of the 3-D mesh (positive, and exact on a planar patch), the
  patch's boundary vertices held where the conformal map put them, in the
  gnomonic chart of each connected group of inner vertices (geodesics are
  straight lines there, so a planar embedding is a spherical one): an
  embedding of the patch when its boundary is convex in that chart (Tutte
  1963, Floater 2003), and checked on every triangle of F in any case;
- a group that fits no such chart (a vertex with a star spanning much of the
  sphere among it) first moves that vertex alone into the spherical kernel of its
  link (the positions x with det(x, p_a, p_b) > 0 for each of its faces: a cone,
  found by a linear program, ``_kernel_point``), then holds it there; where that
  kernel is empty it holds the vertex where it is; where all the inverted triangles
  together cannot be untangled, each cluster of them (sharing vertices) is
  tried on its own, and those that succeed are kept;
- the result is centred again (a Moebius map close to the identity), and
  checked again (``SPHERE_UNTANGLE_PASSES`` passes at most).

What stays inverted is reported (``quality["flipped"]``).  On beetle.off with
its holes capped by fans, 5 of the 6 inverted triangles are fan triangles at
the centre of the 512-edge hole's cap, whose link spans nearly a hemisphere
(every neighbour within 89.4 degrees of its mean direction: no gnomonic chart
fits): the kernel placement moves that centre alone and all 512 fan triangles
come out positive; the sixth is untangled by the mean-value map (0 stay
inverted; 5 did before the kernel placement).

Every other vertex keeps its conformal position up to that Moebius map (the
length cross-ratios of the edges away from the patch are unchanged).  On
bunny.off: k = 1, the sliver's 3 vertices move by at most 0.006 (chordal;
the median edge is ~0.05), the re-centring moves the rest by < 3e-6, the
distortion median goes from 1.06467 to 1.06470 and its max from 8.2 (the
inverted sliver) to 2.9.  Meshes that need no flip, or whose flips invert
nothing, are untouched (bit-identical to ``untangle=False``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import spsolve

from .._tolerances import SPHERE_UNTANGLE_MAX_RINGS, SPHERE_UNTANGLE_MIN_COS, SPHERE_UNTANGLE_PASSES
from ..mesh import mesh_topology
from .euclidean import dual_tree, euclidean_metric, euclidean_triangle_angles, half_edge_twins, layout_faces
from .topology import checked_surface_vertices

__all__ = ["SphericalUniformization", "uniformize_sphere", "spherical_quality", "mobius_centre", "ball_translate",
           "mean_value_weights",
           "closed_surface_check",
           "conformal_distortion"]

#: Moebius centring stops when the centroid's norm is below this (or after CENTRE_MAX_ITER steps).
CENTRE_TOL = 1e-13
CENTRE_MAX_ITER = 200


@dataclass(frozen=True)
class SphericalUniformization:
    """A genus-0 mesh mapped discretely conformally onto the unit sphere.

    Attributes
    ----------
    positions : (n, 3) float64
        Unit vectors, one per vertex; the vertices' centroid is the origin.
    faces : (m, 3) int64
        The input faces (oriented like the input; the triangles on S^2 are
        counterclockwise seen from outside where not flipped).
    geometry : str
        ``"spherical"``.
    genus, euler_characteristic : int
        0 and 2.
    infinity : int
        The vertex sent to the north pole before centring.
    converged : bool
    iterations, flips : int
        Newton iterations and intrinsic flips of the flat metric.
    angle_error : float
        Max ``|angle sum - 2 pi|`` of the flat metric at the interior vertices.
    quality : dict
        ``spherical_quality`` of the result (``positions``) on F.  On the
        conformal positions (``conformal_positions``): ``metric_flipped``,
        ``metric_angle_error`` and ``metric_cross_ratio_error``, the same
        measures on the triangulation the metric lives on (intrinsically
        flipped); ``flipped_conformal``, the inverted triangles of F, and
        ``flipped_conformal_off_metric``, those among the triangles the flips
        replaced (all of them: an obtuse sliver whose long edge was flipped can
        come out inverted on F, the metric's triangles not);
        ``distortion_median_conformal``.  ``faces_off_metric``, the triangles of
        F the flips replaced, and ``flipped_off_metric``, the flipped ones among
        them in the result.  The untangling (module docstring):
        ``untangle_passes``, ``untangle_rings`` (k), ``untangle_moved`` (vertices
        re-placed), ``untangle_max_displacement`` (their largest chordal move,
        before the re-centring), ``untangle_recentre_displacement`` (the largest
        move of the re-centring), ``untangle_cross_ratio_change`` (max change of
        the length cross-ratio of an edge of F against the conformal positions:
        0 when nothing moved).
    timings : dict
        Seconds per stage.
    conformal_positions : (n, 3) float64
        The exactly conformal positions, centred, before the untangling (the
        same array as ``positions`` when nothing was moved).
    untangled : (k,) int64
        The vertices the untangling re-placed (sorted; empty when none).
    """

    positions: np.ndarray
    faces: np.ndarray
    geometry: str
    genus: int
    euler_characteristic: int
    infinity: int
    converged: bool
    iterations: int
    flips: int
    angle_error: float
    quality: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    conformal_positions: np.ndarray | None = None
    untangled: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


def _check(V, F):
    Va = checked_surface_vertices(V)
    if isinstance(F, (str, bytes)) or F is None:
        raise TypeError(f"F must be an (m, 3) array of integers; got {type(F).__name__}")
    Fa = np.asarray(F)
    if not np.issubdtype(Fa.dtype, np.integer):
        raise TypeError(f"F must be an (m, 3) array of integers; got dtype {Fa.dtype}")
    if Fa.ndim != 2 or Fa.shape[1] != 3 or len(Fa) == 0:
        raise ValueError(f"F must have shape (m, 3) with m >= 1; got shape {Fa.shape}")
    Fa = Fa.astype(np.int64)
    if Fa.min() < 0 or Fa.max() >= len(Va):
        raise ValueError(f"F has vertex indices outside [0, {len(Va)})")
    e = Va[Fa[:, [2, 0, 1]]] - Va[Fa[:, [1, 2, 0]]]            # edge opposite corner k
    l2 = np.einsum("fkd,fkd->fk", e, e)
    area2 = np.linalg.norm(np.cross(e[:, 0], e[:, 1]), axis=1)
    bad = area2 <= 1e-14 * l2.max(axis=1)
    if bad.any():
        f = int(np.argmax(bad))
        raise ValueError(f"F[{f}] = {Fa[f].tolist()} is a degenerate triangle (zero area or a zero-length edge)")
    return Va, Fa, np.log(l2)


def closed_surface_check(V, F, genus):
    """Validate a closed, connected, consistently oriented manifold mesh of the given genus.

    Returns (V (n, 3) float64, F (m, 3) int64, lambda (m, 3) = 2 log edge lengths).
    Raises ValueError naming what is wrong (and what to call instead).
    """
    Va, Fa, lam = _check(V, F)
    topo = mesh_topology(Fa, len(Va))
    topo.raise_if_not_manifold(what="closed surface")
    if not topo.referenced.all():
        raise ValueError(f"V has {int((~topo.referenced).sum())} vertices no face references; remove them")
    if topo.n_components != 1:
        raise ValueError(f"the mesh must be connected; it has {topo.n_components} components")
    if len(topo.boundary_loops):
        raise ValueError(f"the mesh has {len(topo.boundary_loops)} boundary loop(s); expected a closed surface "
                         "(a disk goes to hyperbary.param.parameterize, surfaces with boundary and "
                         "chi < 0 to hyperbary.surface.uniformize)")
    chi = int(topo.euler_characteristic)
    want = 2 - 2 * genus
    if chi != want:
        raise ValueError(f"the mesh must be a closed surface of genus {genus} (Euler characteristic {want}); "
                         f"got Euler characteristic {chi}")
    return Va, Fa, lam


def _stereographic_inverse(q):
    """(k, 2) plane -> (k, 3) unit sphere, from the north pole (0, 0, 1)."""
    r2 = np.einsum("ij,ij->i", q, q)
    out = np.empty((len(q), 3))
    out[:, 0] = 2.0 * q[:, 0] / (1.0 + r2)
    out[:, 1] = 2.0 * q[:, 1] / (1.0 + r2)
    out[:, 2] = (r2 - 1.0) / (r2 + 1.0)
    return out


def ball_translate(x, a):
    """The Moebius map of the unit ball sending a to 0, applied to unit vectors x (k, 3)."""
    aa = float(a @ a)
    ax = x @ a
    d = x - a
    dd = np.einsum("ij,ij->i", d, d)
    y = ((1.0 - aa) * d - dd[:, None] * a) / (1.0 - 2.0 * ax + aa)[:, None]
    return y / np.linalg.norm(y, axis=1, keepdims=True)


def mobius_centre(X, tol=CENTRE_TOL, max_iter=CENTRE_MAX_ITER):
    """Moebius-normalise points of S^2 so that their centroid is the origin.

    Newton iteration (module docstring); unique up to a rotation.

    Parameters
    ----------
    X : (k, 3) array_like of unit vectors (not all on one circle)

    Returns
    -------
    (Y (k, 3), iterations, ``|centroid|``)

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> X = rng.normal(size=(200, 3)) + [0, 0, 2.0]
    >>> X /= np.linalg.norm(X, axis=1, keepdims=True)
    >>> Y, it, c = mobius_centre(X)
    >>> bool(np.abs(Y.mean(axis=0)).max() < 1e-12)
    True
    """
    Y = np.asarray(X, dtype=np.float64)
    Y = Y / np.linalg.norm(Y, axis=1, keepdims=True)
    c = Y.mean(axis=0)
    it = 0
    while np.linalg.norm(c) > tol and it < max_iter:
        M = Y.T @ Y / len(Y)
        a = np.linalg.solve(2.0 * (np.eye(3) - M), c)
        na = np.linalg.norm(a)
        if na > 0.5:
            a *= 0.5 / na
        Y = ball_translate(Y, a)
        c = Y.mean(axis=0)
        it += 1
    return Y, it, float(np.linalg.norm(c))


def conformal_distortion(V, F, W):
    """Per face, sigma_max / sigma_min of the affine map from triangle V[F] to W[F] (3-D or 2-D images).

    Returns (m,) float (inf where the image is degenerate).

    Examples
    --------
    >>> import numpy as np
    >>> V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]); F = np.array([[0, 1, 2]])
    >>> conformal_distortion(V, F, 3 * V[:, :2]).tolist()
    [1.0]
    """
    def frame(P):
        e1 = P[:, 1] - P[:, 0]
        e2 = P[:, 2] - P[:, 0]
        if P.shape[2] == 2:
            return np.stack([e1, e2], axis=2)          # (m, 2, 2), columns e1, e2
        x = e1 / np.linalg.norm(e1, axis=1, keepdims=True)
        nrm = np.cross(e1, e2)
        y = np.cross(nrm, x)
        y /= np.maximum(np.linalg.norm(y, axis=1, keepdims=True), 1e-300)
        A = np.stack([np.einsum("ij,ij->i", e1, x), np.einsum("ij,ij->i", e1, y)], axis=1)
        B = np.stack([np.einsum("ij,ij->i", e2, x), np.einsum("ij,ij->i", e2, y)], axis=1)
        return np.stack([A, B], axis=2)
    P = np.asarray(V, dtype=np.float64)[F]
    Q = np.asarray(W, dtype=np.float64)
    Q = Q[F] if Q.ndim == 2 else Q
    S, T = frame(P), frame(Q)
    with np.errstate(divide="ignore", invalid="ignore"):
        J = T @ np.linalg.inv(S)
        s = np.linalg.svd(J, compute_uv=False)
        return np.where(s[:, 1] > 0, s[:, 0] / s[:, 1], np.inf)


def _signed_areas(P, F):
    """Signed areas of the geodesic triangles on unit vectors P[F] (Van Oosterom & Strackee
    1983): positive where counterclockwise seen from outside."""
    A, B, C = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
    det = np.einsum("ij,ij->i", A, np.cross(B, C))
    den = 1.0 + np.einsum("ij,ij->i", A, B) + np.einsum("ij,ij->i", B, C) + np.einsum("ij,ij->i", C, A)
    return 2.0 * np.arctan2(det, den)


def _spherical_triangles(P, F):
    """Signed areas and corner angles of the geodesic triangles on unit vectors P[F]."""
    A, B, C = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
    area = _signed_areas(P, F)

    def corner(X, Y, Z):
        # angle at X between the great circles to Y and Z: atan2 form, no acos
        ty = np.cross(np.cross(X, Y), X)
        tz = np.cross(np.cross(X, Z), X)
        return np.arctan2(np.einsum("ij,ij->i", np.cross(ty, tz), X), np.einsum("ij,ij->i", ty, tz))
    ang = np.stack([corner(A, B, C), corner(B, C, A), corner(C, A, B)], axis=1)
    return area, ang


def spherical_quality(V, F, P):
    """Measured on the returned positions: area, angle sums, flips, conformal distortion.

    Returns a dict: ``area`` (total signed spherical area; 4 pi for a
    one-sheeted tiling), ``area_error`` (``|area - 4 pi|``), ``angle_error`` (max
    over vertices ``|sum of signed geodesic corner angles - 2 pi|``),
    ``flipped`` (triangles clockwise seen from outside), ``off_sphere``
    (max ``| |``p``| - 1 |``), ``distortion_median`` / ``distortion_max`` (of the
    affine maps from the 3-D triangles to the chordal triangles),
    ``cross_ratio_error`` (max relative change of the length cross-ratio
    l_il l_jk / (l_ki l_lj) of the edges of F; 0 for an exact vertex scaling).
    """
    return _quality(V, F, P)


def _quality(V, F, P, dist=None):
    """``spherical_quality``, with the distortion per face given where already computed."""
    area, ang = _spherical_triangles(P, F)
    n = len(P)
    sums = np.bincount(F.ravel(), weights=ang.ravel(), minlength=n)
    dist = conformal_distortion(V, F, P) if dist is None else dist
    return dict(area=float(area.sum()), area_error=float(abs(area.sum() - 4 * math.pi)),
                angle_error=float(np.abs(sums - 2 * math.pi).max()), flipped=int((area <= 0).sum()),
                off_sphere=float(np.abs(np.linalg.norm(P, axis=1) - 1.0).max()),
                distortion_median=float(np.median(dist)), distortion_max=float(dist.max()),
                cross_ratio_error=_cross_ratio_error(V, F, P))


def _cross_ratio_error(V, F, P):
    """Max over interior edges of ``|log cr(P) - log cr(V)|``, cr = l_il l_jk / (l_ki l_lj)."""
    n = len(V)
    tw = half_edge_twins(F, n)

    def logcr(X):
        ll = np.log(np.linalg.norm(X[F[:, [2, 0, 1]]] - X[F[:, [1, 2, 0]]], axis=2)).ravel()
        h = np.arange(3 * len(F))
        nxt = 3 * (h // 3) + (h % 3 + 1) % 3
        prv = 3 * (h // 3) + (h % 3 + 2) % 3
        t = tw[h]
        tn = 3 * (t // 3) + (t % 3 + 1) % 3
        tp = 3 * (t // 3) + (t % 3 + 2) % 3
        # face f: k, i, j; half-edge h opposite k; nxt is edge j-k, prv edge k-i; twin face l
        return ll[nxt] + ll[tn] - ll[prv] - ll[tp]
    return float(np.abs(logcr(P) - logcr(V)).max())


#: Flips into the star are made only at a solution up to its degenerate link triangles
#: (angle error below this); a round that ended farther away is a failed candidate.
STAR_FLIP_ERR = 1e-6

#: Rounds of flips into the star of the vertex at infinity (see ``_disk_metric``).
MAX_STAR_ROUNDS = 12

#: How many vertices (best score first) are tried as the point at infinity.
INFINITY_CANDIDATES = 8


def _infinity_scores(Va, Fa):
    """Per vertex v: the largest angle, in the mesh inverted at V[v] (the start of the
    metric), of a triangle across the link of v at its corner opposite the link edge.

    The Dirichlet problem fails (no flat disk, see the module docstring) when such an
    angle reaches pi; the vertex with the smallest score leaves the most room.
    """
    n, m = len(Va), len(Fa)
    tw = half_edge_twins(Fa, n)
    h = np.arange(3 * m)
    f, k = h // 3, h % 3
    g, kk = tw // 3, tw % 3
    v, i, j, a = Fa[f, k], Fa[f, (k + 1) % 3], Fa[f, (k + 2) % 3], Fa[g, kk]

    def inverted(x, y):
        return (np.linalg.norm(Va[x] - Va[y], axis=1)
                / (np.linalg.norm(Va[x] - Va[v], axis=1) * np.linalg.norm(Va[y] - Va[v], axis=1)))
    with np.errstate(divide="ignore", invalid="ignore"):
        L = np.stack([inverted(i, j), inverted(j, a), inverted(i, a)], axis=1)
        bad = ~np.isfinite(L).all(axis=1) | (L <= 0).any(axis=1)      # a == v: valence-3 link
        L[bad] = 1.0
    ang = euclidean_triangle_angles(L)[:, 0]
    ang[bad] = np.pi
    score = np.full(n, -1.0)
    np.maximum.at(score, v, ang)
    return score


def _star_irregularity(Va, Fa):
    """Per vertex v: the coefficient of variation of the lengths of the edges of its link
    (0 for a regular star).

    The order in which vertices are tried as the point at infinity.  Measured on bunny.off
    subdivided twice (56k vertices): the three most regular stars each converge at the first
    try in 5 Newton iterations and one round, where two of the three smallest
    ``_infinity_scores`` (link variation 0.3 - 0.5) failed (Newton gave up after one step, under
    the give-up rule of the time, since removed).
    """
    n = len(Va)
    deg = np.bincount(Fa.ravel(), minlength=n).astype(np.float64)
    s1, s2 = np.zeros(n), np.zeros(n)
    for k in range(3):              # the link edge of corner k is the edge opposite it
        e = np.linalg.norm(Va[Fa[:, (k + 1) % 3]] - Va[Fa[:, (k + 2) % 3]], axis=1)
        s1 += np.bincount(Fa[:, k], weights=e, minlength=n)
        s2 += np.bincount(Fa[:, k], weights=e * e, minlength=n)
    mean = s1 / deg
    return np.sqrt(np.maximum(s2 / deg - mean * mean, 0.0)) / mean


def _flip_into_star(Fc, lamc, tw, h):
    """Flip the edge of half-edge h (a disk face's edge to the star of the vertex at
    infinity) with Ptolemy: the disk face's third vertex joins the star.  In place."""
    f, k = h // 3, h % 3
    t = tw[h]
    g, kk = t // 3, t % 3
    k1, k2, kk1, kk2 = (k + 1) % 3, (k + 2) % 3, (kk + 1) % 3, (kk + 2) % 3
    vi, vj, vk, vl = Fc[f, k1], Fc[f, k2], Fc[f, k], Fc[g, kk]
    l_ij, l_jk, l_ki = lamc[f, k], lamc[f, k1], lamc[f, k2]
    l_il, l_lj = lamc[g, kk1], lamc[g, kk2]
    p, q = 0.5 * (l_ki + l_lj), 0.5 * (l_il + l_jk)
    l_kl = 2.0 * np.logaddexp(p, q) - l_ij
    Fc[f] = (vk, vi, vl)
    lamc[f] = (l_il, l_kl, l_ki)
    Fc[g] = (vl, vj, vk)
    lamc[g] = (l_jk, l_kl, l_lj)


def _disk_metric(Va, Fa, lam, v, tol, max_iter, flips, max_rounds=MAX_STAR_ROUNDS):
    """The flat metric of the mesh minus the star of v with the link data of the module docstring.

    Where the solution would push a vertex k across the link (its disk triangle on a link
    edge ij degenerates, the angle pi at k), the edge ij is flipped to k-v by Ptolemy in
    the closed intrinsic triangulation (Delaunay with respect to the vertex at infinity,
    Gillespie, Springborn, Crane 2021): k joins the link, its u held where it is (there
    exp(u_k / 2) l_kv = exp(u_i / 2) l_iv exactly: k lies on the segment ij), and the
    Dirichlet problem is solved again from there.  Returns (metric, closed faces, closed
    lambda, fixed mask, rounds, Newton iterations and flips of all rounds).
    """
    n = len(Va)
    # Dirichlet data u_i = -2 log |V_i - V_v| on the link, and the same everywhere as the start:
    # the chords of the mesh inverted at V_v (exact where the mesh is inscribed in a sphere).
    r = np.linalg.norm(Va - Va[v], axis=1)
    r[v] = 1.0
    u = -2.0 * np.log(r)
    u -= np.median(u)
    theta = np.full(n, 2.0 * math.pi)
    Fc, lamc = Fa.copy(), lam.copy()
    its = nflips = 0
    for rounds in range(1, max_rounds + 1):
        star = (Fc == v).any(axis=1)
        fixed = np.zeros(n, dtype=bool)
        fixed[Fc[star].ravel()] = True
        met = euclidean_metric(Fc[~star], lamc[~star], theta, fixed=fixed, initial=u, tol=tol,
                               max_iter=max_iter, flips=flips)
        u = met.log_scale
        its += met.iterations
        nflips += met.flips
        G = met.faces
        lamd = met.log_lengths - u[G[:, [1, 2, 0]]] - u[G[:, [2, 0, 1]]]
        Fc = np.concatenate([G, Fc[star]])
        lamc = np.concatenate([lamd, lamc[star]])
        if met.converged or met.angle_error > STAR_FLIP_ERR:
            break                      # solved, or Newton gave up far from a solution: no star flips
        ang = met.angles
        tw = half_edge_twins(Fc, n)
        h = 3 * np.arange(len(G))[:, None] + np.arange(3)
        across = (ang >= math.pi) & (tw[h] >= 3 * len(G))         # angle pi facing a link edge
        hs = h[across]
        if len(hs) == 0:
            break
        touched = np.zeros(len(Fc), dtype=bool)
        for hh in hs.tolist():                                   # a few edges per round
            f, g = hh // 3, tw[hh] // 3
            if touched[f] or touched[g]:
                continue
            touched[f] = touched[g] = True
            _flip_into_star(Fc, lamc, tw, hh)
    return met, Fc, lamc, fixed, rounds, its, nflips


def _metric_cross_ratio_error(met, P):
    """Max ``|log cr(chords of P) - log cr(metric)|`` over the interior edges of the metric's
    (flipped) triangulation: 0 when the chords are a vertex scaling of its lengths."""
    F = met.faces
    tw = half_edge_twins(F, len(P))
    chord = 2.0 * np.log(np.linalg.norm(P[F[:, [2, 0, 1]]] - P[F[:, [1, 2, 0]]], axis=2)).ravel()
    metric = met.log_lengths.ravel()
    h = np.flatnonzero(tw >= 0)
    t = tw[h]

    def logcr(ll):
        nx = 3 * (h // 3) + (h % 3 + 1) % 3
        pv = 3 * (h // 3) + (h % 3 + 2) % 3
        tn = 3 * (t // 3) + (t % 3 + 1) % 3
        tp = 3 * (t // 3) + (t % 3 + 2) % 3
        return ll[nx] + ll[tn] - ll[pv] - ll[tp]
    return float(0.5 * np.abs(logcr(chord) - logcr(metric)).max())


def mean_value_weights(V, F, n):
    """Floater's mean value weights of the triangles V[F], one per directed edge i -> j.

    w_ij = (tan(a / 2) + tan(b / 2)) / ``|V_i - V_j|``, a and b the corner angles at i of the
    two triangles on the edge (Floater, *Mean value coordinates*, CAGD 2003): positive for
    any non-degenerate triangles, so a Tutte map with these weights and a convex boundary
    is an embedding (Floater 2003, Tutte 1963), and it reproduces a planar patch exactly.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    n : int
        Number of vertices (the size of the matrix).

    Returns
    -------
    (n, n) scipy.sparse.csr_matrix; row i holds the weights of i's neighbours (zero rows
    for vertices of no face in F).

    Examples
    --------
    >>> import numpy as np
    >>> V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]])
    >>> F = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]])
    >>> W = mean_value_weights(V, F, 5)
    >>> W[0].toarray().round(12).tolist()   # tan(90 deg / 2) = 1 from each side, length 1
    [[0.0, 2.0, 2.0, 2.0, 2.0]]
    """
    rows, cols, vals = [], [], []
    for k in range(3):
        a, b, c = F[:, k], F[:, (k + 1) % 3], F[:, (k + 2) % 3]
        eb, ec = V[b] - V[a], V[c] - V[a]
        lb, lc = np.linalg.norm(eb, axis=1), np.linalg.norm(ec, axis=1)
        dot = np.einsum("ij,ij->i", eb, ec)
        cr = np.linalg.norm(np.cross(eb, ec), axis=1)
        # tan(alpha / 2) = sin / (1 + cos) = (1 - cos) / sin: the form without cancellation
        t = np.where(dot >= 0, cr / np.maximum(lb * lc + dot, 1e-300), (lb * lc - dot) / np.maximum(cr, 1e-300))
        rows += [a, a]
        cols += [b, c]
        vals += [t / lb, t / lc]
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


def _tangent_frame(c):
    """Unit vectors e1, e2 with (e1, e2, c) a right-handed orthonormal frame."""
    a = np.zeros(3)
    a[int(np.argmin(np.abs(c)))] = 1.0
    e1 = np.cross(c, a)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(c, e1)


def _kernel_point(P, F, incidence, v):
    """A position of vertex v alone on S^2 that makes every face of F at v positive, or None.

    A face (v, a, b) is positive exactly where det(x, P_a, P_b) = (P_a x P_b) . x > 0: linear
    in x, so the positions form a convex cone (the spherical kernel of v's link), found by
    a linear program that maximises the smallest margin over the box ``|x|``_inf <= 1.  The
    result is the point nearest P[v] on the arc from P[v] to that centre with half its
    margin.  Needs no chart: it serves a vertex whose star spans nearly a hemisphere (the
    centre of a fan capping a hole), where the gnomonic charts of ``_untangle`` do not fit.
    """
    from scipy.optimize import linprog

    faces = incidence[v].indices
    G = F[faces]
    k = np.argmax(G == v, axis=1)
    r = np.arange(len(G))
    N = np.cross(P[G[r, (k + 1) % 3]], P[G[r, (k + 2) % 3]])
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    res = linprog(np.array([0.0, 0.0, 0.0, -1.0]), A_ub=np.c_[-N, np.ones(len(N))], b_ub=np.zeros(len(N)),
                  bounds=[(-1.0, 1.0)] * 3 + [(None, 1.0)], method="highs")
    if not res.success or not res.x[3] > 0:
        return None
    kx = res.x[:3] / np.linalg.norm(res.x[:3])
    dk, d0 = N @ kx, N @ P[v]
    delta = 0.5 * dk.min()
    need = d0 < delta
    t = float(((delta - d0[need]) / (dk[need] - d0[need])).max()) if need.any() else 0.0
    x = (1.0 - t) * P[v] + t * kx
    return x / np.linalg.norm(x)


def _untangle(V, F, P, bad, adjacency, incidence, ignore=None, max_rings=SPHERE_UNTANGLE_MAX_RINGS):
    """Re-place the smallest k-ring patch around the faces ``bad`` so that no face of F is inverted.

    The inner vertices (those of the bad faces, grown by k - 1 rings, with any region the
    patch encloses) are re-placed by the Tutte map with Floater's mean value weights of the
    3-D mesh, the patch's boundary vertices held; each connected group of inner vertices
    in the gnomonic chart at the mean direction of the group and its neighbours, where
    geodesic triangles are straight triangles (so a planar embedding is a spherical one,
    orientation included).  A group that does not fit in such a chart (some vertex of it
    or its neighbours farther than ``SPHERE_UNTANGLE_MIN_COS`` from the centre: a vertex
    with a star spanning much of the sphere, such as the centre of a fan capping a hole)
    has its inner vertex of widest star held instead, as long as every bad face keeps an
    inner vertex.  k grows from 1 until no face of F is inverted.  Returns (Q, inner mask,
    k, ok); Q is P where not ok.  Faces in ``ignore`` may stay inverted (other clusters,
    untangled on their own).
    """
    n = len(P)
    ignore = np.zeros(len(F), dtype=bool) if ignore is None else ignore
    # per vertex, the cosine of the angle to its farthest neighbour (how wide its star is)
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    width = np.full(n, 1.0)
    np.minimum.at(width, e[:, 0], np.einsum("ij,ij->i", P[e[:, 0]], P[e[:, 1]]))
    held = np.zeros(n, dtype=bool)
    placed = np.zeros(n, dtype=bool)                     # moved by _kernel_point (and held)
    P0 = P
    inner = np.zeros(n, dtype=bool)
    inner[F[bad].ravel()] = True
    rings = 1
    while rings <= max_rings:
        inner &= ~held
        if not inner[F[bad]].any(axis=1).all():
            break                                        # a bad face with all its vertices held
        patch = (incidence.T @ inner.astype(np.float64)) > 0          # faces with an inner vertex
        rest = np.flatnonzero(~patch)
        # On a sphere a patch is a union of disks when the rest is connected: absorb the
        # regions it encloses (all but the largest component of the rest).
        ncomp, lab = connected_components(adjacency[rest][:, rest], directed=False)
        if ncomp > 1:
            patch[rest[lab != np.argmax(np.bincount(lab))]] = True
            inner = ((incidence @ (~patch).astype(np.float64)) == 0) & ~held   # all its faces in the patch
            patch = (incidence.T @ inner.astype(np.float64)) > 0
        W = mean_value_weights(V, F[patch], n)
        # the Tutte system decouples into the connected groups of inner vertices (the
        # boundary is held): one chart per group
        iv = np.flatnonzero(inner)
        ncomp, lab = connected_components(W[iv][:, iv], directed=False)
        Q = P.copy()
        retry = False
        for comp in range(ncomp):                        # a few groups
            Ii = iv[lab == comp]
            Bi = np.setdiff1d(W[Ii].indices, iv)
            verts = np.concatenate([Ii, Bi])
            c = P[verts].sum(axis=0)
            c /= np.linalg.norm(c)
            if (P[verts] @ c).min() < SPHERE_UNTANGLE_MIN_COS:
                w = int(Ii[np.argmin(width[Ii])])
                if not placed[w]:
                    # not local: first try that widest star's centre alone in the kernel of
                    # its link (no chart needed), then hold it there
                    x = _kernel_point(P, F, incidence, w)
                    if x is not None:
                        P = P.copy() if not placed.any() else P
                        P[w] = x
                        placed[w] = True
                        if not ((_signed_areas(P, F) <= 0) & ~ignore).any():
                            return P, placed, rings, True
                held[w] = True                           # not local: hold its widest star
                retry = True
                break
            e1, e2 = _tangent_frame(c)
            xb = (P[Bi] @ np.stack([e1, e2], axis=1)) / (P[Bi] @ c)[:, None]     # gnomonic chart
            WI = W[Ii]
            A = (sp.diags(np.asarray(WI.sum(axis=1)).ravel()) - WI[:, Ii]).tocsc()
            x = np.asarray(spsolve(A, WI[:, Bi] @ xb)).reshape(-1, 2)
            y = x[:, :1] * e1 + x[:, 1:] * e2 + c
            Q[Ii] = y / np.linalg.norm(y, axis=1, keepdims=True)
        if retry:
            continue                                     # the same ring, one vertex more held
        flipped = (_signed_areas(Q, F) <= 0) & ~ignore
        if not flipped.any():
            return Q, inner | placed, rings, True
        # grow one ring (and take in any face the re-placement inverted)
        inner = inner.copy()
        inner[F[patch].ravel()] = True
        inner[F[flipped].ravel()] = True
        rings += 1
    return P0, np.zeros(n, dtype=bool), min(rings, max_rings), False


def _untangle_clusters(V, F, P, bad, adjacency, incidence):
    """``_untangle`` of all the inverted faces at once; where that fails, of each cluster of
    them (faces sharing a vertex) on its own, keeping every cluster that succeeds.
    Returns (Q, moved mask, largest k, all untangled)."""
    Q, inner, k, ok = _untangle(V, F, P, bad, adjacency, incidence)
    if ok:
        return Q, inner, k, True
    bf = np.flatnonzero(bad)
    B = incidence[:, bf]
    ncomp, lab = connected_components(B.T @ B, directed=False)
    if ncomp == 1:
        return P, inner, k, False
    moved = np.zeros(len(P), dtype=bool)
    kmax = k
    Q = P
    for comp in range(ncomp):                           # a few clusters
        sub = np.zeros(len(F), dtype=bool)
        sub[bf[lab == comp]] = True
        Q2, inner, k, ok = _untangle(V, F, Q, sub, adjacency, incidence, ignore=bad & ~sub)
        kmax = max(kmax, k)
        if ok:
            Q, moved = Q2, moved | inner
    return Q, moved, kmax, False


def uniformize_sphere(V, F, *, infinity=None, tol=1e-11, max_iter=100, flips=True, untangle=True):
    """Map a closed genus-0 mesh discretely conformally onto S^2 (module docstring).

    Parameters
    ----------
    V : (n, 3) array_like of float
    F : (m, 3) array_like of int
        A closed, connected, consistently oriented manifold mesh of genus 0.
    infinity : int, optional
        The vertex whose star is removed.  Default: of the
        ``INFINITY_CANDIDATES`` vertices with the most regular stars (``_star_irregularity``),
        the first for which the metric converges.
    tol : float
        Angle-sum tolerance of the flat metric (radians).
    max_iter : int
    flips : bool
        Intrinsic Delaunay flips in the flat metric (``euclidean_metric``).
    untangle : bool
        Re-place the vertices of the triangles of F that the conformal positions
        invert, with the smallest ring around them (module docstring).  False:
        the conformal positions as they are.

    Returns
    -------
    SphericalUniformization

    Examples
    --------
    >>> import numpy as np
    >>> from hyperbary.surface.examples import sphere
    >>> V, F = sphere(200)
    >>> S = uniformize_sphere(V * [1.0, 2.0, 0.5], F)
    >>> bool(S.converged), S.quality["flipped"]
    (True, 0)
    >>> bool(np.abs(np.linalg.norm(S.positions, axis=1) - 1).max() < 1e-12)
    True
    """
    t0 = time.perf_counter()
    timings = {}
    Va, Fa, lam = closed_surface_check(V, F, 0)
    n, m = len(Va), len(Fa)
    deg = np.bincount(Fa.ravel(), minlength=n)
    if infinity is None:
        candidates = np.argsort(_star_irregularity(Va, Fa), kind="stable")[:INFINITY_CANDIDATES].tolist()
    else:
        if isinstance(infinity, bool) or not isinstance(infinity, (int, np.integer)) or not 0 <= infinity < n:
            raise ValueError(f"infinity must be a vertex index in [0, {n}); got {infinity!r}")
        candidates = [int(infinity)]
    timings["setup"] = time.perf_counter() - t0
    t = time.perf_counter()
    tried = 0
    for v in candidates:                      # a handful of solves at most
        tried += 1
        met, Fc, lamc, fixed, rounds, its, nflips = _disk_metric(Va, Fa, lam, v, tol, max_iter, flips)
        if met.converged:
            break
    timings["metric"] = time.perf_counter() - t
    t = time.perf_counter()
    tw = half_edge_twins(met.faces, n)
    # Rooted at the smallest triangle: the plane's triangles grow towards the removed star
    # (by ~1e7 on bunny), and laying out from the small end keeps each corner's rounding
    # error relative to its own triangle (from a large root, small triangles far away lose
    # all their digits).
    parent, ph, depth = dual_tree(tw, root=int(np.argmin(met.log_lengths.max(axis=1))))
    uv = layout_faces(met.faces, met.log_lengths, tw, parent, ph, depth)
    q = np.zeros((n, 2))
    q[met.faces.ravel()] = uv.reshape(-1, 2)
    # centre and scale the plane first (a similarity: a Moebius map), for a well-spread projection
    q -= np.median(q, axis=0)
    q /= np.median(np.linalg.norm(q, axis=1))
    timings["layout"] = time.perf_counter() - t
    t = time.perf_counter()
    P = _stereographic_inverse(q)
    P[v] = (0.0, 0.0, 1.0)
    # Orientation: a counterclockwise plane maps to a clockwise sphere seen from outside from
    # the north pole, so reflect when the faces come out clockwise.
    det = np.einsum("ij,ij->i", P[Fa[:, 0]], np.cross(P[Fa[:, 1]], P[Fa[:, 2]]))
    if np.count_nonzero(det < 0) > len(det) // 2:
        P[:, 1] = -P[:, 1]
    P, cit, cres = mobius_centre(P)
    P = P / np.linalg.norm(P, axis=1, keepdims=True)
    timings["sphere"] = time.perf_counter() - t
    t = time.perf_counter()
    # the measures of the metric, on the exactly conformal positions Pc (before any untangling)
    Pc = P
    quality = {}
    quality["metric_cross_ratio_error"] = _metric_cross_ratio_error(met, Pc)
    # the same measures on the triangulation the metric lives on (the flipped disk and the star)
    G = Fc
    area_g, ang_g = _spherical_triangles(Pc, G)
    quality["metric_flipped"] = int((area_g <= 0).sum())
    quality["metric_angle_error"] = float(np.abs(np.bincount(G.ravel(), weights=ang_g.ravel(), minlength=n)
                                                 - 2 * math.pi).max())
    # F's triangles that the intrinsic Delaunay flips replaced: the metric (so the layout)
    # says nothing of their orientation, and an obtuse sliver among them can come out
    # inverted (bunny.off's F[6890], 145 degrees) while every triangle the metric lives on
    # is positive.
    n3 = np.int64(n)

    def face_keys(G):
        r = np.sort(G, axis=1).astype(np.int64)
        return (r[:, 0] * n3 + r[:, 1]) * n3 + r[:, 2]
    off_metric = ~np.isin(face_keys(Fa), face_keys(G))
    bad = _signed_areas(Pc, Fa) <= 0
    quality["flipped_conformal"] = int(bad.sum())
    quality["flipped_conformal_off_metric"] = int((bad & off_metric).sum())
    dist_c = conformal_distortion(Va, Fa, Pc)
    quality["distortion_median_conformal"] = float(np.median(dist_c))
    timings["quality"] = time.perf_counter() - t
    t = time.perf_counter()
    moved = np.zeros(n, dtype=bool)
    passes = nrings = 0
    disp = recentre = 0.0
    if untangle and bad.any():
        adjacency = sp.csr_matrix((np.ones(3 * m), (np.repeat(np.arange(m), 3), half_edge_twins(Fa, n) // 3)),
                                  shape=(m, m))
        incidence = sp.csr_matrix((np.ones(3 * m), (Fa.ravel(), np.repeat(np.arange(m), 3))), shape=(n, m))
        while bad.any() and passes < SPHERE_UNTANGLE_PASSES:
            passes += 1
            Q, inner, k, ok = _untangle_clusters(Va, Fa, P, bad, adjacency, incidence)
            nrings = max(nrings, k)
            if not inner.any():
                break                  # no patch stayed local: flipped > 0 says so
            moved |= inner
            disp = max(disp, float(np.linalg.norm(Q - P, axis=1).max()))
            # centre again (a Moebius map close to the identity: the centroid moved by
            # about (moved vertices / n) x displacement)
            P, cit2, _ = mobius_centre(Q)
            P = P / np.linalg.norm(P, axis=1, keepdims=True)
            cit += cit2
            recentre = max(recentre, float(np.linalg.norm(P - Q, axis=1).max()))
            bad = _signed_areas(P, Fa) <= 0
    timings["untangle"] = time.perf_counter() - t
    t = time.perf_counter()
    quality.update(_quality(Va, Fa, P, dist=None if passes else dist_c))
    quality["flipped_off_metric"] = int(((_signed_areas(P, Fa) <= 0) & off_metric).sum())
    quality["faces_off_metric"] = int(off_metric.sum())
    quality["untangle_passes"] = passes
    quality["untangle_rings"] = nrings
    quality["untangle_moved"] = int(moved.sum())
    quality["untangle_max_displacement"] = disp
    quality["untangle_recentre_displacement"] = recentre
    # how far the result departs from the conformal metric: the length cross-ratios of F's
    # edges against those of Pc (Moebius-invariant, so 0 away from the moved vertices)
    quality["untangle_cross_ratio_change"] = _cross_ratio_error(Pc, Fa, P) if passes else 0.0
    quality["centring_iterations"] = cit
    quality["infinity_candidates_tried"] = tried
    quality["star_rounds"] = rounds
    quality["star_size"] = int((Fc == v).any(axis=1).sum())
    quality["centroid"] = float(np.linalg.norm(P.mean(axis=0)))
    timings["quality"] += time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0
    return SphericalUniformization(positions=P, faces=Fa, geometry="spherical", genus=0, euler_characteristic=2,
                                   infinity=v, converged=bool(met.converged), iterations=its,
                                   flips=nflips, angle_error=met.angle_error, quality=quality, timings=timings,
                                   conformal_positions=Pc, untangled=np.flatnonzero(moved))
