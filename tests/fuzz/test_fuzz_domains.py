"""Fuzzing the domain checks and the results (issue 14, items 3, 4, 7): huge, NaN and
rim inputs are refused by every entry point with a ValueError/TypeError (never a NaN
that slipped past a comparison), and no result comes back on or past the rim."""

import pytest

pytest.importorskip("hypothesis", reason="hypothesis is part of the [test] extra")

import numpy as np
from hypothesis import assume, given, strategies as st

import hyperbary as hb
from _strategies import fuzz
from hyperbary._backends.formulas import one_minus_norm2


def in_disk(u):
    """1 - |u|^2 > 0 for the float point exactly (hypot may round a point of the disk to 1)."""
    return bool(np.all(one_minus_norm2(u) > 0))

TRI = np.array([[0.5, 0.0], [-0.25, 0.4], [-0.25, -0.4]])
HUGE = st.floats(min_value=1.0, allow_nan=False, allow_infinity=False).map(lambda x: x * 1e150) | \
    st.sampled_from([np.nan, np.inf, -np.inf, 1e308, 1.3e154, 1.0, 1 + 2 ** -52])


def _calls(p):
    """Entry points that take one disk point ``p``."""
    return [lambda: hb.convert(p[None], "poincare", "klein"),
            lambda: hb.convert(p[None], "poincare", "hyperboloid"),
            lambda: hb.distance(p, [0.0, 0.0]),
            lambda: hb.geodesic(p, [0.0, 0.0], 0.5),
            lambda: hb.mobius_translation(complex(p[0], p[1])),
            lambda: hb.barycentric_coordinates(p[None], TRI),
            lambda: hb.Mobius(1.0, 0.0)(p[None])]


@fuzz(60)
@given(HUGE, st.floats(0, 2 * np.pi), st.integers(0, 6), st.booleans())
def test_points_off_the_disk_are_refused_everywhere(big, angle, which, numba):
    p = np.array([big * np.cos(angle), big * np.sin(angle)]) if np.isfinite(big) else np.array([big, 0.0])
    assume(not in_disk(p))
    if numba:
        pytest.importorskip("numba", reason="numba is the [fast] extra")
    with hb.use_backend("numba" if numba else "numpy"):
        with pytest.raises(ValueError):
            _calls(p)[which]()


@fuzz(60)
@given(st.floats(-1e300, 1e300), st.floats(-1e300, 1e300), st.floats(0, 1e300), st.integers(0, 2))
def test_hyperboloid_points_huge_or_nan_are_refused_or_held(x, y, z, which):
    X = np.array([x, y, z])
    calls = [lambda: hb.convert(X[None], "hyperboloid", "poincare"),
             lambda: hb.distance(X, [0.0, 0.0, 1.0], "hyperboloid"),
             lambda: hb.barycentric_coordinates(X[None], hb.convert(TRI, "poincare", "hyperboloid"),
                                                model="hyperboloid")]
    try:
        out = calls[which]()
    except ValueError:
        return
    assert np.all(np.isfinite(out) | np.isnan(out))
    if which == 0:
        assert in_disk(out[0])                       # in the disk, never on the rim


@fuzz(80)
@given(st.floats(-1, 1, exclude_min=True, exclude_max=True), st.floats(-1, 1), st.floats(-1e4, 1e4),
       st.sampled_from(["poincare", "klein", "hyperboloid", "halfplane"]))
def test_geodesic_extrapolation_is_in_the_model_or_refused(ax, bx, t, model):
    a, b = np.array([ax * 0.7, 0.1]), np.array([bx * 0.7, -0.1])
    A, B = (hb.convert(a, "poincare", model), hb.convert(b, "poincare", model)) if model != "poincare" else (a, b)
    try:
        g = hb.geodesic(A, B, t, model=model)
    except ValueError as e:
        assert "float64" in str(e)
        return
    assert np.isfinite(g).all()
    if model in ("poincare", "klein"):
        assert in_disk(g)
    if model == "halfplane":
        assert g[1] > 0


@fuzz(60)
@given(st.floats(-1e-280, 1e-280) | st.floats(-1e6, 1e6), st.floats(0, 1e-250, exclude_min=True) | st.floats(1e-6, 1e6),
       st.sampled_from(["poincare", "klein", "hyperboloid"]))
def test_halfplane_conversion_never_lands_on_the_rim(x, y, target):
    try:
        out = hb.convert([x, y], "halfplane", target)
    except ValueError as e:
        assert "hyperboloid" in str(e) or "Klein" in str(e)
        return
    assert np.isfinite(out).all()
    if target != "hyperboloid":
        assert in_disk(out)


@fuzz(40)
@given(st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([np.nan, 800.0, -711.0, 1e300]))
def test_isometry_parameters_finite_or_refused(v):
    for f in (hb.rotation, hb.boost, lambda r: hb.boost(0.1, r)):
        try:
            L = f(v)
        except ValueError:
            continue
        assert np.isfinite(L).all() and hb.is_lorentz(L)


def test_unit_cases():
    with pytest.raises(ValueError, match="too large"):
        hb.Mobius(1e200, 1e200)
    with pytest.raises(TypeError, match="angle"):
        hb.rotation("x")
    with pytest.raises(TypeError, match="x"):
        hb.lorentz_inner("abc", [0, 0, 1])
    with pytest.raises(ValueError, match="hyperboloid model holds"):
        hb.geodesic([0, 0], [0.5, 0], 50.0)
    with pytest.raises(ValueError, match="hyperboloid model holds"):
        hb.convert([0.0, 1e-300], "halfplane", "poincare")
    far = hb.convert([0.0, 1e-300], "halfplane", "hyperboloid")        # the hyperboloid holds it
    assert np.isfinite(far).all() and far[2] > 1e299
    with pytest.raises(ValueError, match="float64"):
        hb.convert([0.0, 1e17, 1e17], "hyperboloid", "poincare")
    P = np.array([[0.5, 0.0], [0.0, 0.5], [-0.5, 0.0]])
    with pytest.raises(ValueError, match="float64"):
        hb.interpolated_cages(P, hb.Mobius(np.cosh(1.0), np.sinh(1.0))(P), [100.0])
    with pytest.raises(ValueError, match="1e200|unit disk"):
        hb.mean_value_coordinates([[1e200, 0.0]], P)
