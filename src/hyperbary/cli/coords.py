"""``hyperbary coords``: barycentric coordinates of points w.r.t. a polygon."""

from __future__ import annotations

import click

from ..coordinates import barycentric_coordinates
from ..io import POINT_SUFFIXES, write_points
from ..models import MODELS
from ._common import CliError, check_output_path, kind_option, load_points

#: Models in which coordinates exist (the half-plane has none: see coordinates.py).
COORDINATE_MODELS = tuple(m for m in MODELS if m != "halfplane")


@click.command()
@click.argument("points", type=click.Path(dir_okay=False))
@click.argument("polygon", type=click.Path(dir_okay=False))
@kind_option()
@click.option("--model", type=click.Choice(COORDINATE_MODELS), default=None,
              help="Model of the inputs (default: the JSON files' 'model', else poincare).")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="Output file: .npy, .csv or .json.")
def coords(points, polygon, kind, model, output):
    """Barycentric coordinates of POINTS with respect to POLYGON.

    POINTS (m, d) and POLYGON (n, d) are .npy, .csv or .json files; the
    (m, n) coordinates are written to OUTPUT in the format of its suffix.
    """
    out = check_output_path(output, points, polygon)
    if out.suffix.lower() not in POINT_SUFFIXES:
        raise CliError(f"output {out}: unsupported file type {out.suffix!r}; expected one of {', '.join(POINT_SUFFIXES)}")
    X, mx = load_points(points, "POINTS")
    P, mp = load_points(polygon, "POLYGON")
    given = {m.get("model") for m in (mx, mp) if m.get("model") is not None}
    if model is None:
        if len(given) > 1:
            raise CliError(f"POINTS and POLYGON name different models ({', '.join(sorted(given))}); pass --model")
        model = given.pop() if given else "poincare"
    elif given - {model}:
        raise CliError(f"--model {model} disagrees with the model named in the input files ({', '.join(given)})")
    C = barycentric_coordinates(X, P, kind=kind, model=model)
    write_points(out, C, key="values", kind=kind, model=model)
    click.echo(f"wrote {out}: {C.shape[0] if C.ndim > 1 else 1} x {C.shape[-1]} {kind} coordinates ({model})")
