"""Spherical barycentric coordinates (curvature +1; Langer, Belyaev & Seidel 2006).

The reference is the textbook construction done in 50 digits with mpmath:
normalize, a tangent frame at the query by Gram-Schmidt, the gnomonic images
``v_i / <v, v_i>``, planar coordinates there (angles by atan2, areas by cross
products), ``lambda_i = lambda_hat_i / cos(theta_i)``.  It shares no code with
hyperbary.
"""

import mpmath as mp
import numpy as np
import pytest

import hyperbary as hb
from hyperbary.coordinates import check_sphere_polygon
from hyperbary.models import sphere_distance

mp.mp.dps = 50
SEED = 20261215


# --------------------------------------------------------------------------
# the mpmath reference

def _mp_unit(x):
    v = [mp.mpf(float(c)) for c in x]
    n = mp.sqrt(sum(c * c for c in v))
    return [c / n for c in v], n


def _dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def _mp_planar(p, kind):
    """Planar coordinates of the origin w.r.t. the polygon p (list of [x, y])."""
    n = len(p)
    r = [mp.sqrt(q[0] ** 2 + q[1] ** 2) for q in p]
    A = [(p[i][0] * p[(i + 1) % n][1] - p[i][1] * p[(i + 1) % n][0]) / 2 for i in range(n)]
    if kind == "mean_value":
        alpha = [mp.atan2(2 * A[i], p[i][0] * p[(i + 1) % n][0] + p[i][1] * p[(i + 1) % n][1]) for i in range(n)]
        w = [(mp.tan(alpha[i - 1] / 2) + mp.tan(alpha[i] / 2)) / r[i] for i in range(n)]
    elif kind == "wachspress":
        w = []
        for i in range(n):
            a, b, c = p[i - 1], p[i], p[(i + 1) % n]
            C = ((b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])) / 2
            w.append(C / (A[i - 1] * A[i]))
    else:
        # cot of the angles opposite the edge (0, p_i) in the triangles at both sides
        w = []
        for i in range(n):
            a, b, c = p[i - 1], p[i], p[(i + 1) % n]
            def cot_at(q, s, t):       # angle at q in the triangle (q, s, t)
                u, v = [s[0] - q[0], s[1] - q[1]], [t[0] - q[0], t[1] - q[1]]
                return (u[0] * v[0] + u[1] * v[1]) / abs(u[0] * v[1] - u[1] * v[0])
            w.append(cot_at(a, [0, 0], b) + cot_at(c, [0, 0], b))
    tot = sum(w)
    return [wi / tot for wi in w]


def reference(x, polygon, kind):
    """Coordinates of the float point x w.r.t. the float polygon (its vertices as given:
    sum lambda_i V_i = x)."""
    v, nv = _mp_unit(x)
    U, norms = zip(*[_mp_unit(q) for q in polygon])
    # tangent frame at v: Gram-Schmidt from the axis least aligned with v
    k = min(range(3), key=lambda i: abs(v[i]))
    a = [mp.mpf(1) if i == k else mp.mpf(0) for i in range(3)]
    c = _dot(a, v)
    e1 = [a[i] - c * v[i] for i in range(3)]
    n1 = mp.sqrt(_dot(e1, e1))
    e1 = [q / n1 for q in e1]
    e2 = [v[1] * e1[2] - v[2] * e1[1], v[2] * e1[0] - v[0] * e1[2], v[0] * e1[1] - v[1] * e1[0]]
    cos = [_dot(v, u) for u in U]
    hat = [[u[i] / ci - v[i] for i in range(3)] for u, ci in zip(U, cos)]
    p = [[_dot(h, e1), _dot(h, e2)] for h in hat]
    lam_hat = _mp_planar(p, kind)
    return np.array([float(lh / ci * nv / ni) for lh, ci, ni in zip(lam_hat, cos, norms)])


# --------------------------------------------------------------------------
# configurations

def chart(A):
    """Points of the gnomonic chart at the pole (straight lines: great circles) on the sphere."""
    A = np.asarray(A, dtype=np.float64)
    S = np.concatenate([A, np.ones(A.shape[:-1] + (1,))], axis=-1)
    return S / np.linalg.norm(S, axis=-1, keepdims=True)


def cap_polygon(radius, n=5, phase=0.2):
    """A convex n-gon inscribed in the circle of angular radius ``radius`` about the pole, irregular."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False) + phase
    t = t + 0.25 * np.sin(2 * t + 1) * (2 * np.pi / n) / 2
    rho = np.full(n, float(radius))
    return np.c_[np.sin(rho) * np.cos(t), np.sin(rho) * np.sin(t), np.cos(rho)]


def cap_points(radius, m, rng):
    """Points at angular distance < radius from the pole."""
    rho = radius * np.sqrt(rng.uniform(0, 1, m))
    t = rng.uniform(0, 2 * np.pi, m)
    return np.c_[np.sin(rho) * np.cos(t), np.sin(rho) * np.sin(t), np.cos(rho)]


def rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


SIZES = [1e-6, 1e-3, 0.1, 0.5, 1.0, 1.3, 1.5, np.pi / 2 - 1e-3]


def configuration(size, rng, m=6):
    """A polygon of angular radius ``size``, randomly rotated, and queries inside it that see
    every vertex within 90 degrees (the domain of the construction)."""
    R = rotation(rng)
    P = cap_polygon(size)
    W = rng.dirichlet(np.ones(len(P)), m)
    X = W @ P
    X /= np.linalg.norm(X, axis=1)[:, None]
    # pulled towards the pole (the polygon is star-shaped from it) where a vertex would be
    # 90 degrees away or more
    alpha = np.arctan2(np.hypot(X[:, 0], X[:, 1]), X[:, 2])
    phi = np.arctan2(X[:, 1], X[:, 0])
    alpha = np.minimum(alpha, 0.9 * (np.pi / 2 - size))
    X = np.c_[np.sin(alpha) * np.cos(phi), np.sin(alpha) * np.sin(phi), np.cos(alpha)]
    return X @ R.T, P @ R.T


# --------------------------------------------------------------------------
# properties

@pytest.mark.parametrize("kind", hb.KINDS)
@pytest.mark.parametrize("size", SIZES)
def test_reproduction_and_sum(kind, size):
    rng = np.random.default_rng(SEED)
    X, P = configuration(size, rng, m=200)
    lam = hb.barycentric_coordinates(X, P, kind, model="sphere")
    assert np.isfinite(lam).all()
    # to the rounding of the sum (|lambda| grows like 1 / cos(theta) near a hemisphere)
    err = np.abs(hb.reconstruct(lam, P, model="sphere") - X).max(axis=1)
    assert (err <= 4e-16 * (1 + np.abs(lam).sum(axis=1))).all()
    # sum lambda_i = sum lambda_hat_i / cos(theta_i) >= 1 where lambda_hat >= 0
    if kind != "discrete_harmonic":
        assert (lam >= 0).all() and (lam.sum(axis=1) >= 1 - 1e-15).all()


@pytest.mark.parametrize("kind", hb.KINDS)
@pytest.mark.parametrize("size", [1e-6, 0.5, 0.7])
def test_lagrange(kind, size):
    P = cap_polygon(size, n=6) @ rotation(np.random.default_rng(SEED)).T
    lam = hb.barycentric_coordinates(P, P, kind, model="sphere")
    np.testing.assert_array_equal(lam, np.eye(6))


def slerp_edge_points(P, t):
    a, b = P, np.roll(P, -1, axis=0)
    return np.concatenate([hb.geodesic(a, b, s, model="sphere") for s in t])


def assert_sin_weights(lam, E, P, repeats):
    """``lam`` at the edge points ``E = slerp_edge_points(P, t)`` (``repeats = len(t)``) is exactly
    0 off the edge's two vertices and sin d(v, v_j) / sin c, sin d(v, v_i) / sin c on them."""
    n = len(P)
    i = np.tile(np.arange(n), repeats)
    j = (i + 1) % n
    c = sphere_distance(P[i], P[j])
    expect = np.zeros_like(lam)
    rows = np.arange(len(E))
    expect[rows, i] = np.sin(sphere_distance(E, P[j])) / np.sin(c)
    expect[rows, j] = np.sin(sphere_distance(E, P[i])) / np.sin(c)
    support = expect != 0
    assert (lam[~support] == 0.0).all()
    np.testing.assert_allclose(lam[support], expect[support], rtol=1e-9)


@pytest.mark.parametrize("kind", hb.KINDS)
# (on a polygon of size 1e-6, a rounded point of an edge is off it by ~1e-10 of the size:
# exact zeros need an edge that float64 can hold points of)
# (up to 45 degrees every point of the polygon sees every vertex within 90 degrees)
@pytest.mark.parametrize("size", [0.05, 0.3, 0.7, 0.78])
def test_edges_get_the_sin_weights(kind, size):
    P = cap_polygon(size, n=6) @ rotation(np.random.default_rng(SEED)).T
    t = np.array([1e-6, 0.25, 0.5, 0.9, 1 - 1e-6])
    E = slerp_edge_points(P, t)
    lam = hb.barycentric_coordinates(E, P, kind, model="sphere")
    assert_sin_weights(lam, E, P, len(t))
    np.testing.assert_allclose(hb.reconstruct(lam, P, model="sphere"), E, rtol=0, atol=1e-15)


@pytest.mark.parametrize("kind", hb.KINDS)
@pytest.mark.parametrize("size", [1e-5, 0.4, 1.2])
def test_rotation_invariance(kind, size):
    rng = np.random.default_rng(SEED)
    X, P = configuration(size, rng, m=100)
    lam = hb.barycentric_coordinates(X, P, kind, model="sphere")
    # rotating rounds every point by ~eps, which moves the configuration by eps / size of its size
    rtol = 1e-13 + 4 * np.finfo(float).eps / size
    for _ in range(3):
        R = rotation(rng)
        for M in (R, -R):                    # a rotation, and a rotation with a reflection
            np.testing.assert_allclose(hb.barycentric_coordinates(X @ M.T, P @ M.T, kind, model="sphere"),
                                       lam, rtol=rtol, atol=rtol * np.abs(lam).max())


# relative error of lambda against 50 digits, per polygon size (measured: see test_accuracy_figures)
@pytest.mark.parametrize("kind", hb.KINDS)
@pytest.mark.parametrize("size", SIZES)
def test_against_mpmath(kind, size):
    rng = np.random.default_rng(SEED)
    X, P = configuration(size, rng)
    lam = hb.barycentric_coordinates(X, P, kind, model="sphere")
    ref = np.array([reference(x, P, kind) for x in X])
    rel = np.abs(lam - ref).max() / np.abs(ref).max()
    # measured (test_accuracy_figures): <= 1.3e-15 up to 1.5 rad, 1.7e-13 at pi/2 - 1e-3, where
    # cos(theta_i) ~ 1e-4 is itself known only to ~eps / cos(theta_i) from the rounded inputs
    bound = 1e-14 if size <= 1.5 else 1e-12
    assert rel <= bound, (size, rel)


@pytest.mark.parametrize("kind", hb.KINDS)
def test_small_limit_is_the_planar_coordinates_of_the_gnomonic_image(kind):
    rng = np.random.default_rng(SEED)
    t = np.linspace(0, 2 * np.pi, 6, endpoint=False) + 0.3
    A = np.c_[np.cos(t), np.sin(t)] * (1 + 0.2 * np.sin(2 * t))[:, None]
    a = rng.uniform(-0.4, 0.4, (50, 2))
    planar = hb.barycentric_coordinates(a, A, kind, model="euclidean")
    errs = []
    for eps in (1e-3, 1e-5, 1e-7):
        lam = hb.barycentric_coordinates(chart(eps * a), chart(eps * A), kind, model="sphere")
        errs.append(np.abs(lam - planar).max())
    # O(eps^2) (the spherical correction), down to rounding: the naive textbook route stops at ~1e-9
    assert errs[0] < 1e-5 and errs[1] < 1e-9 and errs[2] < 1e-13, errs


@pytest.mark.parametrize("kind", hb.KINDS)
def test_outside(kind):
    rng = np.random.default_rng(SEED)
    P = cap_polygon(0.4)
    rho, az = rng.uniform(0.6, 1.0, 100), rng.uniform(0, 2 * np.pi, 100)
    X = np.c_[np.sin(rho) * np.cos(az), np.sin(rho) * np.sin(az), np.cos(rho)]   # outside, every vertex visible
    lam = hb.barycentric_coordinates(X, P, kind, model="sphere")
    if kind == "mean_value":
        assert np.isfinite(lam).all() and (lam < 0).any()
        np.testing.assert_allclose(hb.reconstruct(lam, P, model="sphere"), X, atol=1e-14)
        ref = np.array([reference(x, P, kind) for x in X[:5]])
        np.testing.assert_allclose(lam[:5], ref, rtol=1e-13)
    else:
        assert np.isnan(lam).all()
    # beyond the gnomonic image's domain (a vertex 90 degrees or more away), outside the polygon:
    # NaN for Wachspress and discrete harmonic; mean value coordinates continue (Langer et al.)
    far = np.array([[0.0, 0.0, -1.0], [np.sin(2.2), 0.0, np.cos(2.2)], [0.6, 0.0, -0.8]])
    lam = hb.barycentric_coordinates(far, P, kind, model="sphere")
    if kind == "mean_value":
        assert np.isfinite(lam).all()
        np.testing.assert_allclose(hb.reconstruct(lam, P, model="sphere"), far, atol=1e-14)
        np.testing.assert_allclose(lam, [reference_langer(x, P) for x in far], rtol=1e-13)
    else:
        assert np.isnan(lam).all()


def reference_langer(x, polygon):
    """Spherical mean value coordinates from angles (Langer et al. 2006, in 50 digits):
    w_i = (tan(alpha_{i-1}/2) + tan(alpha_i/2)) / sin(theta_i), lambda = w / sum w_j cos(theta_j);
    valid wherever no vertex is the query or its antipode."""
    v, nv = _mp_unit(x)
    U, norms = zip(*[_mp_unit(q) for q in polygon])
    n = len(U)
    T = [[u[k] - _dot(v, u) * v[k] for k in range(3)] for u in U]
    def det(a, b, c):
        return (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
    alpha = [mp.atan2(det(v, T[i], T[(i + 1) % n]), _dot(T[i], T[(i + 1) % n])) for i in range(n)]
    sin = [mp.sqrt(_dot(t, t)) for t in T]
    cos = [_dot(v, u) for u in U]
    w = [(mp.tan(alpha[i - 1] / 2) + mp.tan(alpha[i] / 2)) / sin[i] for i in range(n)]
    tot = sum(wi * ci for wi, ci in zip(w, cos))
    return np.array([float(wi / tot * nv / ni) for wi, ni in zip(w, norms)])


@pytest.mark.parametrize("size", [1.0, 1.5, np.pi / 2 - 1e-3])
def test_mean_value_and_wachspress_inside_polygons_wider_than_90_degrees(size):
    # points near the boundary of a wide polygon see the far vertices beyond 90 degrees
    rng = np.random.default_rng(SEED)
    P = cap_polygon(size) @ rotation(rng).T
    W = rng.dirichlet(0.3 * np.ones(5), 40)
    X = W @ P
    X /= np.linalg.norm(X, axis=1)[:, None]
    assert (X @ P.T).min() < 0                          # some vertex beyond 90 degrees
    lam = hb.mean_value_coordinates(X, P, model="sphere")
    assert np.isfinite(lam).all() and (lam > 0).all()
    np.testing.assert_allclose(hb.reconstruct(lam, P, model="sphere"), X, atol=1e-14)
    ref = np.array([reference_langer(x, P) for x in X])
    # measured 2e-16, 1e-15, 1.6e-13 (size 1, 1.5, pi/2 - 1e-3): near a hemisphere the normalisation
    # sum lambda_hat_j cos(theta_j) adds terms of both signs, cos(theta_j) ~ +-1e-3
    rel = np.abs(lam - ref).max() / np.abs(ref).max()
    assert rel <= (1e-14 if size <= 1.5 else 1e-12), rel
    # Wachspress coordinates are projectively invariant: defined in the whole polygon (the
    # homogeneous formula); discrete harmonic ones are not, and are the rational continuation of
    # the per-query construction (tests/test_sphere_dh.py)
    wach = hb.wachspress_coordinates(X, P, model="sphere")
    assert np.isfinite(wach).all() and (wach > 0).all()
    np.testing.assert_allclose(hb.reconstruct(wach, P, model="sphere"), X, atol=1e-14)
    ref = np.array([reference_wachspress_homogeneous(x, P) for x in X])
    rel = np.abs(wach - ref).max() / np.abs(ref).max()
    assert rel <= (1e-14 if size <= 1.5 else 1e-12), rel
    dh = hb.discrete_harmonic_coordinates(X, P, model="sphere")
    assert np.isfinite(dh).all()
    err = np.abs(hb.reconstruct(dh, P, model="sphere") - X).max(axis=1)
    assert (err <= 1e-14 * (1 + np.abs(dh).sum(axis=1))).all()


def _det(a, b, c):
    return (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0]))


def reference_wachspress_homogeneous(x, polygon):
    """Spherical Wachspress coordinates from determinants (50 digits):
    w_i = det(v_{i-1}, v_i, v_{i+1}) / (det(v, v_{i-1}, v_i) det(v, v_i, v_{i+1})),
    lambda = w / sum w_j cos(theta_j); eq. (9) with cos written without a projection plane."""
    v, nv = _mp_unit(x)
    U, norms = zip(*[_mp_unit(q) for q in polygon])
    n = len(U)
    w = [_det(U[i - 1], U[i], U[(i + 1) % n]) / (_det(v, U[i - 1], U[i]) * _det(v, U[i], U[(i + 1) % n]))
         for i in range(n)]
    tot = sum(wi * _dot(v, u) for wi, u in zip(w, U))
    return np.array([float(wi / tot * nv / ni) for wi, ni in zip(w, norms)])


def test_accuracy_figures():
    """Not an assertion of new numbers: prints the table quoted in the docs (run with -s)."""
    rng = np.random.default_rng(SEED)
    for size in SIZES:
        rels = []
        for kind in hb.KINDS:
            X, P = configuration(size, rng)
            lam = hb.barycentric_coordinates(X, P, kind, model="sphere")
            ref = np.array([reference(x, P, kind) for x in X])
            rels.append(np.abs(lam - ref).max() / np.abs(ref).max())
        print(f"size {size:.6g}: " + "  ".join(f"{k} {r:.2e}" for k, r in zip(hb.KINDS, rels)))


# --------------------------------------------------------------------------
# refusals

def _pent():
    return cap_polygon(0.4)


REFUSALS = [
    # (points, polygon, kind, message)
    (np.array([[0.0, 0.0, 1.001]]), _pent(), "mean_value", "points must lie on the unit sphere"),
    (np.array([[0.0, np.nan, 1.0]]), _pent(), "mean_value", "points contains NaN"),
    (np.array([[0.0, 1.0]]), _pent(), "mean_value", r"points must have shape \(\.\.\., 3\)"),
    (np.array([[0.0, 0.0, 1.0]]), _pent() * 1.01, "mean_value", "polygon must lie on the unit sphere"),
    (np.array([[0.0, 0.0, 1.0]]), _pent()[:2], "mean_value", "n >= 3"),
    (np.array([[0.0, 0.0, 1.0]]), np.vstack([_pent(), _pent()[:1]]), "mean_value", r"repeated vertices \(0 and 5\)"),
    (np.array([[0.0, 0.0, 1.0]]), np.vstack([_pent()[:3], -_pent()[:1]]), "mean_value",
     r"antipodal vertices \(0 and 3\)"),
    (np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0, 0], [-0.5, 0.75 ** 0.5, 0], [-0.5, -0.75 ** 0.5, 0]]),
     "mean_value", "must lie inside an open hemisphere"),
    (np.array([[0.0, 0.0, 1.0]]), chart([[0.2, 0.2], [-0.2, -0.2], [0.2, -0.2], [-0.2, 0.2]]), "mean_value",
     r"self-intersecting \(edges 0 and 2"),
    (np.array([[0.0, 0.0, 1.0]]), chart([[0.6, 0], [0.1, 0.1], [0, 0.6], [-0.1, 0.1], [-0.6, 0], [0, -0.6]]),
     "wachspress", "strictly convex"),
    (np.array([[0.0, 0.0, 1.0]]), chart([[0.6, 0], [0.1, 0.1], [0, 0.6], [-0.1, 0.1], [-0.6, 0], [0, -0.6]]),
     "discrete_harmonic", "strictly convex"),
]


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("X, P, kind, message", REFUSALS)
def test_refusals(X, P, kind, message, backend):
    if backend == "numba":
        pytest.importorskip("numba", reason="numba is the [fast] extra")
    with hb.use_backend(backend), pytest.raises(ValueError, match=message):
        hb.barycentric_coordinates(X, P, kind, model="sphere")


def test_a_polygon_whose_mean_direction_is_not_a_centre_is_accepted():
    # two vertices at the pole, one 175 degrees away: the mean direction sees that one beyond
    # 90 degrees, a tilted hemisphere holds all three (found by the linear program)
    P = np.array([[0.0, 0.0, 1.0], [0.0, np.sin(0.01), np.cos(0.01)],
                  [np.sin(np.radians(175)), 0.0, np.cos(np.radians(175))]])
    m = P.sum(axis=0) / np.linalg.norm(P.sum(axis=0))
    assert (P @ m).min() < 0
    assert check_sphere_polygon(P).shape == (3, 3)


def test_convert_refuses_the_sphere():
    with pytest.raises(ValueError, match="source='sphere' cannot be converted.*different geometries"):
        hb.convert([[0.0, 0.0, 1.0]], "sphere", "poincare")
    with pytest.raises(ValueError, match="target='sphere' cannot be converted"):
        hb.convert([[0.0, 0.0]], "poincare", "sphere")


def test_sphere_is_not_one_of_the_hyperbolic_models():
    assert "sphere" not in hb.MODELS
    assert hb.models.GEOMETRIES["spherical"] == ("sphere",)


# --------------------------------------------------------------------------
# distance and geodesics

def test_great_circle_distance_is_accurate_near_0_and_near_pi():
    for d in (1e-12, 1e-8, 1e-3, 1.0, np.pi - 1e-3, np.pi - 1e-8):
        b = np.array([np.sin(d), 0.0, np.cos(d)])
        exact = float(mp.atan2(mp.sqrt(mp.mpf(b[0]) ** 2 + mp.mpf(b[1]) ** 2), mp.mpf(b[2])))
        got = float(hb.distance([0.0, 0.0, 1.0], b, model="sphere"))
        assert abs(got - exact) <= 2e-16 * exact, d


def test_slerp():
    rng = np.random.default_rng(SEED)
    a, b = cap_points(1.0, 20, rng), cap_points(1.0, 20, rng)
    d = sphere_distance(a, b)
    for t in (0.0, 0.3, 1.0):
        g = hb.geodesic(a, b, t, model="sphere")
        np.testing.assert_allclose(np.linalg.norm(g, axis=1), 1.0, atol=1e-15)
        np.testing.assert_allclose(sphere_distance(a, g), t * d, atol=1e-14)
        np.testing.assert_allclose(sphere_distance(g, b), (1 - t) * d, atol=1e-14)
    with pytest.raises(ValueError, match="must not be antipodal"):
        hb.geodesic([0.0, 0.0, 1.0], [0.0, 0.0, -1.0], 0.5, model="sphere")


# --------------------------------------------------------------------------
# array libraries

@pytest.mark.parametrize("kind", hb.KINDS)
def test_torch_equals_numpy_and_differentiates(kind):
    torch = pytest.importorskip("torch", reason="torch is optional")
    pytest.importorskip("array_api_compat", reason="array-api-compat is part of the [test] extra")
    rng = np.random.default_rng(SEED)
    X, P = configuration(0.6, rng, m=50)
    with hb.use_backend("numpy"):
        ref = hb.barycentric_coordinates(X, P, kind, model="sphere")
    Xt = torch.tensor(X, requires_grad=True)
    got = hb.barycentric_coordinates(Xt, torch.tensor(P), kind, model="sphere")
    np.testing.assert_allclose(got.detach().numpy(), ref, rtol=0, atol=1e-14)
    # the gradient of a linear reproduction: d/dX (lambda @ P) = identity
    rec = got @ torch.tensor(P)
    rec[:, 1].sum().backward()
    np.testing.assert_allclose(Xt.grad.numpy(), np.tile([0.0, 1.0, 0.0], (50, 1)), atol=1e-12)


def test_dask_points():
    da = pytest.importorskip("dask.array", reason="dask is optional")
    rng = np.random.default_rng(SEED)
    X, P = configuration(0.6, rng, m=40)
    lazy = hb.barycentric_coordinates(da.from_array(X, chunks=(16, 3)), P, "wachspress", model="sphere")
    np.testing.assert_array_equal(lazy.compute(), hb.barycentric_coordinates(X, P, "wachspress", model="sphere"))


# --------------------------------------------------------------------------
# cage deformation and morph on the sphere

@pytest.mark.parametrize("kind", hb.KINDS)
def test_cage_deformation_on_the_sphere(kind):
    rng = np.random.default_rng(SEED)
    t = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    P = chart(0.5 * np.c_[np.cos(t), np.sin(t)])
    Q = chart(np.c_[0.5 * np.cos(t) + 0.2, 0.35 * np.sin(t)])
    R = rotation(rng)
    P, Q = P @ R.T, Q @ R.T
    f = hb.CageDeformation(P, Q, kind, model="sphere")
    np.testing.assert_allclose(f(P), Q, atol=1e-15)
    X = chart(rng.uniform(-0.3, 0.3, (100, 2))) @ R.T
    Y = f(X)
    np.testing.assert_allclose(np.linalg.norm(Y, axis=1), 1.0, atol=1e-15)
    assert np.isfinite(Y).all()
    np.testing.assert_allclose(hb.CageDeformation(P, P, kind, model="sphere")(X), X, atol=1e-15)
    # rotation-equivariant: f_{RP -> RQ}(R x) = R f(x)
    S = rotation(rng)
    g = hb.CageDeformation(P @ S.T, Q @ S.T, kind, model="sphere")
    np.testing.assert_allclose(g(X @ S.T), Y @ S.T, atol=1e-13)
    # the inverse: Newton's method in the tangent plane, d(f(x), y) <= 1e-10
    Xi, rep = f.inverse(np.vstack([Y, -Q[:1]]), errors="nan", full_output=True)
    assert rep.converged[:-1].all() and rep.outside[-1] and np.isnan(Xi[-1]).all()
    assert (rep.residual[:-1] <= 1e-10).all()
    np.testing.assert_allclose(Xi[:-1], X, atol=1e-9)
    with pytest.raises(ValueError, match="1 of 1 point\\(s\\) cannot be inverted \\(1 outside"):
        f.inverse(-Q[:1])
    with pytest.raises(ValueError, match="points must lie on the unit sphere"):
        f.inverse(2 * Y)
    with pytest.raises(ValueError, match="source and target must have the same number of vertices"):
        hb.CageDeformation(P, Q[:5], kind, model="sphere")
    with pytest.raises(ValueError, match="target must lie on the unit sphere"):
        hb.CageDeformation(P, 2 * Q, kind, model="sphere")


def test_cage_deformation_on_the_sphere_with_torch():
    torch = pytest.importorskip("torch", reason="torch is optional")
    pytest.importorskip("array_api_compat", reason="array-api-compat is part of the [test] extra")
    t = np.linspace(0, 2 * np.pi, 5, endpoint=False)
    P = chart(0.5 * np.c_[np.cos(t), np.sin(t)])
    Q = chart(np.c_[0.5 * np.cos(t) + 0.1, 0.4 * np.sin(t)])
    X = chart(np.random.default_rng(SEED).uniform(-0.3, 0.3, (20, 2)))
    f = hb.CageDeformation(P, Q, model="sphere")
    np.testing.assert_allclose(f(torch.tensor(X)).numpy(), f(X), atol=1e-15)


@pytest.mark.parametrize("kind", hb.KINDS)
def test_morph_on_the_sphere(kind):
    t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    c0 = chart(0.3 * np.c_[np.cos(t), np.sin(t)])
    c1 = chart(0.2 * np.c_[np.cos(t) + 0.3, 1.5 * np.sin(t)])
    cage = chart(0.9 * np.c_[np.cos(t[::5]), np.sin(t[::5])])
    times = np.array([0.0, 0.25, 0.5, 1.0])
    F = hb.morph_curves(c0, c1, cage, times, model="sphere", kind=kind)
    assert F.shape == (4, 40, 3)
    np.testing.assert_allclose(F[0], c0, atol=1e-15)
    np.testing.assert_allclose(F[-1], c1, atol=1e-15)
    # the interpolated coordinates reconstruct the pointwise great-circle interpolation
    for k, s in enumerate(times):
        np.testing.assert_allclose(F[k], hb.geodesic(c0, c1, s, model="sphere"), atol=1e-15)
    # the intrinsic method works on the sphere too (tests/test_morph_sphere.py)
    intr = hb.morph_curves(c0, c1, cage, times, model="sphere", method="intrinsic")
    np.testing.assert_allclose(intr[[0, -1]], F[[0, -1]], atol=1e-12)
    with pytest.raises(ValueError, match="curve1 must lie on the unit sphere"):
        hb.morph_curves(c0, 2 * c1, cage, times, model="sphere")


def test_cage_deformation_contains_target_on_the_sphere():
    rng = np.random.default_rng(SEED)
    t = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    R = rotation(rng)
    hexagon = np.c_[0.5 * np.cos(t) + 0.2, 0.35 * np.sin(t)]
    P = chart(0.5 * np.c_[np.cos(t), np.sin(t)]) @ R.T
    Q = chart(hexagon) @ R.T
    f = hb.CageDeformation(P, Q, model="sphere")
    A = rng.uniform(-1, 1, (500, 2))
    # in the gnomonic chart at R's pole the target is the planar hexagon (great circles are lines)
    expect = np.isfinite(hb.wachspress_coordinates(A, hexagon, model="euclidean")).all(axis=1)
    assert 0 < expect.sum() < len(A)
    np.testing.assert_array_equal(f.contains_target(chart(A) @ R.T), expect)
    assert f.contains_target(Q).all()                                           # boundary included
    assert not f.contains_target(-(chart(A) @ R.T)).any()                       # the far side
