"""Pictures: coordinate fields, polygons in every model, parameterized meshes,
deformed images, morph strips and tilings (matplotlib, Agg backend)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .geodesics import geodesic_polyline  # noqa: E402

__all__ = ["disk_axes", "draw_geodesic_polygon", "save_figure"]


def disk_axes(ax, title=None, rim=True):
    """Prepare ``ax`` to show the Poincare (or Klein) disk: square, no ticks, rim drawn."""
    ax.set_aspect("equal")
    ax.set_xlim(-1.03, 1.03)
    ax.set_ylim(-1.03, 1.03)
    ax.set_xticks([])
    ax.set_yticks([])
    for side in ax.spines.values():
        side.set_visible(False)
    if rim:
        t = np.linspace(0, 2 * np.pi, 512)
        ax.plot(np.cos(t), np.sin(t), color="0.2", lw=1.0)
    if title:
        ax.set_title(title, fontsize=10)
    return ax


def draw_geodesic_polygon(ax, polygon, model="poincare", closed=True, n=64, **kw):
    """Draw the geodesic edges of ``polygon (m, 2)`` in a 2-D model on ``ax``."""
    P = np.asarray(polygon, dtype=float)
    m = len(P)
    kw.setdefault("color", "k")
    kw.setdefault("lw", 1.5)
    pts = []
    for i in range(m if closed else m - 1):  # a loop over edges, for drawing only
        seg = geodesic_polyline(P[i], P[(i + 1) % m], n=n, model=model)
        pts.append(seg if not pts else seg[1:])
    pts = np.concatenate(pts)
    return ax.plot(pts[:, 0], pts[:, 1], **kw)


def save_figure(fig, path, dpi=120):
    """Save and close ``fig``; return the path."""
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path


# [core-render]
# [param-render]
# [deform-render]
# [morph-render]
# [tiling-render]
