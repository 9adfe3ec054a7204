"""Uniformization of a triangle mesh with chi < 0: its hyperbolic metric laid
out as a fundamental domain in the Poincare disk, with its deck group.

Pipeline (each stage timed in ``Uniformization.timings``):

1. ``topology``: :func:`~hyperbary.surface.topology.surface_topology` and the
   refusals of :func:`~hyperbary.surface.topology.check_hyperbolic`;
2. ``metric``: :func:`hyperbary.surface.metric.hyperbolic_metric` (discrete
   conformal scale factors).  By default (``flips="auto"``) plain Newton on
   F; only where a triangle degenerates on the way or Newton does not
   converge is it redone with intrinsic Delaunay flips, and the layout then
   lives on the flipped ``metric.faces`` (``Uniformization.faces``);
3. ``cut``: tree-cotree cut graph (:func:`~hyperbary.surface.topology.cut_graph`);
4. ``layout``: faces placed on the hyperboloid across the dual tree
   (:func:`~hyperbary.surface.layout.layout_metric`);
5. ``group``: side pairings, a canonical basis (closed surfaces) or the
   boundary holonomies (surfaces with boundary)
   (:mod:`hyperbary.surface.group`).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from .._tolerances import (
    SURFACE_BARY_NEGATIVE_TOL,
    SURFACE_BARY_SUM_TOL,
    SURFACE_COMMUTATOR_TOL,
    SURFACE_COVER_MAX_COPIES,
)
from .group import boundary_holonomies, canonical_basis, lorentz_inverse, surface_group
from .layout import _dist, corner_angles, disk_from_hyperboloid, layout_metric
from .topology import _cycles, check_hyperbolic, cut_graph, half_edges, surface_topology

__all__ = ["Uniformization", "uniformize", "UniversalCover", "universal_cover", "layout_quality"]


@dataclass(frozen=True)
class Uniformization:
    """A uniformized surface (see :func:`uniformize`).

    Attributes
    ----------
    uv : ndarray (k, 2)
        Poincare disk positions of the vertex copies (a vertex on a seam has
        several copies), OBJ-style.
    X : ndarray (k, 3)
        The same copies on the hyperboloid.
    uv_s : ndarray (k,)
        ``1 - |uv|^2`` of each copy, computed without cancellation (with
        ``uv`` it locates a copy near the rim to full relative accuracy).
    faces_uv : ndarray (m, 3)
        Indices into ``uv`` of each face's corners, oriented like ``F``
        (positive signed area in D).
    faces : ndarray (m, 3)
        The triangulation the layout is on: ``F`` itself (same rows, same
        order, so ``faces_uv`` is in the order of F) unless flips were
        needed -- with the default ``flips="auto"``, only where plain Newton
        on F degenerates a triangle or does not converge (``flips > 0``) --
        else the metric's intrinsically flipped triangulation on the same
        vertices.
    uv_vertex : ndarray (k,)
        The mesh vertex of each copy.
    generators : ndarray (s, 3, 3)
        One Lorentz matrix per pair of cut sides, carrying side B onto side A.
    side_a, side_b : tuple of ndarray
        Half-edges (``3 f + c`` on ``faces``) of each pair's two sides.
    canonical_basis : ndarray (2g, 3, 3) or None
        ``a1, b1, ..., ag, bg`` with ``prod [a_i, b_i] = I`` (closed surfaces).
    boundary_holonomies : ndarray (b, 3, 3) or None
        Per boundary loop, the hyperbolic element along it (its axis is the
        boundary geodesic, its translation length the loop's length).
    scale_factors : ndarray (n,)
        The metric's log scale factors u.
    edge_lengths : ndarray (m, 3)
        Hyperbolic length of the edge opposite each corner of ``faces``.
    genus, euler_characteristic : int
    boundary_loops : tuple of ndarray
        Vertex indices of each boundary loop, in order.
    converged : bool
    iterations : int
    angle_error : float
        The metric solver's max ``|angle sum - target|``.
    flips : int
    quality : dict
        Measured from the returned layout: ``angle_error``, ``area``,
        ``area_error`` (relative to ``-2 pi chi``), ``distortion_median``,
        ``distortion_max``, ``flipped``; and ``seam_mismatch``,
        ``commutator_error``.
    timings : dict
        Seconds per stage.
    geometry : str
        ``"hyperbolic"`` (beside ``"spherical"`` and ``"euclidean"`` of the
        genus-0 and genus-1 results of :func:`uniformize`).
    """

    uv: np.ndarray
    X: np.ndarray
    uv_s: np.ndarray
    faces_uv: np.ndarray
    faces: np.ndarray
    uv_vertex: np.ndarray
    generators: np.ndarray
    side_a: tuple
    side_b: tuple
    canonical_basis: np.ndarray | None
    boundary_holonomies: np.ndarray | None
    scale_factors: np.ndarray
    edge_lengths: np.ndarray
    genus: int
    euler_characteristic: int
    boundary_loops: tuple
    converged: bool
    iterations: int
    angle_error: float
    flips: int
    quality: dict
    timings: dict
    root_face: int = 0
    boundary_cycle: np.ndarray = field(default=None, repr=False)
    geometry: str = "hyperbolic"

    def map_points(self, face, bary, model="poincare"):
        """Map points of the 3-D mesh into the disk.

        The point with Euclidean barycentric coordinates ``b`` in the 3-D
        triangle ``face`` goes to the point of the geodesic triangle whose
        hyperbolic barycentric coordinates (Prop. 4.1 of Bensad & Ikemakhen,
        :func:`hyperbary.triangle.triangle_coordinates`) are proportional to
        ``b``: ``normalize_L(sum_i b_i v_i)``.  Vertices go to vertices,
        edges to geodesic edges, and the map is continuous across edges
        inside the domain.

        Parameters
        ----------
        face : int or array_like (k,)
            Face indices into ``faces``.
        bary : array_like (k, 3) or (3,)
            Barycentric coordinates, non-negative, summing to 1.
        model : {"poincare", "hyperboloid"}

        Returns
        -------
        ndarray (k, 2) (or (k, 3) on the hyperboloid)

        Examples
        --------
        >>> from hyperbary.surface.examples import genus_surface
        >>> U = uniformize(*genus_surface(2, resolution=10))
        >>> p = U.map_points(0, [[1.0, 0.0, 0.0], [1 / 3, 1 / 3, 1 / 3]])
        >>> bool(np.allclose(p[0], U.uv[U.faces_uv[0, 0]]))
        True
        """
        b = np.atleast_2d(np.asarray(bary, dtype=np.float64))
        if b.shape[-1] != 3:
            raise ValueError(f"bary must have shape (k, 3); got {b.shape}")
        if np.any(b < -SURFACE_BARY_NEGATIVE_TOL) or np.any(np.abs(b.sum(-1) - 1) > SURFACE_BARY_SUM_TOL):
            raise ValueError("bary must be non-negative and sum to 1 (points of the triangle)")
        f = np.asarray(face)
        if not np.issubdtype(f.dtype, np.integer):
            raise TypeError("face must be an integer or an array of integers")
        f = np.broadcast_to(f, b.shape[:1])
        if f.min() < 0 or f.max() >= len(self.faces_uv):
            raise ValueError(f"face indices must lie in [0, {len(self.faces_uv)})")
        T = self.X[self.faces_uv[f]]                          # (k, 3, 3)
        p = np.einsum("ki,kij->kj", b, T)
        q = p[:, 2] ** 2 - p[:, 0] ** 2 - p[:, 1] ** 2
        p = p / np.sqrt(q)[:, None]
        if model == "hyperboloid":
            return p
        if model != "poincare":
            raise ValueError(f"model must be 'poincare' or 'hyperboloid'; got {model!r}")
        return disk_from_hyperboloid(p)

    def copies_uv(self, cover):
        """Disk positions of the vertex copies in every copy of a :class:`UniversalCover`: (N, k, 2)."""
        return cover.uv(self)


def _signed_det(X):
    return np.linalg.det(X)


def layout_quality(X, faces_uv, faces, lengths, V, is_boundary, chi, F=None):
    """Quality of a layout, measured from the laid-out positions.

    Returns
    -------
    dict
        ``angle_error`` (max ``|angle sum - 2 pi|`` at interior vertices, ``pi``
        on the boundary, from the distances of the laid-out copies),
        ``area`` and ``area_error`` (relative to ``-2 pi chi``),
        ``distortion_median``/``distortion_max`` (per triangle, sigma_max /
        sigma_min of the affine map from the 3-D triangle to the Euclidean
        triangle with the hyperbolic edge lengths; only over the faces of
        ``faces`` that are triangles of the input ``F``: a face created by an
        intrinsic flip has no 3-D triangle), ``distortion_faces`` (how many),
        ``flipped`` (faces with non-positive orientation in D).
    """
    T = X[faces_uv]                                            # (m, 3, 3)
    lw = _dist(T[:, [1, 2, 0]], T[:, [2, 0, 1]])
    ang = corner_angles(lw)
    n = len(is_boundary)
    s = np.bincount(faces.ravel(), ang.ravel(), minlength=n)
    target = np.where(is_boundary, np.pi, 2 * np.pi)
    used = np.bincount(faces.ravel(), minlength=n) > 0
    area = float(np.sum(np.pi - ang.sum(1)))
    want = -2 * np.pi * chi
    out = dict(angle_error=float(np.abs(s - target)[used].max()), area=area,
               area_error=abs(area - want) / want,
               flipped=int(np.count_nonzero(_signed_det(T) <= 0)))
    if V is not None:
        keep = np.ones(len(faces), dtype=bool)
        if F is not None and not np.array_equal(F, faces):
            nv = int(max(F.max(), faces.max())) + 1
            key = lambda T: np.sort(T, axis=1) @ np.array([nv * nv, nv, 1], dtype=np.int64)  # noqa: E731
            keep = np.isin(key(faces), key(np.asarray(F, dtype=np.int64)))
        out.update(_distortion(V[faces[keep]], np.asarray(lengths)[keep]))
        out["distortion_faces"] = int(keep.sum())
    else:
        out.update(distortion_median=np.nan, distortion_max=np.nan)
    return out


def _tri2d(l):
    """2-D triangles (m, 3, 2) with side lengths l (opposite corner k)."""
    a, b, c = l[:, 0], l[:, 1], l[:, 2]
    x = (b * b + c * c - a * a) / (2 * c)
    y = np.sqrt(np.maximum(b * b - x * x, 0.0))
    z = np.zeros_like(a)
    return np.stack([np.stack([z, z], -1), np.stack([c, z], -1), np.stack([x, y], -1)], 1)


def _distortion(P, lengths):
    l3 = np.linalg.norm(P[:, [2, 0, 1]] - P[:, [1, 2, 0]], axis=2)
    S = _tri2d(l3)
    T = _tri2d(np.asarray(lengths, float))
    Ms = np.stack([S[:, 1] - S[:, 0], S[:, 2] - S[:, 0]], -1)
    Mt = np.stack([T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]], -1)
    Jm = Mt @ np.linalg.inv(Ms)
    sv = np.linalg.svd(Jm, compute_uv=False)
    r = sv[:, 0] / sv[:, 1]
    return dict(distortion_median=float(np.median(r)), distortion_max=float(r.max()))


def _boundary_half_edge_loops(faces, n):
    _, dest, twin = half_edges(faces, n)
    orig = faces.ravel()
    bh = np.flatnonzero(twin < 0)
    if not len(bh):
        return []
    out_of = np.full(n, -1)
    out_of[orig[bh]] = np.arange(len(bh))
    succ = out_of[dest[bh]]
    return [bh[c] for c in _cycles(succ)]


def _from_metric(V, F, metric, chi, genus, timings):
    n = len(metric.log_scale)
    FF = np.asarray(metric.faces, dtype=np.int64)
    L = np.asarray(metric.lengths, dtype=np.float64)
    a, b, c = L[:, 0], L[:, 1], L[:, 2]
    bad = ~((a < b + c) & (b < c + a) & (c < a + b))
    if bad.any():
        # plain Newton (flips=False) can end with lengths that are no triangle's: no layout exists
        warnings.warn(f"{int(bad.sum())} triangles of the metric violate the triangle inequality (degenerate); "
                      "the layout cannot be consistent there: use flips='auto' or True", RuntimeWarning, stacklevel=3)
    t = time.perf_counter()
    cut = cut_graph(FF, n, L)
    timings["cut"] = time.perf_counter() - t
    t = time.perf_counter()
    lay = layout_metric(cut, L, getattr(metric, "angles", None))
    timings["layout"] = time.perf_counter() - t
    t = time.perf_counter()
    grp = surface_group(cut, lay)
    loops_h = _boundary_half_edge_loops(FF, n)
    basis, hol, comm = None, None, np.nan
    if not loops_h:
        basis, comm = canonical_basis(cut, grp, genus)
        if comm > SURFACE_COMMUTATOR_TOL:
            warnings.warn(f"the canonical basis satisfies prod [a_i, b_i] = I only to {comm:.2g}", RuntimeWarning,
                          stacklevel=3)
    else:
        hol = boundary_holonomies(cut, grp, loops_h)
    timings["group"] = time.perf_counter() - t
    q = layout_quality(lay.X, lay.wedge, FF, L, V, np.asarray(metric.is_boundary, bool), chi, F)
    q.update(seam_mismatch=grp.seam_mismatch, seam_matrix_mismatch=grp.matrix_mismatch, commutator_error=comm)
    return Uniformization(
        uv=lay.uv, X=lay.X, uv_s=lay.s, faces_uv=lay.wedge, faces=FF, uv_vertex=lay.wedge_vertex,
        generators=grp.generators, side_a=grp.side_a, side_b=grp.side_b, canonical_basis=basis,
        boundary_holonomies=hol, scale_factors=np.asarray(metric.log_scale), edge_lengths=L,
        genus=int(genus), euler_characteristic=int(chi),
        boundary_loops=tuple(FF.ravel()[h] for h in loops_h),
        converged=bool(metric.converged), iterations=int(metric.iterations),
        angle_error=float(metric.angle_error), flips=int(metric.flips), quality=q, timings=timings,
        root_face=int(cut.root), boundary_cycle=grp.boundary_cycle)


def uniformize(V, F, *, boundary="geodesic", tol=1e-12, max_iter=200, initial=None, flips="auto"):
    """Uniformize a surface on the sphere, a flat torus or the hyperbolic plane.

    A closed genus-0 mesh goes onto the unit sphere
    (:func:`~hyperbary.surface.spherical.uniformize_sphere`, its own
    defaults), a closed genus-1 mesh onto a flat torus
    (:func:`~hyperbary.surface.flat.uniformize_torus`, its own defaults),
    an annulus (genus 0, two boundary loops) onto its flat cylinder
    (:func:`~hyperbary.surface.cylinder.uniformize_annulus`, its own
    defaults); a mesh with ``chi < 0`` gets a fundamental domain in the Poincare disk
    and its group.  ``.geometry`` of the result says which.

    Parameters
    ----------
    V : array_like (n, 3)
    F : array_like (m, 3), int
        A connected, orientable, consistently oriented manifold, closed of
        any genus or with boundary loops and ``chi < 0``.
    boundary : {"geodesic"}
        Boundary condition of the metric: boundary loops become geodesics
        (angle sum pi at boundary vertices).
    tol, max_iter, initial
        Passed to :func:`hyperbary.surface.metric.hyperbolic_metric` (chi < 0
        only).
    flips : {"auto", True, False}
        Intrinsic Delaunay flips of the metric: ``"auto"`` (default) only if
        plain Newton on F degenerates a triangle or does not converge, so
        ``faces`` is F wherever flips were not needed; ``True`` always,
        ``False`` never (see :func:`~hyperbary.surface.metric.hyperbolic_metric`).

    Returns
    -------
    Uniformization, SphericalUniformization, FlatUniformization or CylinderUniformization
        ``geometry`` "hyperbolic", "spherical" or "euclidean".  For chi < 0,
        ``converged`` False (with a RuntimeWarning) when the metric solver
        stopped early; the layout is still returned.

    Raises
    ------
    ValueError
        Naming what was found: a disk ("use parameterize"), another
        surface with boundary and chi >= 0, a non-orientable, non-manifold or
        disconnected mesh, inconsistent orientation, degenerate triangles,
        unreferenced vertices.

    Examples
    --------
    >>> from hyperbary.surface.examples import genus_surface
    >>> U = uniformize(*genus_surface(2, resolution=10))
    >>> U.genus, len(U.canonical_basis), U.quality["flipped"]
    (2, 4, 0)
    >>> bool(abs(U.quality["area"] - 4 * np.pi) < 1e-8)
    True
    >>> from hyperbary.surface.examples import sphere, torus
    >>> uniformize(*sphere(200)).geometry, uniformize(*torus(24, 12)).geometry, U.geometry
    ('spherical', 'euclidean', 'hyperbolic')
    """
    from .metric import hyperbolic_metric

    if boundary != "geodesic":
        raise ValueError(f"boundary must be 'geodesic' (the only boundary condition implemented); got {boundary!r}")
    timings = {}
    t = time.perf_counter()
    V = np.asarray(V, dtype=np.float64)
    topo = surface_topology(V, F)
    if (topo.is_manifold and topo.n_components == 1 and topo.orientable and topo.consistently_oriented
            and topo.n_boundary_loops == 0 and topo.euler_characteristic in (0, 2)):
        # the closed surfaces of non-negative curvature: their own solvers check the rest
        if topo.euler_characteristic == 2:
            from .spherical import uniformize_sphere
            return uniformize_sphere(V, F)
        from .flat import uniformize_torus
        return uniformize_torus(V, F)
    if (topo.is_manifold and topo.n_components == 1 and topo.orientable and topo.consistently_oriented
            and topo.n_boundary_loops == 2 and topo.euler_characteristic == 0):
        from .cylinder import uniformize_annulus      # the annulus: its flat cylinder
        return uniformize_annulus(V, F)
    topo = check_hyperbolic(topo)
    F = np.asarray(F, dtype=np.int64)
    timings["topology"] = time.perf_counter() - t
    t = time.perf_counter()
    metric = hyperbolic_metric(V, F, tol=tol, max_iter=max_iter, initial=initial, flips=flips)
    timings["metric"] = time.perf_counter() - t
    if not metric.converged:
        warnings.warn(f"the metric solver stopped after {metric.iterations} iterations with angle error "
                      f"{metric.angle_error:.3g} (tol {tol:g})", RuntimeWarning, stacklevel=2)
    U = _from_metric(V, F, metric, topo.euler_characteristic, topo.genus, timings)
    return U


# ---------------------------------------------------------------------------
# universal cover


@dataclass(frozen=True)
class UniversalCover:
    """Copies ``L D`` of the fundamental domain (see :func:`universal_cover`).

    Attributes
    ----------
    matrices : ndarray (N, 3, 3)
        Lorentz matrices, the identity first.
    word_length : ndarray (N,)
        Length of the shortest word found for each copy.
    parent : ndarray (N,)
        The copy it was reached from (-1 for the domain itself).
    letter : ndarray (N,)
        ``+-(k + 1)``: the generator ``k`` (or its inverse) appended.
    """

    matrices: np.ndarray
    word_length: np.ndarray
    parent: np.ndarray
    letter: np.ndarray

    def __len__(self):
        return len(self.matrices)

    def X(self, U):
        """Hyperboloid positions of every copy's vertices: (N, k, 3)."""
        return np.einsum("nij,kj->nki", self.matrices, U.X)

    def uv(self, U):
        """Poincare disk positions of every copy's vertices: (N, k, 2)."""
        return disk_from_hyperboloid(self.X(U))


def _cover_size_bound(s, depth):
    letters = 2 * s
    return 1 + sum(letters * (letters - 1) ** (k - 1) for k in range(1, depth + 1))


def universal_cover(U, depth, max_copies=SURFACE_COVER_MAX_COPIES):
    """Images of the fundamental domain under the group words of length <= ``depth``.

    Copies are deduplicated like :func:`hyperbary.regular_tiling`: a k-d
    tree on the image of one interior point (the centre of the root face),
    with a radius below half the distance between any two of its images
    (the point's distance to the domain's boundary bounds it from below).

    Parameters
    ----------
    U : Uniformization
    depth : int, >= 0
    max_copies : int
        Refuse when the number of candidate words (at most ``1 + 2s + 2s(2s-1)
        + ...`` for ``s`` generators, before deduplication) would exceed it.

    Returns
    -------
    UniversalCover

    Examples
    --------
    >>> from hyperbary.surface.examples import genus_surface
    >>> U = uniformize(*genus_surface(2, resolution=10))
    >>> c1, c2 = universal_cover(U, 1), universal_cover(U, 2)
    >>> len(c1) == 1 + 2 * len(U.generators), len(c2) > len(c1)
    (True, True)
    """
    depth = int(depth)
    if depth < 0:
        raise ValueError(f"depth must be >= 0; got {depth}")
    s = len(U.generators)
    bound = _cover_size_bound(s, depth)
    if bound > max_copies:
        raise ValueError(f"universal_cover(depth={depth}) would examine up to {bound} words of {s} generators "
                         f"(limit max_copies={max_copies}); use a smaller depth")
    letters = np.concatenate([U.generators, lorentz_inverse(U.generators)])
    codes = np.r_[np.arange(1, s + 1), -np.arange(1, s + 1)]
    T = U.X[U.faces_uv[U.root_face]]
    p = T.sum(0)
    p = p / np.sqrt(p[2] ** 2 - p[0] ** 2 - p[1] ** 2)
    # lower bound of d(p, boundary of D): distance to an edge >= distance to its nearer end - half its length
    h = U.boundary_cycle
    f, c = h // 3, h % 3
    a, b = U.X[U.faces_uv[f, c]], U.X[U.faces_uv[f, (c + 1) % 3]]
    r0 = float(np.min(np.minimum(_dist(p, a), _dist(p, b)) - 0.5 * _dist(a, b)))
    radius = max(r0, 1e-6)
    mats = [np.eye(3)[None]]
    wl = [np.zeros(1, np.int64)]
    par = [np.full(1, -1)]
    let = [np.zeros(1, np.int64)]
    frontier = mats[0]
    fidx = np.zeros(1, np.int64)
    total = 1
    for k in range(1, depth + 1):                      # a loop over word lengths, each vectorized
        cand = np.einsum("fij,wjk->fwik", frontier, letters).reshape(-1, 3, 3)
        cpar = np.repeat(fidx, len(letters))
        clet = np.tile(codes, len(frontier))
        pts = cand @ p
        known = cKDTree(np.concatenate([M @ p for M in mats]))
        d, _ = known.query(pts, distance_upper_bound=radius)
        new = ~np.isfinite(d)
        cand, cpar, clet, pts = cand[new], cpar[new], clet[new], pts[new]
        pairs = cKDTree(pts).query_pairs(radius, output_type="ndarray") if len(pts) else np.zeros((0, 2), int)
        keep = np.ones(len(cand), dtype=bool)
        keep[pairs[:, 1]] = False
        frontier = cand[keep]
        fidx = total + np.arange(len(frontier))
        total += len(frontier)
        mats.append(frontier)
        wl.append(np.full(len(frontier), k))
        par.append(cpar[keep])
        let.append(clet[keep])
    return UniversalCover(np.concatenate(mats), np.concatenate(wl), np.concatenate(par), np.concatenate(let))
