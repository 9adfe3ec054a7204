"""Coordinates of dask arrays: lazy, chunk by chunk, the same numbers as NumPy."""

import numpy as np
import pytest

import hyperbary as hb

da = pytest.importorskip("dask.array", reason="dask is part of the [test] extra")

HEX = 0.6 * np.c_[np.cos(np.arange(6) * np.pi / 3), np.sin(np.arange(6) * np.pi / 3)]


@pytest.mark.parametrize("kind", hb.KINDS)
@pytest.mark.parametrize("model", ["poincare", "hyperboloid", "euclidean"])
def test_dask_matches_numpy(rng, kind, model):
    X = rng.uniform(-0.3, 0.3, (3, 2500, 2))
    P = HEX
    if model == "hyperboloid":
        X, P = hb.convert(X, "poincare", model), hb.convert(P, "poincare", model)
    D = da.from_array(X, chunks=(1, 700, 1))              # the point axis split, the last axis too
    c = hb.barycentric_coordinates(D, P, kind, model)
    assert isinstance(c, da.Array)                        # lazy
    assert c.shape == (3, 2500, 6) and c.numblocks[:2] == (3, 4)
    np.testing.assert_allclose(c.compute(), hb.barycentric_coordinates(X, P, kind, model), atol=0, equal_nan=True)


def test_dask_errors():
    with pytest.raises(ValueError, match="strictly convex"):        # the polygon: at once
        hb.wachspress_coordinates(da.zeros((10, 2), chunks=5), [[0.6, 0], [0.1, 0.1], [0, 0.6], [-0.6, 0]])
    X = np.zeros((10, 2))
    X[7] = [1.5, 0.0]
    lazy = hb.mean_value_coordinates(da.from_array(X, chunks=5), HEX)
    with pytest.raises(ValueError, match="inside the unit disk"):    # the points: when computed
        lazy.compute()
