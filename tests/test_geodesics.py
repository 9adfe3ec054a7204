import numpy as np
import pytest

import hyperbary as hb


def test_geodesic_splits_length_and_models_agree(rng):
    a, b = rng.uniform(-0.6, 0.6, (2, 40, 2))
    t = rng.uniform(0, 1, 40)
    g = hb.geodesic(a, b, t)
    d = hb.distance(a, b)
    np.testing.assert_allclose(hb.distance(a, g), t * d, rtol=1e-9, atol=1e-13)
    np.testing.assert_allclose(hb.distance(g, b), (1 - t) * d, rtol=1e-9, atol=1e-13)
    for model in ("hyperboloid", "klein", "halfplane"):
        gm = hb.geodesic(hb.convert(a, "poincare", model), hb.convert(b, "poincare", model), t, model=model)
        np.testing.assert_allclose(hb.convert(gm, model, "poincare"), g, atol=1e-12)
    # geodesics are straight in the Klein model
    k = hb.convert(np.stack([a, g, b]), "poincare", "klein")
    cross = np.cross(np.c_[k[1] - k[0], np.zeros(40)], np.c_[k[2] - k[0], np.zeros(40)])[:, 2]
    np.testing.assert_allclose(cross, 0, atol=1e-13)


def test_geodesic_endpoints_shapes_and_degenerate():
    a, b = np.array([0.1, 0.2]), np.array([-0.3, 0.5])
    g = hb.geodesic(a, b, np.linspace(0, 1, 5))
    assert g.shape == (5, 2)
    np.testing.assert_allclose(g[[0, -1]], [a, b], atol=1e-15)
    np.testing.assert_allclose(hb.geodesic(a, a, 0.3), a)
    np.testing.assert_allclose(hb.geodesic(a, b, 0.5, model="euclidean"), (a + b) / 2)
    assert hb.geodesic_polyline(a, b, n=7).shape == (7, 2)


def test_geodesic_near_the_rim():
    a = np.array([np.tanh(10.0), 0.0])
    b = hb.Mobius.rotation(1e-5)(a[None])[0]
    mid = hb.geodesic(a, b, 0.5)
    d = hb.distance(a, b)
    assert hb.distance(a, mid) == pytest.approx(d / 2, rel=1e-9)
    assert np.hypot(*mid) < np.hypot(*a)          # bows toward the centre


def test_geodesic_refuses_bad_input():
    with pytest.raises(ValueError, match="inside the unit disk"):
        hb.geodesic([0, 0], [1.0, 0], 0.5)
    with pytest.raises(ValueError, match="NaN"):
        hb.geodesic([0, 0], [0.5, 0], np.nan)
