"""Pictures of tilings: the tiles with motif copies, the Fig. 4 animation."""

from __future__ import annotations

import numpy as np
from matplotlib.collections import LineCollection

from .animation import check_animation_path, figure_frames, write_animation
from .base import closed_curve, disk_axes, geodesic_edges, new_figure
from .morph import CURVE_COLOUR

__all__ = ["tiling_figure", "tiling_animation"]


def _tiling_axes(tiling, size, title):
    fig = new_figure((size, size))
    ax = disk_axes(fig.add_subplot(), title=title)
    tiles = tiling.tiles("poincare")
    edges = geodesic_edges(tiles, n=16).reshape(-1, 16, 2)
    ax.add_collection(LineCollection(edges, colors="0.35", linewidths=0.5))
    return fig, ax


def tiling_figure(tiling, motif=None, title=None, size=5.0):
    """The tiles of a :class:`hyperbary.tiling.RegularTiling`, with the motif copies ``(T, n, 2)``."""
    fig, ax = _tiling_axes(tiling, size, title)
    if motif is not None:
        M = np.asarray(motif, dtype=float)
        ax.add_collection(LineCollection([closed_curve(m) for m in M], colors=CURVE_COLOUR, linewidths=0.8))
    return fig


def tiling_animation(tiling, frames, path, fps=20, title=None, size=5.0):
    """Animate motif copies ``frames (k, T, n, 2)`` over the tiling; GIF or MP4, returns ``path``."""
    check_animation_path(path)
    F = np.asarray(frames, dtype=float)
    fig, ax = _tiling_axes(tiling, size, title)
    coll = LineCollection([], colors=CURVE_COLOUR, linewidths=0.8)
    ax.add_collection(coll)

    def update(i):
        coll.set_segments(np.concatenate([F[i], F[i][:, :1]], axis=1))

    return write_animation(figure_frames(fig, update, len(F)), path, fps=fps)
