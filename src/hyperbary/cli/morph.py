"""``hyperbary morph``: an animated morph between two closed curves (Section 7.3)."""

from __future__ import annotations

import click
import numpy as np

from ..data import glyph_curve
from ..io import read_curve
from ..models import SPHERE_MODEL
from ..morph import (MORPH_METHODS, MORPH_MODELS, align_curves, enclosing_cage, morph_curves, resample_curve,
                     self_intersecting_frames)
from ..plot import check_animation_path, morph_animation, morph_strip_figure, save_figure
from ._common import CliError, check_output_path, kind_option, load_points
from .coords import gnomonic_lift

#: The models of ``hyperbary morph``: the hyperbolic ones and the sphere.
CLI_MORPH_MODELS = MORPH_MODELS + (SPHERE_MODEL,)


#: The built-in curves of ``hyperbary morph``: two glyphs of the bundled DejaVu Sans font.
MORPH_DEFAULT_GLYPHS = ("G", "Q")


#: Sides of the built-in cage; curves near the rim get more (``enclosing_cage(sides="auto")``).
DEFAULT_CAGE_SIDES = 10

#: Most frames drawn in a still strip (``-o OUT.png``).
STRIP_FRAMES = 7


def morph_setup(source, target, model, vertices, cage=None, sides=None):
    """Source and target (read or built in), resampled, aligned; and a cage around them
    (read from ``cage``, else regular with ``sides``, else fitted)."""
    if (source is None) != (target is None):
        raise CliError("give both --source and --target, or neither (for the built-in curves)")
    if source is None and model == SPHERE_MODEL:     # the glyphs in the north pole's gnomonic chart
        c0, c1 = (resample_curve(gnomonic_lift(glyph_curve(g, vertices, radius=0.45)), vertices, model=model)
                  for g in MORPH_DEFAULT_GLYPHS)
    elif source is None:
        c0 = glyph_curve(MORPH_DEFAULT_GLYPHS[0], vertices, radius=0.45, model=model)
        c1 = glyph_curve(MORPH_DEFAULT_GLYPHS[1], vertices, radius=0.45, model=model)
    else:
        c0 = resample_curve(_read(source, "--source", model), vertices, model=model)
        c1 = resample_curve(_read(target, "--target", model), vertices, model=model)
    c0, c1 = align_curves(c0, c1, model=model, orientation="same")
    if cage is not None:
        return c0, c1, _read(cage, "--cage", model)
    if sides is not None:
        return c0, c1, enclosing_cage([c0, c1], sides=sides, model=model)
    try:
        return c0, c1, enclosing_cage([c0, c1], sides=DEFAULT_CAGE_SIDES, model=model)
    except ValueError:                  # near the rim: more sides
        return c0, c1, enclosing_cage([c0, c1], sides="auto", model=model)


def _read(path, name, model):
    """A curve file in ``model``: converted between the hyperbolic models (read_curve); on the
    sphere (unit vectors (n, 3)) a file naming another model is refused."""
    if model != SPHERE_MODEL:
        return read_curve(path, model=model)[0]
    pts, meta = load_points(path, name)
    if meta.get("model", SPHERE_MODEL) != SPHERE_MODEL:
        raise CliError(f"{name} {path}: the file's points are {meta['model']!r} points; --model sphere "
                       "needs unit vectors of R^3 (no map of the hyperbolic plane onto the sphere is an isometry)")
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise CliError(f"{name} {path}: --model sphere needs points of shape (n, 3); got shape {pts.shape}")
    return pts


@click.command()
@click.option("--source", type=click.Path(dir_okay=False),
              help='Source curve: .json ({"model": "poincare"|"hyperboloid"|"sphere", "points": [[...], ...]}, '
                   'or a list of Poincare points), .npy or .csv.')
@click.option("--target", type=click.Path(dir_okay=False), help="Target curve, same format.")
@click.option("--method", type=click.Choice(MORPH_METHODS), default=MORPH_METHODS[0], show_default=True,
              help="paper: interpolate coordinates w.r.t. the cage; intrinsic: interpolate edge lengths "
                   "and turning angles (fewer self-intersections).")
@click.option("--model", type=click.Choice(CLI_MORPH_MODELS), default=MORPH_MODELS[0], show_default=True,
              help="Model in which the morph is computed (poincare: linear, hyperboloid: sinh weights, "
                   "sphere: unit vectors (n, 3), sin weights; drawn in an orthographic view).")
@kind_option(help="Coordinate family of the paper's method.")
@click.option("--frames", type=click.IntRange(min=2, max=2000), default=48, show_default=True,
              help="Frames of the animation, from the source (t = 0) to the target (t = 1).")
@click.option("--vertices", type=click.IntRange(min=8, max=5000), default=300, show_default=True,
              help="Both curves are resampled to this many points by hyperbolic arc length.")
@click.option("--fps", type=click.IntRange(min=1, max=100), default=20, show_default=True,
              help="Frames per second of the animation.")
@click.option("--cage", type=click.Path(dir_okay=False), default=None,
              help="Cage polygon (same formats as --source); default: a regular polygon around both curves.")
@click.option("--sides", type=click.IntRange(min=3), default=None,
              help=f"Sides of the regular default cage (default: {DEFAULT_CAGE_SIDES}, more for curves near the rim).")
@click.option("-o", "--output", default="morph.gif", show_default=True, type=click.Path(dir_okay=False),
              help=f"Animation: .gif, or .mp4 (needs imageio-ffmpeg); .png: a still strip of up to {STRIP_FRAMES} frames.")
def morph(source, target, method, model, kind, frames, vertices, fps, cage, sides, output):
    """Animate a morph between two closed curves (Section 7.3), drawing the cage.

    Without --source/--target, morphs two built-in glyph outlines.  Curves are
    resampled by hyperbolic arc length and aligned (cyclic shift, same
    orientation); frames that cross themselves are drawn in red and counted.
    With --model sphere the curves are unit vectors (n, 3) in an open
    hemisphere, resampled by great-circle arc length, and drawn in the
    orthographic view centred on them (the rim is the horizon).
    """
    out = check_output_path(output, source, target, cage)
    still = out.suffix.lower() == ".png"
    if not still:
        check_animation_path(out)
    c0, c1, C = morph_setup(source, target, model, vertices, cage, sides)
    frames = min(frames, STRIP_FRAMES) if still else frames
    t = np.linspace(0.0, 1.0, frames)
    F = morph_curves(c0, c1, C, t, model=model, kind=kind, method=method)
    flags = self_intersecting_frames(F, model=model)
    if still:
        save_figure(morph_strip_figure({method: (F, flags)}, C, t, model=model,
                                       title=f"{method} morph ({model}; red: crosses itself)"), out)
    else:
        morph_animation(F, C, out, model=model, flags=flags, fps=fps, title=f"{method} morph ({model})")
    click.echo(f"wrote {out}: {frames} frames of {vertices} points, {int(flags.sum())} self-intersecting "
               f"({method}, {model})")
