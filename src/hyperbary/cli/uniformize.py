"""``hyperbary uniformize``: a closed surface on the sphere (genus 0) or a flat torus (genus 1), an
annulus on its flat cylinder, a surface with chi < 0 laid out in the hyperbolic plane with its group."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import click
import numpy as np

from ..batch import is_cylinder, uniformization_summary, write_uniformization_obj
from ..io import atomic_output
from ..io.meshes import read_mesh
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
              help="OBJ to write: positions and, hyperbolic or flat, one `vt` per corner of the fundamental "
                   "domain (seams as separate vt indices), spherical, one `vt` per vertex (longitude, latitude "
                   "scaled to [0, 1]); the group, lattice or positions on S^2 go to the same name with .json "
                   "(default: STEM-uniformized.obj).")
@click.option("--png", type=click.Path(dir_okay=False), default=None,
              help="Write OUT.png (the universal cover in the disk; the torus's lattice; the sphere's "
                   "latitude/longitude checkerboard pulled back) and OUT-surface.png (the mesh textured by a "
                   "hyperbolic or flat checkerboard through the map; none for the sphere).")
@click.option("--cover-depth", type=click.IntRange(min=0, max=6), default=2, show_default=True,
              help="Group words up to this length in the universal cover picture.")
def uniformize_command(mesh, output, png, cover_depth):
    """Uniformize a MESH: closed of genus 0 onto the sphere, closed of genus 1 onto a flat torus
    (its modulus tau and lattice), of negative Euler characteristic (closed of genus >= 2, or
    with boundary loops made geodesic) in the Poincare disk: a fundamental domain and its
    deck group.

    Without MESH, a built-in genus-2 surface.  Prints the figures of the result
    (iterations, angle and area errors, flipped triangles, distortion; the torus's tau,
    lattice and seams; the hyperbolic generators, seam and commutator errors).  An
    annulus (genus 0, two boundary loops) goes onto its flat cylinder (its modulus,
    height / circumference).  Disks go to `hyperbary param`.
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
        hyperbolic = U.geometry == "hyperbolic"
        if hyperbolic and (len(U.faces) != len(F) or not np.array_equal(U.faces, np.asarray(F))):
            click.echo(f"note: the metric needed {U.flips} Delaunay flips; the OBJ's faces are its "
                       "triangulation (same vertices)", err=True)
        write_uniformization_obj(out, V, F, U)
        with atomic_output(js) as tmp:
            tmp.write_text(json.dumps(uniformization_summary(U), indent=1))
        written = [out, js]
        bar.update()
        if pngs:
            bar.set_postfix_str("draw")
            written += _pictures(V, F, U, stem, cover_depth, pngs)
            bar.update()
    for w in caught:
        click.echo(f"warning: {w.message}", err=True)
    click.echo(f"mesh                 {mesh or 'built-in genus-2 surface'}: {len(V)} vertices, {len(F)} faces, "
               f"{_kind(U)}, chi = {U.euler_characteristic}, geometry {U.geometry}")
    report = _report_cylinder if is_cylinder(U) else \
        {"spherical": _report_sphere, "euclidean": _report_torus, "hyperbolic": _report_hyperbolic}[U.geometry]
    report(U)
    for p in written:
        click.echo(f"wrote {p}")


def _kind(U):
    b = len(getattr(U, "boundary_loops", ()))
    return f"closed, genus {U.genus}" if b == 0 else f"genus {U.genus} with {b} boundary loop{'s' * (b > 1)}"


def _pictures(V, F, U, stem, cover_depth, pngs):
    """The pictures of each geometry; returns the paths written."""
    from ..plot import (cylinder_checkerboard_figure, cylinder_strip_figure, save_figure, sphere_checkerboard_figure,
                        textured_surface_figure, torus_checkerboard_figure, torus_lattice_figure,
                        universal_cover_figure)

    if is_cylinder(U):
        return [save_figure(cylinder_strip_figure(U, title=f"{stem}: flat cylinder, fundamental domain and its "
                                                  f"translates, modulus {U.modulus:.6f}"), pngs[0]),
                save_figure(cylinder_checkerboard_figure(V, F, U, title=f"{stem}: flat checkerboard pulled back"),
                            pngs[1])]

    if U.geometry == "spherical":
        return [save_figure(sphere_checkerboard_figure(V, U, title=f"{stem}: latitude/longitude checkerboard "
                                                       "of S^2 pulled back"), pngs[0])]
    if U.geometry == "euclidean":
        return [save_figure(torus_lattice_figure(U, title=f"{stem}: fundamental parallelogram and its tiling, "
                                                 f"tau = {complex(U.modulus).real:.4f} + {complex(U.modulus).imag:.4f} i"), pngs[0]),
                save_figure(torus_checkerboard_figure(V, F, U, title=f"{stem}: flat checkerboard pulled back"),
                            pngs[1])]
    cover = universal_cover(U, cover_depth)
    return [save_figure(universal_cover_figure(U, cover=cover, title=f"{stem}: universal cover, "
                                               f"{len(cover.matrices)} copies"), pngs[0]),
            save_figure(textured_surface_figure(V, U, title=f"{stem}: hyperbolic checkerboard "
                                                "pulled back, seams in red"), pngs[1])]


def _report_cylinder(U):
    q = U.quality
    _metric_line(U)
    click.echo(f"modulus              {U.modulus:.9g} (height / circumference, circumference 1)")
    click.echo(f"seams                {len(U.seam_edges)} seam edges along the cut, matched by (1, 0) to "
               f"{q['seam_mismatch']:.1e}")
    click.echo(f"boundary             both loops straight to {q['boundary_straightness']:.1e}")
    click.echo(f"layout angle error   {q['angle_error']:.1e} (2 pi inside, pi on the boundary)")
    click.echo(f"flipped triangles    {q['flipped']}")
    click.echo(f"conformal distortion median {q['distortion_median']:.4f}, max {q['distortion_max']:.3g}")


def _metric_line(U):
    click.echo(f"metric               {U.iterations} Newton iterations, {U.flips} flips, angle error "
               f"{U.angle_error:.1e} ({U.timings['metric']:.2f} s)")


def _report_sphere(U):
    q = U.quality
    _metric_line(U)
    click.echo(f"sphere angle error   {q['angle_error']:.1e} on F, {q['metric_angle_error']:.1e} on the metric's "
               "triangulation (2 pi at every vertex)")
    click.echo(f"area                 {q['area']:.12g} = 4 pi to {q['area_error']:.1e}")
    click.echo(f"flipped triangles    {q['flipped']} of F ({q['flipped_off_metric']} of them replaced by the "
               f"metric's flips), {q['metric_flipped']} of the metric's triangulation")
    if q.get("untangle_moved"):
        # the exactly conformal positions inverted some of F's triangles: say what was moved
        click.echo(f"untangled            {q['untangle_moved']} vertices moved (k = {q['untangle_rings']} rings, "
                   f"at most {q['untangle_max_displacement']:.1e}): {q['flipped_conformal']} of F's triangles "
                   "were inverted by the conformal positions")
    click.echo(f"conformal distortion median {q['distortion_median']:.4f}, max {q['distortion_max']:.3g}")


def _report_torus(U):
    q = U.quality
    tau = complex(U.modulus)
    _metric_line(U)
    click.echo(f"modulus              tau = {tau.real:.6g} + {tau.imag:.6g} i (reduced)")
    w1, w2 = np.asarray(U.lattice)
    click.echo(f"lattice              omega_1 = ({w1[0]:.6g}, {w1[1]:.3g}), omega_2 = ({w2[0]:.6g}, {w2[1]:.6g}), "
               "area 1")
    click.echo(f"seams                {len(U.seam_edges)} seam edges, matched to {q['seam_mismatch']:.1e}")
    click.echo(f"layout angle error   {q['angle_error']:.1e} (2 pi at every vertex)")
    click.echo(f"flipped triangles    {q['flipped']}")
    click.echo(f"conformal distortion median {q['distortion_median']:.4f}, max {q['distortion_max']:.3g}")


def _report_hyperbolic(U):
    q = U.quality
    _metric_line(U)
    click.echo(f"layout angle error   {q['angle_error']:.1e} (2 pi inside, pi on the boundary)")
    click.echo(f"area                 {q['area']:.12g} = -2 pi chi to {q['area_error']:.1e} (relative)")
    click.echo(f"flipped triangles    {q['flipped']}")
    click.echo(f"conformal distortion median {q['distortion_median']:.4f}, max {q['distortion_max']:.3g}")
    gens = f"{len(U.generators)} side pairings, seams matched to {q['seam_mismatch']:.1e}"
    if U.canonical_basis is not None:
        gens += f"; canonical basis of {len(U.canonical_basis)}, prod [a_i, b_i] = I to {q['commutator_error']:.1e}"
    click.echo(f"group                {gens}")
