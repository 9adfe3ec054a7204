"""The command line: outputs, formats, one-line errors, no overwritten inputs."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

import hyperbary as hb
from hyperbary.cli import cli

SQUARE = [[0.5, 0.0], [0.0, 0.5], [-0.5, 0.0], [0.0, -0.5]]


@pytest.fixture
def files(tmp_path, rng):
    pts = rng.uniform(-0.2, 0.2, (6, 2))
    np.save(tmp_path / "pts.npy", pts)
    np.savetxt(tmp_path / "poly.csv", SQUARE, delimiter=",")
    (tmp_path / "poly.json").write_text(json.dumps({"model": "poincare", "points": SQUARE}))
    return tmp_path, pts


def run(*args):
    return CliRunner().invoke(cli, list(map(str, args)))


@pytest.mark.parametrize("suffix", [".npy", ".csv", ".json"])
def test_coords_writes_every_format(files, suffix):
    d, pts = files
    out = d / f"c{suffix}"
    res = run("coords", d / "pts.npy", d / "poly.json", "--kind", "wachspress", "-o", out)
    assert res.exit_code == 0, res.output
    if suffix == ".npy":
        got = np.load(out)
    elif suffix == ".csv":
        got = np.loadtxt(out, delimiter=",")
    else:
        got = np.array(json.loads(out.read_text())["values"])
    np.testing.assert_allclose(got, hb.wachspress_coordinates(pts, SQUARE), atol=1e-15)


def test_coords_hyperboloid_model(files):
    d, pts = files
    np.savetxt(d / "h.csv", hb.convert(pts, "poincare", "hyperboloid"), delimiter=",")
    np.savetxt(d / "hp.csv", hb.convert(np.array(SQUARE), "poincare", "hyperboloid"), delimiter=",")
    res = run("coords", d / "h.csv", d / "hp.csv", "--model", "hyperboloid", "-o", d / "c.npy")
    assert res.exit_code == 0, res.output
    lam = np.load(d / "c.npy")
    np.testing.assert_allclose(lam @ hb.convert(np.array(SQUARE), "poincare", "hyperboloid"),
                               hb.convert(pts, "poincare", "hyperboloid"), atol=1e-12)


@pytest.mark.parametrize("args, message", [
    (["coords", "{d}/pts.npy", "{d}/bad.csv", "-o", "{d}/x.npy"], "inside the unit disk"),
    (["coords", "{d}/pts.npy", "{d}/poly.csv", "-o", "{d}/poly.csv"], "refusing to overwrite"),
    (["coords", "{d}/missing.npy", "{d}/poly.csv", "-o", "{d}/x.npy"], "no such file"),
    (["coords", "{d}/pts.npy", "{d}/poly.csv", "-o", "{d}/x.txt"], "unsupported file type"),
    (["coords", "{d}/pts.npy", "{d}/poly.json", "--model", "klein", "-o", "{d}/x.npy"], "disagrees"),
    (["coords", "{d}/pts.npy", "{d}/garbage.json", "-o", "{d}/x.npy"], "cannot read"),
])
def test_errors_are_one_line_and_nonzero(files, args, message):
    d, _ = files
    np.savetxt(d / "bad.csv", [[1.5, 0.0], [0.0, 0.5], [-0.5, 0.0]], delimiter=",")
    (d / "garbage.json").write_text("{not json")
    before = (d / "poly.csv").read_bytes()
    res = run(*[a.format(d=d) for a in args])
    assert res.exit_code != 0
    assert message in res.output
    assert "Traceback" not in res.output
    assert len(res.output.strip().splitlines()) == 1
    assert (d / "poly.csv").read_bytes() == before


def test_help_everywhere():
    for cmd in ([], ["coords"], ["demo"]):
        res = run(*cmd, "--help")
        assert res.exit_code == 0 and "Usage" in res.output


def test_console_script_exits_nonzero_without_traceback(files):
    import subprocess
    import sys
    d, _ = files
    for module in ("hyperbary", "hyperbary.cli"):         # python -m hyperbary, as the console script
        p = subprocess.run([sys.executable, "-m", module, "coords", str(d / "nope.npy"), str(d / "poly.csv"),
                            "-o", str(d / "o.npy")], capture_output=True, text=True)
        assert p.returncode == 2 and "Traceback" not in p.stderr and "no such file" in p.stderr
