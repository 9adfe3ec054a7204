import numpy as np
import pytest

import hyperbary as hb
from hyperbary import planar


def brute_force(P, closed):
    """Every pair of edges through the exact tests (no sweep)."""
    orig = planar._box_overlapping_pairs
    planar._box_overlapping_pairs = lambda A, B: np.triu_indices(len(A), k=1)
    try:
        return hb.polygon_self_intersections(P, closed=closed)
    finally:
        planar._box_overlapping_pairs = orig


@pytest.mark.parametrize("closed", [True, False])
def test_sweep_finds_the_same_crossings_as_all_pairs(rng, closed):
    found = 0
    for k in range(300):
        P = rng.uniform(-1, 1, (int(rng.integers(3, 40)), 2))
        if k % 3 == 0:
            P = np.round(P, 1)            # collinear, touching and repeated configurations
        got = hb.polygon_self_intersections(P, closed=closed)
        np.testing.assert_array_equal(got, brute_force(P, closed))
        found += len(got)
    assert found > 100


def test_known_crossings():
    star = np.array([[np.cos(a), np.sin(a)] for a in np.arange(5) * 4 * np.pi / 5])   # pentagram
    assert len(hb.polygon_self_intersections(star)) == 5
    assert hb.polygon_self_intersections([[0, 0], [1, 0], [1, 1], [0, 1]]).shape == (0, 2)
    # an edge folding back on the previous one
    assert [0, 1] in hb.polygon_self_intersections([[0, 0], [2, 0], [1, 0], [1, 1]]).tolist()
    assert not hb.is_convex_polygon(star) and hb.is_convex_polygon(star[[0, 3, 1, 4, 2]])
    assert hb.polygon_signed_area(star[[0, 3, 1, 4, 2]]) > 0
