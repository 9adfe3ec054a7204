"""``hyperbary param`` and ``hyperbary param-batch``: disk-like meshes laid out in the Poincare disk."""

from __future__ import annotations

import warnings
from pathlib import Path

import click

from ..batch import mesh_paths, parameterize_batch, summary_table
from ..data import disk_surface
from ..io.meshes import read_mesh, write_obj
from ..mesh import validated_disk_mesh
from ..param import BOUNDARY_KINDS, DEFAULT_RADIUS, METHODS, SOLVERS, WEIGHT_KINDS, TutteSolver, quality_of
from ._common import CliError, check_output_path, picture_pair, progress, refuse_ignored


def boundary_options(f):
    """The options that say where the boundary goes and how the system is built and solved."""
    for opt in reversed([
        click.option("--boundary", type=click.Choice(BOUNDARY_KINDS), default=BOUNDARY_KINDS[0],
                     show_default=True, help="Target of the boundary loop."),
        click.option("--sides", type=int, default=None, help="Sides of --boundary polygon."),
        click.option("--radius", type=float, default=DEFAULT_RADIUS, show_default=True,
                     help="Hyperbolic radius of the circle (circumradius of the polygon)."),
        click.option("--method", type=click.Choice(METHODS), default=METHODS[0], show_default=True,
                     help="klein: guaranteed embedding; poincare: the paper's system (20)."),
        click.option("--weights", type=click.Choice(WEIGHT_KINDS), default="mean_value", show_default=True,
                     help="Tutte weights."),
        click.option("-t", "t", type=float, default=1e-3, show_default=True, help="Parameter of --weights paper."),
        click.option("--solver", type=click.Choice(SOLVERS), default=SOLVERS[0], show_default=True,
                     help="Linear solver: auto = MKL PARDISO for large meshes if installed "
                     "(pip install 'hyperbary[solvers]'), else SciPy's SuperLU; amg = multigrid + BiCGSTAB."),
    ]):
        f = opt(f)
    return f


def _param_outputs(out, png, mesh, stem):
    """Resolve and check the OBJ and PNG paths of ``hyperbary param``."""
    return check_output_path(out if out is not None else f"{stem}-hyperbolic.obj", mesh), picture_pair(png, mesh)


@click.command()
@click.argument("mesh", required=False, type=click.Path())
@boundary_options
@click.option("--vertices", type=int, default=3000, show_default=True,
              help="Size of the built-in surface (without MESH).")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None,
              help="OBJ to write (default: STEM-hyperbolic.obj).")
@click.option("--png", type=click.Path(dir_okay=False), default=None,
              help="Write OUT.png (the mesh in the disk) and OUT-surface.png (checkerboard).")
def param(mesh, boundary, sides, radius, method, weights, t, vertices, output, png, solver):
    """Lay out a disk-like MESH (OBJ, OFF, PLY, STL) in the Poincare disk.

    Without MESH, a built-in curved disk surface is used.  Writes an OBJ with
    the original positions and the disk coordinates as `vt`, optionally the
    pictures, and prints the quality figures.  For a folder of meshes, see
    `hyperbary param-batch`.
    """

    if mesh and Path(mesh).is_dir():
        raise CliError(f"{mesh} is a folder; use: hyperbary param-batch {mesh} -o OUTDIR")
    refuse_ignored(weights != "paper", "t", "without --weights paper")
    refuse_ignored(mesh is not None, "vertices", "with a MESH file (it sizes the built-in surface)")
    refuse_ignored(boundary != "polygon", "sides", "without --boundary polygon")
    stem = Path(mesh).stem if mesh else "surface"
    out, pngs = _param_outputs(output, png, mesh, stem)
    steps = ["read", "check", "weights + factor", "solve", "quality", "write OBJ"] + (["draw"] if pngs else [])
    with warnings.catch_warnings(record=True) as caught, \
            progress(len(steps), "param") as bar:
        warnings.simplefilter("always", UserWarning)

        def step(name):
            bar.set_postfix_str(name)

        step("read")
        V, F = read_mesh(mesh) if mesh else disk_surface(vertices)
        bar.update()
        step("check")
        dm = validated_disk_mesh(V, F)
        bar.update()
        step("weights + factor")
        solver = TutteSolver.from_mesh(dm, weights=weights, method=method, t=t, solver=solver)
        bar.update()
        step("solve")
        UV = solver.solve(boundary, radius, sides)
        bar.update()
        step("quality")
        q = quality_of(dm, UV, boundary=boundary, radius=radius, sides=sides)
        bar.update()
        step("write OBJ")
        write_obj(out, V, dm.F, UV)
        bar.update()
        written = [out]
        if pngs:
            step("draw")
            from ..plot import parameterization_figures

            title = f"{stem}: {boundary}, {method}, {weights}"
            written += parameterization_figures(dm.V, dm.F, UV, pngs[0], pngs[1], boundary=dm.loop,
                                                title=title)
            bar.update()
    for w in caught:
        click.echo(f"warning: {w.message}", err=True)
    click.echo(f"mesh                 {mesh or f'built-in surface ({vertices} vertices)'}: "
               f"{dm.n} vertices, {len(dm.F)} faces, boundary loop of {len(dm.loop)}")
    if len(dm.unreferenced):
        click.echo(f"ignored              {len(dm.unreferenced)} unreferenced vertex(es)")
    if solver.negative_weights:
        click.echo(f"negative weights     {solver.negative_weights} (no embedding guarantee)")
    click.echo(str(q))
    for p in written:
        click.echo(f"wrote {p}")


@click.command("param-batch")
@click.argument("folder", type=click.Path(exists=True, file_okay=False))
@click.option("-o", "--outdir", required=True, type=click.Path(file_okay=False),
              help="Folder for STEM-hyperbolic.obj per mesh and summary.csv / summary.json.")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Dask scheduler to run on (e.g. tcp://host:8786; its workers need hyperbary and "
              "the same file system). Default: a LocalCluster on this machine.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Worker processes of the LocalCluster (default: min(CPUs, meshes)).")
@boundary_options
@click.option("--png", is_flag=True, help="Also write STEM-hyperbolic.png and STEM-hyperbolic-surface.png.")
def param_batch(folder, outdir, scheduler, workers, boundary, sides, radius, method, weights, t, solver, png):
    """Lay out every mesh (OBJ, OFF, PLY, STL) in FOLDER in the Poincare disk, as
    a batch on a Dask cluster, one task per mesh: disks by `hyperbary param`'s
    method, surfaces of negative Euler characteristic by `hyperbary uniformize`
    (the boundary options apply to the disks).

    Writes OUTDIR/STEM-hyperbolic.obj (positions and `vt`) for each mesh it
    lays out (and STEM-hyperbolic.json with the group of a uniformized
    surface), OUTDIR/summary.csv and summary.json (mesh, kind, vertices,
    faces, flipped, distortion medians, time, status, error), and prints the
    table.  A mesh that fails (a sphere, a torus, unreadable, ...) is reported
    in the summary and does not stop the batch.

    Exit status: 0 if every mesh succeeded; 1 if some failed (the summary
    and the other results are still written); 2 for a usage error.
    """
    refuse_ignored(weights != "paper", "t", "without --weights paper")
    refuse_ignored(boundary != "polygon", "sides", "without --boundary polygon")

    paths = mesh_paths(folder)
    if not paths:
        raise CliError(f"{folder}: no mesh files (OBJ, OFF, PLY, STL)")
    out = Path(outdir)
    rows = parameterize_batch(paths, out, scheduler=scheduler, n_workers=workers, boundary=boundary,
                              radius=radius, sides=sides, method=method, weights=weights, t=t,
                              solver=solver, png=png)
    click.echo(summary_table(rows))
    failed = [r for r in rows if r["status"] != "ok"]
    click.echo(f"wrote {out / 'summary.csv'} and {out / 'summary.json'}: {len(rows) - len(failed)} of "
               f"{len(rows)} mesh(es) parameterized" + (f", {len(failed)} failed" if failed else ""))
    if failed:
        click.get_current_context().exit(1)
