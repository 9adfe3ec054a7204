import numpy as np
import pytest

import hyperbary as hb

HYP = ("hyperboloid", "poincare", "klein", "halfplane")


def disk_points(rng, n, rmax=0.999):
    r = rmax * np.sqrt(rng.uniform(0, 1, n))
    t = rng.uniform(0, 2 * np.pi, n)
    return np.c_[r * np.cos(t), r * np.sin(t)]


def test_models_constant():
    assert hb.MODELS == ("hyperboloid", "poincare", "klein", "halfplane", "euclidean")


@pytest.mark.parametrize("src", HYP)
@pytest.mark.parametrize("dst", HYP)
def test_convert_round_trip_every_pair(rng, src, dst):
    u = disk_points(rng, 200)
    a = hb.convert(u, "poincare", src)
    b = hb.convert(a, src, dst)
    back = hb.convert(b, dst, "poincare")
    assert b.shape[-1] == (3 if dst == "hyperboloid" else 2)
    np.testing.assert_allclose(back, u, atol=1e-12)
    # distances are model-independent
    np.testing.assert_allclose(hb.distance(b[:-1], b[1:], model=dst), hb.distance(u[:-1], u[1:]), rtol=1e-9)


def test_convert_formulas_and_broadcasting(rng):
    u = disk_points(rng, 24).reshape(2, 3, 4, 2)
    X = hb.convert(u, "poincare", "hyperboloid")
    assert X.shape == (2, 3, 4, 3)
    n2 = (u ** 2).sum(-1)
    np.testing.assert_allclose(X[..., 2], (1 + n2) / (1 - n2), rtol=1e-13)        # Prop 3.2
    np.testing.assert_allclose(hb.lorentz_inner(X, X), -1.0, atol=1e-12)
    np.testing.assert_allclose(hb.convert(u, "poincare", "klein"), X[..., :2] / X[..., 2:], rtol=1e-13)
    # Cayley map: centre -> i, and the real diameter -> the imaginary axis
    np.testing.assert_allclose(hb.convert([[0.0, 0.0], [0.5, 0.0]], "poincare", "halfplane"), [[0, 1], [0, 3]])


def test_distance_reference_values():
    import mpmath as mp
    mp.mp.dps = 40
    for r in (1e-9, 0.3, 2.0, 15.0, 30.0):
        x = np.tanh(r / 2)     # rounded input: the reference is the distance of the rounded point
        assert hb.distance([0.0, 0.0], [x, 0.0]) == pytest.approx(float(2 * mp.atanh(mp.mpf(x))), rel=1e-14)
        apex, far = [0, 0, 1], [np.sinh(r), 0.0, np.cosh(r)]
        assert hb.distance(apex, far, model="hyperboloid") == pytest.approx(r, rel=1e-12)
        assert hb.distance([0.0, 1.0], [0.0, np.exp(r)], model="halfplane") == pytest.approx(r, rel=1e-13)
    assert hb.distance([0.0, 0.0], [3.0, 4.0], model="euclidean") == 5.0


def test_distance_accurate_near_the_rim():
    # two points at hyperbolic distance 1e-6, 40 units from the centre
    r = np.tanh(10.0)                    # hyperbolic distance 20 from the centre
    a, b = np.array([r, 0.0]), np.array([np.tanh(10.0 + 5e-7), 0.0])
    # reference: d = 2 (artanh b - artanh a) = 1e-6 exactly in exact arithmetic of the *rounded* inputs
    import mpmath as mp
    mp.mp.dps = 40
    ref = 2 * (mp.atanh(mp.mpf(b[0])) - mp.atanh(mp.mpf(a[0])))
    assert hb.distance(a, b) == pytest.approx(float(ref), rel=1e-12)


def test_conversion_keeps_digits_near_the_rim():
    # 1 - |u| ~ 1e-12: the hyperboloid height must come out with full relative accuracy
    u = np.array([1 - 1e-12, 0.0])
    z = hb.convert(u, "poincare", "hyperboloid")[2]
    import mpmath as mp
    mp.mp.dps = 40
    x = mp.mpf(u[0])
    ref = (1 + x * x) / (1 - x * x)
    assert z == pytest.approx(float(ref), rel=1e-13)


@pytest.mark.parametrize("bad, model, match", [
    ([1.0, 0.0], "poincare", "inside the unit disk"),
    ([0.8, 0.8], "klein", "inside the unit disk"),
    ([0.0, 0.0, -1.0], "hyperboloid", "upper sheet"),
    ([0.5, 0.0, 1.0], "hyperboloid", "off it"),
    ([0.0, -1.0], "halfplane", "upper half-plane"),
    ([np.nan, 0.0], "poincare", "NaN"),
    ([0.0, 0.0, 0.0], "poincare", r"shape \(\.\.\., 2\)"),
])
def test_convert_refuses_bad_points(bad, model, match):
    target = "poincare" if model != "poincare" else "klein"
    with pytest.raises(ValueError, match=match):
        hb.convert(bad, model, target)


def test_convert_refuses_bad_models_and_types():
    with pytest.raises(ValueError, match="source must be one of"):
        hb.convert([0, 0], "disk", "klein")
    with pytest.raises(ValueError, match="target must be one of"):
        hb.convert([0, 0], "poincare", "euclidean")
    with pytest.raises(TypeError, match="points must be an array"):
        hb.convert("0,0", "poincare", "klein")


def test_hyperboloid_tolerance_is_relative():
    # far out on the sheet, rounding of x^2 + y^2 - z^2 is ~ eps z^2: still accepted
    r = 18.0
    X = np.array([np.sinh(r), 0.0, np.cosh(r)])
    assert hb.distance(X, [0, 0, 1], model="hyperboloid") == pytest.approx(r, rel=1e-9)
    Y = np.array([np.sinh(3.0), 0.0, np.cosh(3.0)])
    with pytest.raises(ValueError, match="off it"):
        hb.distance(Y * (1 + 1e-6), [0, 0, 1], model="hyperboloid")
