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


# [core-commands]
# [param-commands]
# [deform-commands]
# [morph-commands]
# [tiling-commands]


#: Parts of ``hyperbary demo``: (name, function(outdir) -> list of written paths).
DEMO_PARTS = []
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
