"""Pictures of parameterizations: meshes in the disk, surfaces textured through the map."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection, PolyCollection

from ..geodesics import geodesic
from .base import disk_axes, new_figure, save_figure

__all__ = ["draw_disk_mesh", "draw_flipped", "flipped_triangles", "hyperbolic_checkerboard", "draw_checkered_surface",
           "parameterization_figures", "readable_view", "view_direction", "FLIPPED_COLOUR", "WIREFRAME_EDGES"]

#: Fill colour of flipped triangles.
FLIPPED_COLOUR = "#ff7f0e"

#: Edges a wireframe draws at full weight; beyond, lines thin and fade (width and alpha ~ edges^-0.3).
WIREFRAME_EDGES = 3000


def _mesh_edges(F):
    F = np.asarray(F, dtype=np.int64)
    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    return np.unique(np.sort(E, axis=1), axis=0)


def draw_disk_mesh(ax, UV, F, n=8, boundary=None, **kw):
    """Draw a mesh laid out in the Poincare disk, every edge a geodesic arc.

    Parameters
    ----------
    ax : matplotlib Axes (see :func:`disk_axes`)
    UV : array_like, shape (n_vertices, 2)
        Poincare coordinates.
    F : array_like, shape (m, 3), int
    n : int
        Points per edge (2 draws straight chords).
    boundary : array_like of int, optional
        The boundary loop, drawn thicker.

    Returns
    -------
    matplotlib.collections.LineCollection
    """
    UV = np.asarray(UV, dtype=float)
    E = _mesh_edges(F)
    # big meshes: thinner, fainter lines (and chords), so that 1e5+ edges read as a fabric,
    # not a black disc
    crowd = max(1.0, len(E) / WIREFRAME_EDGES)
    t = np.linspace(0.0, 1.0, max(int(n) if crowd < 8 else 2, 2))[:, None]
    pts = geodesic(UV[E[:, 0]], UV[E[:, 1]], t)          # (n, edges, 2), vectorized
    kw.setdefault("colors", "0.15")
    kw.setdefault("linewidths", 0.5 / crowd ** 0.3)
    kw.setdefault("alpha", min(1.0, 1.8 / crowd ** 0.3))
    lc = LineCollection(np.swapaxes(pts, 0, 1), **kw)
    ax.add_collection(lc)
    if boundary is not None:
        loop = np.asarray(boundary, dtype=np.int64)
        seg = geodesic(UV[loop], UV[np.roll(loop, -1)], t)
        ax.add_collection(LineCollection(np.swapaxes(seg, 0, 1), colors="tab:red", linewidths=1.4))
    return lc


def flipped_triangles(UV, F):
    """Indices of the triangles of a disk layout whose orientation is against the majority's.

    Tested on the Klein images of the corners, where geodesic triangles are
    straight, so the sign of the cross product is the hyperbolic orientation.

    Examples
    --------
    >>> UV = np.array([[0.0, 0.0], [0.5, 0.0], [0.0, 0.5], [0.4, 0.4]])
    >>> flipped_triangles(UV, [[0, 1, 2], [1, 3, 2], [0, 2, 1], [1, 2, 3]]).tolist()
    [2, 3]
    """
    UV = np.asarray(UV, dtype=float)
    F = np.asarray(F, dtype=np.int64)
    K = 2.0 * UV / (1.0 + np.sum(UV * UV, axis=-1, keepdims=True))
    a, b, c = K[F[:, 0]], K[F[:, 1]], K[F[:, 2]]
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    major = 1.0 if np.sum(cross > 0) >= np.sum(cross < 0) else -1.0
    return np.flatnonzero(cross * major < 0)


def draw_flipped(ax, UV, F, color=FLIPPED_COLOUR):
    """Fill the flipped triangles (:func:`flipped_triangles`) of a disk layout; return their count."""
    bad = flipped_triangles(UV, F)
    if len(bad):
        UV = np.asarray(UV, dtype=float)
        ax.add_collection(PolyCollection(UV[np.asarray(F)[bad]], facecolors=color, edgecolors=color,
                                         linewidths=0.6, zorder=3))
    return len(bad)


def readable_view(V, tilt=30.0):
    """``(elev, azim)`` in degrees: looking at a surface along the normal of its best-fitting
    plane (from the side the normal's z points to), tilted by ``tilt`` for depth.

    Examples
    --------
    >>> g = np.linspace(-1, 1, 5)
    >>> X, Y = np.meshgrid(g, g)
    >>> [round(a) for a in readable_view(np.c_[X.ravel(), Y.ravel(), 0.1 * X.ravel() ** 2])]
    [60, 0]
    """
    P = np.asarray(V, dtype=float)
    P = P[np.all(np.isfinite(P), axis=1)]
    _, _, W = np.linalg.svd(P - P.mean(axis=0), full_matrices=False)
    nrm = W[-1] if W[-1][2] >= 0 else -W[-1]
    elev = np.degrees(np.arcsin(np.clip(nrm[2], -1.0, 1.0)))
    azim = np.degrees(np.arctan2(nrm[1], nrm[0])) if np.hypot(nrm[0], nrm[1]) > 1e-9 else 0.0
    return float(np.clip(elev - tilt, -90.0, 90.0)), float(azim)


def view_direction(elev, azim):
    """The unit vector from the scene towards a matplotlib camera at ``(elev, azim)`` degrees."""
    e, a = np.radians(elev), np.radians(azim)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def hyperbolic_checkerboard(UV, cell=0.5):
    """Checkerboard parity (0 or 1) of points of the Poincare disk.

    Cells are hyperbolic polar boxes of hyperbolic width ``cell``: ring k
    (distance to 0 in [k cell, (k+1) cell)) is cut into 4 * 2**j sectors, the
    power of two that makes the cells closest to ``cell`` long, so all cells
    have about the same hyperbolic size (the rings' lengths grow like sinh)
    and sector edges continue from ring to ring until the count doubles.

    Parameters
    ----------
    UV : array_like, shape (..., 2)
    cell : float

    Returns
    -------
    ndarray of int, shape (...)

    Examples
    --------
    >>> hyperbolic_checkerboard([[0.0, 0.0], [0.3, 0.01]], cell=0.5).tolist()   # rings 0 and 1
    [0, 1]
    """
    UV = np.asarray(UV, dtype=float)
    r = 2.0 * np.arctanh(np.minimum(np.hypot(UV[..., 0], UV[..., 1]), 1.0 - 1e-16))
    ring = np.floor(r / cell).astype(np.int64)
    want = np.maximum(1.0, 2.0 * np.pi * np.sinh((ring + 0.5) * cell) / cell / 4.0)
    sectors = 4 * 2 ** np.round(np.log2(want)).astype(np.int64)     # doubling, so most sector edges align
    theta = np.mod(np.arctan2(UV[..., 1], UV[..., 0]), 2.0 * np.pi)
    sector = np.floor(theta / (2.0 * np.pi) * sectors).astype(np.int64)
    return (ring + sector) % 2


def _subdivided(V, F, UV, level):
    """Split every triangle into level**2 sub-triangles; return their 3-D
    corners (k, 3, 3) and Poincare centroids (k, 2) (interpolated in Klein,
    where the geodesic triangle is straight)."""
    s = int(level)
    i, j = np.meshgrid(np.arange(s), np.arange(s), indexing="ij")
    up = (i + j) < s
    dn = (i + j) < s - 1
    iu, ju, idn, jdn = i[up], j[up], i[dn], j[dn]
    bary = np.concatenate([
        np.stack([np.stack([iu, ju], -1), np.stack([iu + 1, ju], -1), np.stack([iu, ju + 1], -1)], 1),
        np.stack([np.stack([idn + 1, jdn], -1), np.stack([idn + 1, jdn + 1], -1), np.stack([idn, jdn + 1], -1)], 1),
    ]) / s                                                  # (s^2, 3, 2): weights of corners 1 and 2
    W = np.concatenate([1.0 - bary.sum(-1, keepdims=True), bary], axis=-1)   # (s^2, 3, 3)
    P = np.asarray(V, dtype=float)[F]                        # (m, 3, 3)
    U = np.asarray(UV, dtype=float)[F]
    q = np.sum(U * U, axis=-1, keepdims=True)
    K = 2.0 * U / (1.0 + q)                                  # Klein
    sub = np.einsum("skc,fcd->fskd", W, P).reshape(-1, 3, 3)
    Kc = np.einsum("sc,fcd->fsd", W.mean(axis=1), K).reshape(-1, 2)
    Uc = Kc / (1.0 + np.sqrt(np.maximum(1.0 - np.sum(Kc * Kc, axis=-1, keepdims=True), 0.0)))
    return sub, Uc


def draw_checkered_surface(ax, V, F, UV, cell=0.35, max_polygons=160000, colors=None, light=None):
    """Draw the 3-D surface textured, through the map ``UV``, by the
    hyperbolic checkerboard of :func:`hyperbolic_checkerboard`, Lambert-shaded.

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d Axes3D
    V : array_like, shape (n, 3)
    F : array_like, shape (m, 3), int
    UV : array_like, shape (n, 2), Poincare coordinates
    cell : float
        Hyperbolic size of the checkerboard cells.
    max_polygons : int
        Triangles are subdivided (up to 6 x 6) while this allows.

    Returns
    -------
    mpl_toolkits.mplot3d.art3d.Poly3DCollection
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    F = np.asarray(F, dtype=np.int64)
    level = int(np.clip(np.floor(np.sqrt(max_polygons / max(len(F), 1))), 1, 6))
    sub, Uc = _subdivided(V, F, UV, level)
    parity = hyperbolic_checkerboard(Uc, cell)
    c0, c1 = colors if colors is not None else ((0.96, 0.78, 0.25), (0.12, 0.28, 0.58))
    base = np.where(parity[:, None] == 0, np.asarray(c0), np.asarray(c1))
    nrm = np.cross(sub[:, 1] - sub[:, 0], sub[:, 2] - sub[:, 0])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    # default: a headlight from the camera, so the faces seen are the faces lit
    lv = view_direction(ax.elev, ax.azim) if light is None else np.asarray(light, dtype=float)
    lv = lv / np.linalg.norm(lv)
    shade = 0.35 + 0.65 * np.abs(nrm @ lv)
    pc = Poly3DCollection(sub, facecolors=np.clip(base * shade[:, None], 0, 1), edgecolors="none",
                          linewidths=0)
    ax.add_collection3d(pc)
    P = np.asarray(V, dtype=float)
    lo, hi = P.min(axis=0), P.max(axis=0)
    pad = 1e-3 * (hi - lo).max()                   # a flat surface still gets a box
    lo, hi = lo - pad, hi + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(hi - lo, zoom=1.1)            # true proportions, filling the axes
    ax.set_axis_off()
    return pc


def parameterization_figures(V, F, UV, disk_path, surface_path, boundary=None, title=None,
                             cell=0.35, view=None):
    """Write two PNGs: the mesh in the Poincare disk (geodesic edges, flipped
    triangles filled in orange and counted) and the 3-D surface textured by
    the hyperbolic checkerboard through the map, seen from ``view``
    (``(elev, azim)`` degrees; default :func:`readable_view`).

    Returns
    -------
    list of pathlib.Path
    """
    fig = new_figure((6, 6))
    ax = disk_axes(fig.add_subplot(), title=title)
    draw_disk_mesh(ax, UV, F, boundary=boundary)
    flipped = draw_flipped(ax, UV, F)
    if flipped:
        ax.text(0.0, -1.02, f"{flipped} flipped triangle(s), in orange", color=FLIPPED_COLOUR, ha="center",
                va="top", fontsize=9)
    out = [save_figure(fig, Path(disk_path), dpi=150)]
    fig = new_figure((6, 6))
    ax = fig.add_axes((0.0, 0.0, 1.0, 0.94 if title else 1.0), projection="3d")
    ax.view_init(*(readable_view(V) if view is None else view))
    draw_checkered_surface(ax, V, F, UV, cell=cell)
    if title:
        fig.suptitle(title, fontsize=10)
    out.append(save_figure(fig, Path(surface_path), dpi=150))
    return out
