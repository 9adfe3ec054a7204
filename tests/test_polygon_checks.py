"""The polygon checks at scale (issue 13: O(n log n), below 1 ms for n <= 1024 in
benchmarks/bench_checks.py): the same decisions and messages as the all-pairs tests they
replace, on random simple polygons of 1024 vertices, with one crossing, a repeated or an
antipodal vertex planted at a random place, and near-degenerate cases."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

import hyperbary as hb
from hyperbary import planar
from hyperbary.coordinates import check_polygon, check_sphere_polygon
from hyperbary.models import sphere_distance
from hyperbary.planar import check_planar_polygon, close_pairs

MODELS = ("poincare", "klein", "hyperboloid", "euclidean", "sphere")


def star(rng, n, radius=0.6):
    """A random star-shaped (so simple) polygon around 0, not convex."""
    t = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = radius * rng.uniform(0.5, 1.0, n)
    return np.c_[r * np.cos(t), r * np.sin(t)]


def in_model(P, model):
    if model == "sphere":
        S = np.c_[P, np.ones(len(P))]
        return S / np.linalg.norm(S, axis=1)[:, None]
    return P if model in ("poincare", "euclidean") else hb.convert(P, "poincare", model)


def check(P, model, convex=False):
    if model == "sphere":
        return check_sphere_polygon(P, convex)
    if model == "euclidean":
        return check_planar_polygon(P, "polygon", convex)
    return check_polygon(P, model, convex)


def all_pairs_first_crossing(P2):
    """The first crossing pair of the all-pairs test (no sweep)."""
    orig = planar._box_overlapping_pairs
    planar._box_overlapping_pairs = lambda A, B: np.triu_indices(len(A), k=1)
    try:
        hits = planar.polygon_self_intersections(P2)
    finally:
        planar._box_overlapping_pairs = orig
    return tuple(hits[0]) if len(hits) else None


@pytest.mark.parametrize("model", MODELS)
def test_random_simple_polygons_accepted_and_one_crossing_refused(rng, model):
    for _ in range(3):
        P = star(rng, 1024)
        check(in_model(P, model), model)                           # simple: accepted
        k = int(rng.integers(2, 1020))
        Q = P.copy()
        Q[k - 1:k + 3] *= 0.6 / np.hypot(*Q[k - 1:k + 3].T)[:, None]   # four vertices on a circle,
        Q[[k, k + 1]] = Q[[k + 1, k]]                              # two swapped: edges k-1, k+1 cross
        assert all_pairs_first_crossing(Q) == (k - 1, k + 1)
        with pytest.raises(ValueError, match=rf"self-intersecting \(edges {k - 1} and {k + 1} cross\)"):
            check(in_model(Q, model), model)


@pytest.mark.parametrize("model", MODELS)
def test_convex_polygons_of_many_vertices(rng, model):
    t = np.sort(rng.uniform(0, 2 * np.pi, 1024))
    C = 0.6 * np.c_[np.cos(t), np.sin(t)]
    check(in_model(C, model), model, convex=True)
    D = C.copy()
    k = int(rng.integers(1, 1023))
    D[k] *= 0.999                                                    # one reflex vertex: simple, not convex
    check(in_model(D, model), model)
    with pytest.raises(ValueError, match="strictly convex"):
        check(in_model(D, model), model, convex=True)
    E = C.copy()
    E[k] = 0.5 * (C[k - 1] + C[k + 1])                               # three collinear (Klein) vertices
    if model in ("klein", "euclidean"):
        with pytest.raises(ValueError, match="strictly convex"):
            check(E, model, convex=True)


@pytest.mark.parametrize("model", MODELS)
def test_repeated_vertex_planted(rng, model):
    P = star(rng, 1024)
    i, j = sorted(rng.choice(1024, 2, replace=False))
    P = np.insert(P, j, P[i] * (1 + 1e-15), axis=0)                  # vertex j repeats vertex i
    with pytest.raises(ValueError, match=rf"repeated vertices \({i} and {j}\)"):
        check(in_model(P, model), model)


def test_sphere_antipodal_planted_and_brute_force_agree(rng):
    U = in_model(star(rng, 200, 0.3), "sphere")
    for _ in range(5):
        V = U.copy()
        i, j = sorted(rng.choice(len(V), 2, replace=False))
        V[j] = -V[i]
        dist = sphere_distance(V[:, None], V[None])               # the former O(n^2) test
        np.fill_diagonal(dist, -np.inf)
        a, b = np.unravel_index(np.argmax(dist), dist.shape)
        assert (min(a, b), max(a, b)) == (i, j)
        with pytest.raises(ValueError, match=rf"antipodal vertices \({i} and {j}\)"):
            check_sphere_polygon(V)
    # a whole hemisphere's worth of vertices, none antipodal: still accepted (slow path of the test)
    t = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    ring = np.c_[np.cos(t), np.sin(t), np.full(64, 1e-3)]
    check_sphere_polygon(ring / np.linalg.norm(ring, axis=1)[:, None])


def test_close_pairs_equal_the_kd_tree(rng):
    for k in range(40):
        n = int(rng.integers(2, 400))
        d = 3 if k % 2 else 2
        P = rng.uniform(-1, 1, (n, d))
        if k % 4 == 0:
            P = np.round(P, 1)                                       # exact duplicates, shared coordinates
        if k % 4 == 1:
            P[:, 0] = 0.25                                           # all on one line across the sweep
        r = float(rng.choice([1e-12, 1e-3, 0.05, 0.3]))
        ref = cKDTree(P).query_pairs(r, output_type="ndarray")
        ref = ref[np.lexsort((ref[:, 1], ref[:, 0]))] if len(ref) else ref.reshape(0, 2)
        i, j = close_pairs(P, r)
        np.testing.assert_array_equal(np.c_[i, j].reshape(-1, 2), ref)


def test_near_degenerate_polygons():
    # a sliver triangle folded onto itself: an adjacent fold, named as by the all-pairs test
    T = np.array([[0.0, 0.0], [0.5, 0.0], [0.25, 1e-20]])
    assert all_pairs_first_crossing(T) == tuple(hb.polygon_self_intersections(T)[0])
    with pytest.raises(ValueError, match="self-intersecting"):
        check_planar_polygon(T)
    # a vertex touching a non-adjacent edge (T junction)
    Q = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 0.0], [0.0, 1.0]])
    assert all_pairs_first_crossing(Q) == tuple(hb.polygon_self_intersections(Q)[0])
    with pytest.raises(ValueError, match=r"edges \d and \d cross"):
        check_planar_polygon(Q)
    # a tiny polygon near the rim is still a polygon
    t = np.linspace(0, 2 * np.pi, 1024, endpoint=False)
    rim = hb.convert(np.c_[1e-6 * np.cos(t) + 0.99999, 1e-6 * np.sin(t)], "klein", "poincare")
    check_polygon(rim, "poincare", convex=True)


def test_the_turn_shortcut_only_accepts_what_the_sweep_accepts(rng):
    """planar._proper_convex (turns alone) against the self-intersection sweep and the strict
    turn test: wherever it says "simple and strictly convex", both agree; stars, a pentagram
    (every turn one way, two full turns) and flat turns go to the sweep."""
    cases = []
    for n in (3, 4, 5, 16, 300):
        t = np.sort(rng.uniform(0, 2 * np.pi, n))
        cases.append(np.c_[np.cos(t), np.sin(t)] * rng.uniform(0.1, 2.0))          # convex, random
        cases.append(np.c_[np.cos(t), 0.05 * np.sin(t)][::-1])                        # thin, clockwise
        cases.append(star(rng, max(n, 5)))
    t = 2 * np.pi * np.arange(5) / 5
    pentagram = np.c_[np.cos(t), np.sin(t)][[0, 2, 4, 1, 3]]
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    flat = np.insert(square, 1, [0.5, 1e-13], axis=0)                        # a turn of sine ~1e-13
    tiny_edge = np.array([[0.0, 0.0], [1.0 - 1e-11, 0.0], [1.0, 1e-11], [1.0, 1.0], [0.0, 1.0]])  # a cut corner
    cases += [pentagram, flat, tiny_edge]
    proved = []
    for P in cases:
        if planar._proper_convex(P):
            proved.append(len(P))
            assert len(planar.polygon_self_intersections(P)) == 0
            assert planar._convex_turns(P, strict=True)
            check_planar_polygon(P, "polygon", convex=True)
    assert len(proved) == 11                       # the random convex and thin ones, and tiny_edge
    assert not planar._proper_convex(pentagram) and not planar._proper_convex(flat)
    with pytest.raises(ValueError, match="self-intersecting"):
        check_planar_polygon(pentagram)
    with pytest.raises(ValueError, match="strictly convex"):
        check_planar_polygon(flat, "polygon", convex=True)


def test_folds_are_the_adjacent_pairs_that_turn_back(rng):
    """planar._folds (on the vertex arrays) against the definition pair by pair: adjacent
    edges fold where, at their shared vertex, the far ends lie on one ray (integer-grid
    polylines: many collinear turns, both ways)."""
    found = 0
    for _ in range(200):
        n = int(rng.integers(3, 12))
        P = np.cumsum(rng.choice([-1, 0, 1], (n, 2)), axis=0).astype(float)
        if (np.diff(P, axis=0) == 0).all(axis=1).any() or (P[0] == P[-1]).all():
            continue                                  # a repeated vertex: no turn to speak of
        for closed in (True, False):
            ne = n if closed else n - 1
            ref = []
            for i in range(ne):
                for j in range(i + 1, ne):
                    if j == i + 1:
                        sv, ea, eb = P[j], P[i], P[(j + 1) % n]
                    elif closed and i == 0 and j == ne - 1:
                        sv, ea, eb = P[0], P[1], P[ne - 1]
                    else:
                        continue
                    u, v = ea - sv, eb - sv
                    if u[0] * v[1] - u[1] * v[0] == 0 and u @ v > 0:       # exact on the grid
                        ref.append((i, j))
            i, j = planar._folds(P, ne, closed)
            assert list(zip(i.tolist(), j.tolist())) == sorted(set(ref))
            found += len(ref)
    assert found > 20
