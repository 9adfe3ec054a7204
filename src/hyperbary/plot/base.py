"""The drawing layer's basics: figures without pyplot state, the disk, geodesic polygons.

Figures are :class:`matplotlib.figure.Figure` objects with an Agg canvas of
their own (:func:`new_figure`), so nothing here touches pyplot's global state
or switches the caller's backend; ``fig.savefig`` gives tight figures.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .._backends.formulas import sphere_frame
from ..geodesics import geodesic, geodesic_polyline
from ..models import convert

__all__ = ["new_figure", "disk_axes", "draw_geodesic_polygon", "geodesic_edges", "save_figure",
           "as_disk", "closed_curve", "SphereView"]


def new_figure(figsize=(6.0, 6.0), **kw):
    """A matplotlib Figure with its own Agg canvas (no pyplot, no global state).

    Examples
    --------
    >>> fig = new_figure((2, 2)); ax = disk_axes(fig.add_subplot())
    >>> fig.canvas.draw(); fig.canvas.buffer_rgba().shape[2]
    4
    """
    fig = Figure(figsize=figsize, **kw)
    FigureCanvasAgg(fig)
    return fig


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


def geodesic_edges(polygons, n=24, closed=True):
    """Points along every geodesic edge of Poincare polygons ``(..., m, 2)``: ``(..., E, n, 2)``.

    Vectorized (one call to :func:`hyperbary.geodesic`), for line collections.

    Examples
    --------
    >>> geodesic_edges([[0.0, 0.0], [0.5, 0.0], [0.0, 0.5]], n=5).shape
    (3, 5, 2)
    """
    P = np.asarray(polygons, dtype=float)
    Q = np.roll(P, -1, axis=-2)
    if not closed:
        P, Q = P[..., :-1, :], Q[..., :-1, :]
    ts = np.linspace(0.0, 1.0, int(n))
    return geodesic(P[..., None, :], Q[..., None, :], ts, model="poincare")


def save_figure(fig, path, dpi=120):
    """Save ``fig`` (tight bounding box) to ``path``; return the path."""
    from ..io.atomic import atomic_output

    with atomic_output(path) as tmp:              # never a half-written picture
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight", format=Path(path).suffix[1:].lower() or None)
    return path


def as_disk(points, model):
    """Points of ``model`` as Poincare disk points (for drawing)."""
    P = np.asarray(points, dtype=float)
    return P if model == "poincare" else convert(P, model, "poincare")


def closed_curve(curve):
    """The curve ``(n, d)`` with its first point repeated at the end (for drawing)."""
    return np.concatenate([curve, curve[:1]], axis=0)


class SphereView:
    """The orthographic view of the unit sphere from far along ``centre``: the visible
    hemisphere fills the unit disk (its rim is the horizon), so sphere pictures are drawn
    on the same :func:`disk_axes` as the hyperbolic ones.

    Parameters
    ----------
    *points : array_like, each shape (..., 3)
        Unit vectors; the view looks at their normalised mean direction.

    Examples
    --------
    >>> view = SphereView([[0.0, 0.0, 1.0], [0.0, 0.6, 0.8]])
    >>> view(view.centre).round(12) + 0.0
    array([0., 0.])
    >>> bool(np.isclose(np.hypot(*view([1.0, 0.0, 0.0])), 1.0))      # on the horizon
    True
    """

    def __init__(self, *points):
        m = sum(np.asarray(p, dtype=float).reshape(-1, 3).sum(axis=0) for p in points)
        nm = np.linalg.norm(m)
        self.centre = m / nm if nm > 0.0 else np.array([0.0, 0.0, 1.0])
        self.e1, self.e2 = sphere_frame(self.centre)

    def __call__(self, points):
        """The view's ``(x, y)`` of unit vectors ``(..., 3)``: shape ``(..., 2)``."""
        P = np.asarray(points, dtype=float)
        return np.stack([P @ self.e1, P @ self.e2], axis=-1)

    def edges(self, polygon, n=48, closed=True):
        """The polyline ``(N, 2)`` along the great-circle edges of ``polygon (m, 3)``."""
        P = np.asarray(polygon, dtype=float)
        Q = np.roll(P, -1, axis=0)
        if not closed:
            P, Q = P[:-1], Q[:-1]
        pts = geodesic(P[:, None], Q[:, None], np.linspace(0.0, 1.0, int(n))[None, :], model="sphere")
        return self(pts.reshape(-1, 3))
