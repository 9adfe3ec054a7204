"""Pictures of the coordinates: the coordinate fields, one polygon in four models."""

from __future__ import annotations

import matplotlib
import numpy as np
from matplotlib.colors import LinearSegmentedColormap, Normalize

from ..coordinates import barycentric_coordinates, mean_value_coordinates
from ..geodesics import geodesic
from ..models import convert
from .base import disk_axes, draw_geodesic_polygon, new_figure

__all__ = ["disk_grid", "coordinate_field_figure", "models_figure", "VERTEX_COLOURS"]


def disk_grid(resolution=320):
    """Pixel centres covering [-1, 1]^2 (y up) and the mask of those inside the open disk."""
    t = (np.arange(resolution) + 0.5) / resolution * 2.0 - 1.0
    X, Y = np.meshgrid(t, t[::-1])
    pts = np.stack([X, Y], axis=-1)
    return pts, (X * X + Y * Y) < 1.0


def _signed_colours(lo, hi):
    """A linear colour scale from ``lo <= 0`` to ``hi > 0`` with white at 0: blues below
    zero, reds above, each part as long as its share of the range (no stretched half)."""
    reds = matplotlib.colormaps["Reds"]
    if lo >= 0:
        cmap = LinearSegmentedColormap.from_list("phi", [(0.0, "white"), (1.0, reds(0.9))])
    else:
        z = -lo / (hi - lo)
        cmap = LinearSegmentedColormap.from_list(
            "phi", [(0.0, matplotlib.colormaps["Blues"](0.85)), (z, "white"), (1.0, reds(0.9))])
    return cmap.with_extremes(bad="0.82"), Normalize(vmin=lo, vmax=hi)


def coordinate_field_figure(polygon, kind="mean_value", resolution=320):
    """One panel per vertex: the Poincare coordinate function phi_i as a colour field.

    Wachspress and discrete harmonic fields are blank (NaN) outside the
    polygon; mean value coordinates extrapolate to the whole disk.
    """
    P = np.asarray(polygon, dtype=float)
    n = len(P)
    pts, inside = disk_grid(resolution)
    field = np.full(pts.shape[:2] + (n,), np.nan)
    field[inside] = barycentric_coordinates(pts[inside], P, kind=kind)
    lo = min(float(np.nanmin(field)), 0.0)
    fig = new_figure((3.0 * n, 3.25))
    axes = fig.subplots(1, n)
    cmap, norm = _signed_colours(lo, 1.0)
    for i, ax in enumerate(axes):
        disk_axes(ax, title=f"$\\varphi_{{{i + 1}}}$")
        im = ax.imshow(field[..., i], extent=(-1, 1, -1, 1), cmap=cmap, norm=norm, interpolation="bilinear")
        ax.contour(pts[..., 0], pts[..., 1], field[..., i], levels=np.linspace(0.1, 0.9, 9),
                   colors="k", linewidths=0.35, alpha=0.5)
        draw_geodesic_polygon(ax, P, lw=1.4)
        ax.plot(*P.T, "o", color="k", ms=3)
        ax.plot(*P[i], "o", color="gold", mec="k", ms=7)
    bar = fig.colorbar(im, ax=axes, shrink=0.8, pad=0.01)
    bar.set_label("$\\varphi_i$ (negative: blue)" if lo < 0 else "$\\varphi_i$")
    fig.suptitle(f"hyperbolic {kind.replace('_', ' ')} coordinates in the Poincare disk", y=1.0)
    return fig


#: Vertex colours of the demo figures.
VERTEX_COLOURS = np.array([[0.89, 0.10, 0.11], [1.00, 0.60, 0.00], [0.20, 0.63, 0.17],
                           [0.12, 0.47, 0.71], [0.42, 0.24, 0.60], [0.65, 0.34, 0.16],
                           [0.97, 0.51, 0.75], [0.40, 0.40, 0.40]])


def _blend(P, q):
    """RGB of disk points q inside P: the vertex colours mixed by the Klein coordinates
    (which sum to 1), NaN outside; the same colour for the same point in every model."""
    # Klein coordinates kappa_i ~ phi_i (1 + |u_i|^2), from the Poincare ones: points near the rim
    # have no float64 Klein representation
    phi = mean_value_coordinates(q, P)
    kappa = phi * (1.0 + (P ** 2).sum(axis=1))
    kappa /= kappa.sum(axis=1, keepdims=True)
    rgb = kappa @ VERTEX_COLOURS[np.arange(len(P)) % len(VERTEX_COLOURS)]
    rgb[~np.all(kappa >= 0, axis=1)] = np.nan        # outside the (convex) polygon
    return np.clip(rgb, 0.0, 1.0)                     # rounding only: a convex mix of colours


def models_figure(polygon, resolution=300):
    """The same geodesic polygon in the Poincare, Klein, half-plane and hyperboloid models,
    each point coloured by its mean value coordinates (vertex colours mixed)."""
    P = np.asarray(polygon, dtype=float)
    ts = np.linspace(0.0, 1.0, 96)
    edges = geodesic(P[:, None], np.roll(P, -1, axis=0)[:, None], ts[None, :]).reshape(-1, 2)
    fig = new_figure((16, 4.2))
    for j, model in enumerate(("poincare", "klein", "halfplane")):
        ax = fig.add_subplot(1, 4, j + 1)
        e, v = convert(edges, "poincare", model), convert(P, "poincare", model)
        if model == "halfplane":
            lo, hi = e.min(axis=0), e.max(axis=0)
            pad = 0.08 * (hi - lo).max()
            x0, x1, y1 = lo[0] - pad, hi[0] + pad, hi[1] + pad
            ax.set_aspect("equal")
            ax.axhline(0, color="0.2", lw=1)
            ax.set_xlim(x0, x1)
            ax.set_ylim(-pad, y1)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title("upper half-plane (real axis = ideal boundary)", fontsize=10)
            gx = np.linspace(x0, x1, resolution)
            gy = np.linspace(y1, 1e-9, resolution)
            G = np.stack(np.meshgrid(gx, gy), axis=-1)
            ok = G[..., 1] > 0
            extent = (x0, x1, 0, y1)
        else:
            disk_axes(ax, title="Poincare disk" if model == "poincare" else "Klein disk (geodesics straight)")
            G, ok = disk_grid(resolution)
            extent = (-1, 1, -1, 1)
        img = np.ones(G.shape[:2] + (4,))
        img[..., 3] = 0.0
        q = convert(G[ok], model, "poincare")
        rgb = _blend(P, q)
        inside = ~np.isnan(rgb[:, 0])
        sub = img[ok]
        sub[inside, :3], sub[inside, 3] = rgb[inside], 1.0
        img[ok] = sub
        ax.imshow(img, extent=extent, interpolation="bilinear")
        ax.plot(*e.T, color="k", lw=1.3)
        ax.scatter(*v.T, c=VERTEX_COLOURS[: len(P)], edgecolors="k", s=30, zorder=3)
    ax = fig.add_subplot(1, 4, 4, projection="3d")
    zmax = convert(P, "poincare", "hyperboloid")[:, 2].max() * 1.05
    # rings of constant hyperbolic radius, denser where the sheet is flat, so the picture
    # shows the pentagon's own shape rather than the sheet's steep sides
    r = np.arccosh(np.linspace(1.0, zmax, 160))
    th = np.linspace(0, 2 * np.pi, 360)
    R, TH = np.meshgrid(r, th)
    Xs, Ys, Zs = np.sinh(R) * np.cos(TH), np.sinh(R) * np.sin(TH), np.cosh(R)
    q = convert(np.stack([Xs, Ys, Zs], -1).reshape(-1, 3), "hyperboloid", "poincare")
    rgb = _blend(P, q).reshape(Xs.shape + (3,))
    face = np.where(np.isnan(rgb), 1.0, rgb)
    alpha = np.where(np.isnan(rgb[..., :1]), 0.0, 1.0)
    ax.plot_surface(Xs, Ys, Zs, facecolors=np.concatenate([face, alpha], -1), rstride=1, cstride=1,
                    linewidth=0, antialiased=False, shade=False)
    ax.plot_wireframe(Xs, Ys, Zs, rstride=30, cstride=32, color="0.7", linewidth=0.3)
    e = convert(edges, "poincare", "hyperboloid")
    ax.plot(*e.T, color="k", lw=1.2, zorder=5)
    ax.scatter(*convert(P, "poincare", "hyperboloid").T, c=VERTEX_COLOURS[: len(P)], edgecolors="k", s=30,
               depthshade=False, zorder=6)
    ax.set_title("hyperboloid (time coordinate up)", fontsize=10)
    half = float(np.abs(e[:, :2]).max())
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)
    ax.set_zlim(1.0, zmax)
    ax.set_box_aspect((1, 1, 0.55))
    ax.set_axis_off()
    ax.view_init(elev=52, azim=-62)
    fig.suptitle("one geodesic pentagon in four models, points coloured by their mean value coordinates",
                 y=1.0)
    return fig
