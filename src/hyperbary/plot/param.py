"""Pictures of parameterizations: meshes in the disk, surfaces textured through the map."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection

from ..geodesics import geodesic
from .base import disk_axes, new_figure, save_figure

__all__ = ["draw_disk_mesh", "hyperbolic_checkerboard", "draw_checkered_surface", "parameterization_figures"]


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
    t = np.linspace(0.0, 1.0, max(int(n), 2))[:, None]
    pts = geodesic(UV[E[:, 0]], UV[E[:, 1]], t)          # (n, edges, 2), vectorized
    kw.setdefault("colors", "0.15")
    kw.setdefault("linewidths", 0.25 if len(E) > 3000 else 0.5)
    lc = LineCollection(np.swapaxes(pts, 0, 1), **kw)
    ax.add_collection(lc)
    if boundary is not None:
        loop = np.asarray(boundary, dtype=np.int64)
        seg = geodesic(UV[loop], UV[np.roll(loop, -1)], t)
        ax.add_collection(LineCollection(np.swapaxes(seg, 0, 1), colors="tab:red", linewidths=1.4))
    return lc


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


def draw_checkered_surface(ax, V, F, UV, cell=0.35, max_polygons=160000, colors=None, light=(0.3, -0.5, 0.8)):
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
    lv = np.asarray(light, dtype=float)
    lv /= np.linalg.norm(lv)
    shade = 0.35 + 0.65 * np.abs(nrm @ lv)
    pc = Poly3DCollection(sub, facecolors=np.clip(base * shade[:, None], 0, 1), edgecolors="none",
                          linewidths=0)
    ax.add_collection3d(pc)
    P = np.asarray(V, dtype=float)
    lo, hi = P.min(axis=0), P.max(axis=0)
    mid, half = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_axis_off()
    return pc


def parameterization_figures(V, F, UV, disk_path, surface_path, boundary=None, title=None,
                             cell=0.35, view=(35, -60)):
    """Write two PNGs: the mesh in the Poincare disk (geodesic edges) and the
    3-D surface textured by the hyperbolic checkerboard through the map.

    Returns
    -------
    list of pathlib.Path
    """
    fig = new_figure((6, 6))
    ax = disk_axes(fig.add_subplot(), title=title)
    draw_disk_mesh(ax, UV, F, boundary=boundary)
    out = [save_figure(fig, Path(disk_path), dpi=150)]
    fig = new_figure((6, 6))
    ax = fig.add_subplot(projection="3d")
    draw_checkered_surface(ax, V, F, UV, cell=cell)
    ax.view_init(*view)
    if title:
        ax.set_title(title, fontsize=10)
    out.append(save_figure(fig, Path(surface_path), dpi=150))
    return out
