"""Genus 1: the flat torus of a closed triangle mesh, its lattice and its modulus.

The Euclidean discrete conformal metric (``euclidean_metric``) with angle
sum 2 pi at every vertex is flat; cut along a tree-cotree cut graph
(``cut_graph``) the surface is a disk, laid out in the plane face by face
across a dual spanning tree.  Across every seam the two copies of an edge
differ by a translation of the lattice of periods; the lattice is reduced
(Lagrange-Gauss: omega_1 a shortest vector, ``|omega_2|`` >= ``|omega_1|``,
``|Re(omega_2 / omega_1)|`` <= 1/2), normalised by a similarity of the plane
(area 1, omega_1 along +x) and its modulus tau = omega_2 / omega_1, in the
fundamental domain of the modular group (``|tau|`` >= 1, ``|Re tau|`` <= 1/2,
Im tau > 0), is a conformal invariant of the torus.

Reference value: the torus of revolution
X(t, p) = ((R + r cos p) cos t, (R + r cos p) sin t, r sin p), R > r > 0, has
ds^2 = (R + r cos p)^2 (dt^2 + dq^2) with dq = r dp / (R + r cos p), and
int_0^{2 pi} r dp / (R + r cos p) = 2 pi r / sqrt(R^2 - r^2), so it is
conformal to the rectangle 2 pi x 2 pi r / sqrt(R^2 - r^2):
tau = i sqrt(R^2 - r^2) / r after the reduction (``torus_of_revolution_modulus``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .euclidean import dual_tree, euclidean_metric, half_edge_twins, layout_faces
from .spherical import closed_surface_check, conformal_distortion
from .topology import cut_graph

__all__ = ["FlatUniformization", "uniformize_torus", "reduce_lattice", "torus_of_revolution_modulus",
           "torus_of_revolution", "flat_quality"]


@dataclass(frozen=True)
class FlatUniformization:
    """A genus-1 mesh laid out on its flat torus (a fundamental domain with seams).

    Attributes
    ----------
    uv : (k, 2) float64
        Positions of the corners of the layout (one per vertex copy).
    faces_uv : (m, 3) int64
        Rows of ``uv`` per face, in the order of F and oriented like F
        (counterclockwise in the plane).
    vertex_of_uv : (k,) int64
        The mesh vertex of each row of ``uv``.
    generators : (2, 3, 3) float64
        The translations by omega_1 and omega_2 as homogeneous matrices.
    seam_words : (s, 2) int64
        For each seam edge (``seam_edges``), the integers (a, b) with: its copy
        in the face on its left is its copy in the other face moved by
        a omega_1 + b omega_2.
    seam_edges : (s, 2) int64
        The mesh vertices of each seam edge.
    lattice : (2, 2) float64
        omega_1, omega_2 as rows (area 1, omega_1 = (``|omega_1|``, 0)).
    modulus : complex
        tau = omega_2 / omega_1, reduced (``|tau|`` >= 1, ``|Re tau|`` <= 1/2, Im tau > 0).
    geometry : str
        ``"euclidean"``.
    genus, euler_characteristic : int
        1 and 0.
    converged : bool
    iterations, flips : int
    angle_error : float
        Max ``|angle sum - 2 pi|`` of the metric.
    quality : dict
        ``flat_quality``.
    timings : dict
        Seconds per stage.
    """

    uv: np.ndarray
    faces_uv: np.ndarray
    vertex_of_uv: np.ndarray
    generators: np.ndarray
    seam_words: np.ndarray
    seam_edges: np.ndarray
    lattice: np.ndarray
    modulus: complex
    geometry: str
    genus: int
    euler_characteristic: int
    converged: bool
    iterations: int
    flips: int
    angle_error: float
    quality: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)


def torus_of_revolution_modulus(R, r):
    """The reduced modulus i sqrt(R^2 - r^2) / r (or its inverse, whichever has Im >= 1).

    Examples
    --------
    >>> round(torus_of_revolution_modulus(1.0, 0.4).imag, 6)
    2.291288
    """
    if not (np.isfinite(R) and np.isfinite(r) and R > r > 0):
        raise ValueError(f"need R > r > 0; got R={R!r}, r={r!r}")
    a = math.sqrt(R * R - r * r) / r
    return complex(0.0, max(a, 1.0 / a))


def torus_of_revolution(nu, nv, R=1.0, r=0.4, rotate=True):
    """A torus of revolution, nu x nv grid (t, p), each quad split into two triangles.

    ``rotate``: the diagonals of rings alternate (no preferred direction:
    the grid's discretisation error then has no first-order shear).

    Examples
    --------
    >>> V, F = torus_of_revolution(12, 6)
    >>> V.shape, F.shape
    ((72, 3), (144, 3))
    """
    t, p = np.meshgrid(np.arange(nu) * (2 * np.pi / nu), np.arange(nv) * (2 * np.pi / nv), indexing="ij")
    V = np.stack([(R + r * np.cos(p)) * np.cos(t), (R + r * np.cos(p)) * np.sin(t), r * np.sin(p)], -1).reshape(-1, 3)
    iu, iv = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    iu, iv = iu.ravel(), iv.ravel()
    ju, jv = (iu + 1) % nu, (iv + 1) % nv
    a, b, c, d = iu * nv + iv, ju * nv + iv, ju * nv + jv, iu * nv + jv
    alt = ((iu + iv) % 2 == 1) if rotate else np.zeros(len(iu), dtype=bool)
    F1 = np.where(alt[:, None], np.stack([a, b, d], 1), np.stack([a, b, c], 1))
    F2 = np.where(alt[:, None], np.stack([b, c, d], 1), np.stack([a, c, d], 1))
    return V, np.concatenate([F1, F2]).astype(np.int64)


def reduce_lattice(w1, w2):
    """Lagrange-Gauss reduction of a lattice basis (complex numbers).

    Returns (omega_1, omega_2) with ``|omega_1|`` minimal, tau = omega_2 / omega_1
    in the fundamental domain (``|tau|`` >= 1, ``|Re tau|`` <= 1/2, Im tau > 0).

    Examples
    --------
    >>> reduce_lattice(1 + 0j, 5 + 1j)
    ((1+0j), 1j)
    """
    a, b = complex(w1), complex(w2)
    if abs((b / a).imag) < 1e-14:
        raise ValueError("the periods are parallel: not a lattice")
    for _ in range(200):
        if abs(b) < abs(a):
            a, b = b, a
        k = round((b / a).real)
        if k == 0:
            break
        b = b - k * a
    if (b / a).imag < 0:
        b = -b
    t = b / a
    if abs(t) < 1.0 - 1e-15:           # cannot happen after the reduction; guard the loop limit
        a, b = b, -a
    return a, b


def flat_quality(V, F, uv, faces_uv, theta=None):
    """Angle sums, area, flips and conformal distortion measured on the layout.

    Returns a dict: ``angle_error`` (max over vertices |sum of corner angles
    of the laid-out triangles - theta|, theta 2 pi by default: (n,) targets
    otherwise, pi on a geodesic boundary), ``area`` (of the layout),
    ``flipped`` (clockwise triangles), ``distortion_median`` / ``_max``.
    """
    P = uv[faces_uv]
    e = P[:, [2, 0, 1]] - P[:, [1, 2, 0]]                    # edge opposite corner k
    e1, e2 = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
    area2 = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    # corner angle at k between the edges to k+1 and k+2: atan2(cross, dot)
    a = P[:, [1, 2, 0]] - P
    b = P[:, [2, 0, 1]] - P
    ang = np.arctan2(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0], np.einsum("fkd,fkd->fk", a, b))
    n = len(V)
    sums = np.bincount(F.ravel(), weights=ang.ravel(), minlength=n)
    dist = conformal_distortion(V, F, P)
    del e
    target = 2 * math.pi if theta is None else np.asarray(theta, dtype=np.float64)
    return dict(angle_error=float(np.abs(sums - target).max()), area=float(0.5 * area2.sum()),
                flipped=int((area2 <= 0).sum()), distortion_median=float(np.median(dist)),
                distortion_max=float(dist.max()))


def corner_rows(F, G, P, lattice, n, flips):
    """The rows of ``uv`` of a flat layout with seams, and the seams' translation words.

    Parameters
    ----------
    F : (m, 3) int
        The mesh's faces.
    G : (m', 3) int
        The faces the metric lives on (F itself when ``flips == 0``).
    P : (m', 3, 2) float
        Per-corner positions of the layout of G.
    lattice : (r, 2) float
        The translations of the seams as rows (r = 2 on a torus, 1 on a cylinder).
    n : int
    flips : int
        The metric's flips: when nonzero, the vertex positions of G's layout
        place each face of F at the translates of its vertices nearest its
        first corner.

    Returns
    -------
    uv (k, 2), faces_uv (m, 3), vertex_of_uv (k,), seam_edges (s, 2), words (s, r), seam_mismatch
        One row per (vertex, position) pair; F's edges whose two faces use
        other rows are seams, moved onto their partner by ``words @ lattice``
        (``seam_mismatch``: the largest residual of that).
    """
    m = len(F)
    pinv = np.linalg.pinv(lattice)                    # (2, r): coefficients of a lattice vector
    if flips == 0:
        # F itself is the triangulation of the metric: corners share a row where the faces
        # are glued across an uncut edge (the dual tree's), i.e. one row per vertex copy
        Q = P
    else:
        # vertex positions from the layout of the flipped triangulation; each face of F at
        # the translates of its vertices nearest its first corner
        pv = np.zeros((n, 2))
        pv[G.ravel()] = P.reshape(-1, 2)
        Q = pv[F]
        off = Q[:, :1] - Q
        kcoef = np.rint(off.reshape(-1, 2) @ pinv).reshape(m, 3, -1)
        Q = Q + kcoef @ lattice
    # rows of uv: one per (vertex, position) pair, found by rounding to the layout's scale
    e1, e2 = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
    area = 0.5 * abs(float((e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]).sum()))
    key_scale = 1e-7 * math.sqrt(area / max(m, 1))
    keys = np.concatenate([F.reshape(-1, 1).astype(np.float64), np.rint(Q.reshape(-1, 2) / key_scale)], axis=1)
    _, first, inv = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    uv = Q.reshape(-1, 2)[first]
    faces_uv = inv.reshape(m, 3).astype(np.int64)
    vertex_of_uv = F.reshape(-1)[first].astype(np.int64)
    # seams of F: edges whose two faces use different rows; their translation words
    twF = half_edge_twins(F, n)
    hF = np.flatnonzero(twF > np.arange(3 * m))
    fF, kF = hF // 3, hF % 3
    gF, kkF = twF[hF] // 3, twF[hF] % 3
    d1 = uv[faces_uv[fF, (kF + 1) % 3]] - uv[faces_uv[gF, (kkF + 2) % 3]]
    d2 = uv[faces_uv[fF, (kF + 2) % 3]] - uv[faces_uv[gF, (kkF + 1) % 3]]
    seam = (faces_uv[fF, (kF + 1) % 3] != faces_uv[gF, (kkF + 2) % 3]) | \
           (faces_uv[fF, (kF + 2) % 3] != faces_uv[gF, (kkF + 1) % 3])
    dd = 0.5 * (d1 + d2)[seam]
    words = np.rint(dd @ pinv).astype(np.int64)
    seam_mismatch = float(max(np.abs(d1[seam] - words @ lattice).max(initial=0.0),
                              np.abs(d2[seam] - words @ lattice).max(initial=0.0)))
    seam_edges = np.stack([F[fF, (kF + 1) % 3], F[fF, (kF + 2) % 3]], axis=1)[seam]
    return uv, faces_uv, vertex_of_uv, seam_edges, words, seam_mismatch


def _cut_and_layout(G, tw, log_lengths, n, m, weights):
    """Cut (``cut_graph``), layout across the dual tree, seam translations and the reduced basis."""
    cg = cut_graph(G, n, weights=weights)
    # cut_graph's half-edge 3 f + k runs G[f, k] -> G[f, k+1]: ours (opposite k) is its 3 f + k + 1
    h = np.arange(3 * m)
    theirs = 3 * (h // 3) + (h % 3 + 1) % 3
    cut = cg.is_cut[cg.edge_of[theirs]]
    parent, ph, depth = dual_tree(tw, cut, root=int(cg.root))
    uvc = layout_faces(G, log_lengths, tw, parent, ph, depth)
    # translations across the seams: our copy of the edge minus the twin's copy
    sh = np.flatnonzero(cut & (tw > h))
    f, k = sh // 3, sh % 3
    g, kk = tw[sh] // 3, tw[sh] % 3
    Ti = uvc[f, (k + 1) % 3] - uvc[g, (kk + 2) % 3]
    Tj = uvc[f, (k + 2) % 3] - uvc[g, (kk + 1) % 3]
    mismatch = float(np.abs(Ti - Tj).max()) if len(sh) else 0.0
    z = 0.5 * ((Ti + Tj)[:, 0] + 1j * (Ti + Tj)[:, 1])
    # a basis: a shortest translation and the shortest one not parallel to it, then reduced
    order = np.argsort(np.abs(z))
    a = z[order[0]]
    ratio = z[order] / a
    nonpar = np.flatnonzero(np.abs(ratio.imag) > 1e-6 * np.abs(ratio))
    if len(nonpar) == 0:
        raise ValueError("the seam translations are all parallel: the layout failed (is the mesh a torus?)")
    w1, w2 = reduce_lattice(a, z[order[nonpar[0]]])
    B = np.array([[w1.real, w2.real], [w1.imag, w2.imag]])
    words = np.rint(np.linalg.solve(B, np.stack([z.real, z.imag])).T)
    return dict(uvc=uvc, mismatch=mismatch, w1=w1, w2=w2, unit=bool((np.abs(words).sum(axis=1) == 1).all()))


def uniformize_torus(V, F, *, tol=1e-11, max_iter=100, flips=True):
    """The flat torus of a closed genus-1 mesh (module docstring).

    Parameters
    ----------
    V : (n, 3) array_like of float
    F : (m, 3) array_like of int
        A closed, connected, consistently oriented manifold mesh of genus 1.
    tol : float
        Angle-sum tolerance of the metric (radians).
    max_iter : int
    flips : bool
        Intrinsic Delaunay flips in the metric.  Where flips were made, the
        faces of F are laid out from the flipped metric's vertex positions
        (each face at the lattice translates of its vertices nearest its
        first corner).

    Returns
    -------
    FlatUniformization

    Examples
    --------
    >>> V, F = torus_of_revolution(40, 16, R=1.0, r=0.4)
    >>> T = uniformize_torus(V, F)
    >>> bool(T.converged), bool(abs(T.modulus - torus_of_revolution_modulus(1.0, 0.4)) < 0.02)
    (True, True)
    """
    t0 = time.perf_counter()
    timings = {}
    Va, Fa, lam = closed_surface_check(V, F, 1)
    n, m = len(Va), len(Fa)
    theta = np.full(n, 2.0 * math.pi)
    # start at the scale where the mean edge has length 1 (any gauge: the result is normalised)
    u0 = np.full(n, -float(np.mean(lam)) / 2.0)
    timings["setup"] = time.perf_counter() - t0
    t = time.perf_counter()
    met = euclidean_metric(Fa, lam, theta, initial=u0, tol=tol, max_iter=max_iter, flips=flips)
    timings["metric"] = time.perf_counter() - t
    t = time.perf_counter()
    G = met.faces
    tw = half_edge_twins(G, n)
    # The cut graph is a bouquet of two loops (every seam translation +-omega_1 or +-omega_2)
    # or a theta graph (a third arc of translation omega_1 +- omega_2); a few dual trees are
    # tried (cut_graph's weights: none, the metric's lengths, their squares) for a bouquet.
    ell = np.exp(0.5 * (met.log_lengths - met.log_lengths.max()))
    for attempt, weights in enumerate((None, ell, ell * ell)):
        cut_data = _cut_and_layout(G, tw, met.log_lengths, n, m, weights)
        if cut_data["unit"]:
            break
    uvc, seam_mismatch_metric, w1, w2 = (cut_data[k] for k in ("uvc", "mismatch", "w1", "w2"))
    timings["layout"] = time.perf_counter() - t
    t = time.perf_counter()
    area = abs((np.conj(w1) * w2).imag)
    # the similarity: rotate omega_1 onto +x, scale to area 1
    s = np.conj(w1) / abs(w1) / math.sqrt(area)
    zc = (uvc[..., 0] + 1j * uvc[..., 1]) * s
    zc -= zc.reshape(-1).mean()
    W1, W2 = w1 * s, w2 * s
    tau = W2 / W1
    lattice = np.array([[W1.real, W1.imag], [W2.real, W2.imag]])
    uv, faces_uv, vertex_of_uv, seam_edges, words, seam_mismatch = corner_rows(
        Fa, G, np.stack([zc.real, zc.imag], axis=-1), lattice, n, met.flips)
    gens = np.zeros((2, 3, 3))
    gens[:, 0, 0] = gens[:, 1, 1] = gens[:, 2, 2] = 1.0
    gens[:, :2, 2] = lattice
    timings["lattice"] = time.perf_counter() - t
    t = time.perf_counter()
    quality = flat_quality(Va, Fa, uv, faces_uv)
    quality["seam_mismatch"] = seam_mismatch
    quality["seam_mismatch_metric"] = seam_mismatch_metric
    quality["unit_words"] = bool((np.abs(words).sum(axis=1) == 1).all())
    quality["area_error"] = abs(quality["area"] - 1.0)
    quality["cut_attempts"] = attempt + 1
    timings["quality"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0
    return FlatUniformization(uv=uv, faces_uv=faces_uv, vertex_of_uv=vertex_of_uv, generators=gens,
                              seam_words=words, seam_edges=seam_edges, lattice=lattice, modulus=complex(tau),
                              geometry="euclidean", genus=1, euler_characteristic=0,
                              converged=bool(met.converged), iterations=met.iterations, flips=met.flips,
                              angle_error=met.angle_error, quality=quality, timings=timings)
