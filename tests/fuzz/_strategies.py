"""Shared hypothesis strategies and the settings of the fuzz suite (seeded, bounded)."""

import numpy as np
from hypothesis import HealthCheck, settings, strategies as st

#: every fuzz test: derandomized (the same examples on every run), a bounded number of them
FUZZ = settings(derandomize=True, max_examples=60, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def fuzz(n):
    """The fuzz settings with ``n`` examples."""
    return settings(FUZZ, max_examples=n)


@st.composite
def convex_polygons(draw, max_n=8):
    """(n, 2) strictly convex polygons: a jittered regular n-gon of radius 10^[-8, -0.3],
    centred anywhere in |c| < 0.6, either orientation."""
    n = draw(st.integers(3, max_n))
    rad = 10.0 ** draw(st.floats(-8.0, -0.3))
    jit = draw(st.lists(st.floats(-0.25, 0.25), min_size=n, max_size=n))
    t = 2 * np.pi * (np.arange(n) + np.array(jit)) / n + draw(st.floats(0, 2 * np.pi))
    c = np.array([draw(st.floats(-0.6, 0.6)), draw(st.floats(-0.6, 0.6))]) * (1 - rad)
    P = c + rad * np.c_[np.cos(t), np.sin(t)]
    return P[::-1].copy() if draw(st.booleans()) else P


@st.composite
def queries(draw, P):
    """A query anywhere: inside, near, far outside, up to 1e-12 from the rim."""
    c, rad = P.mean(axis=0), np.abs(P - P.mean(axis=0)).max()
    a = draw(st.floats(0, 2 * np.pi))
    mode = draw(st.sampled_from(["near", "far", "rim"]))
    if mode == "near":
        q = c + rad * draw(st.floats(0.0, 3.0)) * np.array([np.cos(a), np.sin(a)])
    else:
        rr = 1 - 10.0 ** draw(st.floats(-12.0, -0.5)) if mode == "rim" else draw(st.floats(0.0, 0.99))
        q = rr * np.array([np.cos(a), np.sin(a)])
    if np.hypot(*q) >= 1 - 1e-12:
        q = q * (1 - 1e-12) / np.hypot(*q)
    return q
