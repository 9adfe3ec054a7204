"""The compiled (numba) coordinate kernel against the NumPy reference path."""

import numpy as np
import pytest

import hyperbary as hb
from hyperbary._backends import kernels as _kernels
from hyperbary.coordinates import _LIFTED

pytestmark = pytest.mark.skipif(not _kernels.available(), reason="numba is part of the [test] extra")


def _with(backend, fn, *args):
    with hb.use_backend(backend):
        return fn(*args)


def cases(rng):
    t = np.linspace(0, 2 * np.pi, 7, endpoint=False) + 0.1
    P = 0.6 * np.c_[np.cos(t), np.sin(t)] * (1 + 0.1 * np.sin(3 * t))[:, None]
    inside = rng.uniform(-0.3, 0.3, (500, 2))
    outside = rng.uniform(-0.99, 0.99, (500, 2))
    outside = outside[np.hypot(*outside.T) < 0.99]
    edge = hb.geodesic(P, np.roll(P, -1, 0), 0.37)
    far = np.array([[np.tanh(10.0) * np.cos(2.0), np.tanh(10.0) * np.sin(2.0)]])
    return P, np.vstack([inside, outside, P, edge, far])


@pytest.mark.parametrize("kind", hb.KINDS)
@pytest.mark.parametrize("model", ["poincare", "hyperboloid", "klein", "euclidean"])
def test_kernel_matches_numpy(rng, kind, model):
    P, X = cases(rng)
    if model == "klein":
        X = X[:-1]                         # the far point has no float64 Klein image
    if model not in ("poincare", "euclidean"):
        P, X = hb.convert(P, "poincare", model), hb.convert(X, "poincare", model)
    a = _with("numba", _LIFTED[kind], X, P, model)
    b = _with("numpy", _LIFTED[kind], X, P, model)
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-13, equal_nan=True)
    if kind != "mean_value":
        assert np.isnan(a).any()           # outside points exist in the sample
    assert np.isfinite(a[:500]).all()      # the interior sample


def test_kernel_keeps_rim_accuracy():
    far = hb.Mobius(np.cosh(10.0), np.sinh(10.0))
    t = np.linspace(0, 2 * np.pi, 5, endpoint=False)
    P = far(0.3 * np.c_[np.cos(t), np.sin(t)])
    u = far(np.array([[0.01, -0.02], [0.1, 0.05]]))
    for kind in hb.KINDS:
        a = _with("numba", _LIFTED[kind], u, P, "poincare")
        b = _with("numpy", _LIFTED[kind], u, P, "poincare")
        np.testing.assert_allclose(a, b, rtol=1e-13)
        np.testing.assert_allclose(hb.reconstruct(a, P), u, atol=1e-16)
