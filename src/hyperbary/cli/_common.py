"""What every command shares: the one-line error, output paths that never
overwrite an input, the point reader, and options whose choices come from the
library's own constants."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import click

from ..coordinates import KINDS
from ..io import read_points

__all__ = ["CliError", "HyperbaryGroup", "check_output_path", "load_points", "kind_option", "picture_pair",
           "progress", "refuse_ignored"]


class CliError(click.ClickException):
    """An error to report in one line (exit status 2)."""

    exit_code = 2


class HyperbaryGroup(click.Group):
    """A click group that turns the library's errors into one line, never a traceback."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except (click.ClickException, click.exceptions.Exit, click.Abort):
            raise
        except (ValueError, TypeError, OSError, KeyError, RuntimeError, ImportError) as exc:
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise CliError(msg) from None


def _same_file(a, b):
    try:
        return os.path.samefile(a, b)      # hard links and symlinks too, not just equal paths
    except OSError:
        return False


def check_output_path(out, *inputs):
    """Refuse an output path that is one of the input files; create its folder."""
    out = Path(out)
    for inp in inputs:
        if inp is not None and out.exists() and _same_file(out, inp):
            raise CliError(f"output {out} is an input file; refusing to overwrite it")
    if out.parent and not out.parent.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
    return out


def picture_pair(png, *inputs):
    """``--png OUT``: the checked paths ``OUT.png`` (the picture in the disk) and
    ``OUT-surface.png`` (the 3-D surface); None without ``--png``."""
    if png is None:
        return None
    png = Path(png)
    base = png.with_suffix("") if png.suffix.lower() == ".png" else png
    return (check_output_path(base.with_name(base.name + ".png"), *inputs),
            check_output_path(base.with_name(base.name + "-surface.png"), *inputs))


def refuse_ignored(condition, option, reason):
    """Refuse an option the user gave (on the command line) that would have no effect."""
    ctx = click.get_current_context()
    source = ctx.get_parameter_source(option)
    if condition and source is click.core.ParameterSource.COMMANDLINE:
        name = next(p for p in ctx.command.params if p.name == option).opts[0]
        raise CliError(f"{name} has no effect {reason}; leave it out")


def load_points(path, name):
    """Points of a ``.npy``/``.csv``/``.json`` file, and the JSON object's other entries."""
    try:
        return read_points(path, name)
    except ValueError as exc:
        raise CliError(str(exc).splitlines()[0]) from None


def kind_option(help="Coordinate family."):
    """``--kind``, with the library's families as choices."""
    return click.option("--kind", type=click.Choice(KINDS), default=KINDS[0], show_default=True, help=help)


def progress(total, desc):
    """A tqdm bar on a terminal's stderr; silent in logs and pipes."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, file=sys.stderr, leave=False, disable=None)
