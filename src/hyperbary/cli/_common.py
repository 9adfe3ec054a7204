"""What every command shares: the one-line error, output paths that never
overwrite an input, the point reader, and options whose choices come from the
library's own constants."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import click

from ..coordinates import KINDS
from ..io import output_transaction, read_points, same_file

__all__ = ["CliError", "HyperbaryGroup", "check_output_path", "load_points", "kind_option", "picture_pair",
           "progress", "refuse_ignored"]


class CliError(click.ClickException):
    """An error to report in one line (exit status 2)."""

    exit_code = 2


class HyperbaryGroup(click.Group):
    """A click group that turns the library's errors into one line, never a traceback.

    Every command runs in one :func:`hyperbary.io.output_transaction`: its
    outputs are written to temporary files and renamed into place only when
    the whole command succeeded, so a failing command leaves every existing
    file as it was.  Usage errors are one line too.
    """

    def invoke(self, ctx):
        try:
            done = None
            with output_transaction():
                try:
                    return super().invoke(ctx)
                except click.exceptions.Exit as exc:   # a chosen exit status (some items failed): keep
                    done = exc
            raise done
        except (click.ClickException, click.exceptions.Exit, click.Abort):
            raise
        except (ValueError, TypeError, OSError, KeyError, RuntimeError, ImportError) as exc:
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise CliError(msg) from None

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode, **extra)
        try:
            # non-standalone click returns ctx.exit()'s status instead of raising it
            rv = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except click.UsageError as exc:
            where = exc.ctx.command_path if exc.ctx is not None else (prog_name or "hyperbary")
            msg = " ".join(exc.format_message().split())
            click.echo(f"Error: {msg} (see {where} --help)", err=True)
            sys.exit(exc.exit_code)
        except click.ClickException as exc:
            exc.show()
            sys.exit(exc.exit_code)
        except click.exceptions.Exit as exc:
            sys.exit(exc.exit_code)
        except (click.Abort, EOFError, KeyboardInterrupt):
            click.echo("Aborted!", err=True)
            sys.exit(1)
        sys.exit(rv if isinstance(rv, int) and not isinstance(rv, bool) else 0)


def _same_file(a, b):
    return same_file(a, b)         # hard links and symlinks too, not just equal paths


def check_output_path(out, *inputs):
    """Refuse an output path that is one of the input files (or a folder); create its folder.

    Inputs are compared with ``os.path.samefile`` (a hard link or symlink to
    an input is that input) and by resolved path (an input that does not
    exist yet cannot be overwritten either)."""
    out = Path(out)
    for inp in inputs:
        if inp is None:
            continue
        if (out.exists() and _same_file(out, inp)) or out.resolve() == Path(inp).resolve():
            raise CliError(f"output {out} is an input file; refusing to overwrite it")
    if out.is_dir():
        raise CliError(f"output {out} is a folder; give a file name")
    parent = out.parent
    if parent.exists() and not parent.is_dir():
        raise CliError(f"output {out}: {parent} is a file, not a folder")
    if not parent.exists():
        for up in parent.parents:
            if up.exists():
                if not up.is_dir():
                    raise CliError(f"output {out}: {up} is a file, not a folder")
                break
        parent.mkdir(parents=True, exist_ok=True)       # an empty folder: nothing is lost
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
