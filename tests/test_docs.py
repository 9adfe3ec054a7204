"""The documentation builds without a warning (``sphinx-build -W``), gallery included.

Needs the ``[docs]`` extra; skipped, with the reason, without it.  The build runs the
gallery's examples, so it also checks that each still runs and draws its figures.
"""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
NEEDED = ("sphinx", "pydata_sphinx_theme", "numpydoc", "sphinx_gallery", "sphinx_click", "mpmath")

#: Generous: the build takes about a minute on two cores (the examples run in it).
BUILD_TIMEOUT_S = 900


def _missing():
    return [m for m in NEEDED if importlib.util.find_spec(m) is None]


@pytest.mark.skipif(bool(_missing()), reason=f"needs the [docs] extra (missing: {', '.join(_missing())})")
def test_docs_build_without_warnings(tmp_path):
    out = tmp_path / "html"
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=os.pathsep.join(
        [str(ROOT / "src")] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    proc = subprocess.run(
        # run_stale_examples: every example runs, even one unchanged since a local build
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q", "-d", str(tmp_path / "doctrees"),
         "-D", "sphinx_gallery_conf.run_stale_examples=True",
         str(DOCS), str(out)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=BUILD_TIMEOUT_S)
    assert proc.returncode == 0, proc.stderr[-4000:]
    # every public name has its page, and the CLI page lists every option of every command
    import click

    import hyperbary
    import hyperbary.plot
    from hyperbary.cli import cli

    generated = out / "api" / "generated"
    for module in (hyperbary, hyperbary.plot):
        for name in module.__all__:
            assert (generated / f"{module.__name__}.{name}.html").is_file(), name
    cli_page = (out / "cli.html").read_text()
    for name, command in cli.commands.items():
        assert f'id="hyperbary-{name}"' in cli_page, name
        for param in command.params:
            if isinstance(param, click.Option):
                for opt in param.opts:       # sphinx-click's anchor of each option
                    assert f'id="cmdoption-hyperbary-{name}-{opt.lstrip("-")}"' in cli_page, (name, opt)
    examples = sorted((DOCS / "examples").glob("plot_*.py"))
    assert len(examples) >= 11
    for ex in examples:
        assert (out / "auto_examples" / f"{ex.stem}.html").is_file(), ex.name
