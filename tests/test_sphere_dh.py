"""Discrete harmonic coordinates on the sphere beyond 90 degrees: the rational continuation.

The construction (eq. (9) with cos for cosh) takes the planar discrete harmonic
coordinates of the gnomonic images ``p_j = t_j / c_j`` seen from the query v
(``t_j`` the tangent part of ``v_j``, ``c_j = <v, v_j>``); it needs every
``c_j > 0``.  As a function of ``t, c`` it is rational, and the library
evaluates that rational function for ``c_j`` of either sign, with the limit
where one ``c_k = 0``.

The reference here is written from the other planar form (Floater's areas),
in 50 digits, in 3-D determinants (no tangent frame), with every division by
a ``c_j`` cleared::

    N_i = s_{i+1}^2 D_{i-1} c_{i-1} c_i - s_i^2 E_i c_{i-1} c_{i+1} + s_{i-1}^2 D_i c_i c_{i+1}
    lambda_i ~ N_i prod_{l not in {i-1, i, i+1}} c_l / (D_{i-1} D_i),   sum_j lambda_j c_j = 1

(``D_j = det(v, v_j, v_{j+1})``, ``E_j = det(v, v_{j-1}, v_{j+1})``,
``s_j^2 = 1 - c_j^2``); it is checked against the textbook gnomonic
construction of tests/test_sphere.py where every ``c_j > 0``.  It shares no code
with hyperbary.
"""

import mpmath as mp
import numpy as np
import pytest

import hyperbary as hb
from hyperbary.planar import planar_coordinates

from test_sphere import SEED, assert_sin_weights, cap_polygon, configuration, reference as reference_gnomonic, rotation, slerp_edge_points
from hyperbary.models import sphere_distance

mp.mp.dps = 50
EPS = np.finfo(float).eps
PATHS = ("numpy", "numba", "array_api_strict")


def coords(X, P, path="numpy"):
    X, P = np.asarray(X, dtype=np.float64), np.asarray(P, dtype=np.float64)
    if path == "numba":
        pytest.importorskip("numba", reason="numba is the [fast] extra")
    if path == "array_api_strict":
        xps = pytest.importorskip("array_api_strict", reason="array-api-strict is part of the [test] extra")
        pytest.importorskip("array_api_compat", reason="array-api-compat is part of the [test] extra")
        with hb.use_backend("numpy"):
            return np.from_dlpack(hb.discrete_harmonic_coordinates(xps.asarray(X), xps.asarray(P), model="sphere"))
    with hb.use_backend(path):
        return hb.discrete_harmonic_coordinates(X, P, model="sphere")


# --------------------------------------------------------------------------
# the reference

def _unit(x):
    v = [mp.mpf(float(a)) for a in x]
    n = mp.sqrt(sum(a * a for a in v))
    return [a / n for a in v], n


def _det(a, b, c):
    return (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0]))


def reference(x, polygon):
    """The cleared area form above, for the float point x and polygon as given
    (``sum lambda_i V_i = x``); defined where at most one ``c_j`` is 0."""
    v, nv = _unit(x)
    U, norms = zip(*[_unit(q) for q in polygon])
    n = len(U)
    c = [sum(a * b for a, b in zip(v, u)) for u in U]
    s2 = [1 - ci * ci for ci in c]
    D = [_det(v, U[j], U[(j + 1) % n]) for j in range(n)]
    E = [_det(v, U[j - 1], U[(j + 1) % n]) for j in range(n)]
    lam = []
    for i in range(n):
        ip, inn = (i - 1) % n, (i + 1) % n
        N = s2[inn] * D[ip] * c[ip] * c[i] - s2[i] * E[i] * c[ip] * c[inn] + s2[ip] * D[i] * c[i] * c[inn]
        rest = mp.fprod(c[l] for l in range(n) if l not in (ip, i, inn))
        lam.append(N * rest / (D[ip] * D[i]))
    tot = sum(a * b for a, b in zip(lam, c))
    return np.array([float(a / tot * nv / ni) for a, ni in zip(lam, norms)])


def regular(radius, n, phase=0.2):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False) + phase
    return np.c_[np.sin(radius) * np.cos(t), np.sin(radius) * np.sin(t), np.full(n, np.cos(radius))]


def inside(P, m, rng):
    """Queries all over the (convex) polygon: normalised positive combinations, some near the boundary."""
    W = np.concatenate([rng.dirichlet(np.ones(len(P)), m // 2), rng.dirichlet(0.2 * np.ones(len(P)), m - m // 2)])
    X = W @ P
    return X / np.linalg.norm(X, axis=1)[:, None]


def conditioning(lam, X, P):
    """Per query: ``max |lambda| kappa / min(|c_j|, 1)``, ``kappa = sum_j |lambda_j c_j|`` (``sum_j lambda_j
    c_j = 1``: the cancellation in the normalisation, large near the poles) and ``c_j = <v, v_j>`` known
    to ~eps absolute from the rounded inputs."""
    c = X @ P.T
    return np.abs(lam).max(axis=1) * np.abs(lam * c).sum(axis=1) / np.minimum(np.abs(c).min(axis=1), 1.0)


WIDE = [1.0, 1.3, 1.5, np.pi / 2 - 1e-2, np.pi / 2 - 1e-3]


def test_the_reference_is_the_gnomonic_construction_where_that_is_defined():
    rng = np.random.default_rng(SEED)
    for size in (1e-3, 0.3, 1.2):
        P = cap_polygon(size, n=6) @ rotation(rng).T
        X = inside(P, 20, rng)
        X = X[(X @ P.T > 0).all(axis=1)]
        assert len(X) >= 5
        for x in X:
            np.testing.assert_allclose(reference(x, P), reference_gnomonic(x, P, "discrete_harmonic"), rtol=1e-14)


# --------------------------------------------------------------------------
# properties

@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("n", [4, 5, 7])
@pytest.mark.parametrize("size", WIDE)
def test_everywhere_inside_a_wide_regular_polygon(size, n, path):
    rng = np.random.default_rng(SEED)
    P = regular(size, n) @ rotation(rng).T
    X = inside(P, 400, rng)
    assert (X @ P.T <= 0).any(axis=1).mean() > 0.3          # many queries see a vertex beyond 90 degrees
    lam = coords(X, P, path)
    assert np.isfinite(lam).all()
    # the continuation has poles inside (see below): |lambda| is not bounded, the error of the
    # sum is to its rounding
    err = np.abs(hb.reconstruct(lam, P, model="sphere") - X).max(axis=1)
    # (measured <= 3.4e-15 at pi/2 - 1e-3)
    assert (err <= 1e-14 * (1 + np.abs(lam).sum(axis=1))).all(), (err / (1 + np.abs(lam).sum(axis=1))).max()
    if path != "numpy":
        ref = coords(X, P, "numpy")
        # (BLAS's products round the frame differently): to the conditioning of each query
        assert (np.abs(lam - ref).max(axis=1) <= 1e-13 * conditioning(ref, X, P)).all()


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("size", [0.9, np.pi / 2 - 1e-3])
def test_lagrange_and_edges_of_a_wide_polygon(size, path):
    P = cap_polygon(size, n=6) @ rotation(np.random.default_rng(SEED)).T
    np.testing.assert_array_equal(coords(P, P, path), np.eye(6))
    t = np.array([1e-6, 0.25, 0.5, 0.9, 1 - 1e-6])
    E = slerp_edge_points(P, t)
    assert (E @ P.T < 0).any()                                  # edges seeing vertices beyond 90 degrees
    lam = coords(E, P, path)
    assert_sin_weights(lam, E, P, len(t))


def pole_polygon(n=6, radius=1.2):
    """A convex n-gon of angular radius ``radius`` with vertex 0 exactly at the pole (0, 0, 1),
    so that the equator (z = 0 exactly) is where <v, v_0> = 0 exactly, and crosses the polygon."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False) + np.pi
    t = t + 0.2 * np.sin(2 * t)
    Q = np.c_[np.sin(radius) * np.cos(t), np.sin(radius) * np.sin(t), np.full(n, np.cos(radius))]
    a = radius                                 # rotate about y: vertex 0 (azimuth pi) to the pole
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    P = Q @ R.T
    P[0] = [0.0, 0.0, 1.0]
    return P


@pytest.mark.parametrize("path", PATHS)
def test_continuity_across_a_vertex_at_90_degrees(path):
    P = pole_polygon()
    phi = np.linspace(-0.3, 0.3, 7)
    on = np.c_[np.cos(phi), np.sin(phi), np.zeros_like(phi)]
    assert (on @ P[0] == 0.0).all()
    lam0 = coords(on, P, path)
    assert np.isfinite(lam0).all()
    # the limit is a combination of v_{n-1}, v_0, v_1 only (the other weights vanish with c_0)
    np.testing.assert_array_equal(lam0[:, 2:-1], 0.0)
    np.testing.assert_allclose(hb.reconstruct(lam0, P, model="sphere"), on, rtol=0, atol=2e-15)
    np.testing.assert_allclose(lam0, [reference(x, P) for x in on], rtol=1e-13)
    scale = np.abs(lam0).max()

    def at(h):
        return np.c_[np.cos(phi) * np.sqrt(1 - h * h), np.sin(phi) * np.sqrt(1 - h * h), np.full_like(phi, h)]

    for sgn in (1.0, -1.0):
        slope = np.abs(coords(at(sgn * 1e-6), P, path) - lam0).max(axis=1) / 1e-6
        assert (slope < 1e3).all()
        for h in (1e-14, 1e-12, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-4):   # both sides of the threshold 1e-8
            near = at(sgn * h)
            lam = coords(near, P, path)
            assert np.isfinite(lam).all()
            # Lipschitz at the great circle: the limit is the value there
            assert (np.abs(lam - lam0).max(axis=1) <= 1.01 * slope * h + 1e-14 * scale).all() or h > 1e-6, (h, sgn)
            if h >= 1e-9:
                ref = np.array([reference(x, P) for x in near[::3]])
                np.testing.assert_allclose(lam[::3], ref, rtol=1e-13, atol=1e-14 * scale)


@pytest.mark.parametrize("path", PATHS)
def test_two_vertices_exactly_90_degrees_away_have_no_limit(path):
    # v = (0, 1, 0) is 90 degrees from v_0 and v_1 exactly; the continuation's value depends on the
    # direction it is approached from there (measured in 50 digits): NaN
    U = np.array([[1.0, 0, 0], [0, 0, 1.0], [-1.0, 1, -0.3], [-0.2, 1, -1]])
    P = U / np.linalg.norm(U, axis=1)[:, None]
    v = np.array([[0.0, 1.0, 0.0]])
    assert np.isnan(coords(v, P, path)).all()
    h = 1e-9
    a, b = reference([h, 1.0, 0.0], P), reference([0.0, 1.0, h], P)
    assert np.abs(a - b).max() > 0.5
    near = np.array([[h, 1.0, 0.0], [0.0, 1.0, h]])
    near /= np.linalg.norm(near, axis=1)[:, None]
    np.testing.assert_allclose(coords(near, P, path), [a, b], rtol=1e-6)


def test_the_continuation_has_poles_inside():
    # a square of angular radius 1: between these two points of it (every <v, v_j> of one sign
    # along the arc: v_0 beyond 90 degrees) the normalisation sum_j w_j changes sign
    P = regular(1.0, 4)
    a = np.array([-0.51464329, -0.34055046, 0.78687208])
    b = np.array([-0.53288338, -0.33065814, 0.77890981])
    lo, hi = a / np.linalg.norm(a), b / np.linalg.norm(b)
    assert np.isfinite(hb.wachspress_coordinates(np.stack([lo, hi]), P, model="sphere")).all()   # inside
    for _ in range(40):
        mid = (lo + hi) / np.linalg.norm(lo + hi)
        la = reference(lo, P)
        lm = reference(mid, P)
        # the pole is where lambda changes sign through infinity
        if np.sign(la[0]) == np.sign(lm[0]):
            lo = mid
        else:
            hi = mid
    assert np.sign(np.sign(P @ lo)).tolist() == np.sign(P @ a).tolist() == [-1.0, 1.0, 1.0, 1.0]
    big = reference(lo, P)
    assert np.abs(big).max() > 1e8
    lam = hb.discrete_harmonic_coordinates(lo, P, model="sphere")
    assert np.isnan(lam).all() or np.abs(lam).max() > 1e6


@pytest.mark.parametrize("path", PATHS)
def test_agrees_with_the_gnomonic_construction_where_every_vertex_is_within_90_degrees(path):
    # today's per-query construction is the lift of the planar function (a user's function takes
    # that route): the continuation is the same numbers, to a few ulps
    gnomonic = hb.lift_planar(lambda x, p: planar_coordinates(x, p, "discrete_harmonic"), convex=True)
    rng = np.random.default_rng(SEED)
    for size in (1e-6, 1e-3, 0.3, 1.0, 1.5, np.pi / 2 - 1e-3):
        X, P = configuration(size, rng, m=200)
        assert (X @ P.T > 0).all()
        old = gnomonic(X, P, model="sphere")
        new = coords(X, P, path)
        assert np.isfinite(old).all()
        assert (np.abs(new - old).max(axis=1) <= 16 * EPS * np.abs(old).max(axis=1)).all(), size


ACCURACY = [1e-6, 1e-3, 0.1, 0.5, 1.0, 1.3, 1.5, np.pi / 2 - 1e-3]


@pytest.mark.parametrize("size", ACCURACY)
def test_against_mpmath_everywhere_inside(size):
    rng = np.random.default_rng(SEED)
    P = cap_polygon(size) @ rotation(rng).T
    X = inside(P, 30, rng)
    lam = coords(X, P)
    ref = np.array([reference(x, P) for x in X])
    # per query, relative to its largest coordinate (near the poles of the continuation the
    # coordinates are large and as sensitive to the rounded inputs)
    rel = np.abs(lam - ref).max(axis=1) / np.abs(ref).max(axis=1)
    # measured (30 queries; test_accuracy_figures, 60): <= 6.4e-16 up to 0.5 rad, 1.1e-14, 1.3e-14, 6.8e-14
    # at 1, 1.3, 1.5 rad (rows near the poles, conditioning ~100), 4.2e-12 at pi/2 - 1e-3
    bound = {1.0: 5e-14, 1.3: 5e-14, 1.5: 2e-13}.get(size, 2e-15 if size < 1 else 1e-11)
    assert rel.max() <= bound, (size, rel.max())
    if size <= 1.5:
        # to the conditioning (measured <= 5.5 eps of it)
        assert (rel <= 16 * EPS * conditioning(ref, X, P) / np.abs(ref).max(axis=1)).all()


def test_accuracy_figures():
    """Not an assertion of new numbers: prints the table of the report (run with -s)."""
    for size in ACCURACY:
        rng = np.random.default_rng(SEED)
        P = cap_polygon(size) @ rotation(rng).T
        X = inside(P, 60, rng)
        lam = coords(X, P)
        ref = np.array([reference(x, P) for x in X])
        rel = np.abs(lam - ref).max(axis=1) / np.abs(ref).max(axis=1)
        beyond = (X @ P.T <= 0).any(axis=1).mean()
        print(f"size {size:.6g}: max {rel.max():.2e} median {np.median(rel):.2e} max |lambda| {np.abs(ref).max():.1e} "
              f"beyond 90 deg {beyond:.0%}")


@pytest.mark.parametrize("path", PATHS)
def test_rotation_invariance_of_a_wide_polygon(path):
    rng = np.random.default_rng(SEED)
    P = cap_polygon(1.3, n=6)
    X = inside(P, 100, rng)
    lam = coords(X, P, path)
    cond = np.abs(lam).sum(axis=1, keepdims=True)
    for _ in range(2):
        R = rotation(rng)
        for M in (R, -R):
            np.testing.assert_allclose(coords(X @ M.T, P @ M.T, path), lam, rtol=0, atol=1e-13 * cond.max())


@pytest.mark.parametrize("path", PATHS)
def test_outside_is_nan(path):
    rng = np.random.default_rng(SEED)
    P = cap_polygon(1.2, n=5)
    rho, az = rng.uniform(1.35, np.pi, 200), rng.uniform(0, 2 * np.pi, 200)
    X = np.c_[np.sin(rho) * np.cos(az), np.sin(rho) * np.sin(az), np.cos(rho)]
    X = X[~np.isfinite(hb.wachspress_coordinates(X, P, model="sphere")).all(axis=1)]   # outside
    # the antipodes of the polygon, of its vertices and of its edges' points too
    X = np.concatenate([X, -inside(P, 20, rng), -P, -slerp_edge_points(P, [0.3, 0.7])])
    assert np.isnan(coords(X, P, path)).all()
