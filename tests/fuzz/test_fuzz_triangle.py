"""Fuzzing triangle_coordinates (issue 14, item 5): slivers and tiny triangles anywhere
in the disk agree with barycentric_coordinates (the query-frame evaluation, 1e-15) in
every method, and a small triangle is not called degenerate."""

import pytest

pytest.importorskip("hypothesis", reason="hypothesis is part of the [test] extra")

import numpy as np
from hypothesis import given, strategies as st

import hyperbary as hb
from hyperbary.triangle import triangle_coordinates
from _strategies import fuzz


@fuzz(60)
@given(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6), st.floats(-7.5, -0.5), st.floats(-6.0, 0.0),
       st.floats(0, 2 * np.pi), st.floats(0.05, 0.95), st.floats(0.05, 0.95))
def test_slivers_and_tiny_triangles(cx, cy, log_size, log_width, angle, a, b):
    size, width = 10.0 ** log_size, 10.0 ** (log_size + log_width)
    e = np.array([np.cos(angle), np.sin(angle)])
    nrm = np.array([-e[1], e[0]])
    c = np.array([cx, cy])
    T = np.array([c, c + size * e, c + 0.5 * size * e + width * nrm])
    v = hb.geodesic(hb.geodesic(T[0], T[1], a), T[2], b * 0.9)
    ref = hb.barycentric_coordinates(v[None], T, "mean_value")
    if not np.isfinite(ref).all():
        return
    tol = {"cramer": 1e-10, "sinh": 1e-8}
    for method, t in tol.items():
        got = triangle_coordinates(v[None], T, method, "poincare")
        assert np.abs(got - ref).max() <= t, (method, T.tolist(), v.tolist(), np.abs(got - ref).max())


def test_tiny_triangle_is_not_degenerate():
    t = np.arange(3) * 2 * np.pi / 3
    T = 0.3 + 5e-8 * np.c_[np.cos(t), np.sin(t)]
    np.testing.assert_allclose(triangle_coordinates(T.mean(0)[None], T, "cramer", "poincare"), 1 / 3, atol=1e-7)
