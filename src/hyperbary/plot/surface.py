"""Pictures of a uniformization (matplotlib ``Figure`` objects; no pyplot state).

* :func:`universal_cover_figure`: copies of the fundamental domain in the
  Poincare disk, the domain itself highlighted with its side pairings in
  matching colours;
* :func:`textured_surface_figure`: the 3-D mesh painted with a hyperbolic
  checkerboard pulled back through :meth:`Uniformization.map_points`, seams
  in red, boundary loops in black.
"""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.colors import to_rgb

from ..geodesics import geodesic
from ..surface import half_edges, universal_cover
from .base import new_figure
from .param import hyperbolic_checkerboard

__all__ = ["universal_cover_figure", "textured_surface_figure"]


def _side_colours(s):
    cmap = colormaps["tab20"]
    return [cmap(i % 20) for i in range(s)]


def universal_cover_figure(U, depth=2, cover=None, size=(8, 8), title=None, max_copies=3000):
    """The universal cover in the Poincare disk: copies of the fundamental domain.

    Parameters
    ----------
    U : Uniformization
    depth : int
        Word length of the copies drawn (see :func:`universal_cover`).
    cover : UniversalCover, optional
        Copies computed beforehand.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from hyperbary.surface import uniformize, genus_surface
    >>> fig = universal_cover_figure(uniformize(*genus_surface(2, resolution=8)), depth=1)
    >>> len(fig.axes)
    1
    """
    C = universal_cover(U, depth, max_copies=max_copies) if cover is None else cover
    uv = C.uv(U)                                               # (N, k, 2)
    h = U.boundary_cycle
    f, c = h // 3, h % 3
    ring = U.faces_uv[f, c]                                    # the domain's boundary polygon
    fig = new_figure(size)
    ax = fig.add_axes([0.02, 0.02, 0.96, 0.93])
    ax.set_aspect("equal")
    ax.set_axis_off()
    t = np.linspace(0, 2 * np.pi, 400)
    ax.fill(np.cos(t), np.sin(t), color="#f4f1ea", zorder=0)
    cmap = colormaps["Pastel1"]
    order = np.argsort(-C.word_length, kind="stable")          # far copies first
    polys = [uv[i][ring] for i in order]
    fc = [cmap((C.word_length[i] * 3 + i) % 9) for i in order]
    ax.add_collection(PolyCollection(polys, facecolors=fc, edgecolors=(0.25, 0.25, 0.3, 0.6),
                                     linewidths=0.35, zorder=1))
    # the fundamental domain: its triangles, then its sides as geodesics, coloured by pairing
    tri = U.uv[U.faces_uv]
    ax.add_collection(PolyCollection(tri, facecolors="#ffffff", edgecolors=(0.55, 0.55, 0.6, 0.5),
                                     linewidths=0.15, zorder=2))
    cols = _side_colours(len(U.generators))
    ts = np.linspace(0.0, 1.0, 6)
    for k, (A, B) in enumerate(zip(U.side_a, U.side_b)):
        for side in (A, B):
            ff, cc = side // 3, side % 3
            a = U.uv[U.faces_uv[ff, cc]][:, None]
            b = U.uv[U.faces_uv[ff, (cc + 1) % 3]][:, None]
            seg = geodesic(a, b, ts)                            # (e, 6, 2): geodesic edges
            ax.add_collection(LineCollection(seg, colors=[cols[k]], linewidths=2.2, zorder=3))
    # mesh boundary (geodesic boundary loops) in black
    is_b = np.zeros(len(h), bool)
    if U.boundary_holonomies is not None:
        _, _, tw = half_edges(U.faces, len(U.scale_factors))
        is_b = tw[h] < 0
    if is_b.any():
        a = U.uv[U.faces_uv[f[is_b], c[is_b]]][:, None]
        b = U.uv[U.faces_uv[f[is_b], (c[is_b] + 1) % 3]][:, None]
        ax.add_collection(LineCollection(geodesic(a, b, ts), colors="k", linewidths=2.0, zorder=3))
    ax.plot(np.cos(t), np.sin(t), color="k", lw=1.0)
    ax.set_xlim(-1.02, 1.02)
    ax.set_ylim(-1.02, 1.02)
    kind = (f"closed, genus {U.genus}" if U.boundary_holonomies is None
            else f"genus {U.genus}, {len(U.boundary_loops)} geodesic boundary loops")
    fig.suptitle(title or f"Universal cover ({kind}): {len(C)} copies, words of length <= {depth}; "
                 f"{len(U.generators)} side pairings", fontsize=10)
    return fig


def _subdivision(level):
    """Barycentric coordinates of a level-``level`` subdivision: centres (t, 3) and corners (t, 3, 3)."""
    N = int(level)
    pts = {}
    tris = []
    for i in range(N):
        for j in range(N - i):
            tris.append([(i, j), (i + 1, j), (i, j + 1)])
            if j < N - i - 1:
                tris.append([(i + 1, j), (i + 1, j + 1), (i, j + 1)])
    B = np.array([[[N - i - j, i, j] for i, j in t] for t in tris], dtype=float) / N   # (t, 3, 3)
    del pts
    return B.mean(axis=1), B


def _view_matrix(elev, azim):
    e, a = np.radians(elev), np.radians(azim)
    Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, np.cos(e), -np.sin(e)], [0, np.sin(e), np.cos(e)]])
    # camera looks along -z after the rotation; y up on the screen
    return Rx @ Rz


def textured_surface_figure(V, U, elev=-60.0, azim=0.0, level=3, cell=0.3, size=(8, 7), title=None,
                       colours=("#f3c24f", "#2c4f85")):
    """The 3-D mesh painted with a hyperbolic checkerboard pulled back through the layout.

    Each triangle is split into ``level**2`` sub-triangles coloured by the
    checkerboard (:func:`hyperbolic_checkerboard`) at the image of their
    centre under :meth:`Uniformization.map_points`; the checkerboard is
    fixed in D, so it jumps across the seams, which are drawn in red
    (boundary loops in black).  Orthographic view, painter's algorithm,
    back faces culled, Lambert shading.

    ``U.faces`` is drawn over ``V``: the mesh itself when the metric needed
    no flips (``uniformize(..., flips=False)`` or ``U.flips == 0``).

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from hyperbary.surface import uniformize, genus_surface
    >>> V, F = genus_surface(2, resolution=8)
    >>> fig = textured_surface_figure(V, uniformize(V, F, flips=False), level=2)
    >>> len(fig.axes)
    1
    """
    V = np.asarray(V, dtype=np.float64)
    faces = U.faces
    m = len(faces)
    centres, corners = _subdivision(level)
    t = len(centres)
    fidx = np.repeat(np.arange(m), t)
    u = U.map_points(fidx, np.tile(centres, (m, 1)))
    parity = hyperbolic_checkerboard(u, cell).reshape(m, t)
    # seams and boundary: a sub-triangle with two corners on edge k (bary_k = 0) touches it
    _, _, tw = half_edges(faces, len(V))
    seam = np.zeros(3 * m, bool)
    for A, B in zip(U.side_a, U.side_b):
        seam[A] = True
        seam[B] = True
    bnd = tw < 0
    touches = np.stack([(corners[:, :, (c + 2) % 3] == 0).sum(1) >= 2 for c in range(3)], 1)   # (t, 3) edge c->c+1
    seam_f = seam.reshape(m, 3)
    bnd_f = bnd.reshape(m, 3)
    red = (touches[None] & seam_f[:, None]).any(-1)
    black = (touches[None] & bnd_f[:, None]).any(-1)
    # geometry of the sub-triangles
    P = np.einsum("tkc,fcd->ftkd", corners, V[faces])          # (m, t, 3, 3)
    R = _view_matrix(elev, azim)
    Q = P @ R.T
    n = np.cross(Q[..., 1, :] - Q[..., 0, :], Q[..., 2, :] - Q[..., 0, :])
    nn = n / np.linalg.norm(n, axis=-1, keepdims=True)
    front = nn[..., 2] > 0
    light = np.array([0.3, 0.5, 0.81])
    shade = 0.35 + 0.65 * np.clip(nn @ light, 0, 1)
    base = np.array([to_rgb(colours[0]), to_rgb(colours[1])])[parity]
    base[red] = to_rgb("#d62728")
    base[black] = (0.05, 0.05, 0.05)
    rgb = np.clip(base * shade[..., None], 0, 1)
    sel = front.ravel()
    polys = Q.reshape(-1, 3, 3)[sel]
    depth = polys[..., 2].mean(1)
    o = np.argsort(depth)                                       # far first
    fig = new_figure(size)
    ax = fig.add_axes([0.01, 0.01, 0.98, 0.92])
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.add_collection(PolyCollection(polys[o][..., :2], facecolors=rgb.reshape(-1, 3)[sel][o],
                                     edgecolors="none", antialiased=False))
    xy = Q[..., :2].reshape(-1, 2)
    pad = 0.03 * np.ptp(xy, axis=0).max()
    ax.set_xlim(xy[:, 0].min() - pad, xy[:, 0].max() + pad)
    ax.set_ylim(xy[:, 1].min() - pad, xy[:, 1].max() + pad)
    fig.suptitle(title or f"Hyperbolic checkerboard pulled back to the mesh (genus {U.genus}); seams in red",
                 fontsize=10)
    return fig
