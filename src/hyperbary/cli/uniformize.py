"""``hyperbary uniformize``: a surface with chi < 0 laid out in the hyperbolic plane, with its group."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import click
import numpy as np

from ..batch import uniformization_summary
from ..io import atomic_output
from ..io.meshes import read_mesh, write_obj
from ..surface import genus_surface, uniformize, universal_cover
from ._common import CliError, check_output_path, picture_pair, progress

#: Resolution of the built-in genus-2 surface (without MESH).
BUILTIN_RESOLUTION = 12


def _outputs(output, png, mesh, stem):
    """The OBJ, JSON and PNG paths, all checked before anything is written."""
    out = check_output_path(output if output is not None else f"{stem}-uniformized.obj", mesh)
    return out, check_output_path(out.with_suffix(".json"), mesh), picture_pair(png, mesh)


@click.command("uniformize")
@click.argument("mesh", required=False, type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None,
              help="OBJ to write: positions and one `vt` per corner of the fundamental domain (seams as separate "
                   "vt indices); the group goes to the same name with .json (default: STEM-uniformized.obj).")
@click.option("--png", type=click.Path(dir_okay=False), default=None,
              help="Write OUT.png (the universal cover in the disk) and OUT-surface.png (the mesh textured "
                   "by a hyperbolic checkerboard through the map).")
@click.option("--cover-depth", type=click.IntRange(min=0, max=6), default=2, show_default=True,
              help="Group words up to this length in the universal cover picture.")
def uniformize_command(mesh, output, png, cover_depth):
    """Lay out a MESH of negative Euler characteristic (closed of genus >= 2, or with boundary
    loops made geodesic) in the Poincare disk: the discrete conformal hyperbolic metric, a
    fundamental domain and its deck group.

    Without MESH, a built-in genus-2 surface.  Prints the figures of the result
    (iterations, angle and area errors, distortion, generators, seam and
    commutator errors).  Disks go to `hyperbary param`.
    """
    stem = Path(mesh).stem if mesh else "genus2"
    out, js, pngs = _outputs(output, png, mesh, stem)
    steps = ["read", "uniformize", "write"] + (["draw"] if pngs else [])
    with warnings.catch_warnings(record=True) as caught, progress(len(steps), "uniformize") as bar:
        warnings.simplefilter("always", RuntimeWarning)
        bar.set_postfix_str("read")
        V, F = read_mesh(mesh) if mesh else genus_surface(2, resolution=BUILTIN_RESOLUTION)
        bar.update()
        bar.set_postfix_str("uniformize")
        U = uniformize(V, F)
        if not U.converged:      # refused before anything is written
            raise CliError(f"the metric did not converge (angle error {U.angle_error:.2e} after "
                           f"{U.iterations} iterations); nothing was written")
        bar.update()
        bar.set_postfix_str("write")
        if len(U.faces) != len(F) or not np.array_equal(U.faces, np.asarray(F)):
            click.echo(f"note: the metric needed {U.flips} Delaunay flips; the OBJ's faces are its "
                       "triangulation (same vertices)", err=True)
        write_obj(out, V, U.faces, U.uv, faces_uv=U.faces_uv)
        with atomic_output(js) as tmp:
            tmp.write_text(json.dumps(uniformization_summary(U), indent=1))
        written = [out, js]
        bar.update()
        if pngs:
            bar.set_postfix_str("draw")
            from ..plot import save_figure, textured_surface_figure, universal_cover_figure

            cover = universal_cover(U, cover_depth)
            written.append(save_figure(universal_cover_figure(U, cover=cover, title=f"{stem}: universal cover, "
                                                              f"{len(cover.matrices)} copies"), pngs[0]))
            written.append(save_figure(textured_surface_figure(V, U, title=f"{stem}: hyperbolic checkerboard "
                                                               "pulled back, seams in red"), pngs[1]))
            bar.update()
    for w in caught:
        click.echo(f"warning: {w.message}", err=True)
    q = U.quality
    b = len(U.boundary_loops)
    kind = f"closed, genus {U.genus}" if b == 0 else f"genus {U.genus} with {b} boundary loop{'s' * (b > 1)}"
    click.echo(f"mesh                 {mesh or f'built-in genus-2 surface'}: {len(V)} vertices, {len(F)} faces, "
               f"{kind}, chi = {U.euler_characteristic}")
    click.echo(f"metric               {U.iterations} Newton iterations, {U.flips} flips, angle error "
               f"{U.angle_error:.1e} ({U.timings['metric']:.2f} s)")
    click.echo(f"layout angle error   {q['angle_error']:.1e} (2 pi inside, pi on the boundary)")
    click.echo(f"area                 {q['area']:.12g} = -2 pi chi to {q['area_error']:.1e} (relative)")
    click.echo(f"flipped triangles    {q['flipped']}")
    click.echo(f"conformal distortion median {q['distortion_median']:.4f}, max {q['distortion_max']:.3g}")
    gens = f"{len(U.generators)} side pairings, seams matched to {q['seam_mismatch']:.1e}"
    if U.canonical_basis is not None:
        gens += f"; canonical basis of {len(U.canonical_basis)}, prod [a_i, b_i] = I to {q['commutator_error']:.1e}"
    click.echo(f"group                {gens}")
    for p in written:
        click.echo(f"wrote {p}")
