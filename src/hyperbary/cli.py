"""The ``hyperbary`` command line.

Every error becomes one line on stderr and a non-zero exit status, never a
traceback; no command overwrites one of its input files.
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

__all__ = ["main", "cli"]


class CliError(click.ClickException):
    """An error to report in one line."""

    exit_code = 2


class _Group(click.Group):
    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except (click.ClickException, click.exceptions.Exit, click.Abort):
            raise
        except (ValueError, TypeError, OSError, KeyError, RuntimeError) as exc:
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise CliError(msg) from None


def check_output_path(out, *inputs):
    """Refuse an output path that is one of the input files."""
    out = Path(out)
    for inp in inputs:
        if inp is not None and Path(inp).exists() and out.exists() and out.resolve() == Path(inp).resolve():
            raise CliError(f"output {out} is an input file; refusing to overwrite it")
    if out.parent and not out.parent.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
    return out


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="hyperbary")
def cli():
    """hyperbary: hyperbolic barycentric coordinates and their applications."""


_ARRAY_SUFFIXES = (".npy", ".csv", ".json")


def load_array(path, name):
    """Read an array from ``.npy``, ``.csv`` (comma-separated, ``#`` comments) or ``.json``.

    JSON may be a list of points or an object ``{"points": [...], "model": "poincare"}``.
    Returns ``(array, model or None)``.
    """
    import json

    import numpy as np

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in _ARRAY_SUFFIXES:
        raise CliError(f"{name} {path}: unsupported file type {suffix!r}; expected one of {', '.join(_ARRAY_SUFFIXES)}")
    if not path.is_file():
        raise CliError(f"{name} {path}: no such file")
    model = None
    try:
        if suffix == ".npy":
            arr = np.load(path, allow_pickle=False)
        elif suffix == ".csv":
            arr = np.loadtxt(path, delimiter=",", ndmin=2)
        else:
            data = json.loads(path.read_text())
            if isinstance(data, dict):
                if "points" not in data:
                    raise CliError(f"{name} {path}: a JSON object needs a 'points' entry")
                model = data.get("model")
                data = data["points"]
            arr = np.asarray(data, dtype=float)
    except CliError:
        raise
    except (ValueError, OSError) as exc:
        raise CliError(f"{name} {path}: cannot read it ({str(exc).splitlines()[0]})") from None
    return arr, model


def save_array(path, arr, **meta):
    """Write ``arr`` in the format of ``path``'s suffix (``.npy``, ``.csv``, ``.json``)."""
    import json

    import numpy as np

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".npy":
        np.save(path, arr)
    elif suffix == ".csv":
        np.savetxt(path, np.atleast_2d(arr).reshape(-1, arr.shape[-1]), delimiter=",", fmt="%.17g")
    elif suffix == ".json":
        payload = dict(meta, shape=list(arr.shape), values=np.where(np.isnan(arr), None, arr).tolist())
        path.write_text(json.dumps(payload))
    else:
        raise CliError(f"output {path}: unsupported file type {suffix!r}; expected one of {', '.join(_ARRAY_SUFFIXES)}")
    return path


@cli.command()
@click.argument("points", type=click.Path(dir_okay=False))
@click.argument("polygon", type=click.Path(dir_okay=False))
@click.option("--kind", type=click.Choice(["mean_value", "wachspress", "discrete_harmonic"]),
              default="mean_value", show_default=True, help="Coordinate family.")
@click.option("--model", type=click.Choice(["poincare", "hyperboloid", "klein", "euclidean"]), default=None,
              help="Model of the inputs (default: the JSON files' 'model', else poincare).")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="Output file: .npy, .csv or .json.")
def coords(points, polygon, kind, model, output):
    """Barycentric coordinates of POINTS with respect to POLYGON.

    POINTS (m, d) and POLYGON (n, d) are .npy, .csv or .json files; the
    (m, n) coordinates are written to OUTPUT in the format of its suffix.
    """
    from .coordinates import barycentric_coordinates

    out = check_output_path(output, points, polygon)
    if out.suffix.lower() not in _ARRAY_SUFFIXES:
        raise CliError(f"output {out}: unsupported file type {out.suffix!r}; expected one of {', '.join(_ARRAY_SUFFIXES)}")
    X, mx = load_array(points, "POINTS")
    P, mp = load_array(polygon, "POLYGON")
    given = {m for m in (mx, mp) if m is not None}
    if model is None:
        if len(given) > 1:
            raise CliError(f"POINTS and POLYGON name different models ({', '.join(sorted(given))}); pass --model")
        model = given.pop() if given else "poincare"
    elif given - {model}:
        raise CliError(f"--model {model} disagrees with the model named in the input files ({', '.join(given)})")
    C = barycentric_coordinates(X, P, kind=kind, model=model)
    save_array(out, C, kind=kind, model=model)
    click.echo(f"wrote {out}: {C.shape[0] if C.ndim > 1 else 1} x {C.shape[-1]} {kind} coordinates ({model})")


# [core-commands]
def _param_outputs(out, png, mesh, stem):
    """Resolve and check the OBJ and PNG paths of ``hyperbary param``."""
    out = check_output_path(out if out is not None else f"{stem}-hyperbolic.obj", mesh)
    pngs = None
    if png is not None:
        png = Path(png)
        base = png.with_suffix("") if png.suffix.lower() == ".png" else png
        pngs = (check_output_path(base.with_name(base.name + ".png"), mesh),
                check_output_path(base.with_name(base.name + "-surface.png"), mesh))
    return out, pngs


@cli.command()
@click.argument("mesh", required=False, type=click.Path())
@click.option("--boundary", type=click.Choice(["circle", "square", "polygon"]), default="circle",
              show_default=True, help="Target of the boundary loop.")
@click.option("--sides", type=int, default=None, help="Sides of --boundary polygon.")
@click.option("--radius", type=float, default=2.0, show_default=True,
              help="Hyperbolic radius of the circle (circumradius of the polygon).")
@click.option("--method", type=click.Choice(["klein", "poincare"]), default="klein", show_default=True,
              help="klein: guaranteed embedding; poincare: the paper's system (20).")
@click.option("--weights", type=click.Choice(["mean_value", "paper", "uniform", "cotan"]),
              default="mean_value", show_default=True)
@click.option("-t", "t", type=float, default=1e-3, show_default=True, help="Parameter of --weights paper.")
@click.option("--vertices", type=int, default=3000, show_default=True,
              help="Size of the built-in surface (without MESH).")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None,
              help="OBJ to write (default: STEM-hyperbolic.obj).")
@click.option("--png", type=click.Path(dir_okay=False), default=None,
              help="Write OUT.png (the mesh in the disk) and OUT-surface.png (checkerboard).")
@click.option("--solver", type=click.Choice(["auto", "superlu", "pardiso", "amg"]), default="auto",
              show_default=True, help="Linear solver: auto = MKL PARDISO for large meshes if installed "
              "(pip install 'hyperbary[solvers]'), else SciPy's SuperLU; amg = multigrid + BiCGSTAB.")
def param(mesh, boundary, sides, radius, method, weights, t, vertices, output, png, solver):
    """Lay out a disk-like MESH (OBJ, OFF, PLY, STL) in the Poincare disk.

    Without MESH, a built-in curved disk surface is used.  Writes an OBJ with
    the original positions and the disk coordinates as `vt`, optionally the
    pictures, and prints the quality figures.  For a folder of meshes, see
    `hyperbary param-batch`.
    """
    import warnings

    from tqdm import tqdm

    from .meshio import read_mesh, validated_disk_mesh, write_obj
    from .param import TutteSolver, _quality, disk_surface

    if mesh and Path(mesh).is_dir():
        raise CliError(f"{mesh} is a folder; use: hyperbary param-batch {mesh} -o OUTDIR")
    stem = Path(mesh).stem if mesh else "surface"
    out, pngs = _param_outputs(output, png, mesh, stem)
    steps = ["read", "check", "weights + factor", "solve", "quality", "write OBJ"] + (["draw"] if pngs else [])
    with warnings.catch_warnings(record=True) as caught, \
            tqdm(total=len(steps), desc="param", file=sys.stderr, leave=False, disable=None) as bar:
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
        q = _quality(dm, UV, boundary=boundary, radius=radius, sides=sides)
        bar.update()
        step("write OBJ")
        write_obj(out, V, dm.F, UV)
        bar.update()
        written = [out]
        if pngs:
            step("draw")
            from .render import parameterization_figures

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


@cli.command("param-batch")
@click.argument("folder", type=click.Path(exists=True, file_okay=False))
@click.option("-o", "--outdir", required=True, type=click.Path(file_okay=False),
              help="Folder for STEM-hyperbolic.obj per mesh and summary.csv / summary.json.")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Dask scheduler to run on (e.g. tcp://host:8786; its workers need hyperbary and "
              "the same file system). Default: a LocalCluster on this machine.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Worker processes of the LocalCluster (default: min(CPUs, meshes)).")
@click.option("--boundary", type=click.Choice(["circle", "square", "polygon"]), default="circle",
              show_default=True, help="Target of the boundary loops.")
@click.option("--sides", type=int, default=None, help="Sides of --boundary polygon.")
@click.option("--radius", type=float, default=2.0, show_default=True,
              help="Hyperbolic radius of the circle (circumradius of the polygon).")
@click.option("--method", type=click.Choice(["klein", "poincare"]), default="klein", show_default=True)
@click.option("--weights", type=click.Choice(["mean_value", "paper", "uniform", "cotan"]),
              default="mean_value", show_default=True)
@click.option("-t", "t", type=float, default=1e-3, show_default=True, help="Parameter of --weights paper.")
@click.option("--solver", type=click.Choice(["auto", "superlu", "pardiso", "amg"]), default="auto",
              show_default=True, help="Linear solver (see hyperbary param --help).")
@click.option("--png", is_flag=True, help="Also write STEM-hyperbolic.png and STEM-hyperbolic-surface.png.")
def param_batch(folder, outdir, scheduler, workers, boundary, sides, radius, method, weights, t, solver, png):
    """Lay out every mesh (OBJ, OFF, PLY, STL) in FOLDER in the Poincare disk, as
    a batch on a Dask cluster, one task per mesh.

    Writes OUTDIR/STEM-hyperbolic.obj (positions and `vt`) for each mesh that
    is a disk, and OUTDIR/summary.csv and summary.json (mesh, vertices, faces,
    flipped, distortion medians, time, status, error), and prints the table.
    A mesh that fails (closed, several boundary loops, unreadable) is
    reported in the summary and does not stop the batch.

    Exit status: 0 if every mesh succeeded; 1 if some failed (the summary
    and the other results are still written); 2 for a usage error.
    """
    from .batch import mesh_paths, parameterize_batch, summary_table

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


def _demo_param(outdir):
    """Fig. 8: the built-in surface on a hyperbolic circle and a hyperbolic square."""
    from .param import disk_surface, parameterize
    from .render import parameterization_figures

    V, F = disk_surface(3000)
    from .param import boundary_loop

    loop = boundary_loop(F)
    paths = []
    for name in ("circle", "square"):
        UV = parameterize(V, F, boundary=name, method="klein")
        paths += parameterization_figures(V, F, UV, Path(outdir) / f"param-{name}.png",
                                          Path(outdir) / f"param-{name}-surface.png", boundary=loop,
                                          title=f"Fig. 8: hyperbolic {name} (Klein-Tutte)")
    return paths


# [param-commands]
# [deform-commands]
def _read_image(path):
    """An image file as an array: gray / gray+alpha / RGB / RGBA, uint8 or 16-bit gray."""
    import numpy as np
    from PIL import Image, UnidentifiedImageError

    path = Path(path)
    if not path.is_file():
        raise CliError(f"IMAGE {path}: no such file")
    try:
        with Image.open(path) as im:
            im.load()
            mode = im.mode
            if mode in ("1", "CMYK", "YCbCr", "LAB", "HSV"):
                im = im.convert("RGB")
            elif mode == "P":
                im = im.convert("RGBA" if "transparency" in im.info else "RGB")
            elif mode == "PA":
                im = im.convert("RGBA")
            elif mode.startswith("I;16"):
                return np.array(im).astype(np.uint16)
            elif mode == "I":
                a = np.array(im)
                if a.min() < 0 or a.max() > 65535:
                    raise CliError(f"IMAGE {path}: 32-bit integer pixels outside 0..65535 are not supported")
                return a.astype(np.uint16)
            return np.array(im)
    except UnidentifiedImageError:
        raise CliError(f"IMAGE {path}: not an image Pillow can read") from None


def _write_image(path, arr):
    import numpy as np
    from PIL import Image

    if arr.dtype == np.uint16 and arr.ndim == 3:
        raise CliError(f"output {path}: Pillow cannot write 16-bit images with several channels; "
                       f"use --outside keep for a 16-bit gray image")
    if arr.ndim == 3 and arr.shape[2] == 1:
        arr = arr[:, :, 0]
    Image.fromarray(arr).save(path)
    return path


def _load_cage(path, name, shape):
    """A cage from .json/.npy/.csv; JSON objects may say ``"units": "pixels"`` (col, row)."""
    import json

    from .deform import disk_from_pixels

    arr, _model = load_array(path, name)
    units = "disk"
    if Path(path).suffix.lower() == ".json":
        data = json.loads(Path(path).read_text())
        if isinstance(data, dict):
            units = data.get("units", "disk")
    if units not in ("disk", "pixels"):
        raise CliError(f"{name} {path}: 'units' must be 'disk' or 'pixels'; got {units!r}")
    return disk_from_pixels(arr, shape) if units == "pixels" else arr


def _gif_frame(arr, cage):
    """An 8-bit RGB preview of a warped image with its cage drawn."""
    import numpy as np
    from PIL import Image, ImageDraw

    from .deform import pixels_from_disk
    from .geodesics import geodesic_polyline

    a = arr if arr.ndim == 3 else arr[:, :, None]
    a = a.astype(np.float64) / (np.iinfo(a.dtype).max if np.issubdtype(a.dtype, np.integer) else 1.0)
    a = np.clip(a, 0.0, 1.0)                        # a preview: float images may hold any value
    if a.shape[2] in (2, 4):                        # composite on white
        alpha = a[:, :, -1:]
        a = a[:, :, :-1] * alpha + (1.0 - alpha)
    if a.shape[2] == 1:
        a = np.repeat(a, 3, axis=2)
    im = Image.fromarray(np.rint(a * 255).astype(np.uint8))
    n = len(cage)
    pts = np.concatenate([geodesic_polyline(cage[i], cage[(i + 1) % n], n=32) for i in range(n)])
    px = pixels_from_disk(pts, arr.shape)
    ImageDraw.Draw(im).line([tuple(p) for p in px] + [tuple(px[0])], fill=(200, 20, 60),
                            width=max(1, arr.shape[0] // 256))
    return im


@cli.command()
@click.argument("image", required=False, type=click.Path(dir_okay=False))
@click.option("--source", type=click.Path(dir_okay=False),
              help="Source cage P: .json (list of [x, y], or {\"points\": ..., \"units\": \"disk\"|\"pixels\"}), "
                   ".npy or .csv.")
@click.option("--target", type=click.Path(dir_okay=False), help="Target cage Q, same format and length.")
@click.option("--kind", type=click.Choice(["mean_value", "wachspress", "discrete_harmonic"]),
              default="mean_value", show_default=True, help="Coordinate family.")
@click.option("--model", type=click.Choice(["poincare", "hyperboloid"]), default="poincare", show_default=True,
              help="poincare: the paper's f; hyperboloid: the isometry-equivariant map through H^2.")
@click.option("--outside", type=click.Choice(["keep", "transparent"]), default="keep", show_default=True,
              help="Pixels outside the target cage keep their colour or become transparent.")
@click.option("--size", type=click.IntRange(min=16, max=4096), default=512, show_default=True,
              help="Side of the built-in picture (without IMAGE).")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="Output image (PNG).")
@click.option("--gif", type=click.Path(dir_okay=False), default=None,
              help="Also write an animation of the cage moving from P to Q.")
@click.option("--frames", type=click.IntRange(min=2, max=500), default=16, show_default=True,
              help="Frames of the --gif animation.")
@click.option("--tile", type=click.IntRange(min=16), default=None,
              help="Warp tile by tile (images too large for memory): IMAGE may be a .npy file (memory-mapped), "
                   "-o a .npy or .png file (written tile by tile).")
def deform(image, source, target, kind, model, outside, size, output, gif, frames, tile):
    """Deform IMAGE by the hyperbolic cage deformation taking --source to --target.

    The image is placed on the Poincare disk's bounding square [-1, 1]^2, y up.
    Without IMAGE, a built-in hyperbolic checkerboard with a face on it;
    without cages, the built-in Fig. 7-like octagons.  Cages are in disk
    coordinates unless their JSON file says "units": "pixels" ((col, row) of
    pixel centres, row 0 at the top).  --gif animates the cage along the
    geodesics from each p_i to q_i (an 8-bit preview, cage drawn).  --tile N
    warps N x N blocks at a time, reading only the input windows they need
    (e.g. hyperbary deform BIG.npy --tile 1024 -o OUT.npy).
    """
    import warnings

    import numpy as np

    from .deform import (NotInvertibleWarning, checkerboard_image, example_cages, interpolated_cages,
                         warp_image)

    out = check_output_path(output, image, source, target)
    gif_out = check_output_path(gif, image, source, target, output) if gif else None
    if gif_out is not None and gif_out.resolve() == out.resolve():
        raise CliError("--gif and -o name the same file")
    if (source is None) != (target is None):
        raise CliError("give both --source and --target, or neither (for the built-in cages)")
    if tile is not None:
        return _deform_tiled(image, source, target, kind, model, outside, size, out, gif, tile)
    img = _read_image(image) if image else checkerboard_image(size)
    if source is None:
        P, Q = example_cages()
    else:
        P, Q = _load_cage(source, "--source", img.shape), _load_cage(target, "--target", img.shape)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotInvertibleWarning)   # reported below
        warped, rep = warp_image(img, P, Q, kind=kind, model=model, outside=outside, full_output=True)
        _write_image(out, warped)
        click.echo(f"wrote {out} ({warped.shape[1]} x {warped.shape[0]}, {warped.dtype}): {rep.summary()}")
        if gif_out is not None:
            cages = interpolated_cages(P, Q, np.linspace(0.0, 1.0, frames))
            ims = [_gif_frame(warp_image(img, P, c, kind=kind, model=model, outside=outside), c) for c in cages]
            ims[0].save(gif_out, save_all=True, append_images=ims[1:] + [ims[-1]] * 4, duration=90, loop=0)
            click.echo(f"wrote {gif_out} ({frames} frames)")
    if rep.n_failed:
        click.echo(f"warning: {rep.n_failed} pixel(s) inside the target cage could not be inverted "
                   f"and were treated as outside", err=True)


def _deform_tiled(image, source, target, kind, model, outside, size, out, gif, tile):
    """``deform --tile``: warp_image_to_file, input read lazily, output written tile by tile."""
    import warnings

    import numpy as np

    from .deform import NotInvertibleWarning, checkerboard_image, example_cages, warp_image_to_file

    if gif:
        raise CliError("--gif needs the whole image in memory; leave out --tile")
    if out.suffix.lower() not in (".npy", ".png"):
        raise CliError(f"output {out}: with --tile, write .npy or .png")
    if image is None:
        src = checkerboard_image(size)
        shape = src.shape
    elif Path(image).suffix.lower() == ".npy":
        if not Path(image).is_file():
            raise CliError(f"IMAGE {image}: no such file")
        src = image
        try:
            shape = np.load(image, mmap_mode="r").shape
        except ValueError as e:
            raise CliError(f"IMAGE {image}: not a .npy array ({e})") from None
    else:
        src = _read_image(image)
        shape = src.shape
    if source is None:
        P, Q = example_cages()
    else:
        P, Q = _load_cage(source, "--source", shape), _load_cage(target, "--target", shape)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotInvertibleWarning)   # reported below
        try:
            _, rep = warp_image_to_file(src, out, P, Q, kind=kind, model=model, outside=outside, tile=tile,
                                        full_output=True)
        except ValueError as e:
            raise CliError(str(e)) from None
    click.echo(f"wrote {out} ({shape[1]} x {shape[0]}, tiles of {tile}): {rep['inverted']} pixel(s) inverted, "
               f"{rep['not_invertible']} not invertible, {rep['outside']} outside; largest input window "
               f"{rep['max_window'][0]} x {rep['max_window'][1]}")
    if rep["not_invertible"]:
        click.echo(f"warning: {rep['not_invertible']} pixel(s) inside the target cage could not be inverted "
                   f"and were treated as outside", err=True)


# [morph-commands]
#: The built-in curves of ``hyperbary morph``: two glyphs of the bundled DejaVu Sans font.
MORPH_DEFAULT_GLYPHS = ("G", "Q")


def _morph_setup(source, target, model, vertices):
    """Source and target (read or built in), resampled, aligned; and a cage around them."""
    from .morph import align_curves, enclosing_cage, glyph_curve, read_curve, resample_curve

    if (source is None) != (target is None):
        raise CliError("give both --source and --target, or neither (for the built-in curves)")
    if source is None:
        c0 = glyph_curve(MORPH_DEFAULT_GLYPHS[0], vertices, radius=0.45, model=model)
        c1 = glyph_curve(MORPH_DEFAULT_GLYPHS[1], vertices, radius=0.45, model=model)
    else:
        c0 = resample_curve(read_curve(source, model=model)[0], vertices, model=model)
        c1 = resample_curve(read_curve(target, model=model)[0], vertices, model=model)
    c0, c1 = align_curves(c0, c1, model=model, orientation="same")
    return c0, c1, enclosing_cage([c0, c1], sides=10, model=model)


@cli.command()
@click.option("--source", type=click.Path(dir_okay=False),
              help='Source curve: JSON {"model": "poincare"|"hyperboloid", "points": [[...], ...]}.')
@click.option("--target", type=click.Path(dir_okay=False), help="Target curve, same format.")
@click.option("--method", type=click.Choice(["paper", "intrinsic"]), default="paper", show_default=True,
              help="paper: interpolate coordinates w.r.t. the cage; intrinsic: interpolate edge lengths "
                   "and turning angles (fewer self-intersections).")
@click.option("--model", type=click.Choice(["poincare", "hyperboloid"]), default="poincare", show_default=True,
              help="Model in which the morph is computed (poincare: linear, hyperboloid: sinh weights).")
@click.option("--kind", type=click.Choice(["mean_value", "wachspress", "discrete_harmonic"]),
              default="mean_value", show_default=True, help="Coordinate family of the paper's method.")
@click.option("--frames", type=click.IntRange(min=2, max=2000), default=48, show_default=True)
@click.option("--vertices", type=click.IntRange(min=8, max=5000), default=300, show_default=True,
              help="Both curves are resampled to this many points by hyperbolic arc length.")
@click.option("--fps", type=click.IntRange(min=1, max=100), default=20, show_default=True)
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="Animation: .gif, or .mp4 (needs imageio-ffmpeg).")
def morph(source, target, method, model, kind, frames, vertices, fps, output):
    """Animate a morph between two closed curves (Section 7.3), drawing the cage.

    Without --source/--target, morphs two built-in glyph outlines.  Curves are
    resampled by hyperbolic arc length and aligned (cyclic shift, same
    orientation); frames that cross themselves are drawn in red and counted.
    """
    import numpy as np

    from . import render
    from .morph import morph_curves, self_intersecting_frames

    out = check_output_path(output, source, target)
    render.check_animation_path(out)
    c0, c1, cage = _morph_setup(source, target, model, vertices)
    t = np.linspace(0.0, 1.0, frames)
    F = morph_curves(c0, c1, cage, t, model=model, kind=kind, method=method)
    flags = self_intersecting_frames(F, model=model)
    render.morph_animation(F, cage, out, model=model, flags=flags, fps=fps, title=f"{method} morph ({model})")
    click.echo(f"wrote {out}: {frames} frames of {vertices} points, {int(flags.sum())} self-intersecting "
               f"({method}, {model})")


# [tiling-commands]
def _tiling_motifs(tiling, n=120):
    """Built-in motifs of the tiling animation: a star and a glyph inside the central tile."""
    import numpy as np

    from .morph import align_curves, glyph_curve, star_curve

    r = np.tanh(0.5 * tiling.inradius())          # Poincare inradius of the central tile
    a = star_curve(n, arms=tiling.p, inner=0.3 * r, outer=0.8 * r, rotation=np.pi / tiling.p)
    b = glyph_curve("S", n, radius=0.75 * r)
    return align_curves(a, b, orientation="same")


@cli.command()
@click.option("--p", "p", type=int, default=7, show_default=True, help="Sides of each tile.")
@click.option("--q", "q", type=int, default=3, show_default=True, help="Tiles at each vertex; (p-2)(q-2) > 4.")
@click.option("--depth", type=int, default=3, show_default=True, help="Layers around the central tile.")
@click.option("--method", type=click.Choice(["paper", "intrinsic"]), default="paper", show_default=True,
              help="How the motif morphs inside the central tile.")
@click.option("--frames", type=click.IntRange(min=2, max=1000), default=32, show_default=True)
@click.option("--fps", type=click.IntRange(min=1, max=100), default=16, show_default=True)
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="Animation (.gif, .mp4 with imageio-ffmpeg) or a still frame (.png).")
def tiling(p, q, depth, method, frames, fps, output):
    """Animate the regular {p,q} tiling of the disk with a morphing motif in every tile (Fig. 4).

    The motif's hyperboloid coordinates with respect to the central tile are
    carried into every tile by reconstruction; the animation goes from a star
    to a glyph and back.
    """
    import numpy as np

    from . import render
    from .tiling import animated_tiling, regular_tiling

    out = check_output_path(output)
    still = out.suffix.lower() == ".png"
    if not still:
        render.check_animation_path(out)
    T = regular_tiling(p, q, depth)
    a, b = _tiling_motifs(T)
    title = f"{{{p},{q}}} tiling, depth {depth}"
    if still:
        M = animated_tiling(a, b, T, [0.5], method=method)[0]
        render.save_figure(render.tiling_figure(T, M, title=title), out)
        click.echo(f"wrote {out}: {len(T)} tiles")
        return
    half = np.linspace(0.0, 1.0, (frames + 1) // 2 + 1)
    t = np.concatenate([half, half[-2:0:-1]])[:frames] if frames > 2 else half[[0, -1]]
    F = animated_tiling(a, b, T, t, method=method)
    render.tiling_animation(T, F, out, fps=fps, title=title)
    click.echo(f"wrote {out}: {len(T)} tiles, {len(t)} frames")




#: Parts of ``hyperbary demo``: (name, function(outdir) -> list of written paths).
DEMO_PARTS = []
def _demo_core(outdir):
    from . import render

    paths = []
    for kind in ("mean_value", "wachspress", "discrete_harmonic"):
        fig = render.coordinate_field_figure(render.DEMO_PENTAGON, kind)
        paths.append(render.save_figure(fig, Path(outdir) / f"coordinates-{kind.replace('_', '-')}.png"))
    paths.append(render.save_figure(render.models_figure(render.DEMO_PENTAGON), Path(outdir) / "models.png"))
    return paths


DEMO_PARTS.append(("coordinates", _demo_core))
# [core-demo]
DEMO_PARTS.append(("parameterization", _demo_param))
# [param-demo]
# [deform-demo]
def _demo_deform(outdir):
    from . import render
    from .deform import checkerboard_image, example_cages, warp_image

    img = checkerboard_image(400)
    P, Q = example_cages()
    warped = [warp_image(img, P, Q, model=m) for m in ("poincare", "hyperboloid")]
    fig = render.deformation_figure(img, warped, P, Q, titles=[
        "before: source cage P", "after: the paper's f (Poincare)", "after: f through H^2 (hyperboloid)"])
    return [render.save_figure(fig, Path(outdir) / "deformation.png")]


DEMO_PARTS.append(("deformation", _demo_deform))
# [morph-demo]
def _demo_morph(outdir):
    import numpy as np

    from . import render
    from .morph import morph_curves, self_intersecting_frames

    c0, c1, cage = _morph_setup(None, None, "poincare", 300)
    t = np.linspace(0.0, 1.0, 7)
    strips = {}
    for method in ("paper", "intrinsic"):
        F = morph_curves(c0, c1, cage, t, method=method)
        strips[method] = (F, self_intersecting_frames(F))
    fig = render.morph_strip_figure(strips, cage, t, title="morphing in the Poincare disk (red: crosses itself)")
    return [render.save_figure(fig, Path(outdir) / "morphing.png")]


DEMO_PARTS.append(("morphing", _demo_morph))
# [tiling-demo]
def _demo_tiling(outdir):
    from . import render
    from .tiling import animated_tiling, regular_tiling

    T = regular_tiling(7, 3, 3)
    a, b = _tiling_motifs(T)
    M = animated_tiling(a, b, T, [0.5])[0]
    fig = render.tiling_figure(T, M, title="{7,3} tiling, motif halfway between a star and an S")
    return [render.save_figure(fig, Path(outdir) / "tiling.png")]


DEMO_PARTS.append(("tiling", _demo_tiling))


@cli.command()
@click.option("-o", "--outdir", default="hyperbary-demo", show_default=True,
              type=click.Path(file_okay=False), help="Folder for the figures.")
def demo(outdir):
    """Write the demonstration figures, on built-in defaults, to OUTDIR."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    for name, fn in DEMO_PARTS:
        click.echo(f"[{name}]", err=True)
        for path in fn(out):
            click.echo(str(path))


def main(argv=None):
    """Entry point of the console script."""
    try:
        cli.main(args=argv, prog_name="hyperbary", standalone_mode=True)
    except SystemExit as exc:  # click's normal exit path
        code = exc.code
        if code not in (0, None):
            sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    main()
