"""Pictures of morphs: strips of frames (Figs. 5 and 6), animations."""

from __future__ import annotations

import numpy as np

from .animation import check_animation_path, figure_frames, write_animation
from .base import SphereView, as_disk, closed_curve, disk_axes, draw_geodesic_polygon, new_figure

__all__ = ["morph_strip_figure", "morph_animation", "CURVE_COLOUR", "CROSSING_COLOUR"]

#: Colours of a curve, of a curve that crosses itself, and of a cage.
CURVE_COLOUR, CROSSING_COLOUR, CAGE_COLOUR = "#1f3a93", "#d62728", "0.55"


def morph_strip_figure(strips, cage, times, model="poincare", title=None):
    """A strip of disks per method, one per frame (Figs. 5 and 6 of the paper).

    Parameters
    ----------
    strips : dict
        ``label -> (frames (k, n, d), flags (k,) bool)``; flagged
        (self-intersecting) frames are drawn in red.
    cage : array_like, shape (m, d)
    times : array_like, shape (k,)
    model : {"poincare", "hyperboloid", "sphere"}
        Model of ``frames`` and ``cage``; drawn in the Poincare disk (the
        sphere: in the orthographic view centred on the cage and curves,
        :class:`SphereView`, the horizon drawn as the rim).
    """
    project, draw_cage = _drawing(model, cage, [f for f, _ in strips.values()])
    k = len(times)
    fig = new_figure((1.9 * k, 2.1 * len(strips)))
    axes = fig.subplots(len(strips), k, squeeze=False)
    for r, (label, (frames, flags)) in enumerate(strips.items()):
        F = project(frames)
        for c in range(k):
            ax = disk_axes(axes[r, c], title=f"t = {times[c]:.2f}" if r == 0 else None)
            draw_cage(ax, color=CAGE_COLOUR, lw=0.8)
            bad = bool(flags[c])
            ax.plot(*closed_curve(F[c]).T, color=CROSSING_COLOUR if bad else CURVE_COLOUR, lw=1.0)
            if bad:
                ax.text(0.0, -0.93, "crosses itself", color=CROSSING_COLOUR, ha="center", fontsize=7)
        axes[r, 0].text(-1.25, 0.0, label, rotation=90, va="center", ha="center", fontsize=10)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return fig


def morph_animation(frames, cage, path, model="poincare", flags=None, fps=20, title=None, size=4.0):
    """An animation of morph frames in the Poincare disk, with the cage drawn
    (the sphere: in the orthographic view of :func:`morph_strip_figure`).

    Self-intersecting frames (``flags``) are drawn in red and labelled.
    Writes GIF (Pillow) or MP4 (imageio-ffmpeg, when installed); returns ``path``.
    """
    check_animation_path(path)
    project, draw_cage = _drawing(model, cage, [frames])
    F = project(frames)
    C = project(cage)
    flags = np.zeros(len(F), bool) if flags is None else np.asarray(flags, bool)
    fig = new_figure((size, size))
    ax = disk_axes(fig.add_subplot(), title=title)
    draw_cage(ax, color=CAGE_COLOUR, lw=1.0)
    ax.plot(*C.T, "o", color=CAGE_COLOUR, ms=3)
    (line,) = ax.plot([], [], lw=1.6)
    label = ax.text(0.0, -0.95, "", color=CROSSING_COLOUR, ha="center", fontsize=9)
    count = ax.text(0.98, 0.98, "", transform=ax.transAxes, ha="right", va="top", fontsize=8, color="0.3")

    def update(i):
        line.set_data(*closed_curve(F[i]).T)
        line.set_color(CROSSING_COLOUR if flags[i] else CURVE_COLOUR)
        label.set_text("self-intersecting" if flags[i] else "")
        count.set_text(f"{i + 1}/{len(F)}")

    return write_animation(figure_frames(fig, update, len(F)), path, fps=fps)


def _drawing(model, cage, frames):
    """``project(points) -> (..., 2)`` and ``draw_cage(ax, **kw)`` for ``model``."""
    if model == "sphere":
        view = SphereView(cage, *frames)
        return view, lambda ax, **kw: ax.plot(*view.edges(cage).T, **kw)
    C = as_disk(cage, model)
    return (lambda P: as_disk(P, model)), (lambda ax, **kw: draw_geodesic_polygon(ax, C, **kw))
