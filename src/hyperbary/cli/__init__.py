"""The ``hyperbary`` command line: one module per command.

Every error becomes one line on stderr and a non-zero exit status, never a
traceback; no command overwrites one of its input files.
"""

from __future__ import annotations

import sys

import click

from ._common import CliError, HyperbaryGroup
from .coords import coords
from .deform import deform
from .demo import DEMO_PARTS, demo
from .morph import morph
from .param import param, param_batch
from .studio import studio
from .tiling import tiling
from .uniformize import uniformize_command

__all__ = ["main", "cli", "CliError", "DEMO_PARTS"]


@click.group(cls=HyperbaryGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="hyperbary")
def cli():
    """hyperbary: hyperbolic barycentric coordinates and their applications."""


for _command in (coords, param, param_batch, uniformize_command, deform, morph, tiling, demo, studio):
    cli.add_command(_command)


def main(argv=None):
    """Entry point of the console script (and of ``python -m hyperbary``)."""
    try:
        cli.main(args=argv, prog_name="hyperbary", standalone_mode=True)
    except SystemExit as exc:  # click's normal exit path
        code = exc.code
        if code not in (0, None):
            sys.exit(code)
