"""``--model sphere`` on the command line: coords, deform and morph take unit vectors (n, 3),
refuse bad input in one line (exit 2), never overwrite an input, and write what the library
computes."""

import json

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

import hyperbary as hb
from hyperbary.cli import cli
from hyperbary.cli.coords import gnomonic_lift
from hyperbary.cli.deform import lift_view, sphere_checkerboard, sphere_example_cages, warp_sphere
from hyperbary.data import blob_curve, example_cages, star_curve
from hyperbary.deform import CageDeformation
from hyperbary.morph import align_curves, enclosing_cage, morph_curves, resample_curve, self_intersecting_frames

SQUARE = gnomonic_lift(0.6 * np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]))


def run(*args):
    return CliRunner().invoke(cli, list(map(str, args)))


def one_line_error(res, text):
    assert res.exit_code == 2, res.output
    assert text in res.output and "Traceback" not in res.output
    assert len(res.output.strip().splitlines()) == 1, res.output


@pytest.fixture
def files(tmp_path, rng):
    pts = gnomonic_lift(rng.uniform(-0.3, 0.3, (7, 2)))
    np.save(tmp_path / "pts.npy", pts)
    np.savetxt(tmp_path / "poly.csv", SQUARE, delimiter=",")
    (tmp_path / "poly.json").write_text(json.dumps({"model": "sphere", "points": SQUARE.tolist()}))
    return tmp_path, pts


# ---------------------------------------------------------------- coords

@pytest.mark.parametrize("kind", ["mean_value", "wachspress", "discrete_harmonic"])
def test_coords_sphere_equal_the_library(files, kind):
    d, pts = files
    res = run("coords", d / "pts.npy", d / "poly.csv", "--model", "sphere", "--kind", kind, "-o", d / "c.json")
    assert res.exit_code == 0, res.output
    got = json.loads((d / "c.json").read_text())
    assert got["model"] == "sphere" and got["kind"] == kind
    lam = np.array(got["values"])
    np.testing.assert_array_equal(lam, hb.barycentric_coordinates(pts, SQUARE, kind=kind, model="sphere"))
    np.testing.assert_allclose(lam @ SQUARE, pts, atol=1e-14)          # sum lambda_i v_i = v


def test_coords_sphere_model_read_from_json(files):
    d, pts = files
    res = run("coords", d / "pts.npy", d / "poly.json", "-o", d / "c.npy")     # the JSON says "sphere"
    assert res.exit_code == 0 and "(sphere)" in res.output, res.output
    np.testing.assert_array_equal(np.load(d / "c.npy"), hb.barycentric_coordinates(pts, SQUARE, model="sphere"))


def test_coords_sphere_builtin():
    res = run("coords", "--model", "sphere", "-o", "-")
    assert res.exit_code == 0, res.output
    lam = np.loadtxt(res.output.splitlines(), delimiter=",")
    g = np.linspace(-0.5, 0.5, 5)
    X = gnomonic_lift(np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2))
    np.testing.assert_allclose(lam @ gnomonic_lift(hb.data.DEMO_PENTAGON), X, atol=1e-14)


def test_coords_sphere_refusals(files):
    d, pts = files
    np.save(d / "off.npy", 1.01 * pts)
    np.save(d / "flat.npy", pts[:, :2])
    np.save(d / "wide.npy", np.array([[1.0, 0, 0], [0, 1.0, 0], [-1.0, 0, 0], [0, -1.0, 0]]))
    np.save(d / "spread.npy", np.array([[1.0, 0, 0], [0, 1.0, 0], [-0.6, -0.6, 0.1], [0.6, -0.6, -0.5]])
            / np.linalg.norm([[1.0, 0, 0], [0, 1.0, 0], [-0.6, -0.6, 0.1], [0.6, -0.6, -0.5]], axis=1)[:, None])
    one_line_error(run("coords", d / "off.npy", d / "poly.csv", "--model", "sphere", "-o", d / "x.npy"),
                   "unit sphere")
    one_line_error(run("coords", d / "flat.npy", d / "poly.csv", "--model", "sphere", "-o", d / "x.npy"),
                   "(..., 3)")
    one_line_error(run("coords", d / "pts.npy", d / "wide.npy", "--model", "sphere", "-o", d / "x.npy"),
                   "hemisphere")
    one_line_error(run("coords", d / "pts.npy", d / "spread.npy", "--model", "sphere", "-o", d / "x.npy"),
                   "hemisphere")
    one_line_error(run("coords", d / "pts.npy", d / "poly.json", "--model", "poincare", "-o", d / "x.npy"),
                   "disagrees")
    one_line_error(run("coords", d / "pts.npy", d / "poly.csv", "--model", "sphere", "-o", d / "poly.csv"),
                   "refusing to overwrite")
    assert not (d / "x.npy").exists()
    np.testing.assert_array_equal(np.loadtxt(d / "poly.csv", delimiter=","), SQUARE)


# ---------------------------------------------------------------- deform

def test_deform_sphere_identity_keeps_the_picture(tmp_path):
    img = sphere_checkerboard(64)
    Image.fromarray(img).save(tmp_path / "in.png")
    P = lift_view(example_cages()[0])
    (tmp_path / "p.json").write_text(json.dumps({"points": P.tolist()}))
    res = run("deform", tmp_path / "in.png", "--source", tmp_path / "p.json", "--target", tmp_path / "p.json",
              "--model", "sphere", "--outside", "keep", "--no-cages", "-o", tmp_path / "out.png")
    assert res.exit_code == 0, res.output
    out = np.asarray(Image.open(tmp_path / "out.png"))
    np.testing.assert_array_equal(out, img)        # f = id: every pixel samples its own centre


@pytest.mark.parametrize("kind", ["mean_value", "wachspress", "discrete_harmonic"])
def test_deform_sphere_equals_the_inverse_map(tmp_path, kind):
    size = 96
    img = sphere_checkerboard(size)
    P, Q = sphere_example_cages()
    res = run("deform", "--model", "sphere", "--kind", kind, "--size", size, "--no-cages", "-o", tmp_path / "out.png")
    assert res.exit_code == 0 and "sphere" in res.output, res.output
    out = np.asarray(Image.open(tmp_path / "out.png"))
    assert out.shape == (size, size, 4)                        # transparent outside the target cage
    np.testing.assert_array_equal(out, warp_sphere(img, P, Q, kind, "transparent")[0])
    # each opaque pixel has the input's colour, sampled bilinearly, where f^-1 sends its centre
    from scipy.ndimage import map_coordinates

    f = CageDeformation(P, Q, kind=kind, model="sphere")
    c = hb.deform.warp.pixel_centres(size, size)
    rows, cols = np.nonzero(out[..., 3] == 255)
    x = f.inverse(lift_view(c[rows, cols]))
    assert np.abs(f(x) - lift_view(c[rows, cols])).max() < 1e-9
    px = hb.deform.pixels_from_disk(x[:, :2], (size, size))
    want = np.stack([map_coordinates(img[..., k].astype(float), [px[:, 1], px[:, 0]], order=1, mode="nearest")
                     for k in range(3)], axis=1)
    assert np.abs(out[rows, cols, :3] - want).max() <= 1.0     # rounding to uint8
    assert (out[..., 3] == 0).sum() > 0 and (out[..., 3] == 255).sum() > 0.25 * size * size


def test_deform_sphere_pixel_cages_and_gif(tmp_path):
    P, Q = (c[:, :2] for c in sphere_example_cages())        # their view: (x, y) of the unit vectors
    shape = (80, 80)
    for name, c in (("p", P), ("q", Q)):
        (tmp_path / f"{name}.json").write_text(json.dumps(
            {"units": "pixels", "points": hb.deform.pixels_from_disk(c, shape).tolist()}))
    res = run("deform", "--model", "sphere", "--size", 80, "--source", tmp_path / "p.json", "--target",
              tmp_path / "q.json", "-o", tmp_path / "a.png", "--gif", tmp_path / "a.gif", "--frames", 3)
    assert res.exit_code == 0, res.output
    res = run("deform", "--model", "sphere", "--size", 80, "-o", tmp_path / "b.png")
    assert res.exit_code == 0, res.output
    a, b = (np.asarray(Image.open(tmp_path / f"{n}.png")) for n in "ab")
    assert np.abs(a.astype(int) - b.astype(int)).max() <= 1    # pixels units: the same cages
    assert Image.open(tmp_path / "a.gif").n_frames == 3


def test_deform_sphere_refusals(tmp_path):
    P, Q = (lift_view(c) for c in example_cages())
    np.save(tmp_path / "p.npy", P)
    np.save(tmp_path / "flat.npy", example_cages()[0])
    np.save(tmp_path / "wide.npy", np.array([[1.0, 0, 0], [0, 1.0, 0], [-1.0, 0, 0], [0, -1.0, 0]]))
    np.save(tmp_path / "off.npy", 1.1 * P)
    (tmp_path / "h.json").write_text(json.dumps({"model": "hyperboloid", "points": P.tolist()}))
    base = ["deform", "--model", "sphere", "--size", 32, "--source"]
    one_line_error(run(*base, tmp_path / "flat.npy", "--target", tmp_path / "p.npy", "-o", tmp_path / "x.png"),
                   "(n, 3)")
    one_line_error(run(*base, tmp_path / "wide.npy", "--target", tmp_path / "wide.npy", "-o", tmp_path / "x.png"),
                   "hemisphere")
    one_line_error(run(*base, tmp_path / "off.npy", "--target", tmp_path / "p.npy", "-o", tmp_path / "x.png"),
                   "unit sphere")
    one_line_error(run(*base, tmp_path / "h.json", "--target", tmp_path / "p.npy", "-o", tmp_path / "x.png"),
                   "'hyperboloid' points")
    one_line_error(run("deform", "--model", "sphere", "--tile", 64, "-o", tmp_path / "x.npy"), "--tile")
    one_line_error(run(*base, tmp_path / "p.npy", "--target", tmp_path / "p.npy", "-o", tmp_path / "p.npy"),
                   "refusing to overwrite")
    assert not (tmp_path / "x.png").exists() and not (tmp_path / "x.npy").exists()
    np.testing.assert_array_equal(np.load(tmp_path / "p.npy"), P)


# ---------------------------------------------------------------- morph

def sphere_pair(n=60):
    c0 = gnomonic_lift(0.8 * star_curve(n, inner=0.2, outer=0.45))
    c1 = gnomonic_lift(0.8 * blob_curve(n, seed=2, radius=0.35))
    return c0, c1


@pytest.mark.parametrize("method", ["paper", "intrinsic"])
def test_morph_sphere_files_equal_the_library(tmp_path, method):
    c0, c1 = sphere_pair()
    (tmp_path / "s.json").write_text(json.dumps({"model": "sphere", "points": c0.tolist()}))
    np.save(tmp_path / "t.npy", c1)
    res = run("morph", "--model", "sphere", "--method", method, "--source", tmp_path / "s.json", "--target",
              tmp_path / "t.npy", "--frames", 5, "--vertices", 40, "-o", tmp_path / "m.gif")
    assert res.exit_code == 0, res.output
    assert Image.open(tmp_path / "m.gif").n_frames == 5
    a0, a1 = align_curves(resample_curve(c0, 40, model="sphere"), resample_curve(c1, 40, model="sphere"),
                          model="sphere", orientation="same")
    F = morph_curves(a0, a1, enclosing_cage([a0, a1], sides=10, model="sphere"), np.linspace(0, 1, 5),
                     model="sphere", method=method)
    n_bad = int(self_intersecting_frames(F, model="sphere").sum())
    assert f"{n_bad} self-intersecting ({method}, sphere)" in res.output


def test_morph_sphere_builtin_strip(tmp_path):
    res = run("morph", "--model", "sphere", "--method", "intrinsic", "--frames", 4, "--vertices", 60,
              "-o", tmp_path / "m.png")
    assert res.exit_code == 0, res.output
    assert "0 self-intersecting (intrinsic, sphere)" in res.output
    assert Image.open(tmp_path / "m.png").size[0] > 400


def test_morph_sphere_refusals(tmp_path):
    c0, c1 = sphere_pair()
    np.save(tmp_path / "s.npy", c0)
    np.save(tmp_path / "off.npy", 1.2 * c1)
    np.save(tmp_path / "flat.npy", c1[:, :2])
    (tmp_path / "p.json").write_text(json.dumps({"model": "poincare", "points": (0.5 * c1[:, :2]).tolist()}))
    base = ["morph", "--model", "sphere", "--frames", 3, "--vertices", 30, "--source", tmp_path / "s.npy", "--target"]
    one_line_error(run(*base, tmp_path / "off.npy", "-o", tmp_path / "x.gif"), "unit sphere")
    one_line_error(run(*base, tmp_path / "flat.npy", "-o", tmp_path / "x.gif"), "(n, 3)")
    one_line_error(run(*base, tmp_path / "p.json", "-o", tmp_path / "x.gif"), "'poincare' points")
    one_line_error(run(*base, tmp_path / "s.npy", "-o", tmp_path / "s.npy"), "refusing to overwrite")
    assert not (tmp_path / "x.gif").exists()
    np.testing.assert_array_equal(np.load(tmp_path / "s.npy"), c0)
