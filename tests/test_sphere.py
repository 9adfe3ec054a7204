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
    i = np.tile(np.arange(6), len(t))
    j = (i + 1) % 6
    c = sphere_distance(P[i], P[j])
    expect = np.zeros_like(lam)
    rows = np.arange(len(E))
    expect[rows, i] = np.sin(sphere_distance(E, P[j])) / np.sin(c)
    expect[rows, j] = np.sin(sphere_distance(E, P[i])) / np.sin(c)
    support = expect != 0
    assert (lam[~support] == 0.0).all()
    np.testing.assert_allclose(lam[support], expect[support], rtol=1e-9)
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
    # beyond the construction's domain (a vertex 90 degrees or more away): NaN for every family
    far = np.array([[0.0, 0.0, -1.0], [np.sin(2.2), 0.0, np.cos(2.2)]])
    assert np.isnan(hb.barycentric_coordinates(far, P, kind, model="sphere")).all()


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
