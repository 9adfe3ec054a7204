"""``hyperbary studio`` without its extra: one line naming it, exit status 2 (the server's tests: tests/studio)."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("missing", ["starlette", "uvicorn"])
def test_missing_extra_is_one_line(missing):
    code = (f"import sys; sys.modules[{missing!r}] = None\n"
            "from hyperbary.cli import main\n"
            "main(['studio', '--no-browser', '--port', '0'])\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       env={"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"})
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and f"needs {missing}" in lines[0] and "hyperbary[studio]" in lines[0], r.stderr


def test_help_lists_the_options():
    from click.testing import CliRunner

    from hyperbary.cli import cli

    out = CliRunner().invoke(cli, ["studio", "--help"]).output
    for opt in ("--port", "--host", "--no-browser", "IMAGE"):
        assert opt in out
