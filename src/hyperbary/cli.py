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
# [param-commands]
# [deform-commands]
# [morph-commands]
# [tiling-commands]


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
# [param-demo]
# [deform-demo]
# [morph-demo]
# [tiling-demo]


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
