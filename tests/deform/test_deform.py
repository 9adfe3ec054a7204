"""Cage deformation (Section 7.2): the map, its inverse, image warps, the CLI."""

import json

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

import hyperbary as hb
from hyperbary._backends import deform_kernels
from hyperbary.deform.cage import map_through_coordinates
from hyperbary.deform.forward import evaluate
from hyperbary.deform.warp import pixel_centres
from hyperbary.cli import cli

MODELS = ("poincare", "hyperboloid")
P8, Q8 = hb.example_cages()
_t = np.arange(5) * 2 * np.pi / 5
PENT = 0.6 * np.c_[np.cos(_t), np.sin(_t)]                                   # convex
PENT_Q = np.c_[0.85 * np.cos(_t + 0.3), 0.5 * np.sin(_t + 0.3)] + [0.05, 0.0]  # convex


def cages(kind):
    return (P8, Q8) if kind == "mean_value" else (PENT, PENT_Q)


def points_in(cage, rng, m):
    """m random points inside the geodesic polygon ``cage`` (rejection sampling)."""
    inside = hb.CageDeformation(cage, cage)
    r = np.abs(cage).max() + 0.02
    out = []
    while sum(len(o) for o in out) < m:
        u = rng.uniform(-r, r, (4 * m, 2))
        u = u[np.hypot(*u.T) < 0.999]
        out.append(u[inside.contains_target(u)])
    return np.concatenate(out)[:m]


def edge_points(cage, t):
    n = len(cage)
    return np.concatenate([hb.geodesic(cage[i], cage[(i + 1) % n], t) for i in range(n)])


def random_mobius(rng):
    w = rng.uniform(-0.5, 0.5, 2)
    return hb.Mobius.rotation(rng.uniform(0, 2 * np.pi)) @ hb.mobius_translation(w)


# ---------------------------------------------------------------- the map

@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("kind", hb.KINDS)
def test_vertices_go_to_target_vertices(kind, model, backend):
    P, Q = cages(kind)
    f = hb.CageDeformation(P, Q, kind=kind, model=model)
    np.testing.assert_allclose(f(P), Q, atol=1e-15)
    np.testing.assert_allclose(evaluate(P, f.prepared.forward), Q, atol=1e-15)
    np.testing.assert_allclose(f.inverse(Q), P, atol=1e-15)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("kind", hb.KINDS)
def test_same_cages_give_the_identity(rng, kind, model, backend):
    P, _ = cages(kind)
    f = hb.CageDeformation(P, P, kind=kind, model=model)
    u = np.concatenate([points_in(P, rng, 300), edge_points(P, np.array([0.3, 0.8]))])
    np.testing.assert_allclose(f(u), u, atol=1e-14)
    np.testing.assert_allclose(evaluate(u, f.prepared.forward), u, atol=1e-14)
    np.testing.assert_allclose(f.inverse(u), u, atol=1e-13)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("kind", hb.KINDS)
def test_fast_kernel_is_the_core_map(rng, kind, model, backend):
    """The kernels used by the inverse compute exactly the f of barycentric_coordinates,
    inside, outside, on edges and at vertices."""
    P, Q = cages(kind)
    f = hb.CageDeformation(P, Q, kind=kind, model=model)
    u = rng.uniform(-0.9, 0.9, (3000, 2))
    u = np.concatenate([u[np.hypot(*u.T) < 0.97], edge_points(P, np.array([0.25, 0.5])), P])
    ref = map_through_coordinates(u, f.source, f.target, kind, model)     # the core's coordinates
    with np.errstate(invalid="ignore"):
        ref[~(1.0 - (ref ** 2).sum(axis=1) > 0.0)] = np.nan                # as f: NaN off the disk
    fast = evaluate(u, f.prepared.forward)
    ok = np.isfinite(ref).all(axis=1)
    assert ok.sum() > 500
    np.testing.assert_allclose(fast[ok], ref[ok], atol=1e-13)
    np.testing.assert_allclose(f(u)[ok], ref[ok], atol=1e-13)
    if kind != "mean_value":             # undefined outside P, in both
        outside_p = ~hb.CageDeformation(P, P).contains_target(u)
        assert np.isnan(ref[outside_p]).all() and np.isnan(fast[outside_p]).all()
        assert np.isfinite(ref[~outside_p]).all()


def test_poincare_map_is_the_papers_formula(rng):
    f = hb.CageDeformation(P8, Q8)
    u = points_in(P8, rng, 200)
    phi = hb.mean_value_coordinates(u, P8)                  # eq. (15) coordinates w.r.t. P
    np.testing.assert_allclose(f(u), phi @ Q8, atol=1e-15)


def test_hyperboloid_map_commutes_with_isometries_and_poincare_does_not(rng):
    u = np.concatenate([points_in(P8, rng, 200), rng.uniform(-0.3, 0.3, (50, 2))])
    gaps = {}
    for model in MODELS:
        worst = 0.0
        for _ in range(4):
            M = random_mobius(rng)
            f = hb.CageDeformation(P8, Q8, model=model)
            fm = hb.CageDeformation(M(P8), M(Q8), model=model)
            worst = max(worst, hb.distance(fm(M(u)), M(f(u))).max())
        gaps[model] = worst
    assert gaps["hyperboloid"] < 1e-11
    assert gaps["poincare"] > 1e-2


def test_hyperboloid_inverse_commutes_with_isometries(rng):
    M = random_mobius(rng)
    f = hb.CageDeformation(P8, Q8, model="hyperboloid")
    fm = hb.CageDeformation(M(P8), M(Q8), model="hyperboloid")
    y = points_in(Q8, rng, 200)
    assert hb.distance(fm.inverse(M(y)), M(f.inverse(y))).max() < 1e-9


@pytest.mark.parametrize("kind", hb.KINDS)
def test_hyperboloid_map_takes_edges_to_edges(kind):
    """On H^2 an edge point is a sinh-combination of two vertices, so f maps it onto the
    geodesic edge of Q at the same hyperbolic fraction; the Poincare map does not."""
    P, Q = cages(kind)
    t = np.array([0.2, 0.5, 0.9])
    fh = hb.CageDeformation(P, Q, kind=kind, model="hyperboloid")
    fp = hb.CageDeformation(P, Q, kind=kind, model="poincare")
    for i in range(len(P)):
        j = (i + 1) % len(P)
        a = hb.geodesic(P[i], P[j], t)
        e = hb.distance(P[i], P[j])
        frac = np.sinh(hb.distance(P[i], a)) / np.sinh(e)            # weight of p_j on H^2
        ratio = np.sinh(hb.distance(a, P[j])) / np.sinh(e)
        # the point of the Q edge with the same sinh weights
        Qt = hb.convert(Q[[i, j]], "poincare", "hyperboloid")
        X = ratio[:, None] * Qt[0] + frac[:, None] * Qt[1]
        X = X / np.sqrt(X[:, 2] ** 2 - X[:, 0] ** 2 - X[:, 1] ** 2)[:, None]
        expect = hb.convert(X, "hyperboloid", "poincare")
        assert hb.distance(fh(a), expect).max() < 1e-12
        assert hb.distance(fp(a), expect).max() > 1e-3


# ---------------------------------------------------------------- the inverse

@pytest.mark.parametrize("model", MODELS)
def test_inverse_round_trip(rng, model, backend):
    f = hb.CageDeformation(P8, Q8, model=model)
    y = np.concatenate([points_in(Q8, rng, 2000), edge_points(Q8, np.array([0.1, 0.6]))])
    x, rep = f.inverse(y, full_output=True)
    assert rep.converged.all() and rep.n_failed == 0 and rep.n_outside == 0
    res = hb.distance(f(x), y)                    # checked with the core's f, not the kernel's
    assert res.max() <= 1e-10
    assert rep.max_residual <= 1e-10 and rep.max_iterations <= 8
    # and the other way: f^-1(f(x0)) = x0 for x0 in P (where f(x0) is in Q)
    x0 = points_in(P8, rng, 500)
    y0 = f(x0)
    keep = f.contains_target(y0)
    assert keep.mean() > 0.8
    assert hb.distance(f.inverse(y0[keep]), x0[keep]).max() < 1e-9


def test_inverse_backends_agree(rng):
    pytest.importorskip("numba")
    if deform_kernels.compiled() is None:
        pytest.skip("numba disabled (HYPERBARY_DISABLE_NUMBA)")
    y = points_in(Q8, rng, 1500)
    out = {}
    for b in ("numpy", "numba"):
        with hb.use_backend(b):
            out[b] = hb.CageDeformation(P8, Q8, model="hyperboloid").inverse(y, full_output=True)
    (xa, ra), (xb, rb) = out["numpy"], out["numba"]
    # the same algorithm on f's that agree to ~1e-15: the same iteration counts, except
    # possibly where a residual lands within rounding of the tolerance
    assert (ra.iterations == rb.iterations).mean() > 0.995
    assert ra.converged.all() and rb.converged.all()
    assert hb.distance(xa, xb).max() < 1e-12


def test_inverse_reports_points_it_cannot_invert():
    f = hb.CageDeformation(P8, Q8)
    y = np.array([[[0.0, 0.0], [0.0, 0.95]], [[0.1, 0.1], [-0.97, 0.0]]])     # two outside Q
    with pytest.raises(ValueError, match=r"2 of 4 point\(s\) cannot be inverted \(2 outside"):
        f.inverse(y)
    x, rep = f.inverse(y, errors="nan", full_output=True)
    assert x.shape == (2, 2, 2) and rep.converged.shape == (2, 2)
    np.testing.assert_array_equal(rep.outside, [[False, True], [False, True]])
    assert np.isnan(x[rep.outside]).all() and np.isfinite(x[~rep.outside]).all()
    assert hb.distance(f(x[~rep.outside]), y[~rep.outside]).max() <= 1e-10
    with pytest.raises(ValueError, match="errors"):
        f.inverse(y, errors="ignore")


def winding_numbers(curve, pts):
    """Winding numbers of the closed polyline ``curve (k, 2)`` around ``pts (m, 2)``."""
    d = curve[None, :, :] - pts[:, None, :]
    ang = np.arctan2(d[..., 1], d[..., 0])
    dang = np.diff(np.concatenate([ang, ang[:, :1]], axis=1), axis=1)
    dang = (dang + np.pi) % (2 * np.pi) - np.pi
    return np.rint(dang.sum(axis=1) / (2 * np.pi)).astype(int)


@pytest.mark.parametrize("kind", ["wachspress", "discrete_harmonic"])
def test_points_outside_the_image_of_the_cage_are_reported(kind, backend):
    """The Poincare map does not take the edges of P onto those of Q, so with coordinates
    undefined outside P some points of Q have no preimage: they are reported, and they are
    exactly the points that f(boundary of P) does not wind around."""
    f = hb.CageDeformation(PENT, PENT_Q, kind=kind)
    y = pixel_centres(128, 128).reshape(-1, 2)
    y = y[np.hypot(*y.T) < 1]
    y = y[f.contains_target(y)]
    x, rep = f.inverse(y, errors="nan", full_output=True)
    assert 0 < rep.n_failed < 50
    boundary = f(edge_points(PENT, np.linspace(0, 1, 400, endpoint=False)))
    # (the core's Wachspress / discrete harmonic coordinates are NaN at a few edge points
    # close to a vertex, where rounding puts them just outside P; skip those samples)
    boundary = boundary[np.isfinite(boundary).all(axis=1)]
    assert len(boundary) > 1900
    wn = np.abs(winding_numbers(boundary, y))
    np.testing.assert_array_equal(wn[~rep.converged], 0)
    np.testing.assert_array_equal(wn[rep.converged], 1)
    assert np.isnan(x[~rep.converged]).all()
    assert hb.distance(f(x[rep.converged]), y[rep.converged]).max() <= 1e-10
    with pytest.raises(ValueError, match="Newton"):
        f.inverse(y)
    with pytest.warns(hb.NotInvertibleWarning, match="could not be inverted"):
        hb.warp_image(np.zeros((128, 128)), PENT, PENT_Q, kind=kind)


# ---------------------------------------------------------------- images

def linear_image(H, W):
    """Channels: the disk coordinates x, y of the pixel centres, and a constant."""
    u = pixel_centres(H, W)
    return np.concatenate([u, np.full((H, W, 1), 0.25)], axis=2)


@pytest.mark.parametrize("model", MODELS)
def test_warp_is_the_image_of_the_exact_map(model, backend):
    """Bilinear interpolation of a linear image is exact, so the warped image of the
    coordinate image holds f^-1(y) at each pixel y: checking f of it against y with the
    core's f checks the whole pipeline (inverse, sampling, convention)."""
    H, W = 96, 80
    img = linear_image(H, W)
    out, rep = hb.warp_image(img, P8, Q8, model=model, full_output=True)
    y = pixel_centres(H, W)
    inv = rep.converged
    assert inv.sum() > 0.25 * H * W and rep.n_failed == 0
    f = hb.CageDeformation(P8, Q8, model=model)
    assert hb.distance(f(out[inv][:, :2]), y[inv]).max() < 1e-9
    np.testing.assert_array_equal(out[~inv], img[~inv])          # outside="keep"
    in_disk = np.hypot(y[..., 0], y[..., 1]) < 1
    expect = np.zeros((H, W), dtype=bool)
    expect[in_disk] = f.contains_target(y[in_disk])
    np.testing.assert_array_equal(inv, expect)


def bilinear(img, rows, cols):
    """Straightforward bilinear sampling with edge clamping, for reference."""
    H, W = img.shape[:2]
    r = np.clip(rows, 0, H - 1)
    c = np.clip(cols, 0, W - 1)
    r0 = np.minimum(np.floor(r).astype(int), H - 2)
    c0 = np.minimum(np.floor(c).astype(int), W - 2)
    a, b = (r - r0)[:, None], (c - c0)[:, None]
    return ((1 - a) * (1 - b) * img[r0, c0] + (1 - a) * b * img[r0, c0 + 1]
            + a * (1 - b) * img[r0 + 1, c0] + a * b * img[r0 + 1, c0 + 1])


def test_warp_of_a_photo_like_image_matches_direct_sampling(rng):
    img = rng.integers(0, 256, (70, 90, 3)).astype(np.uint8)
    out = hb.warp_image(img, P8, Q8, model="hyperboloid")
    f = hb.CageDeformation(P8, Q8, model="hyperboloid")
    y = pixel_centres(70, 90)
    inq = np.hypot(y[..., 0], y[..., 1]) < 1
    inq[inq] = f.contains_target(y[inq])
    x = f.inverse(y[inq])
    cr = hb.pixels_from_disk(x, img.shape)
    expect = np.rint(bilinear(img.astype(float), cr[:, 1], cr[:, 0])).astype(np.uint8)
    assert np.abs(out[inq].astype(int) - expect).max() <= 1      # rounding of .5 ties
    assert (out[inq] == expect).mean() > 0.999


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32, np.float64])
@pytest.mark.parametrize("channels", [None, 1, 2, 3, 4])
def test_dtypes_and_channels_are_kept(rng, dtype, channels):
    shape = (40, 48) if channels is None else (40, 48, channels)
    hi = np.iinfo(dtype).max if np.issubdtype(dtype, np.integer) else 1.0
    img = (rng.random(shape) * hi).astype(dtype)
    out = hb.warp_image(img, P8, Q8)
    assert out.dtype == img.dtype and out.shape == img.shape
    tr, rep = hb.warp_image(img, P8, Q8, outside="transparent", full_output=True)
    c = 1 if channels is None else channels
    c_out = c + 1 if c in (1, 3) else c
    assert tr.dtype == img.dtype and tr.shape == (40, 48, c_out)
    assert (tr[~rep.converged] == 0).all()                        # transparent: alpha 0
    if c in (1, 3):
        assert (tr[rep.converged][:, -1] == hi).all()             # opaque where inverted
    base = img if channels is not None else img[:, :, None]
    np.testing.assert_array_equal(tr[rep.converged][:, :c], out.reshape(40, 48, c)[rep.converged])
    assert not np.array_equal(out, img)                           # something did move
    np.testing.assert_array_equal(out.reshape(40, 48, c)[~rep.converged], base[~rep.converged])


def test_backends_give_the_same_picture():
    pytest.importorskip("numba")
    if deform_kernels.compiled() is None:
        pytest.skip("numba disabled (HYPERBARY_DISABLE_NUMBA)")
    img = hb.checkerboard_image(96)
    outs = []
    for b in ("numpy", "numba"):
        with hb.use_backend(b):
            outs.append(hb.warp_image(img, P8, Q8).astype(int))
    assert np.abs(outs[0] - outs[1]).max() <= 1 and (outs[0] == outs[1]).mean() > 0.999


def test_pixel_coordinates_convention():
    shape = (100, 200, 3)
    corners = hb.disk_from_pixels([[0, 0], [199, 99], [-0.5, -0.5]], shape)
    np.testing.assert_allclose(corners, [[-1 + 1 / 200, 1 - 1 / 100], [1 - 1 / 200, -1 + 1 / 100], [-1, 1]])
    p = np.random.default_rng(1).uniform(0, 99, (20, 2))
    np.testing.assert_allclose(hb.pixels_from_disk(hb.disk_from_pixels(p, shape), shape), p, atol=1e-12)
    # a cage given in pixels gives the same warp as the same cage in disk coordinates
    img = hb.checkerboard_image(64)
    a = hb.warp_image(img, hb.disk_from_pixels(hb.pixels_from_disk(P8, img.shape), img.shape), Q8)
    np.testing.assert_array_equal(a, hb.warp_image(img, P8, Q8))
    with pytest.raises(ValueError, match="shape"):
        hb.disk_from_pixels(p, (0, 5))


def test_interpolated_cages():
    C = hb.interpolated_cages(P8, Q8, [0.0, 0.5, 1.0])
    np.testing.assert_allclose(C[0], P8, atol=1e-15)
    np.testing.assert_allclose(C[2], Q8, atol=1e-14)
    np.testing.assert_allclose(hb.distance(P8, C[1]), hb.distance(C[1], Q8), atol=1e-12)
    np.testing.assert_allclose(hb.distance(P8, C[1]), 0.5 * hb.distance(P8, Q8), atol=1e-12)


def test_checkerboard_image():
    img = hb.checkerboard_image(64)
    assert img.shape == (64, 64, 3) and img.dtype == np.uint8
    assert (img[0, 0] == 255).all()                           # outside the disk: white
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 8
    np.testing.assert_array_equal(img, hb.checkerboard_image(64))


# ---------------------------------------------------------------- refusals

STAR = np.array([[0.6, 0.0], [0.15, 0.15], [0.0, 0.6], [-0.15, 0.15], [-0.6, 0.0],
                 [-0.15, -0.15], [0.0, -0.6], [0.15, -0.15]])   # simple, not convex
BOWTIE = np.array([[0.5, 0.5], [-0.5, -0.5], [0.5, -0.5], [-0.5, 0.5]])


@pytest.mark.parametrize("source, target, kw, match", [
    (P8, Q8[:7], {}, "same number of vertices"),
    (P8[:2], Q8[:2], {}, "source must have shape .* n >= 3"),
    (P8, np.r_[Q8[:7], [[1.2, 0.0]]], {}, "target must lie strictly inside the unit disk"),
    (np.r_[P8[:7], [[0.0, 1.0]]], Q8, {}, "source must lie strictly inside"),
    (BOWTIE, BOWTIE * 0.9, {}, "source is self-intersecting"),
    (PENT, BOWTIE[[0, 1, 2, 3, 0]] * 0.5, {}, "target"),
    (STAR, STAR * 0.9, {"kind": "wachspress"}, "source must be strictly convex"),
    (PENT, STAR[:5], {"kind": "discrete_harmonic"}, "target must be strictly convex"),
    (P8, Q8, {"kind": "harmonic"}, "kind must be one of"),
    (P8, Q8, {"model": "klein"}, "model must be one of"),
])
def test_bad_cages_are_refused(source, target, kw, match):
    with pytest.raises(ValueError, match=match):
        hb.CageDeformation(source, target, **kw)
    with pytest.raises(ValueError, match=match):
        hb.warp_image(np.zeros((8, 8)), source, target, **kw)


@pytest.mark.parametrize("image, match", [
    (np.zeros((8, 8, 5)), "image must have shape"),
    (np.zeros(8), "image must have shape"),
    (np.zeros((2, 8, 8, 3)), "image must have shape"),
    (np.zeros((8, 8), dtype=np.int32), "image must have dtype"),
    (np.zeros((8, 8), dtype=bool), "image must have dtype"),
    (np.full((8, 8), np.nan), "image contains NaN"),
    ([[0, 1], [1, 0]], "image must be a NumPy array"),
])
def test_bad_images_are_refused(image, match):
    with pytest.raises(ValueError, match=match):
        hb.warp_image(image, P8, Q8)


def test_other_refusals():
    with pytest.raises(ValueError, match="outside must be one of"):
        hb.warp_image(np.zeros((8, 8)), P8, Q8, outside="black")
    with pytest.raises(ValueError, match="points must lie strictly inside"):
        hb.CageDeformation(P8, Q8)([[1.0, 0.0]])
    with pytest.raises(ValueError, match="points must lie strictly inside"):
        hb.CageDeformation(P8, Q8).inverse([[0.0, -1.5]])


# ---------------------------------------------------------------- CLI and demo

def test_cli_builtin_picture_and_gif(tmp_path):
    out, gif = tmp_path / "d.png", tmp_path / "d.gif"
    r = CliRunner().invoke(cli, ["deform", "--size", "64", "-o", str(out), "--gif", str(gif),
                                 "--frames", "3", "--model", "hyperboloid", "--outside", "keep", "--no-cages"])
    assert r.exit_code == 0, r.output
    assert "0 not invertible" in r.output
    im = np.array(Image.open(out))
    assert im.shape == (64, 64, 3)
    np.testing.assert_array_equal(im, hb.warp_image(hb.checkerboard_image(64), P8, Q8, model="hyperboloid"))
    with Image.open(gif) as g:
        assert g.n_frames >= 3


def test_cli_user_image_pixel_cages_and_no_overwrite(tmp_path, rng):
    src = tmp_path / "in.png"
    rgba = rng.integers(0, 256, (60, 80, 4)).astype(np.uint8)
    Image.fromarray(rgba).save(src)
    before = src.read_bytes()
    (tmp_path / "P.json").write_text(json.dumps({"points": hb.pixels_from_disk(P8, rgba.shape).tolist(),
                                                 "units": "pixels"}))
    (tmp_path / "Q.json").write_text(json.dumps(Q8.tolist()))
    args = [str(src), "--source", str(tmp_path / "P.json"), "--target", str(tmp_path / "Q.json")]
    r = CliRunner().invoke(cli, ["deform", *args, "-o", str(tmp_path / "out.png"), "--no-cages"])
    assert r.exit_code == 0, r.output
    got = np.array(Image.open(tmp_path / "out.png"))
    np.testing.assert_array_equal(got, hb.warp_image(rgba, P8, Q8, outside="transparent"))
    r = CliRunner().invoke(cli, ["deform", *args, "-o", str(src)])
    assert r.exit_code != 0 and "refusing to overwrite" in r.output and len(r.output.strip().splitlines()) == 1
    assert src.read_bytes() == before


@pytest.mark.parametrize("extra, match", [
    (["--source", "P.json"], "both --source and --target"),
    (["--source", "bad.json", "--target", "bad.json"], "cannot read"),
    (["--source", "P.json", "--target", "Q7.json"], "same number of vertices"),
    (["missing.png"], "no such file"),
])
def test_cli_errors_are_one_line(tmp_path, monkeypatch, extra, match):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "P.json").write_text(json.dumps(P8.tolist()))
    (tmp_path / "Q7.json").write_text(json.dumps(Q8[:7].tolist()))
    (tmp_path / "bad.json").write_text("[[0, 0], [1,")
    r = CliRunner().invoke(cli, ["deform", "--size", "32", *extra, "-o", "o.png"])
    assert r.exit_code != 0 and match in r.output, r.output
    assert len(r.output.strip().splitlines()) == 1 and "Traceback" not in r.output


def test_demo_part_writes_the_deformation_figure(tmp_path):
    from hyperbary.cli import DEMO_PARTS

    fn = dict(DEMO_PARTS)["deformation"]
    paths = fn(tmp_path)
    assert [p.name for p in paths] == ["deformation.png"]
    assert Image.open(paths[0]).size[0] > 800
