"""Chi = 0 with boundary: the annulus on its flat cylinder, and its modulus.

A surface of genus 0 with two boundary loops is conformally a flat cylinder
``[0, 1] x [0, L]`` with its vertical sides glued (circumference 1, height
L), equivalently the round annulus ``exp(-2 pi L) < |z| < 1``: its modulus
``L`` (height / circumference) is a conformal invariant.  Discretely: the
Euclidean vertex-scaling metric (``euclidean_metric``) with angle sum 2 pi at
every interior vertex and pi at every boundary vertex is flat with geodesic
boundary (each loop straight at every vertex, total geodesic curvature 0);
cut along a shortest path of edges from one loop to the other, the surface
is a disk, laid out face by face across a dual spanning tree
(``layout_faces``).  The two copies of every cut edge differ by one
translation T; a similarity of the plane takes T to ``(1, 0)``, the first
boundary loop (the one through the smallest vertex index) onto ``y = 0`` and
the second onto ``y = L``.

Reference values: the planar round annulus ``r0 < |z| < r1`` is mapped onto
the cylinder by ``log z / (2 pi i)`` (up to orientation): ``L = log(r1 / r0) / (2 pi)``
(``round_annulus_modulus``); the circular cylinder of radius rho and height h is
isometric to the rectangle ``2 pi rho x h`` glued: ``L = h / (2 pi rho)``
(``circular_cylinder_modulus``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .._tolerances import CYLINDER_ANGLE_TOL
from .euclidean import dual_tree, euclidean_metric, half_edge_twins, layout_faces
from .flat import corner_rows, flat_quality
from .topology import checked_surface_vertices, surface_topology

__all__ = ["CylinderUniformization", "uniformize_annulus", "round_annulus", "round_annulus_modulus",
           "circular_cylinder", "circular_cylinder_modulus"]


@dataclass(frozen=True)
class CylinderUniformization:
    """An annulus laid out on its flat cylinder (a fundamental rectangle with one seam).

    Attributes
    ----------
    uv : (k, 2) float64
        Positions of the corners of the layout (one per vertex copy), in the
        strip ``0 <= y <= modulus``.
    faces_uv : (m, 3) int64
        Rows of ``uv`` per face, in the order of F and oriented like F.
    vertex_of_uv : (k,) int64
    generators : (1, 3, 3) float64
        The translation by ``(1, 0)`` (the circumference) as a homogeneous matrix.
    seam_words : (s, 1) int64
        For each seam edge: its copy in the face on its left is its copy in
        the other face moved by ``word * (1, 0)``.
    seam_edges : (s, 2) int64
    lattice : (1, 2) float64
        ``[[1, 0]]``.
    modulus : float
        Height / circumference (a conformal invariant).
    boundary_loops : tuple of two ndarray
        The loops' vertices in order; the first lies on ``y = 0``, the second
        on ``y = modulus``.
    cut_path : (p,) int64
        The vertices of the cut, from the first loop to the second.
    geometry : str
        ``"euclidean"``.
    genus, euler_characteristic : int
        0 and 0.
    converged : bool
    iterations, flips : int
    angle_error : float
        Max ``|angle sum - Theta|`` of the metric (2 pi inside, pi on the boundary).
    quality : dict
        ``flat_quality`` on the layout (against 2 pi inside, pi on the boundary),
        ``seam_mismatch``, ``boundary_straightness`` (largest distance of a
        boundary vertex from its line), ``height_from_area`` (area / 1).
    timings : dict
    """

    uv: np.ndarray
    faces_uv: np.ndarray
    vertex_of_uv: np.ndarray
    generators: np.ndarray
    seam_words: np.ndarray
    seam_edges: np.ndarray
    lattice: np.ndarray
    modulus: float
    boundary_loops: tuple
    cut_path: np.ndarray
    geometry: str
    genus: int
    euler_characteristic: int
    converged: bool
    iterations: int
    flips: int
    angle_error: float
    quality: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)


def round_annulus_modulus(r0, r1):
    """``log(r1 / r0) / (2 pi)``, the modulus of the planar annulus ``r0 < |z| < r1``.

    Examples
    --------
    >>> round(round_annulus_modulus(0.5, 1.0), 12)
    0.110317800076
    """
    if not (np.isfinite(r0) and np.isfinite(r1) and 0 < r0 < r1):
        raise ValueError(f"need 0 < r0 < r1; got r0={r0!r}, r1={r1!r}")
    return math.log(r1 / r0) / (2.0 * math.pi)


def circular_cylinder_modulus(radius, height):
    """``height / (2 pi radius)``, the modulus of a circular cylinder.

    Examples
    --------
    >>> round(circular_cylinder_modulus(1.0, 2 * np.pi), 12)
    1.0
    """
    if not (np.isfinite(radius) and np.isfinite(height) and radius > 0 and height > 0):
        raise ValueError(f"need radius > 0 and height > 0; got radius={radius!r}, height={height!r}")
    return height / (2.0 * math.pi * radius)


def _ring_faces(nr, nt):
    """Faces of nr rings of nt vertices (ring i: vertices i nt ... i nt + nt - 1), the
    diagonals alternating (no preferred direction), counter-clockwise in (angle, ring)."""
    i, j = np.meshgrid(np.arange(nr - 1), np.arange(nt), indexing="ij")
    i, j = i.ravel(), j.ravel()
    jn = (j + 1) % nt
    a, b, c, d = i * nt + j, i * nt + jn, (i + 1) * nt + jn, (i + 1) * nt + j
    alt = (i + j) % 2 == 1
    F1 = np.where(alt[:, None], np.stack([a, b, d], 1), np.stack([a, b, c], 1))
    F2 = np.where(alt[:, None], np.stack([b, c, d], 1), np.stack([a, c, d], 1))
    return np.concatenate([F1, F2]).astype(np.int64)


def round_annulus(nr, nt, r0=0.5, r1=1.0, spacing="linear"):
    """The planar annulus ``r0 <= |z| <= r1`` in the plane z = 0: nr rings of nt vertices.

    ``spacing``: "linear" (radii equally spaced) or "log" (equally spaced in
    log r: cells conformally alike).

    Examples
    --------
    >>> V, F = round_annulus(4, 24)
    >>> V.shape, F.shape
    ((96, 3), (144, 3))
    """
    if spacing not in ("linear", "log"):
        raise ValueError(f"spacing must be 'linear' or 'log'; got {spacing!r}")
    round_annulus_modulus(r0, r1)
    r = np.linspace(r0, r1, nr) if spacing == "linear" else np.geomspace(r0, r1, nr)
    R, T = np.meshgrid(r, np.arange(nt) * (2.0 * np.pi / nt), indexing="ij")
    V = np.stack([R * np.cos(T), R * np.sin(T), np.zeros_like(R)], -1).reshape(-1, 3)
    return V, _ring_faces(nr, nt)


def circular_cylinder(nr, nt, radius=1.0, height=1.0):
    """The circular cylinder of ``radius`` and ``height`` about the z axis: nr rings of nt vertices,
    faces oriented outward.

    Examples
    --------
    >>> V, F = circular_cylinder(5, 16)
    >>> V.shape, F.shape
    ((80, 3), (128, 3))
    """
    circular_cylinder_modulus(radius, height)
    z, T = np.meshgrid(np.linspace(0.0, height, nr), np.arange(nt) * (2.0 * np.pi / nt), indexing="ij")
    V = np.stack([radius * np.cos(T), radius * np.sin(T), z], -1).reshape(-1, 3)
    return V, _ring_faces(nr, nt)[:, ::-1].copy()            # (angle, z) counter-clockwise is inward


def _annulus_check(V, F):
    """(V (n, 3), F (m, 3), lambda = 2 log edge lengths (m, 3), the two boundary loops), or the
    ValueError naming what the mesh is instead."""
    Va = checked_surface_vertices(V)
    topo = surface_topology(Va, F)
    Fa = np.asarray(F, dtype=np.int64)
    if topo.is_manifold and topo.orientable and topo.n_boundary_loops == 1 and topo.euler_characteristic == 1:
        raise ValueError("expected an annulus (genus 0, two boundary loops); the mesh is a disk: use "
                         "hyperbary.parameterize to map it into the Poincare disk")
    if (not topo.is_manifold or topo.n_components != 1 or not topo.orientable or topo.n_boundary_loops != 2
            or topo.euler_characteristic != 0):
        raise ValueError(f"expected an annulus (genus 0, two boundary loops); the mesh is a {topo.describe()}")
    if not topo.consistently_oriented:
        raise ValueError("F is not consistently oriented; orient it first (hyperbary.surface.orient_faces)")
    if len(topo.unreferenced_vertices):
        raise ValueError(f"V has {len(topo.unreferenced_vertices)} vertices no face references; remove them")
    if len(topo.degenerate_faces):
        raise ValueError(f"F has {len(topo.degenerate_faces)} degenerate (zero-area) triangles "
                         f"(e.g. face {int(topo.degenerate_faces[0])})")
    e = Va[Fa[:, [2, 0, 1]]] - Va[Fa[:, [1, 2, 0]]]            # edge opposite corner k
    lam = np.log(np.einsum("fkd,fkd->fk", e, e))
    loops = tuple(np.asarray(b, dtype=np.int64) for b in topo.boundary_loops)
    loops = tuple(sorted(loops, key=lambda b: int(b.min())))
    return Va, Fa, lam, loops


def cut_path(G, log_lengths, n, source, target):
    """The shortest path of edges of G (lengths ``exp(log_lengths / 2)``) from any vertex of
    ``source`` to any of ``target``, its vertices in order, and which half-edges of G it
    cuts (3m,) bool.

    Every vertex of ``source`` is a start at distance 0, so the path leaves
    ``source`` at once and ends at the first vertex of ``target`` it reaches.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    a = G[:, [1, 2, 0]].ravel()
    b = G[:, [2, 0, 1]].ravel()
    w = np.exp(0.5 * (log_lengths - log_lengths.max())).ravel()
    A = coo_matrix((w, (a, b)), shape=(n, n)).tocsr()
    A = A.maximum(A.T)                         # an edge has one length; boundary edges one half-edge
    dist, pred, _ = dijkstra(A, indices=np.asarray(source), min_only=True, return_predecessors=True)
    end = int(target[np.argmin(dist[target])])
    if not np.isfinite(dist[end]):
        raise ValueError("the two boundary loops are not joined by edges")
    path = [end]
    while pred[path[-1]] >= 0:                 # a walk along one path (O(sqrt n) steps)
        path.append(int(pred[path[-1]]))
    path = np.array(path[::-1], dtype=np.int64)
    key = np.minimum(a, b) * np.int64(n) + np.maximum(a, b)
    pk = np.minimum(path[:-1], path[1:]) * np.int64(n) + np.maximum(path[:-1], path[1:])
    return path, np.isin(key, pk)


def uniformize_annulus(V, F, *, tol=CYLINDER_ANGLE_TOL, max_iter=100, flips=True):
    """The flat cylinder of an annulus (module docstring).

    Parameters
    ----------
    V : (n, 3) array_like of float
    F : (m, 3) array_like of int
        A connected, consistently oriented manifold mesh of genus 0 with two
        boundary loops.
    tol : float
        Angle-sum tolerance of the metric at its free vertices (radians; see
        ``CYLINDER_ANGLE_TOL`` for why it is tight).
    max_iter : int
    flips : bool
        Intrinsic Delaunay flips in the metric (the faces of F are then laid
        out from the flipped metric's vertex positions, as for the torus).

    Returns
    -------
    CylinderUniformization

    Raises
    ------
    ValueError
        Naming what the mesh is when it is not an annulus.

    Examples
    --------
    >>> V, F = round_annulus(9, 48, r0=0.5, r1=1.0)
    >>> C = uniformize_annulus(V, F)
    >>> bool(C.converged), round(C.modulus, 3), round(round_annulus_modulus(0.5, 1.0), 3)
    (True, 0.11, 0.11)
    """
    t0 = time.perf_counter()
    timings = {}
    Va, Fa, lam, loops = _annulus_check(V, F)
    n, m = len(Va), len(Fa)
    boundary = np.zeros(n, dtype=bool)
    boundary[np.concatenate(loops)] = True
    theta = np.where(boundary, math.pi, 2.0 * math.pi)       # geodesic boundary; flat inside
    u0 = np.full(n, -float(np.mean(lam)) / 2.0)              # the mean edge of length 1 (a gauge)
    timings["setup"] = time.perf_counter() - t0
    t = time.perf_counter()
    met = euclidean_metric(Fa, lam, theta, initial=u0, tol=tol, max_iter=max_iter, flips=flips)
    timings["metric"] = time.perf_counter() - t
    t = time.perf_counter()
    G = met.faces
    tw = half_edge_twins(G, n)
    path, cut = cut_path(G, met.log_lengths, n, loops[0], loops[1])
    parent, ph, depth = dual_tree(tw, cut, root=0)
    uvc = layout_faces(G, met.log_lengths, tw, parent, ph, depth)
    # the translation across the cut: the copy of each cut edge in one face minus that in the other
    h = np.arange(3 * len(G))
    sh = np.flatnonzero(cut & (tw > h))
    f, k = sh // 3, sh % 3
    g, kk = tw[sh] // 3, tw[sh] % 3
    Ti = uvc[f, (k + 1) % 3] - uvc[g, (kk + 2) % 3]
    Tj = uvc[f, (k + 2) % 3] - uvc[g, (kk + 1) % 3]
    z = 0.5 * ((Ti + Tj)[:, 0] + 1j * (Ti + Tj)[:, 1])
    z = z * np.where((z * np.conj(z[0])).real < 0, -1.0, 1.0)        # one direction (the cut's two sides)
    T = z.mean()
    seam_mismatch_metric = float(max(np.abs(Ti - Tj).max(), np.abs(np.abs(z - T)).max()))
    timings["layout"] = time.perf_counter() - t
    t = time.perf_counter()
    # the similarity: T onto (1, 0), the first loop onto y = 0 below the second
    zc = (uvc[..., 0] + 1j * uvc[..., 1]) * (np.conj(T) / abs(T) ** 2)
    on0, on1 = np.isin(G, loops[0]), np.isin(G, loops[1])
    if zc[on1].imag.mean() < zc[on0].imag.mean():
        zc = -zc                                                   # a half turn keeps the orientation
    zc = zc - (zc[on0].real.min() + 1j * zc[on0].imag.mean())
    lattice = np.array([[1.0, 0.0]])
    uv, faces_uv, vertex_of_uv, seam_edges, words, seam_mismatch = corner_rows(
        Fa, G, np.stack([zc.real, zc.imag], axis=-1), lattice, n, met.flips)
    height = float(zc[on1].imag.mean())
    straight = float(max(np.abs(zc[on0].imag).max(), np.abs(zc[on1].imag - height).max()))
    gens = np.eye(3)[None].copy()
    gens[0, 0, 2] = 1.0
    timings["lattice"] = time.perf_counter() - t
    t = time.perf_counter()
    quality = flat_quality(Va, Fa, uv, faces_uv, theta=theta)
    quality["seam_mismatch"] = seam_mismatch
    quality["seam_mismatch_metric"] = seam_mismatch_metric
    quality["boundary_straightness"] = straight
    quality["height_from_area"] = quality["area"]
    timings["quality"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0
    return CylinderUniformization(uv=uv, faces_uv=faces_uv, vertex_of_uv=vertex_of_uv, generators=gens,
                                  seam_words=words, seam_edges=seam_edges, lattice=lattice, modulus=height,
                                  boundary_loops=loops, cut_path=path, geometry="euclidean", genus=0,
                                  euler_characteristic=0, converged=bool(met.converged), iterations=met.iterations,
                                  flips=met.flips, angle_error=met.angle_error, quality=quality, timings=timings)
