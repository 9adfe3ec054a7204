"""``hyperbary uniformize``: OBJ with a vt per corner, the group as JSON, pictures, one-line refusals."""

import json

import numpy as np
from click.testing import CliRunner
from PIL import Image

from hyperbary.cli import cli
from hyperbary.io.meshes import read_mesh, write_obj
from hyperbary.surface import uniformize
from hyperbary.surface.cylinder import round_annulus, round_annulus_modulus, uniformize_annulus
from hyperbary.surface.examples import annulus, disk, mobius_strip, sphere, torus
from hyperbary.surface.flat import torus_of_revolution, torus_of_revolution_modulus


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


def test_sphere_end_to_end(tmp_path):
    V, F = sphere(300)
    V = V * [1.0, 1.5, 0.7]                     # an ellipsoid: not already round
    write_obj(tmp_path / "egg.obj", V, F)
    out = tmp_path / "egg-s.obj"
    r = run("uniformize", tmp_path / "egg.obj", "-o", out, "--png", tmp_path / "egg.png")
    assert r.exit_code == 0, r.output
    assert "geometry spherical" in r.output and "= 4 pi to" in r.output
    assert "flipped triangles    0 of F" in r.output and "Newton iterations" in r.output
    vt, fv, ft = obj_tables(out)
    assert vt.shape == (len(V), 2) and np.array_equal(fv, F) and np.array_equal(ft, F)
    assert vt.min() >= 0 and vt.max() <= 1
    js = json.loads(out.with_suffix(".json").read_text())
    P = np.array(js["positions"])
    assert js["geometry"] == "spherical" and np.abs(np.linalg.norm(P, axis=1) - 1).max() < 1e-12
    # vt is (longitude, latitude) of the positions, scaled to [0, 1]
    np.testing.assert_allclose(np.sin(np.pi * (vt[:, 1] - 0.5)), P[:, 2], atol=1e-12)
    np.testing.assert_allclose(np.angle(P[:, 0] + 1j * P[:, 1]), 2 * np.pi * vt[:, 0] - np.pi, atol=1e-9)
    assert Image.open(tmp_path / "egg.png").size[0] > 300
    assert not (tmp_path / "egg-surface.png").exists()


def test_torus_end_to_end(tmp_path):
    V, F = torus_of_revolution(48, 20, 1.0, 0.4)
    write_obj(tmp_path / "donut.obj", V, F)
    out = tmp_path / "donut-u.obj"
    r = run("uniformize", tmp_path / "donut.obj", "-o", out, "--png", tmp_path / "donut.png")
    assert r.exit_code == 0, r.output
    assert "geometry euclidean" in r.output and "seam edges" in r.output and "tau = " in r.output
    js = json.loads(out.with_suffix(".json").read_text())
    tau = complex(*js["modulus"])
    exact = complex(torus_of_revolution_modulus(1.0, 0.4))
    assert abs(tau - exact) < 0.05 * abs(exact)         # a coarse mesh: within its discretisation error
    U = uniformize(V, F)
    vt, fv, ft = obj_tables(out)
    assert np.array_equal(fv, F) and np.allclose(vt, U.uv, atol=1e-9) and np.array_equal(ft, U.faces_uv)
    assert len(vt) > len(V)                              # seams: more vt than v
    for name in ("donut.png", "donut-surface.png"):
        assert Image.open(tmp_path / name).size[0] > 300


def test_refusals_are_one_line_and_write_nothing(tmp_path):
    write_obj(tmp_path / "torus.obj", *torus())
    write_obj(tmp_path / "disk.obj", *disk())
    write_obj(tmp_path / "mobius.obj", *mobius_strip())
    for name, match in [("mobius.obj", "non-orientable"), ("disk.obj", "parameterize")]:
        out = tmp_path / f"{name}.out.obj"
        r = run("uniformize", tmp_path / name, "-o", out)
        assert r.exit_code == 2 and match in r.output, r.output
        assert len(r.output.strip().splitlines()) == 1 and "Traceback" not in r.output
        assert not out.exists()
    r = run("uniformize", tmp_path / "torus.obj", "-o", tmp_path / "torus.obj")
    assert r.exit_code == 2 and "refusing to overwrite" in r.output


def test_annulus_goes_onto_its_flat_cylinder(tmp_path):
    V, F = round_annulus(9, 48, 0.5, 1.0)
    write_obj(tmp_path / "ring.obj", V, F)
    out = tmp_path / "ring-flat.obj"
    r = run("uniformize", tmp_path / "ring.obj", "-o", out, "--png", tmp_path / "ring.png")
    assert r.exit_code == 0, r.output
    assert "genus 0 with 2 boundary loops" in r.output and "geometry euclidean" in r.output
    C = uniformize_annulus(V, F)
    assert f"modulus              {C.modulus:.9g}" in r.output
    vt, fv, ft = obj_tables(out)
    np.testing.assert_array_equal(fv, F)
    np.testing.assert_allclose(vt, C.uv, atol=1e-12)
    np.testing.assert_array_equal(ft, C.faces_uv)
    js = json.loads(out.with_suffix(".json").read_text())
    assert js["geometry"] == "euclidean" and js["genus"] == 0 and js["euler_characteristic"] == 0
    assert js["modulus"] == C.modulus and abs(js["modulus"] - round_annulus_modulus(0.5, 1.0)) < 1e-3
    np.testing.assert_array_equal(js["generators"], C.generators)
    assert [len(b) for b in js["boundary_loops"]] == [48, 48]
    for name in ("ring.png", "ring-surface.png"):
        assert Image.open(tmp_path / name).size[0] > 300
    # the annulus of the examples (linear rings) too
    write_obj(tmp_path / "annulus.obj", *annulus())
    assert run("uniformize", tmp_path / "annulus.obj", "-o", tmp_path / "a.obj").exit_code == 0


def test_sphere_reports_the_untangled_vertices(tmp_path):
    """A mesh whose exactly conformal positions invert triangles of F (the hull of seeded
    ellipsoid points of tests/surface/test_spherical.py): the report says what was moved."""
    from scipy.spatial import ConvexHull

    rng = np.random.default_rng(0)
    X = rng.standard_normal((100, 3))
    X = X / np.linalg.norm(X, axis=1, keepdims=True) * [1.0, 0.3, 3.0]
    F = ConvexHull(X).simplices.copy()
    inward = np.einsum("ij,ij->i", np.cross(X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]]), X[F].mean(axis=1)) < 0
    F[inward] = F[inward][:, ::-1]
    write_obj(tmp_path / "hull.obj", X, F)
    r = run("uniformize", tmp_path / "hull.obj", "-o", tmp_path / "hull-s.obj")
    assert r.exit_code == 0, r.output
    U = uniformize(X, F)
    q = U.quality
    assert q["flipped_conformal"] > 0 and q["flipped"] == 0          # the case this report is for
    assert "flipped triangles    0 of F" in r.output
    assert f"untangled            {q['untangle_moved']} vertices moved" in r.output
    assert f"{q['flipped_conformal']} of F's triangles were inverted" in r.output
