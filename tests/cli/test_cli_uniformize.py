"""``hyperbary uniformize``: OBJ with a vt per corner, the group as JSON, pictures, one-line refusals."""

import json

import numpy as np
from click.testing import CliRunner
from PIL import Image

from hyperbary.cli import cli
from hyperbary.io.meshes import read_mesh, write_obj
from hyperbary.surface import uniformize
from hyperbary.surface.examples import disk, torus


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def obj_tables(path):
    lines = path.read_text().splitlines()
    vt = np.array([ln.split()[1:] for ln in lines if ln.startswith("vt ")], dtype=float)
    f = np.array([[c.split("/") for c in ln.split()[1:]] for ln in lines if ln.startswith("f ")], dtype=int)
    return vt, f[..., 0] - 1, f[..., 1] - 1


def test_pair_of_pants_end_to_end(data_dir, tmp_path):
    mesh = data_dir / "halftunnel.off"
    out = tmp_path / "pants.obj"
    r = run("uniformize", mesh, "-o", out, "--png", tmp_path / "pants.png", "--cover-depth", "1")
    assert r.exit_code == 0, r.output
    assert "area" in r.output and "= -2 pi chi" in r.output and "flipped triangles    0" in r.output
    V, F = read_mesh(mesh)
    U = uniformize(V, F)
    vt, fv, ft = obj_tables(out)
    # the OBJ holds the layout exactly: positions, faces and one vt per corner of the domain
    np.testing.assert_array_equal(read_mesh(out)[0], V)
    np.testing.assert_array_equal(fv, U.faces)
    np.testing.assert_array_equal(vt, U.uv)
    np.testing.assert_array_equal(ft, U.faces_uv)
    assert len(vt) > len(V)                             # seams: corners of one vertex on both sides of a cut
    group = json.loads((tmp_path / "pants.json").read_text())
    np.testing.assert_allclose(np.array(group["generators"]), U.generators, rtol=0, atol=1e-9 * np.abs(U.generators).max())
    assert group["euler_characteristic"] == -1 and group["boundary_loops"] == 3
    for png in ("pants.png", "pants-surface.png"):
        a = np.asarray(Image.open(tmp_path / png).convert("L"), dtype=float)
        assert min(a.shape) > 300 and a.std() > 10


def test_builtin_surface_runs_without_input(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = run("uniformize")
    assert r.exit_code == 0, r.output
    assert "closed, genus 2" in r.output and "prod [a_i, b_i] = I" in r.output
    assert (tmp_path / "genus2-uniformized.obj").is_file() and (tmp_path / "genus2-uniformized.json").is_file()


def test_refusals_are_one_line_and_write_nothing(tmp_path):
    write_obj(tmp_path / "torus.obj", *torus())
    write_obj(tmp_path / "disk.obj", *disk())
    for name, match in [("torus.obj", "torus"), ("disk.obj", "parameterize")]:
        out = tmp_path / f"{name}.out.obj"
        r = run("uniformize", tmp_path / name, "-o", out)
        assert r.exit_code == 2 and match in r.output, r.output
        assert len(r.output.strip().splitlines()) == 1 and "Traceback" not in r.output
        assert not out.exists()
    r = run("uniformize", tmp_path / "torus.obj", "-o", tmp_path / "torus.obj")
    assert r.exit_code == 2 and "refusing to overwrite" in r.output
