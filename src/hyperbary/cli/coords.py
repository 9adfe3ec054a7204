"""``hyperbary coords``: barycentric coordinates of points w.r.t. a polygon."""

from __future__ import annotations

import sys
from pathlib import Path

import click
import numpy as np

from ..coordinates import barycentric_coordinates
from ..data import DEMO_PENTAGON
from ..io import POINT_SUFFIXES, write_points
from ..models import MODELS, SPHERE_MODEL
from ._common import CliError, check_output_path, kind_option, load_points

#: Models in which coordinates exist (the half-plane has none: see coordinates.py), and the sphere.
COORDINATE_MODELS = tuple(m for m in MODELS if m != "halfplane") + (SPHERE_MODEL,)

#: Points per side of the built-in grid of ``hyperbary coords``.
BUILTIN_GRID = 5


def gnomonic_lift(k):
    """Points ``(..., 2)`` of the north pole's gnomonic chart as unit vectors ``(..., 3)``
    (great circles are the chart's lines, so polygons stay geodesic polygons)."""
    k = np.asarray(k, dtype=float)
    v = np.concatenate([k, np.ones(k.shape[:-1] + (1,))], axis=-1)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@click.command()
@click.argument("points", required=False, type=click.Path(dir_okay=False))
@click.argument("polygon", required=False, type=click.Path(dir_okay=False))
@kind_option()
@click.option("--model", type=click.Choice(COORDINATE_MODELS), default=None,
              help="Model of the inputs (default: the JSON files' 'model', else poincare).")
@click.option("-o", "--output", default=None, type=click.Path(dir_okay=False, allow_dash=True),
              help="Output file: .npy, .csv or .json; '-' prints CSV to the terminal "
                   "(default: STEM-coordinates.npy in the current folder).")
def coords(points, polygon, kind, model, output):
    """Barycentric coordinates of POINTS with respect to POLYGON.

    POINTS (m, d) and POLYGON (n, d) are .npy, .csv (a header line is
    skipped) or .json files (a list of points, or {"points": ..., "model":
    ...}); the (m, n) coordinates are written to OUTPUT in the format of its
    suffix, or printed as CSV with -o -.  With --model sphere, points are
    unit vectors (n, 3) and the polygon lies in an open hemisphere.  Without
    POINTS and POLYGON, the demo's pentagon and a 5 x 5 grid of points inside
    the disk (on the sphere: both seen through the gnomonic chart of the
    north pole, the point (x, y) being the unit vector along (x, y, 1)).
    """
    if (points is None) != (polygon is None):
        raise CliError("give both POINTS and POLYGON, or neither (for the built-in pentagon and grid)")
    to_terminal = output == "-"
    if not to_terminal:
        stem = Path(points).stem if points else "builtin"
        out = check_output_path(output if output is not None else f"{stem}-coordinates.npy", points, polygon)
        if out.suffix.lower() not in POINT_SUFFIXES:
            raise CliError(f"output {out}: unsupported file type {out.suffix!r}; expected one of "
                           f"{', '.join(POINT_SUFFIXES)}")
    if points is None:
        g = np.linspace(-0.5, 0.5, BUILTIN_GRID)
        X, mx = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2), {}
        P, mp = DEMO_PENTAGON, {}
        if model == SPHERE_MODEL:
            X, P = gnomonic_lift(X), gnomonic_lift(P)
    else:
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
    if to_terminal:
        np.savetxt(sys.stdout, np.atleast_2d(C).reshape(-1, C.shape[-1]), delimiter=",", fmt="%.17g")
        return
    write_points(out, C, key="values", kind=kind, model=model)
    click.echo(f"wrote {out}: {C.shape[0] if C.ndim > 1 else 1} x {C.shape[-1]} {kind} coordinates ({model})")
