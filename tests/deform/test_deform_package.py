"""The deformation package's seams (issue 9): the status codes, the CageDeformation form of
the warps, and the NumPy and compiled paths of the forward map and the inverse."""

import warnings

import numpy as np
import pytest

import hyperbary as hb
from hyperbary.deform import InverseStatus
from hyperbary.deform.cage import map_through_coordinates
from hyperbary.deform.forward import evaluate
from hyperbary.deform.warp import pixel_centres
from hyperbary.io.images import read_image
from test_deform import MODELS, P8, PENT, PENT_Q, Q8, cages, points_in


def test_inverse_status_values_are_the_ones_reported(backend):
    assert [int(s) for s in InverseStatus] == [0, 1, 2, 3, 4]
    assert [s.name for s in InverseStatus] == ["CONVERGED", "BAD_START", "STALLED", "MAX_ITERATIONS",
                                               "OUTSIDE"]
    f = hb.CageDeformation(P8, Q8)
    y = np.array([[0.0, 0.0], [0.0, 0.95], [0.1, 0.1], [-0.97, 0.0]])
    _, rep = f.inverse(y, errors="nan", full_output=True)
    np.testing.assert_array_equal(rep.status, [InverseStatus.CONVERGED, InverseStatus.OUTSIDE,
                                               InverseStatus.CONVERGED, InverseStatus.OUTSIDE])
    np.testing.assert_array_equal(rep.converged, rep.status == InverseStatus.CONVERGED)
    np.testing.assert_array_equal(rep.outside, rep.status == InverseStatus.OUTSIDE)
    # points of Q without a preimage (test_points_outside_the_image_of_the_cage_are_reported)
    g = hb.CageDeformation(PENT, PENT_Q, kind="wachspress")
    z = pixel_centres(128, 128).reshape(-1, 2)
    z = z[np.hypot(*z.T) < 1]
    z = z[g.contains_target(z)]
    _, rep = g.inverse(z, errors="nan", full_output=True)
    failed = rep.status[~rep.converged & ~rep.outside]
    assert len(failed) == rep.n_failed > 0
    assert set(failed.tolist()) <= {InverseStatus.BAD_START, InverseStatus.STALLED, InverseStatus.MAX_ITERATIONS}
    # the image path reports the same codes
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hb.NotInvertibleWarning)
        _, rep = hb.warp_image(np.zeros((48, 48)), PENT, PENT_Q, kind="wachspress", full_output=True)
    assert set(np.unique(rep.status).tolist()) <= set(InverseStatus)
    np.testing.assert_array_equal(rep.converged, rep.status == InverseStatus.CONVERGED)
    np.testing.assert_array_equal(rep.outside, rep.status == InverseStatus.OUTSIDE)
    assert rep.n_failed == int(np.count_nonzero(~rep.converged & ~rep.outside)) > 0


@pytest.mark.parametrize("model", MODELS)
def test_warp_with_a_deformation_is_the_cage_form(tmp_path, model, backend):
    img = hb.checkerboard_image(80)
    f = hb.CageDeformation(P8, Q8, model=model)
    a, ra = hb.warp_image(img, P8, Q8, model=model, outside="transparent", full_output=True)
    b, rb = hb.warp_image(img, f, outside="transparent", full_output=True)
    np.testing.assert_array_equal(a, b)
    for name in ("converged", "outside", "iterations", "status"):
        np.testing.assert_array_equal(getattr(ra, name), getattr(rb, name))
    np.testing.assert_array_equal(hb.warp_image(img, f, model=model), hb.warp_image(img, P8, Q8, model=model))
    for suffix in (".npy", ".png"):
        pa = hb.warp_image_to_file(img, tmp_path / f"a{suffix}", P8, Q8, model=model, tile=32)
        pb = hb.warp_image_to_file(img, tmp_path / f"b{suffix}", f, tile=32)
        np.testing.assert_array_equal(read_image(pa), read_image(pb))
    np.testing.assert_array_equal(np.load(tmp_path / "b.npy"), hb.warp_image(img, f))


def test_warp_arguments_of_the_deformation_form():
    img = np.zeros((16, 16), dtype=np.uint8)
    f = hb.CageDeformation(P8, Q8)
    with pytest.raises(TypeError, match="target"):
        hb.warp_image(img, f, Q8)
    with pytest.raises(TypeError, match="target"):
        hb.warp_image(img, P8)
    with pytest.raises(ValueError, match="model"):
        hb.warp_image(img, f, model="hyperboloid")
    with pytest.raises(ValueError, match="kind"):
        hb.warp_image_to_file(img, "x.npy", f, kind="wachspress")
    hb.warp_image(img, f, kind="mean_value", model="poincare")         # the deformation's own: fine


@pytest.fixture(scope="module")
def numpy_results():
    """The forward map and the inverse on the NumPy path, per (kind, model)."""
    out = {}
    rng = np.random.default_rng(7)
    with hb.use_backend("numpy"):
        for kind in hb.KINDS:
            for model in MODELS:
                P, Q = cages(kind)
                f = hb.CageDeformation(P, Q, kind=kind, model=model)
                u = rng.uniform(-0.8, 0.8, (1500, 2))
                u = np.concatenate([u[np.hypot(*u.T) < 0.97], P])
                y = points_in(Q, rng, 400)
                out[kind, model] = (u, f(u), y, *f.inverse(y, errors="nan", full_output=True))
    return out


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("kind", hb.KINDS)
def test_backends_agree_on_the_map_and_its_inverse(numpy_results, kind, model, backend):
    """Each backend's forward map is the core-coordinate statement; its inverse is NumPy's."""
    P, Q = cages(kind)
    f = hb.CageDeformation(P, Q, kind=kind, model=model)
    u, fu_np, y, x_np, rep_np = numpy_results[kind, model]
    fu = f(u)
    ref = map_through_coordinates(u, f.source, f.target, kind, model)
    ok = np.isfinite(fu_np).all(axis=1)
    assert ok.sum() > 300
    np.testing.assert_array_equal(np.isfinite(fu).all(axis=1), ok)
    np.testing.assert_allclose(fu[ok], ref[ok], atol=1e-13)
    np.testing.assert_allclose(fu[ok], fu_np[ok], atol=1e-13)
    np.testing.assert_allclose(evaluate(u, f.prepared.forward)[ok], fu_np[ok], atol=1e-13)
    x, rep = f.inverse(y, errors="nan", full_output=True)
    assert (rep.status == rep_np.status).mean() > 0.99
    both = rep.converged & rep_np.converged
    assert both.mean() > 0.95
    assert hb.distance(x[both], x_np[both]).max() < 1e-9
    assert hb.distance(f(x[both]), y[both]).max() <= 1.5e-10
