"""Barycentric coordinates: reproduction, Lagrange, boundary, invariance, and
independent constructions agreeing."""

import numpy as np
import pytest

import hyperbary as hb
from hyperbary.planar import planar_coordinates

MODELS = ("hyperboloid", "poincare", "klein", "euclidean")


def regular(n, r=0.6, phase=0.3):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False) + phase
    return r * np.c_[np.cos(t), np.sin(t)]


def random_convex_klein(rng, n):
    """A random strictly convex polygon in the Klein disk (so geodesically convex)."""
    t = np.sort(rng.uniform(0, 2 * np.pi, n))
    return rng.uniform(0.4, 0.8) * np.c_[np.cos(t), np.sin(t)] + rng.uniform(-0.1, 0.1, 2)


def inside_klein(rng, K, m):
    """m random points inside the Klein polygon K (convex combinations)."""
    w = rng.dirichlet(np.ones(len(K)), m)
    return w @ K


def to_model(x, model, src="klein"):
    return x if model == "euclidean" else hb.convert(x, src, model)


STAR = np.array([[0.6, 0.0], [0.15, 0.15], [0.0, 0.6], [-0.15, 0.15], [-0.6, 0.0],
                 [-0.15, -0.15], [0.0, -0.6], [0.15, -0.15]])   # non-convex, simple


@pytest.mark.parametrize("kind", hb.KINDS)
@pytest.mark.parametrize("model", MODELS)
def test_reproduction_and_sums(rng, kind, model):
    for n in (3, 5, 9):
        K = random_convex_klein(rng, n)
        P, X = to_model(K, model), to_model(inside_klein(rng, K, 300), model)
        c = hb.barycentric_coordinates(X, P, kind=kind, model=model)
        assert c.shape == (300, n)
        np.testing.assert_allclose(hb.reconstruct(c, P, model=model), X, atol=1e-13 * (1 + np.abs(X).max()))
        tot = c.sum(-1)
        nonneg = np.all(c > -1e-14, axis=-1)
        if kind != "discrete_harmonic":
            assert np.all(nonneg)              # MVC and Wachspress are positive inside convex polygons
        if model in ("klein", "euclidean"):
            np.testing.assert_allclose(tot, 1.0, atol=1e-13)
        else:
            # sum lambda_i = sum lambda_hat_i / cosh(theta_i) <= 1 needs lambda_hat >= 0: it holds
            # wherever the coordinates are non-negative (every point, for MVC and Wachspress);
            # discrete harmonic ones can be negative inside and then sum to more than 1 (below)
            assert np.all(tot[nonneg] <= 1 + 1e-13) and np.all(tot > 0)


# a strictly convex pentagon in the Poincare disk (the hull of seeded random points)
DH_PENTAGON = np.array([[0.442, 0.499], [-0.496, 0.471], [-0.076, -0.12], [0.073, -0.312], [0.308, -0.272]])


@pytest.mark.parametrize("model", ("poincare", "hyperboloid"))
def test_discrete_harmonic_sum_exceeds_one_where_negative(model):
    """The paper's "sum <= 1" needs non-negative planar coordinates: discrete harmonic ones
    are negative at some interior points of a convex polygon, and there the sum exceeds 1."""
    assert hb.is_convex_polygon(hb.convert(DH_PENTAGON, "poincare", "klein"))
    P = to_model(DH_PENTAGON, model, "poincare")
    u = to_model(np.array([0.066, -0.279]), model, "poincare")
    c = hb.discrete_harmonic_coordinates(u, P, model=model)
    np.testing.assert_allclose(hb.reconstruct(c, P, model=model), u, atol=1e-13)
    assert c[1] < -0.02 and c.sum() > 1.01         # Poincare: 1.0127; hyperboloid: 1.0277
    # seeded interior points: some sum to more than 1; those with every coordinate >= 0 do not
    w = np.random.default_rng(5).dirichlet(np.ones(5), 20000)
    X = to_model(w @ hb.convert(DH_PENTAGON, "poincare", "klein"), model, "klein")
    c = hb.discrete_harmonic_coordinates(X, P, model=model)
    tot, nonneg = c.sum(-1), np.all(c >= 0, axis=-1)
    assert tot.max() > 1.01 and np.all(tot[nonneg] <= 1)
    for kind in ("mean_value", "wachspress"):
        assert hb.barycentric_coordinates(X, P, kind, model).sum(-1).max() <= 1


@pytest.mark.parametrize("kind", hb.KINDS)
@pytest.mark.parametrize("model", MODELS)
def test_lagrange_at_vertices(kind, model):
    P = to_model(regular(6), model, "poincare")
    np.testing.assert_allclose(hb.barycentric_coordinates(P, P, kind, model), np.eye(6), atol=1e-15)


@pytest.mark.parametrize("kind", hb.KINDS)
def test_on_edges_the_1d_sinh_coordinates(kind):
    P = hb.convert(regular(5), "poincare", "hyperboloid")
    t = np.array([0.1, 0.5, 0.77])
    for i in range(5):
        a, b = P[i], P[(i + 1) % 5]
        v = hb.geodesic(a, b, t, model="hyperboloid")
        lam = hb.barycentric_coordinates(v, P, kind, "hyperboloid")
        c = hb.distance(a, b, "hyperboloid")
        expect = np.zeros((3, 5))
        # Remark 4.1.3 (formulas.md prints sinh(c - d(v2, v)) for the first weight, which is
        # sinh(d(v1, v)): a typo; the weight of v1 is sinh(d(v, v2)) / sinh(c))
        expect[:, i] = np.sinh(hb.distance(v, b, "hyperboloid")) / np.sinh(c)
        expect[:, (i + 1) % 5] = np.sinh(hb.distance(a, v, "hyperboloid")) / np.sinh(c)
        np.testing.assert_allclose(expect @ P, v, atol=1e-12)
        np.testing.assert_allclose(lam, expect, atol=1e-12)


def test_continuity_across_the_edge_tolerance():
    # approaching an edge, the interior formula converges to the edge coordinates
    P = regular(5)
    a, b = P[0], P[1]
    mid = hb.geodesic(a, b, 0.4)
    inward = -mid / np.hypot(*mid)
    on = hb.mean_value_coordinates(mid, P)
    for eps in (1e-6, 1e-9, 1e-12):
        near = hb.mean_value_coordinates(mid + eps * inward, P)
        assert np.abs(near - on).max() < 50 * eps


@pytest.mark.parametrize("kind", hb.KINDS)
def test_lorentz_invariance_and_poincare_non_invariance(rng, kind):
    K = random_convex_klein(rng, 6)
    P = hb.convert(K, "klein", "hyperboloid")
    V = hb.convert(inside_klein(rng, K, 50), "klein", "hyperboloid")
    L = hb.boost(1.7, 0.4) @ hb.rotation(0.9)
    lam = hb.barycentric_coordinates(V, P, kind, "hyperboloid")
    lam_moved = hb.barycentric_coordinates(hb.apply_lorentz(L, V), hb.apply_lorentz(L, P), kind, "hyperboloid")
    np.testing.assert_allclose(lam_moved, lam, atol=1e-12)
    # the same in the disk with a Moebius map: hyperboloid coordinates are invariant, Poincare ones are not
    m = hb.mobius_translation([0.5, 0.2])
    u, Q = hb.convert(V, "hyperboloid", "poincare"), hb.convert(P, "hyperboloid", "poincare")
    phi, phi_m = hb.barycentric_coordinates(u, Q, kind), hb.barycentric_coordinates(m(u), m(Q), kind)
    assert np.abs(phi - phi_m).max() > 1e-2


@pytest.mark.parametrize("kind", hb.KINDS)
def test_second_construction_boost_to_apex(rng, kind):
    """Spec: a Lorentz map taking v to e3 turns P_hat into the Klein image of the moved polygon."""
    K = random_convex_klein(rng, 7)
    P = hb.convert(K, "klein", "hyperboloid")
    V = hb.convert(inside_klein(rng, K, 40), "klein", "hyperboloid")
    B = hb.boost_to_apex(V)                                   # (40, 3, 3)
    moved = np.einsum("mij,nj->mni", B, P)                    # (40, 7, 3)
    klein = moved[..., :2] / moved[..., 2:]
    lam_hat = planar_coordinates(np.zeros((40, 2)), klein, kind)
    lam = lam_hat / moved[..., 2]                             # cosh(theta_i) = z of the moved vertex
    np.testing.assert_allclose(hb.barycentric_coordinates(V, P, kind, "hyperboloid"), lam, atol=1e-13)


def test_third_construction_gnomonic_projection(rng):
    """Eq. (5)/(9) literally: project into the tangent plane, take planar MVC there."""
    K = random_convex_klein(rng, 5)
    P = hb.convert(K, "klein", "hyperboloid")
    for v in hb.convert(inside_klein(rng, K, 5), "klein", "hyperboloid"):
        hat = hb.gnomonic_projection(P, v)
        np.testing.assert_allclose(hb.lorentz_inner(hat, v), -1.0, atol=1e-12)   # in the tangent plane
        np.testing.assert_allclose(np.sqrt(hb.lorentz_inner(hat - v, hat - v)),
                                   np.tanh(hb.distance(P, v, "hyperboloid")), rtol=1e-10)
        # a Lorentz-orthonormal frame (e1, e2) of the tangent plane
        e1 = np.array([1.0, 0, 0]) + hb.lorentz_inner([1.0, 0, 0], v) * v
        e1 /= np.sqrt(hb.lorentz_inner(e1, e1))
        e2 = np.array([0, 1.0, 0]) + hb.lorentz_inner([0, 1.0, 0], v) * v
        e2 -= hb.lorentz_inner(e2, e1) * e1
        e2 /= np.sqrt(hb.lorentz_inner(e2, e2))
        p = np.c_[hb.lorentz_inner(hat - v, e1), hb.lorentz_inner(hat - v, e2)]
        lam = hb.mean_value_coordinates([0.0, 0.0], p, model="euclidean") / -hb.lorentz_inner(v, P)
        np.testing.assert_allclose(hb.mean_value_coordinates(v, P, "hyperboloid"), lam, atol=1e-12)


@pytest.mark.parametrize("kind", hb.KINDS)
def test_closed_forms_agree_with_the_lift(rng, kind):
    K = random_convex_klein(rng, 6)
    P = hb.convert(K, "klein", "hyperboloid")
    V = hb.convert(inside_klein(rng, K, 100), "klein", "hyperboloid")
    np.testing.assert_allclose(hb.closed_form_coordinates(V, P, kind),
                               hb.barycentric_coordinates(V, P, kind, "hyperboloid"), atol=1e-12)


def test_closed_form_mean_value_outside_and_nonconvex(rng):
    P = hb.convert(STAR, "poincare", "hyperboloid")
    V = hb.convert(rng.uniform(-0.5, 0.5, (100, 2)), "poincare", "hyperboloid")
    np.testing.assert_allclose(hb.closed_form_coordinates(V, P, "mean_value"),
                               hb.mean_value_coordinates(V, P, "hyperboloid"), atol=1e-11)


def test_lift_of_a_user_planar_function(rng):
    """A planar MVC written independently (FHK three-point form, p = 1) lifts to the built-in one."""
    def fhk_mvc(x, P):
        d = P - x[:, None, :]
        r = np.hypot(d[..., 0], d[..., 1])
        dn = np.roll(d, -1, axis=1)
        A = 0.5 * (d[..., 0] * dn[..., 1] - d[..., 1] * dn[..., 0])
        dp = np.roll(d, 1, axis=1)
        B = 0.5 * (dp[..., 0] * dn[..., 1] - dp[..., 1] * dn[..., 0])
        Ap = np.roll(A, 1, axis=1)
        w = (np.roll(r, -1, axis=1) * Ap - r * B + np.roll(r, 1, axis=1) * A) / (Ap * A)
        return w / w.sum(axis=1, keepdims=True)

    lifted = hb.lift_planar(fhk_mvc)
    K = random_convex_klein(rng, 7)
    u = hb.convert(inside_klein(rng, K, 200), "klein", "poincare")
    P = hb.convert(K, "klein", "poincare")
    np.testing.assert_allclose(lifted(u, P), hb.mean_value_coordinates(u, P), atol=1e-12)
    np.testing.assert_allclose(lifted(u, P, model="euclidean"), hb.mean_value_coordinates(u, P, "euclidean"),
                               atol=1e-12)


def test_planar_families_against_independent_forms(rng):
    K = random_convex_klein(rng, 7)
    x = inside_klein(rng, K, 200)
    d = K[None] - x[:, None]
    r = np.hypot(d[..., 0], d[..., 1])

    def cross(a, b):
        return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]

    # Wachspress, local form (6): (cot beta_{i-1} + cot mu_i) / r_i^2, angles at p_i
    prev, nxt = np.roll(K, 1, 0), np.roll(K, -1, 0)
    xi = x[:, None] - K[None]

    def cot(a, b):
        return (a * b).sum(-1) / np.abs(cross(a, b))

    w = (cot(xi, prev - K) + cot(xi, nxt - K)) / r ** 2
    np.testing.assert_allclose(hb.wachspress_coordinates(x, K, "euclidean"), w / w.sum(1, keepdims=True),
                               atol=1e-13)
    # discrete harmonic, FHK three-point form with p = 2
    A = 0.5 * cross(d, np.roll(d, -1, 1))
    B = 0.5 * cross(np.roll(d, 1, 1), np.roll(d, -1, 1))
    Ap = np.roll(A, 1, 1)
    w = (np.roll(r, -1, 1) ** 2 * Ap - r ** 2 * B + np.roll(r, 1, 1) ** 2 * A) / (Ap * A)
    np.testing.assert_allclose(hb.discrete_harmonic_coordinates(x, K, "euclidean"), w / w.sum(1, keepdims=True),
                               atol=1e-12)


def test_klein_wachspress_is_projective_but_not_mean_value(rng):
    K = random_convex_klein(rng, 6)
    k = inside_klein(rng, K, 100)
    np.testing.assert_allclose(hb.wachspress_coordinates(k, K, model="klein"),
                               hb.wachspress_coordinates(k, K, model="euclidean"), atol=1e-13)
    for kind in ("mean_value", "discrete_harmonic"):
        diff = hb.barycentric_coordinates(k, K, kind, "klein") - hb.barycentric_coordinates(k, K, kind, "euclidean")
        assert np.abs(diff).max() > 1e-3


def test_triangles_all_families_agree_with_triangle_coordinates(rng):
    K = random_convex_klein(rng, 3)
    T = hb.convert(K, "klein", "hyperboloid")
    V = hb.convert(inside_klein(rng, K, 50), "klein", "hyperboloid")
    ref = hb.triangle_coordinates(V, T)
    for kind in hb.KINDS:
        np.testing.assert_allclose(hb.barycentric_coordinates(V, T, kind, "hyperboloid"), ref, atol=1e-13)


def test_orientation_and_shapes(rng):
    P = regular(5)
    u = rng.uniform(-0.3, 0.3, (4, 3, 2))
    c = hb.mean_value_coordinates(u, P)
    assert c.shape == (4, 3, 5)
    np.testing.assert_allclose(hb.mean_value_coordinates(u, P[::-1]), c[..., ::-1], atol=1e-14)
    assert hb.wachspress_coordinates(np.zeros(2), P).shape == (5,)


def test_outside_mean_value_extrapolates_others_nan():
    P = regular(5, r=0.4)
    out = np.array([[0.8, 0.1], [-0.5, -0.6]])
    c = hb.mean_value_coordinates(out, P)
    assert np.all(np.isfinite(c)) and np.any(c < 0)
    np.testing.assert_allclose(hb.reconstruct(c, P), out, atol=1e-13)
    for kind in ("wachspress", "discrete_harmonic"):
        assert np.all(np.isnan(hb.barycentric_coordinates(out, P, kind)))
    # non-convex polygon: mean value is fine and reproduces
    u = np.array([[0.05, 0.02], [0.3, 0.3]])
    np.testing.assert_allclose(hb.reconstruct(hb.mean_value_coordinates(u, STAR), STAR), u, atol=1e-14)


def test_polygons_near_the_rim_are_accepted_and_still_checked():
    far = hb.Mobius(np.cosh(9.0), np.sinh(9.0))          # a translation of length 18
    P = far(regular(6, 0.3))
    assert 1 - np.hypot(*P.T).max() < 1e-6
    u = far(np.array([[0.01, 0.02]]))
    for kind in hb.KINDS:
        c = hb.barycentric_coordinates(u, P, kind)
        np.testing.assert_allclose(hb.reconstruct(c, P), u, atol=1e-15)
    with pytest.raises(ValueError, match="strictly convex"):
        hb.wachspress_coordinates(u, far(STAR))
    bowtie = np.array([[0.2, 0.2], [-0.2, -0.2], [0.2, -0.2], [-0.2, 0.2]])
    with pytest.raises(ValueError, match="self-intersecting"):
        hb.mean_value_coordinates(u, far(bowtie))


@pytest.mark.parametrize("call, match", [
    (lambda: hb.mean_value_coordinates([0, 0], [[0.1, 0], [0, 0.1]]), "n >= 3"),
    (lambda: hb.mean_value_coordinates([0, 0], [[0.1, 0], [0, 0.1], [0.1, 0]]), "repeated vertices"),
    (lambda: hb.mean_value_coordinates([0, 0], [[0.2, 0.2], [-0.2, -0.2], [0.2, -0.2], [-0.2, 0.2]]),
     "self-intersecting"),
    (lambda: hb.wachspress_coordinates([0, 0], STAR), "strictly convex"),
    (lambda: hb.discrete_harmonic_coordinates([0, 0], STAR), "strictly convex"),
    (lambda: hb.wachspress_coordinates([0.1, 0.1], [[0.5, 0], [0, 0.5], [-0.5, 0], [0, 0]]),
     "strictly convex"),                               # a vertex on a geodesic edge (a diameter)
    (lambda: hb.mean_value_coordinates([1.0, 0], regular(5)), "inside the unit disk"),
    (lambda: hb.mean_value_coordinates([0, 0], regular(5, r=1.001)), "inside the unit disk"),
    (lambda: hb.mean_value_coordinates([0, 0, 1], regular(5), "hyperboloid"), r"shape \(n, 3\)"),
    (lambda: hb.mean_value_coordinates([0.3, 0, 1], hb.convert(regular(5), "poincare", "hyperboloid"),
                                       "hyperboloid"), "hyperboloid"),
    (lambda: hb.mean_value_coordinates([0, 0, -1], -hb.convert(regular(5), "poincare", "hyperboloid"),
                                       "hyperboloid"), "upper sheet"),
    (lambda: hb.mean_value_coordinates([np.nan, 0], regular(5)), "NaN"),
    (lambda: hb.mean_value_coordinates([0, 0], regular(5), model="halfplane"), "halfplane"),
    (lambda: hb.barycentric_coordinates([0, 0], regular(5), kind="sibson"), "kind must be one of"),
    (lambda: hb.reconstruct(np.ones(4), regular(5)), "4 entries"),
])
def test_bad_input_raises_naming_the_problem(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_type_errors():
    with pytest.raises(TypeError, match="points"):
        hb.mean_value_coordinates("origin", regular(5))
    with pytest.raises(TypeError, match="callable"):
        hb.lift_planar(3)


def test_mean_value_far_outside_near_the_rim_is_nan_not_noise():
    # a query 20 units from the polygon, 1e-9 from the rim: the weights cancel beyond float64
    far = np.array([[np.tanh(10.0) * np.cos(2.0), np.tanh(10.0) * np.sin(2.0)]])
    c = hb.mean_value_coordinates(far, regular(5, 0.3))
    assert np.all(np.isnan(c))
    # while a moderately far point is still resolved and reproduces
    near = np.array([[0.9 * np.cos(2.0), 0.9 * np.sin(2.0)]])
    c = hb.mean_value_coordinates(near, regular(5, 0.3))
    np.testing.assert_allclose(hb.reconstruct(c, regular(5, 0.3)), near, atol=1e-12)


def test_klein_refuses_points_it_cannot_represent():
    with pytest.raises(ValueError, match="too close to the rim for the Klein model"):
        hb.convert([[1 - 1e-12, 0.0]], "poincare", "klein")


@pytest.mark.parametrize("compiled", [False, True])
def test_memory_above_the_output_is_bounded(compiled):
    import tracemalloc

    if compiled:
        pytest.importorskip("numba", reason="numba is part of the [test] extra")
    P = regular(16, 0.7)
    X = np.random.default_rng(3).uniform(-0.4, 0.4, (400_000, 2)).astype(np.float32)
    with hb.use_backend("numba" if compiled else "numpy"):
        hb.mean_value_coordinates(X[:10], P)
        tracemalloc.start()
        out = hb.mean_value_coordinates(X, P)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    # a full-size temporary would be >= 400k x 16 x 8 B = 51 MB; the blocks stay under 12 MB
    assert peak - out.nbytes < 12e6


@pytest.mark.parametrize("kind", ["wachspress", "discrete_harmonic"])
def test_edge_points_near_vertices_are_on_the_edge(kind):
    """Points made by geodesic() on an edge, close to a vertex, are off the edge's line only by
    rounding; they get the edge's 1-D coordinates, not NaN (regression)."""
    P = regular(5)
    t = np.r_[np.geomspace(1e-6, 0.03, 200), 1 - np.geomspace(1e-6, 0.03, 200)]
    for i in range(5):
        a, b = P[i], P[(i + 1) % 5]
        c = hb.barycentric_coordinates(hb.geodesic(a, b, t), P, kind)
        assert not np.isnan(c).any()
        mv = hb.mean_value_coordinates(hb.geodesic(a, b, t), P)
        np.testing.assert_allclose(c, mv, atol=1e-9)      # all families agree on the boundary


def test_closed_forms_lose_digits_near_the_boundary():
    """closed_form_coordinates' documented inaccuracy: Wachspress at 1e-12 from a vertex is off
    by ~1e-3 (the accurate route reproduces the point), and fine 0.3 units inside."""
    P = hb.convert(regular(5, 0.5), "poincare", "hyperboloid")
    c = hb.convert([0.0, 0.0], "poincare", "hyperboloid")
    d = hb.distance(P[0], c, "hyperboloid")
    for delta, low, high in ((1e-12, 1e-5, 1e-1), (0.3, 0.0, 1e-13)):
        v = hb.geodesic(P[0], c, delta / d, model="hyperboloid")
        good = hb.wachspress_coordinates(v, P, model="hyperboloid")
        np.testing.assert_allclose(good @ P, v, atol=1e-13)
        err = np.abs(hb.closed_form_coordinates(v, P, "wachspress") - good).max()
        assert low <= err < high


# ---------------------------------------------------------------------------
# out=: a caller's buffer, filled and returned

def _backends():
    names = ["numpy"]
    try:
        import numba  # noqa: F401
        names.append("numba")
    except ImportError:
        pass
    return names


def _sphere(A):
    S = np.concatenate([A, np.ones(A.shape[:-1] + (1,))], axis=-1)
    return S / np.linalg.norm(S, axis=-1, keepdims=True)


def _case(model, lead=(4, 25)):
    """A polygon and points of the model (inside, outside, a vertex), with leading shape ``lead``."""
    rng = np.random.default_rng(11)
    P = regular(6)
    X = rng.uniform(-0.7, 0.7, lead + (2,))
    X.reshape(-1, 2)[0] = P[2]
    if model == "sphere":
        return _sphere(P), _sphere(X)
    return to_model(P, model, "poincare"), to_model(X, model, "poincare")


@pytest.mark.parametrize("backend", _backends())
@pytest.mark.parametrize("model", MODELS + ("sphere",))
@pytest.mark.parametrize("kind", hb.KINDS)
def test_out_is_filled_and_returned(backend, model, kind):
    P, X = _case(model)
    with hb.use_backend(backend):
        ref = hb.barycentric_coordinates(X, P, kind, model)
        out = np.full(X.shape[:-1] + (6,), -7.0)
        got = hb.barycentric_coordinates(X, P, kind, model, out=out)
        assert got is out
        np.testing.assert_array_equal(out, ref)               # NaN where the allocating call has NaN
        fn = {"mean_value": hb.mean_value_coordinates, "wachspress": hb.wachspress_coordinates,
              "discrete_harmonic": hb.discrete_harmonic_coordinates}[kind]
        out2 = np.empty_like(out)
        assert fn(X, P, model, out=out2) is out2
        np.testing.assert_array_equal(out2, ref)
        one = np.empty(6)                                      # a single point: shape (n,)
        assert fn(X[0, 3], P, model, out=one) is one
        np.testing.assert_array_equal(one, ref[0, 3])
    if kind == "mean_value":
        assert np.isfinite(ref).any() and (ref.reshape(-1, 6)[0] == np.eye(6)[2]).all()


@pytest.mark.parametrize("backend", _backends())
def test_out_of_a_lifted_user_function(backend):
    P, X = _case("poincare")
    lifted = hb.lift_planar(planar_coordinates)                   # mean value, a user's function
    with hb.use_backend(backend):
        out = np.empty(X.shape[:-1] + (6,))
        assert lifted(X, P, out=out) is out
        np.testing.assert_array_equal(out, lifted(X, P))
        S, Xs = _case("sphere")
        out = np.empty(Xs.shape[:-1] + (6,))
        assert lifted(Xs, S, "sphere", out=out) is out
        np.testing.assert_array_equal(out, lifted(Xs, S, "sphere"))


@pytest.mark.parametrize("backend", _backends())
@pytest.mark.parametrize("model", ["poincare", "hyperboloid", "euclidean", "sphere"])
def test_out_refused_with_what_was_expected(backend, model):
    P, X = _case(model, lead=(10,))
    call = lambda out, pts=X: hb.barycentric_coordinates(pts, P, "wachspress", model, out=out)  # noqa: E731
    with hb.use_backend(backend):
        with pytest.raises(ValueError, match=r"out must have shape \(10, 6\).*got \(10, 5\)"):
            call(np.empty((10, 5)))
        with pytest.raises(ValueError, match=r"out must have shape \(10, 6\).*got \(60,\)"):
            call(np.empty(60))
        with pytest.raises(TypeError, match="out must have dtype float64; got float32"):
            call(np.empty((10, 6), np.float32))
        with pytest.raises(TypeError, match="out must be a NumPy ndarray.*got list"):
            call(np.empty((10, 6)).tolist())
        with pytest.raises(ValueError, match="out must be C-contiguous"):
            call(np.empty((6, 10)).T)
        with pytest.raises(ValueError, match="out must be C-contiguous"):
            call(np.empty((10, 12))[:, ::2])
        ro = np.empty((10, 6))
        ro.flags.writeable = False
        with pytest.raises(ValueError, match="out must be writable"):
            call(ro)
        # overlapping the points: the points inside a wider buffer that out also covers
        d = X.shape[-1]
        buf = np.zeros((10, 6 + d))
        buf[:, :d] = X
        with pytest.raises(ValueError, match="out must not overlap points"):
            call(buf.reshape(-1)[:60].reshape(10, 6), buf[:, :d])
        flat = np.zeros(60 + 10 * d)
        flat[60:] = X.ravel()
        call(flat[:60].reshape(10, 6), flat[60:].reshape(10, d))        # adjacent, not overlapping: fine
        with pytest.raises(ValueError, match="out must not overlap points"):
            call(flat[10 * d:10 * d + 60].reshape(10, 6), flat[60:].reshape(10, d))


def test_out_refused_for_lazy_and_foreign_arrays():
    P, X = _case("poincare", lead=(10,))
    out = np.empty((10, 6))
    da = pytest.importorskip("dask.array", reason="dask is part of the [test] extra")
    with pytest.raises(TypeError, match="out= takes NumPy inputs only: a dask result is lazy"):
        hb.barycentric_coordinates(da.from_array(X, chunks=(5, 2)), P, out=out)
    xps = pytest.importorskip("array_api_strict", reason="array-api-strict is part of the [test] extra")
    pytest.importorskip("array_api_compat", reason="array-api-compat is part of the [test] extra")
    with pytest.raises(TypeError, match="out= takes NumPy inputs only: the result of other array libraries"):
        hb.barycentric_coordinates(xps.asarray(X), xps.asarray(P), out=out)
