"""Curve morphing (Section 7.3): the paper's method, the intrinsic method, helpers, CLI."""

import json

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.spatial import ConvexHull

from hyperbary import Mobius, apply_lorentz, boost, convert, distance, geodesic, rotation
from hyperbary.cli import cli
from hyperbary.coordinates import barycentric_coordinates, reconstruct
from hyperbary.data import blob_curve, glyph_curve, star_curve
from hyperbary.io import read_curve, write_curve
from hyperbary.morph import (
    align_curves,
    enclosing_cage,
    intrinsic_description,
    morph_curves,
    resample_curve,
    self_intersecting_frames,
    self_intersections,
)

T = np.linspace(0.0, 1.0, 9)


@pytest.fixture(scope="module")
def pair():
    c0 = star_curve(80, inner=0.2, outer=0.45)
    c1 = blob_curve(80, seed=7, radius=0.35)
    return align_curves(c0, c1, orientation="same")


def random_convex_cage(rng, around):
    """A random strictly convex cage (Klein convex hull) containing the points ``around``."""
    k = convert(np.concatenate(around), "poincare", "klein")
    reach = np.hypot(*k.T).max()
    ang = np.sort(rng.uniform(0, 2 * np.pi, 40))
    pts = (reach + 0.05 + rng.uniform(0, 1 - reach - 0.06, 40))[:, None] * np.c_[np.cos(ang), np.sin(ang)]
    hull = pts[ConvexHull(pts).vertices]
    return convert(hull, "klein", "poincare")


# ---------------------------------------------------------------- the paper's method

@pytest.mark.parametrize("kind", ["mean_value", "wachspress", "discrete_harmonic"])
def test_paper_morph_is_euclidean_interpolation_on_disk_whatever_the_cage(pair, kind, rng):
    c0, c1 = pair
    expected = (1 - T)[:, None, None] * c0 + T[:, None, None] * c1
    for cage in (enclosing_cage([c0, c1], sides=5), random_convex_cage(rng, [c0, c1])):
        F = morph_curves(c0, c1, cage, T, kind=kind)
        assert F.shape == (len(T), len(c0), 2)
        np.testing.assert_allclose(F, expected, atol=1e-12)


@pytest.mark.parametrize("kind", ["mean_value", "wachspress"])
def test_paper_morph_is_geodesic_interpolation_on_hyperboloid(pair, kind, rng):
    c0, c1 = (convert(c, "poincare", "hyperboloid") for c in pair)
    for cage in (enclosing_cage([pair[0], pair[1]], sides=7), random_convex_cage(rng, list(pair))):
        cage = convert(cage, "poincare", "hyperboloid")
        F = morph_curves(c0, c1, cage, T, model="hyperboloid", kind=kind)
        expected = geodesic(c0[None], c1[None], T[:, None], model="hyperboloid")
        np.testing.assert_allclose(F, expected, atol=1e-11)
        # on H^2, and the sinh weights matter: linear weights leave the hyperboloid (the paper's remark)
        np.testing.assert_allclose(F[..., 0] ** 2 + F[..., 1] ** 2 - F[..., 2] ** 2, -1.0, atol=1e-11)
        lam0 = barycentric_coordinates(c0, cage, kind=kind, model="hyperboloid")
        lam1 = barycentric_coordinates(c1, cage, kind=kind, model="hyperboloid")
        lin = reconstruct(0.5 * (lam0 + lam1), cage, model="hyperboloid")
        assert np.abs(lin[:, 0] ** 2 + lin[:, 1] ** 2 - lin[:, 2] ** 2 + 1).max() > 1e-3


def test_paper_morph_endpoints(pair):
    c0, c1 = pair
    F = morph_curves(c0, c1, enclosing_cage(list(pair)), [0.0, 1.0])
    np.testing.assert_allclose(F[0], c0, atol=1e-13)
    np.testing.assert_allclose(F[1], c1, atol=1e-13)


# ---------------------------------------------------------------- the intrinsic method

@pytest.mark.parametrize("model", ["poincare", "hyperboloid"])
def test_intrinsic_frames_follow_interpolated_intrinsic_description(pair, model):
    c0, c1 = (convert(c, "poincare", model) for c in pair)
    cage = convert(enclosing_cage(list(pair)), "poincare", model)
    F = morph_curves(c0, c1, cage, T, model=model, method="intrinsic")
    np.testing.assert_allclose(F[0], c0, atol=1e-10)
    np.testing.assert_allclose(F[-1], c1, atol=1e-10)
    l0, k0 = intrinsic_description(c0, model)
    l1, k1 = intrinsic_description(c1, model)
    for t, frame in zip(T, F):
        lt, kt = intrinsic_description(frame, model)
        # turning angles are exactly the interpolated ones, except at the anchor vertex 0
        np.testing.assert_allclose(kt[1:], ((1 - t) * k0 + t * k1)[1:], atol=1e-9)
        # closing changes the edge lengths, but little
        ref = (1 - t) * l0 + t * l1
        assert np.abs(lt - ref).max() <= 0.15 * ref.mean()
        assert np.sqrt(np.mean((lt - ref) ** 2)) <= 0.08 * ref.mean()


def test_intrinsic_morph_of_congruent_curves_is_rigid():
    c0 = convert(glyph_curve("F", 60, radius=0.35), "poincare", "hyperboloid")
    L = boost(0.7, 1.1) @ rotation(2.4)
    c1 = apply_lorentz(L, c0)                   # same shape, same indexing
    cage = convert(enclosing_cage([convert(c, "hyperboloid", "poincare") for c in (c0, c1)]),
                   "poincare", "hyperboloid")
    l0, k0 = intrinsic_description(c0, "hyperboloid")
    F = morph_curves(c0, c1, cage, T, model="hyperboloid", method="intrinsic")
    for frame in F:
        lt, kt = intrinsic_description(frame, "hyperboloid")
        np.testing.assert_allclose(lt, l0, atol=1e-10)
        np.testing.assert_allclose(kt, k0, atol=1e-9)
    paper = morph_curves(c0, c1, cage, T, model="hyperboloid")
    lp, _ = intrinsic_description(paper[len(T) // 2], "hyperboloid")
    assert np.abs(lp - l0).max() > 1e-3          # the paper's frames are not congruent


def test_intrinsic_avoids_self_intersections_of_a_turned_glyph():
    c0 = glyph_curve("F", 120, radius=0.4)
    c0, c1 = align_curves(c0, Mobius.rotation(2.0)(c0))
    cage = enclosing_cage([c0, c1])
    t = np.linspace(0, 1, 11)
    paper = self_intersecting_frames(morph_curves(c0, c1, cage, t))
    intr = self_intersecting_frames(morph_curves(c0, c1, cage, t, method="intrinsic"))
    assert paper.sum() >= 2 and intr.sum() == 0


def test_intrinsic_frames_do_not_depend_on_the_other_times(pair):
    c0, c1 = pair
    cage = enclosing_cage(list(pair))
    together = morph_curves(c0, c1, cage, T, method="intrinsic")
    for k in (1, 4, 7):
        alone = morph_curves(c0, c1, cage, [T[k]], method="intrinsic")[0]
        np.testing.assert_allclose(alone, together[k], atol=1e-12)


def test_intrinsic_refuses_opposite_orientations(pair):
    c0, c1 = pair
    with pytest.raises(ValueError, match="opposite orientations"):
        morph_curves(c0, c1[::-1], enclosing_cage(list(pair)), T, method="intrinsic")


# ---------------------------------------------------------------- validation

def test_morph_input_errors(pair):
    c0, c1 = pair
    cage = enclosing_cage(list(pair))
    with pytest.raises(ValueError, match="same number of points"):
        morph_curves(c0, c1[:-1], cage, T)
    bad_cage = np.array([[0.9, 0], [0, 0.9], [0.1, 0.1], [-0.9, 0], [0, -0.9]])
    with pytest.raises(ValueError, match="cage must be strictly convex"):
        morph_curves(c0, c1, bad_cage, T)
    small = 0.2 * np.c_[np.cos(np.arange(6)), np.sin(np.arange(6))][[0, 1, 2, 3, 4, 5]]
    small = 0.2 * np.c_[np.cos(np.arange(6) * np.pi / 3), np.sin(np.arange(6) * np.pi / 3)]
    with pytest.raises(ValueError, match="outside the cage"):
        morph_curves(c0, c1, small, T, kind="wachspress")
    with pytest.raises(ValueError, match=r"times must lie in \[0, 1\]"):
        morph_curves(c0, c1, cage, [0.0, 1.5])
    with pytest.raises(ValueError, match="times must have 1 dimensions"):
        morph_curves(c0, c1, cage, 0.5)
    with pytest.raises(ValueError, match="method must be one of"):
        morph_curves(c0, c1, cage, T, method="linear")
    with pytest.raises(ValueError, match="model must be one of"):
        morph_curves(c0, c1, cage, T, model="klein")
    with pytest.raises(ValueError, match="curve0 must lie strictly inside the unit disk"):
        morph_curves(c0 * 3, c1, cage, T)
    with pytest.raises(ValueError, match="curve1 must have shape"):
        morph_curves(c0, c1[:, :1], cage, T)


# ---------------------------------------------------------------- helpers

def test_resample_by_hyperbolic_arc_length():
    sq = convert(0.7 * np.array([[1, 0], [0, 1], [-1, 0], [0, -1]]), "klein", "poincare")
    r = resample_curve(sq, 12)
    d = distance(r, np.roll(r, -1, axis=0))
    np.testing.assert_allclose(d, d[0], rtol=1e-12)         # corners are samples: equal steps
    np.testing.assert_allclose(d.sum(), distance(sq, np.roll(sq, -1, axis=0)).sum(), rtol=1e-12)
    # equivariant under isometries, in both models
    m = Mobius(np.cosh(0.9) + 0j, np.sinh(0.9) * np.exp(0.4j))
    np.testing.assert_allclose(resample_curve(m(sq), 12), m(r), atol=1e-12)
    H = convert(sq, "poincare", "hyperboloid")
    np.testing.assert_allclose(resample_curve(H, 12, model="hyperboloid"),
                               convert(r, "poincare", "hyperboloid"), atol=1e-12)
    # a different vertex count gives curves that morph together
    g = resample_curve(glyph_curve("L", 300), 90)
    assert g.shape == (90, 2)
    with pytest.raises(ValueError, match="n must be >= 3"):
        resample_curve(sq, 2)


def test_align_recovers_shift_and_orientation(rng):
    c = blob_curve(50, seed=3)
    moved = np.roll(c[::-1], 17, axis=0) + rng.normal(0, 1e-3, c.shape)
    a0, a1 = align_curves(c, moved)
    np.testing.assert_allclose(a1, c, atol=1e-2)
    assert np.abs(a1 - c).max() < 5e-3
    # orientation="same" keeps the same orientation even when the reversal fits better
    _, s1 = align_curves(c, c[::-1].copy(), orientation="same")
    _, ka = intrinsic_description(c)
    _, kb = intrinsic_description(s1)
    assert np.sign(ka.sum()) == np.sign(kb.sum())
    with pytest.raises(ValueError, match="same number of points"):
        align_curves(c, c[:-3])


def test_self_intersections_of_known_curves():
    th = 2 * np.pi * (np.arange(40) + 0.5) / 40
    eight = 0.5 * np.c_[np.sin(th), np.sin(2 * th)]       # crosses itself at 0, inside edges 19 and 39
    hits = self_intersections(eight)
    np.testing.assert_array_equal(hits, [[19, 39]])
    assert len(self_intersections(star_curve(50))) == 0
    # the same figure moved towards the rim keeps its crossing (the test runs in a centred frame)
    m = Mobius(np.cosh(9.0) + 0j, np.sinh(9.0) + 0j)
    far = m(eight)
    assert 1 - np.hypot(*far.T).min() < 1e-6
    np.testing.assert_array_equal(self_intersections(far), hits)
    H = convert(eight, "poincare", "hyperboloid")
    np.testing.assert_array_equal(self_intersections(H, model="hyperboloid"), hits)


def test_enclosing_cage_contains_the_curves_and_refuses_the_rim():
    c = glyph_curve("W", 100)
    cage = enclosing_cage([c], sides=9)
    assert np.isfinite(barycentric_coordinates(c, cage, "wachspress")).all()
    with pytest.raises(ValueError, match="use more sides"):
        enclosing_cage([0.95 * np.c_[np.cos(np.arange(5)), np.sin(np.arange(5))]], sides=3)


def test_shapes_are_simple_counter_clockwise():
    for c in (star_curve(60, arms=7), blob_curve(60, seed=2), glyph_curve("G", 150),
              glyph_curve("3", 150, center=(0.2, -0.1))):
        assert len(self_intersections(c)) == 0
        _, k = intrinsic_description(c)
        assert k.sum() > 2 * np.pi                      # counter-clockwise (Gauss-Bonnet: 2 pi + area)
    with pytest.raises(ValueError, match="one visible character"):
        glyph_curve("ab", 10)


def test_curve_files_roundtrip_and_errors(tmp_path):
    c = star_curve(20)
    f = tmp_path / "c.json"
    write_curve(f, convert(c, "poincare", "hyperboloid"), model="hyperboloid")
    back, model = read_curve(f, model="poincare")
    assert model == "poincare"
    np.testing.assert_allclose(back, c, atol=1e-13)
    (tmp_path / "bad.json").write_text(json.dumps({"model": "klein", "points": c.tolist()}))
    with pytest.raises(ValueError, match="model must be one of"):
        read_curve(tmp_path / "bad.json")
    # a plain list of points is a Poincare curve (the README's point format)
    (tmp_path / "list.json").write_text(json.dumps(c.tolist()))
    back, model = read_curve(tmp_path / "list.json")
    assert model == "poincare"
    np.testing.assert_array_equal(back, c)
    (tmp_path / "out.json").write_text(json.dumps((c * 2).tolist()))
    with pytest.raises(ValueError, match="out.json"):
        read_curve(tmp_path / "out.json")            # outside the disk, named by its file
    np.save(tmp_path / "c.npy", c)
    np.testing.assert_array_equal(read_curve(tmp_path / "c.npy")[0], c)


# ---------------------------------------------------------------- CLI

def test_cli_morph_builtin_and_files(tmp_path):
    from PIL import Image

    r = CliRunner().invoke(cli, ["morph", "--frames", "4", "--vertices", "60", "-o", str(tmp_path / "a.gif")])
    assert r.exit_code == 0, r.output
    assert "self-intersecting" in r.output
    assert Image.open(tmp_path / "a.gif").n_frames == 4
    write_curve(tmp_path / "s.json", star_curve(40))
    write_curve(tmp_path / "t.json", convert(blob_curve(55, seed=1), "poincare", "hyperboloid"), "hyperboloid")
    r = CliRunner().invoke(cli, ["morph", "--source", str(tmp_path / "s.json"), "--target", str(tmp_path / "t.json"),
                                 "--method", "intrinsic", "--model", "hyperboloid", "--frames", "3",
                                 "--vertices", "40", "-o", str(tmp_path / "b.gif")])
    assert r.exit_code == 0, r.output
    assert "0 self-intersecting" in r.output


def test_cli_morph_errors(tmp_path):
    write_curve(tmp_path / "s.json", star_curve(40))
    r = CliRunner().invoke(cli, ["morph", "-o", str(tmp_path / "a.mp4")])
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        assert r.exit_code == 2 and "imageio-ffmpeg" in r.output and "Traceback" not in r.output
    r = CliRunner().invoke(cli, ["morph", "--source", str(tmp_path / "s.json"), "-o", str(tmp_path / "a.gif")])
    assert r.exit_code == 2 and "both --source and --target" in r.output
    r = CliRunner().invoke(cli, ["morph", "--source", str(tmp_path / "s.json"), "--target",
                                 str(tmp_path / "s.json"), "-o", str(tmp_path / "s.json")])
    assert r.exit_code == 2 and "refusing to overwrite" in r.output
    r = CliRunner().invoke(cli, ["morph", "-o", str(tmp_path / "a.txt")])
    assert r.exit_code == 2 and ".gif or .mp4" in r.output


def test_demo_morph_strip(tmp_path):
    from hyperbary.cli.demo import demo_morphing as _demo_morph

    (path,) = _demo_morph(tmp_path)
    assert path.exists() and path.stat().st_size > 10_000


def test_cli_morph_near_the_rim_fits_a_cage_and_takes_one(tmp_path):
    th = np.linspace(0.0, 2.0 * np.pi, 60, endpoint=False)
    rim = 0.85 * np.c_[np.cos(th), np.sin(th)]
    (tmp_path / "rim.json").write_text(json.dumps(rim.tolist()))        # a plain list of points
    np.save(tmp_path / "small.npy", 0.3 * rim)
    r = CliRunner().invoke(cli, ["morph", "--source", str(tmp_path / "rim.json"), "--target",
                                 str(tmp_path / "small.npy"), "--frames", "3", "-o", str(tmp_path / "a.gif")])
    assert r.exit_code == 0, r.output
    with pytest.raises(ValueError, match="no regular 10-gon"):
        enclosing_cage([rim], sides=10)                 # the old fixed cage did not fit
    assert len(enclosing_cage([rim], sides="auto")) > 10
    # a cage of one's own, and a still strip
    cage = enclosing_cage([rim], sides=40)
    (tmp_path / "cage.json").write_text(json.dumps(cage.tolist()))
    r = CliRunner().invoke(cli, ["morph", "--source", str(tmp_path / "small.npy"), "--target",
                                 str(tmp_path / "rim.json"), "--cage", str(tmp_path / "cage.json"),
                                 "-o", str(tmp_path / "s.png")])
    assert r.exit_code == 0, r.output
    assert "7 frames" in r.output
    assert (tmp_path / "s.png").stat().st_size > 5_000
    # a .npy curve file that is no curve names itself
    np.save(tmp_path / "bad.npy", np.zeros((4, 5)))
    r = CliRunner().invoke(cli, ["morph", "--source", str(tmp_path / "bad.npy"), "--target",
                                 str(tmp_path / "small.npy"), "-o", str(tmp_path / "b.gif")])
    assert r.exit_code == 2 and "bad.npy" in r.output and "Traceback" not in r.output
