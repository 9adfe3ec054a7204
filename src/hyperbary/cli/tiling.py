"""``hyperbary tiling``: the regular {p,q} tiling with a morphing motif in every tile (Fig. 4)."""

from __future__ import annotations

import click
import numpy as np

from ..data import tiling_motifs
from ..morph import MORPH_METHODS
from ..plot import check_animation_path, save_figure, tiling_animation, tiling_figure
from ..tiling import animated_tiling, regular_tiling
from ._common import check_output_path


@click.command()
@click.option("--p", "p", type=int, default=7, show_default=True, help="Sides of each tile.")
@click.option("--q", "q", type=int, default=3, show_default=True, help="Tiles at each vertex; (p-2)(q-2) > 4.")
@click.option("--depth", type=int, default=3, show_default=True, help="Layers around the central tile.")
@click.option("--method", type=click.Choice(MORPH_METHODS), default=MORPH_METHODS[0], show_default=True,
              help="How the motif morphs inside the central tile.")
@click.option("--frames", type=click.IntRange(min=2, max=1000), default=32, show_default=True,
              help="Frames of the animation (star to glyph and back).")
@click.option("--fps", type=click.IntRange(min=1, max=100), default=16, show_default=True,
              help="Frames per second of the animation.")
@click.option("-o", "--output", default=None, type=click.Path(dir_okay=False),
              help="Animation (.gif, .mp4 with imageio-ffmpeg) or a still frame (.png) "
                   "(default: tiling-P-Q.gif in the current folder).")
def tiling(p, q, depth, method, frames, fps, output):
    """Animate the regular {p,q} tiling of the disk with a morphing motif in every tile (Fig. 4).

    The motif's hyperboloid coordinates with respect to the central tile are
    carried into every tile by reconstruction; the animation goes from a star
    to a glyph and back.
    """
    out = check_output_path(output if output is not None else f"tiling-{p}-{q}.gif")
    still = out.suffix.lower() == ".png"
    if not still:
        check_animation_path(out)
    T = regular_tiling(p, q, depth)
    title = f"{{{p},{q}}} tiling, depth {depth}"
    if still:
        a, b = tiling_motifs(T, method, [0.5])
        M = animated_tiling(a, b, T, [0.5], method=method)[0]
        save_figure(tiling_figure(T, M, title=title), out)
        click.echo(f"wrote {out}: {len(T)} tiles")
        return
    half = np.linspace(0.0, 1.0, (frames + 1) // 2 + 1)
    t = np.concatenate([half, half[-2:0:-1]])[:frames] if frames > 2 else half[[0, -1]]
    a, b = tiling_motifs(T, method, t)
    F = animated_tiling(a, b, T, t, method=method)
    tiling_animation(T, F, out, fps=fps, title=title)
    click.echo(f"wrote {out}: {len(T)} tiles, {len(t)} frames")
