"""``hyperbary demo``: every figure of the library, on built-in data."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from ..coordinates import KINDS
from ..data import DEMO_PENTAGON, checkerboard_image, disk_surface, example_cages, tiling_motifs
from ..deform import warp_image
from ..morph import morph_curves, self_intersecting_frames
from ..param import boundary_loop, parameterize
from ..plot import (coordinate_field_figure, deformation_figure, models_figure, morph_animation, morph_strip_figure,
                    parameterization_figures, save_figure, textured_surface_figure, tiling_animation, tiling_figure,
                    universal_cover_figure)
from ..surface import genus_surface, uniformize
from ..tiling import animated_tiling, regular_tiling
from ._common import progress
from .morph import morph_setup


def demo_coordinates(outdir):
    """The three coordinate fields of the demo pentagon, and the pentagon in four models."""
    paths = []
    for kind in KINDS:
        fig = coordinate_field_figure(DEMO_PENTAGON, kind)
        paths.append(save_figure(fig, Path(outdir) / f"coordinates-{kind.replace('_', '-')}.png"))
    paths.append(save_figure(models_figure(DEMO_PENTAGON), Path(outdir) / "models.png"))
    return paths


def demo_parameterization(outdir):
    """Fig. 8: the built-in surface on a hyperbolic circle and a hyperbolic square."""
    V, F = disk_surface(3000)
    loop = boundary_loop(F)
    paths = []
    for name in ("circle", "square"):
        UV = parameterize(V, F, boundary=name, method="klein")
        paths += parameterization_figures(V, F, UV, Path(outdir) / f"param-{name}.png",
                                          Path(outdir) / f"param-{name}-surface.png", boundary=loop,
                                          title=f"Fig. 8: hyperbolic {name} (Klein-Tutte)")
    return paths


def demo_deformation(outdir):
    """Fig. 7: the built-in picture deformed by both maps."""
    img = checkerboard_image(400)
    P, Q = example_cages()
    warped = [warp_image(img, P, Q, model=m) for m in ("poincare", "hyperboloid")]
    fig = deformation_figure(img, warped, P, Q, titles=[
        "before: source cage P", "after: the paper's f (Poincare)", "after: f through H^2 (hyperboloid)"])
    return [save_figure(fig, Path(outdir) / "deformation.png")]


def demo_morphing(outdir):
    """Figs. 5-6: the paper's and the intrinsic morph of two glyphs, as strips."""
    c0, c1, cage = morph_setup(None, None, "poincare", 300)
    t = np.linspace(0.0, 1.0, 7)
    strips = {}
    for method in ("paper", "intrinsic"):
        F = morph_curves(c0, c1, cage, t, method=method)
        strips[method] = (F, self_intersecting_frames(F))
    fig = morph_strip_figure(strips, cage, t, title="morphing in the Poincare disk (red: crosses itself)")
    return [save_figure(fig, Path(outdir) / "morphing.png")]


def demo_tiling(outdir):
    """Fig. 4: a {7,3} tiling with the motif halfway through its morph."""
    T = regular_tiling(7, 3, 3)
    a, b = tiling_motifs(T)
    M = animated_tiling(a, b, T, [0.5])[0]
    fig = tiling_figure(T, M, title="{7,3} tiling, motif halfway between a star and an S")
    return [save_figure(fig, Path(outdir) / "tiling.png")]


def demo_surfaces(outdir):
    """A closed surface of genus 2 uniformized: its universal cover in the disk (the surface's own
    Fig. 4) and the surface textured by a hyperbolic checkerboard pulled back through the map."""
    V, F = genus_surface(2, resolution=12)
    U = uniformize(V, F)
    return [save_figure(universal_cover_figure(U, depth=2, title="genus 2: the universal cover in the Poincare "
                                               "disk (side pairings coloured)"), Path(outdir) / "surface-cover.png"),
            save_figure(textured_surface_figure(V, U, title="genus 2: hyperbolic checkerboard pulled back, "
                                                "seams in red"), Path(outdir) / "surface-texture.png")]


def demo_animations(outdir):
    """Fig. 4 as an animation (the {7,3} tiling, its motif morphing from a star to an S and
    back) and the intrinsic morph of the two glyphs, as GIFs."""
    T = regular_tiling(7, 3, 3)
    half = np.linspace(0.0, 1.0, 13)
    t = np.concatenate([half, half[-2:0:-1]])
    a, b = tiling_motifs(T, "paper", t)
    tiling_gif = tiling_animation(T, animated_tiling(a, b, T, t), Path(outdir) / "tiling.gif", fps=12,
                                  title="Fig. 4: {7,3} tiling, morphing motif")
    c0, c1, cage = morph_setup(None, None, "poincare", 300)
    F = morph_curves(c0, c1, cage, np.linspace(0.0, 1.0, 36), method="intrinsic")
    morph_gif = morph_animation(F, cage, Path(outdir) / "morphing.gif", flags=self_intersecting_frames(F),
                                fps=12, title="intrinsic morph (Poincare disk)")
    return [tiling_gif, morph_gif]


#: The parts of ``hyperbary demo``: (name, function(outdir) -> list of written paths).
DEMO_PARTS = (
    ("coordinates", demo_coordinates),
    ("parameterization", demo_parameterization),
    ("deformation", demo_deformation),
    ("morphing", demo_morphing),
    ("tiling", demo_tiling),
    ("surfaces", demo_surfaces),
    ("animations", demo_animations),
)


@click.command()
@click.option("-o", "--outdir", default="hyperbary-demo", show_default=True,
              type=click.Path(file_okay=False), help="Folder for the figures.")
def demo(outdir):
    """Write the demonstration figures, on built-in defaults, to OUTDIR."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    with progress(len(DEMO_PARTS), "demo") as bar:
        for name, fn in DEMO_PARTS:
            bar.set_postfix_str(name)
            for path in fn(out):
                click.echo(str(path))
            bar.update()
