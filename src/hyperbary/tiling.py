"""Regular {p, q} tilings of the hyperbolic plane, and motifs carried into every tile (Fig. 4).

:func:`regular_tiling` builds the tiling by reflections: the central tile is
the regular geodesic p-gon with interior angles ``2 pi / q`` centred at the
origin (circumradius ``R`` with ``cosh R = cot(pi/p) cot(pi/q)``); every tile is
``L (central tile)`` for a Lorentz matrix ``L`` that is a product of the
reflections ``R_j`` in the central tile's edges.  Layers follow the
``hypertiling`` package: layer 0 is the central tile, layer ``k + 1`` holds the
tiles that share a vertex with layer ``k`` and are not in an earlier layer.
The tiles around vertex ``j`` of a tile ``L`` are ``L R_j``, ``L R_j R_{j-1}``,
``L R_j R_{j-1} R_j``, ... (``q - 1`` of them), so a layer is one batched
matrix product; duplicates (one tile reached from several neighbours) are
removed by a k-d tree on the tile centres, which are at least two inradii
apart.  A tile's vertices are ``L v_j`` in the central tile's order (so the
tiles that are images by an odd number of reflections run clockwise).

Motifs (:func:`tiled_motif`): a curve inside the central tile is stored as its
hyperboloid barycentric coordinates ``lambda`` with respect to the tile, and
reconstructed in tile ``k`` as ``sum_j lambda_j L_k v_j``.  Since ``lambda`` is
Lorentz-invariant this is *exactly* ``L_k`` applied to the motif.  Animating
the motif (e.g. with :func:`hyperbary.morph.morph_curves`, the central tile as
cage) animates every tile: :func:`animated_tiling`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ._tolerances import TILE_DUPLICATE_FRACTION, TILING_MAX_CANDIDATES
from ._validate import as_float_array, check_choice, check_in_model, check_int
from .coordinates import KINDS, barycentric_coordinates, reconstruct
from .isometries import reflection
from .models import convert
from .morph import MORPH_METHODS, morph_curves

__all__ = [
    "RegularTiling",
    "regular_tiling",
    "regular_polygon",
    "tiled_motif",
    "animated_tiling",
]


def _check_pq(p, q):
    p = check_int(p, "p", minimum=3)
    q = check_int(q, "q", minimum=3)
    if (p - 2) * (q - 2) <= 4:
        geom = "Euclidean" if (p - 2) * (q - 2) == 4 else "spherical"
        raise ValueError(
            f"{{p, q}} = {{{p}, {q}}} is {geom}: a hyperbolic tiling needs (p - 2)(q - 2) > 4, "
            f"got {(p - 2) * (q - 2)}")
    return p, q


def regular_polygon(p, q, model="poincare"):
    """The central tile of the {p, q} tiling: the regular p-gon with angles 2 pi / q.

    Centred at the origin, vertex 0 on the positive x axis, counter-clockwise.

    Parameters
    ----------
    p, q : int
        With ``(p - 2)(q - 2) > 4``.
    model : {"poincare", "hyperboloid", "klein"}

    Returns
    -------
    ndarray, shape (p, d)

    Examples
    --------
    >>> regular_polygon(4, 5).round(6)
    array([[ 0.397975,  0.      ],
           [ 0.      ,  0.397975],
           [-0.397975,  0.      ],
           [-0.      , -0.397975]])
    """
    p, q = _check_pq(p, q)
    check_choice(model, "model", ("poincare", "hyperboloid", "klein"))
    cosh_r = 1.0 / (np.tan(np.pi / p) * np.tan(np.pi / q))
    sinh_r = np.sqrt((cosh_r - 1.0) * (cosh_r + 1.0))
    ang = 2.0 * np.pi * np.arange(p) / p
    V = np.c_[sinh_r * np.cos(ang), sinh_r * np.sin(ang), np.full(p, cosh_r)]
    return convert(V, "hyperboloid", model)


@dataclass(frozen=True, eq=False)
class RegularTiling:
    """Tiles of a regular {p, q} tiling, as returned by :func:`regular_tiling`.

    Attributes
    ----------
    p, q, depth : int
    transforms : ndarray, shape (T, 3, 3)
        Lorentz matrices: tile ``k`` is ``transforms[k]`` applied to the
        central tile (``transforms[0]`` is the identity).
    layers : ndarray of int, shape (T,)
        Layer of each tile (0 for the central tile), non-decreasing.
    central : ndarray, shape (p, 3)
        The central tile on the hyperboloid.
    """

    p: int
    q: int
    depth: int
    transforms: np.ndarray
    layers: np.ndarray
    central: np.ndarray

    def __len__(self):
        return len(self.layers)

    def tiles(self, model="poincare"):
        """The tiles' vertices, shape (T, p, d), in ``model``."""
        check_choice(model, "model", ("poincare", "hyperboloid", "klein"))
        V = np.einsum("tij,pj->tpi", self.transforms, self.central)
        try:
            check_in_model(V, "tiles", "hyperboloid")       # far tiles: the products' rounding
        except ValueError as exc:
            raise ValueError(f"the {{{self.p},{self.q}}} tiling to depth {self.depth} reaches tiles that float64 "
                             f"cannot place on the hyperboloid ({exc}); use a smaller depth") from None
        return V if model == "hyperboloid" else convert(V, "hyperboloid", model)

    def counts_per_layer(self):
        """Number of tiles in each layer 0..depth, shape (depth + 1,)."""
        return np.bincount(self.layers, minlength=self.depth + 1)

    def side_length(self):
        """The common side length: ``cosh(a / 2) = cos(pi/p) / sin(pi/q)``."""
        return 2.0 * np.arccosh(np.cos(np.pi / self.p) / np.sin(np.pi / self.q))

    def inradius(self):
        """The common inradius: ``cosh r = cos(pi/q) / sin(pi/p)``."""
        return np.arccosh(np.cos(np.pi / self.q) / np.sin(np.pi / self.p))


def _vertex_words(R, p, q):
    """Lorentz matrices of the tiles that share a vertex with the central tile.

    Around vertex j (edges j-1 and j meet there): R_j, R_j R_{j-1}, ... (q-1 words).
    """
    words = []
    for j in range(p):            # p * (q - 1) small matrices, built once
        W = np.eye(3)
        for m in range(q - 1):
            W = W @ (R[j] if m % 2 == 0 else R[j - 1])
            words.append(W)
    return np.array(words)


def regular_tiling(p, q, depth):
    """The regular {p, q} tiling of the hyperbolic plane, by reflections, to ``depth`` layers.

    Parameters
    ----------
    p : int, >= 3
        Sides of each tile.
    q : int, >= 3
        Tiles at each vertex; ``(p - 2)(q - 2) > 4``.
    depth : int, >= 0
        Layers beyond the central tile (``hypertiling``'s ``n`` is
        ``depth + 1``).

    Returns
    -------
    RegularTiling
        ``.tiles(model)`` gives the geodesic p-gons ``(T, p, d)``, each
        congruent to the central tile, without duplicates; tiles of adjacent
        layers share whole edges.

    Raises
    ------
    ValueError, TypeError
        For ``(p - 2)(q - 2) <= 4`` (a Euclidean or spherical tiling), ``p`` or
        ``q`` below 3, a negative ``depth``, non-integers.

    Examples
    --------
    >>> t = regular_tiling(7, 3, 3)
    >>> t.counts_per_layer()
    array([ 1,  7, 21, 56])
    >>> t.tiles().shape
    (85, 7, 2)
    """
    p, q = _check_pq(p, q)
    depth = check_int(depth, "depth", minimum=0)
    V = regular_polygon(p, q, model="hyperboloid")
    J = np.array([1.0, 1.0, -1.0])
    normals = np.cross(V, np.roll(V, -1, axis=0)) * J      # <n_j, v_j> = <n_j, v_{j+1}> = 0
    R = reflection(normals)                                 # (p, 3, 3)
    W = _vertex_words(R, p, q)
    inr = np.arccosh(np.cos(np.pi / q) / np.sin(np.pi / p))
    # distinct tile centres are >= 2 inradii apart in hyperbolic distance, hence in R^3
    radius = TILE_DUPLICATE_FRACTION * 2.0 * inr
    transforms = [np.eye(3)[None]]
    layers = [np.zeros(1, dtype=int)]
    frontier = transforms[0]
    for layer in range(1, depth + 1):          # a loop over layers; each layer is vectorized
        need = len(frontier) * len(W)
        if layer > 2:           # the layers grow geometrically: refuse as soon as the last would not fit
            growth = max(len(frontier) / max(len(transforms[-2]), 1), 1.0)
            need = max(need, int(len(frontier) * len(W) * growth ** (depth - layer)))
        if need > TILING_MAX_CANDIDATES:
            gib = need * 9 * 8 / 2 ** 30
            raise ValueError(
                f"depth {depth} of the {{{p},{q}}} tiling is too large: its last layer needs about {need:,} candidate "
                f"tiles (~{gib:.1f} GiB; at most {TILING_MAX_CANDIDATES:,}); use a smaller depth")
        cand = np.einsum("fij,wjk->fwik", frontier, W).reshape(-1, 3, 3)
        centres = cand[:, :, 2]                                # L applied to the apex
        known = cKDTree(np.concatenate([T[:, :, 2] for T in transforms]))
        dist, _ = known.query(centres, k=1, distance_upper_bound=radius)
        cand, centres = cand[~np.isfinite(dist)], centres[~np.isfinite(dist)]
        pairs = cKDTree(centres).query_pairs(radius, output_type="ndarray")
        keep = np.ones(len(cand), dtype=bool)
        keep[pairs[:, 1]] = False                              # keep the first of each cluster
        frontier = cand[keep]
        transforms.append(frontier)
        layers.append(np.full(len(frontier), layer))
    return RegularTiling(p, q, depth, np.concatenate(transforms), np.concatenate(layers), V)


def _check_tiling(tiling):
    if not isinstance(tiling, RegularTiling):
        raise TypeError(f"tiling must be a RegularTiling (from regular_tiling); got {type(tiling).__name__}")
    return tiling


def _motif_in_tile(motif, tiling, model, kind, name="motif"):
    check_choice(model, "model", ("poincare", "hyperboloid"))
    check_choice(kind, "kind", KINDS)
    d = 3 if model == "hyperboloid" else 2
    M = as_float_array(motif, name, last_dim=d)
    if M.ndim not in (2, 3):
        raise ValueError(f"{name} must have shape (n, {d}) or (frames, n, {d}); got {M.shape}")
    X = convert(M, model, "hyperboloid")
    lam = barycentric_coordinates(X, tiling.central, kind=kind, model="hyperboloid")
    # inside the central tile: every Klein coordinate positive (convex tile)
    k = convert(X, "hyperboloid", "klein")
    Vk = convert(tiling.central, "hyperboloid", "klein")
    e = np.roll(Vk, -1, axis=0) - Vk
    side = e[:, 0] * (k[..., None, 1] - Vk[:, 1]) - e[:, 1] * (k[..., None, 0] - Vk[:, 0])
    outside = ~(side > 0).all(axis=-1)
    if outside.any():
        raise ValueError(f"{name} must lie inside the central tile; {int(outside.sum())} point(s) are "
                         "outside it (scale it down, e.g. inside tiling.inradius())")
    return lam


def tiled_motif(motif, tiling, model="poincare", kind="mean_value"):
    """A motif inside the central tile, carried into every tile by reconstruction.

    The motif's hyperboloid coordinates ``lambda`` (shape (..., n, p)) with
    respect to the central tile are reconstructed with each tile's vertices:
    ``sum_j lambda_j L_k v_j``, which is exactly ``L_k`` applied to the motif
    (hyperboloid coordinates are Lorentz-invariant).

    Parameters
    ----------
    motif : array_like, shape (n, d) or (frames, n, d)
        Points (a curve, or frames of an animated curve) strictly inside the
        central tile ``regular_polygon(p, q, model)``.
    tiling : RegularTiling
    model : {"poincare", "hyperboloid"}
    kind : {"mean_value", "wachspress", "discrete_harmonic"}

    Returns
    -------
    ndarray, shape (T, n, d) or (frames, T, n, d)

    Examples
    --------
    >>> from hyperbary.data import star_curve
    >>> t = regular_tiling(5, 4, 1)
    >>> m = tiled_motif(star_curve(30, inner=0.1, outer=0.2), t)
    >>> m.shape
    (11, 30, 2)
    """
    _check_tiling(tiling)
    lam = _motif_in_tile(motif, tiling, model, kind)
    tiles = tiling.tiles("hyperboloid")                                 # (T, p, 3)
    X = reconstruct(lam[..., None, :, :], tiles[:, None], model="hyperboloid")   # (..., T, n, 3)
    return X if model == "hyperboloid" else convert(X, "hyperboloid", model)


def animated_tiling(motif0, motif1, tiling, times, model="poincare", kind="mean_value", method="paper"):
    """Frames of a tiling whose motif morphs from ``motif0`` to ``motif1`` (Fig. 4).

    The motif is morphed inside the central tile with
    :func:`hyperbary.morph.morph_curves` (the tile as cage, on the
    hyperboloid), and every frame is carried into every tile with
    :func:`tiled_motif`.

    Parameters
    ----------
    motif0, motif1 : array_like, shape (n, d)
        Curves inside the central tile, in correspondence.
    tiling : RegularTiling
    times : array_like, shape (k,)
    model : {"poincare", "hyperboloid"}
    kind : coordinate family, for both the morph and the carrying.
    method : {"paper", "intrinsic"}

    Returns
    -------
    ndarray, shape (k, T, n, d)

    Examples
    --------
    >>> from hyperbary.data import star_curve, blob_curve
    >>> t = regular_tiling(7, 3, 1)
    >>> a = star_curve(40, inner=0.08, outer=0.2)
    >>> b = blob_curve(40, radius=0.12, seed=4)
    >>> animated_tiling(a, b, t, [0.0, 0.5, 1.0]).shape
    (3, 8, 40, 2)
    """
    _check_tiling(tiling)
    check_choice(model, "model", ("poincare", "hyperboloid"))
    check_choice(method, "method", MORPH_METHODS)
    d = 3 if model == "hyperboloid" else 2
    A = convert(as_float_array(motif0, "motif0", last_dim=d, ndim=2), model, "hyperboloid")
    B = convert(as_float_array(motif1, "motif1", last_dim=d, ndim=2), model, "hyperboloid")
    _motif_in_tile(A, tiling, "hyperboloid", kind, "motif0")
    _motif_in_tile(B, tiling, "hyperboloid", kind, "motif1")
    frames = morph_curves(A, B, tiling.central, times, model="hyperboloid", kind=kind, method=method)
    X = tiled_motif(frames, tiling, model="hyperboloid", kind=kind)
    return X if model == "hyperboloid" else convert(X, "hyperboloid", model)
