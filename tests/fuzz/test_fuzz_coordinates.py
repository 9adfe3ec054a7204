"""Fuzzing the coordinates (issue 14, items 1-2): every number returned is right
(against a 50-digit mpmath evaluation of the same exact inputs) or NaN, at every
scale and in every model, with the same NaN pattern on every path; points on an
edge or at a vertex within the rounding of the inputs get the boundary values."""

import pytest

pytest.importorskip("hypothesis", reason="hypothesis is part of the [test] extra")

import numpy as np
from hypothesis import event, given, strategies as st

import hyperbary as hb
from _strategies import convex_polygons, fuzz, queries

mp = pytest.importorskip("mpmath", reason="mpmath is part of the [test] extra")
mp.mp.dps = 50

#: what a returned coordinate vector is held to: sum |error| <= this * sum |lambda_hat|
TRUST = 1e-7


def _mp_hat(P, x, model):
    """Exact (50 digits) planar coordinates lambda_hat of the query's frame and the lift
    factors f_i (model coordinates = lambda_hat_i f_i), from the float inputs as exact."""
    Z = [mp.mpc(mp.mpf(float(a)), mp.mpf(float(b))) for a, b in P]
    u = mp.mpc(mp.mpf(float(x[0])), mp.mpf(float(x[1])))
    if model == "euclidean":
        k = [z - u for z in Z]
        f = [mp.mpf(1)] * len(Z)
    else:
        k, f = [], []
        s = 1 - abs(u) ** 2
        for z in Z:
            w = (z - u) / (1 - mp.conj(u) * z)
            k.append(2 * w / (1 + abs(w) ** 2))
            S = 1 - abs(z) ** 2
            f.append(s * s / (abs(1 - mp.conj(u) * z) ** 2 + abs(z - u) ** 2))    # s^2 c (eq. 15)
    n = len(k)
    r = [abs(a) for a in k]
    w = []
    for i in range(n):
        a, b, c = k[i - 1], k[i], k[(i + 1) % n]
        al = mp.arg(b / a)
        be = mp.arg(c / b)
        w.append((mp.tan(al / 2) + mp.tan(be / 2)) / r[i])
    tot = mp.fsum(w)
    return [wi / tot for wi in w], f


@fuzz(120)
@given(st.data())
def test_mean_value_is_right_or_nan(data):
    P = data.draw(convex_polygons())
    x = data.draw(queries(P))
    model = data.draw(st.sampled_from(["poincare", "euclidean"]))
    c = hb.mean_value_coordinates(x[None], P, model=model)[0]
    if np.isnan(c).any():
        assert np.isnan(c).all()                   # NaN is for the whole query
        event("NaN")
        return
    event("finite")
    hat, f = _mp_hat(P, x, model)
    err = sum(abs(mp.mpf(float(ci)) / fi - h) for ci, fi, h in zip(c, f, hat))
    size = sum(abs(h) for h in hat)
    assert err <= TRUST * size, (P.tolist(), x.tolist(), model, float(err / size))


@fuzz(40)
@given(st.data())
def test_same_nan_pattern_and_values_on_every_path(data):
    pytest.importorskip("numba", reason="numba is the [fast] extra")
    xps = pytest.importorskip("array_api_strict", reason="array-api-strict is part of the [test] extra")
    pytest.importorskip("array_api_compat", reason="array-api-compat is part of the [test] extra")
    P = data.draw(convex_polygons())
    X = np.array([data.draw(queries(P)) for _ in range(6)])
    kind = data.draw(st.sampled_from(hb.KINDS))
    model = data.draw(st.sampled_from(["poincare", "euclidean", "klein", "hyperboloid"]))
    if model in ("klein", "hyperboloid"):
        try:
            P, X = hb.convert(P, "poincare", model), hb.convert(X, "poincare", model)
        except ValueError:                         # too close to the rim for the model: refused
            return
    try:
        with hb.use_backend("numpy"):
            ref = hb.barycentric_coordinates(X, P, kind, model)
    except ValueError:
        return                                     # a polygon the model's rounding made degenerate
    with hb.use_backend("numba"):
        fast = hb.barycentric_coordinates(X, P, kind, model)
    strict = np.from_dlpack(hb.barycentric_coordinates(xps.asarray(X), xps.asarray(P), kind, model))
    for got in (fast, strict):
        assert (np.isnan(got) == np.isnan(ref)).all(), (P.tolist(), X.tolist(), kind, model)
        np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12, equal_nan=True)


@fuzz(80)
@given(convex_polygons(), st.sampled_from(["wachspress", "discrete_harmonic"]), st.data())
def test_convex_families_nan_exactly_outside(P, kind, data):
    """Inside (decided exactly on the float inputs, in rational arithmetic): finite;
    outside, beyond the rounding of the inputs: NaN."""
    x = data.draw(queries(P))
    model = data.draw(st.sampled_from(["poincare", "euclidean"]))
    c = hb.barycentric_coordinates(x[None], P, kind, model)[0]
    from fractions import Fraction as Fr
    if model == "poincare":
        K = [(2 * Fr(a) / (1 + Fr(a) ** 2 + Fr(b) ** 2), 2 * Fr(b) / (1 + Fr(a) ** 2 + Fr(b) ** 2)) for a, b in P]
        q = (2 * Fr(x[0]) / (1 + Fr(x[0]) ** 2 + Fr(x[1]) ** 2), 2 * Fr(x[1]) / (1 + Fr(x[0]) ** 2 + Fr(x[1]) ** 2))
    else:
        K, q = [(Fr(a), Fr(b)) for a, b in P], (Fr(x[0]), Fr(x[1]))
    n = len(K)
    cr = [(K[i][0] - q[0]) * (K[(i + 1) % n][1] - q[1]) - (K[i][1] - q[1]) * (K[(i + 1) % n][0] - q[0])
          for i in range(n)]
    inside = all(v > 0 for v in cr) or all(v < 0 for v in cr)
    # how far from the boundary, relative to the polygon: NaN or not is only asserted clear of it
    size = max(abs(float(K[i][0] - K[j][0])) + abs(float(K[i][1] - K[j][1])) for i in range(n) for j in range(n))
    edge = [np.hypot(float(K[(i + 1) % n][0] - K[i][0]), float(K[(i + 1) % n][1] - K[i][1])) for i in range(n)]
    clearance = min(abs(float(v)) / e for v, e in zip(cr, edge)) / size
    if clearance < 1e-6:
        return
    event("inside" if inside else "outside")
    if inside:
        assert np.isfinite(c).all(), (P.tolist(), x.tolist(), model)
        np.testing.assert_allclose(hb.reconstruct(c, P, model), x, rtol=1e-9, atol=1e-12)
    else:
        assert np.isnan(c).all(), (P.tolist(), x.tolist(), model, c)


@fuzz(80)
@given(convex_polygons(max_n=6), st.floats(0.0, 1.0), st.sampled_from(hb.KINDS),
       st.sampled_from(["poincare", "euclidean"]), st.integers(0, 5), st.floats(0.0, 0.9))
def test_points_on_edges_and_at_vertices_get_boundary_values(P, t, kind, model, i, push):
    """A point of an edge as rounded by geodesic() (or the segment), or a vertex moved by
    an ulp or two: never NaN, supported on that edge (or vertex) up to rounding."""
    n = len(P)
    i %= n
    a, b = P[i], P[(i + 1) % n]
    if push > 0.45:
        q = np.nextafter(a, a + (1 if push > 0.7 else -1))               # one ulp from a vertex
        q = np.nextafter(q, q + 1) if push > 0.8 else q
    elif model == "euclidean":
        q = (1 - t) * a + t * b
    else:
        q = hb.geodesic(a, b, t)
    if np.hypot(*q) >= 1:
        return
    c = hb.barycentric_coordinates(q[None], P, kind, model)[0]
    assert np.isfinite(c).all(), (P.tolist(), q.tolist(), kind, model)
    others = np.delete(c, [i, (i + 1) % n])
    assert np.abs(others).max() <= 1e-6 * np.abs(c).sum()


@fuzz(30)
@given(convex_polygons(max_n=6), st.data())
def test_deform_follows_the_coordinates_guard(P, data):
    """The cage deformation's map is NaN wherever the mean value coordinates are (it may be
    NaN elsewhere too: where its image leaves the disk), on the NumPy and compiled paths."""
    from hyperbary.deform import CageDeformation
    X = np.array([data.draw(queries(P)) for _ in range(5)])
    Q = hb.Mobius(np.cosh(0.2), np.sinh(0.2))(P)
    f = CageDeformation(P, Q, kind="mean_value")
    c = hb.mean_value_coordinates(X, P)
    for backend in ("numpy", "numba"):
        with hb.use_backend(backend):
            got = f(X)
        assert np.isnan(got[np.isnan(c).any(axis=1)]).all(), (P.tolist(), X.tolist(), backend)


@fuzz(30)
@given(convex_polygons(max_n=6), st.sampled_from(hb.KINDS), st.sampled_from(["poincare", "euclidean", "klein"]),
       st.integers(0, 5), st.floats(0.0, 1.0))
def test_torch_gradients_finite_at_vertices_and_edges(P, kind, model, i, t):
    """At a vertex and on an edge every family's PyTorch gradient is finite (the masked
    branches of where() stay finite), with respect to the points and to the polygon."""
    torch = pytest.importorskip("torch", reason="PyTorch is an optional array library")
    i %= len(P)
    q = (1 - t) * P[i] + t * P[(i + 1) % len(P)] if model == "euclidean" else hb.geodesic(P[i], P[(i + 1) % len(P)], t)
    Q = np.vstack([P, q[None]])
    if model == "klein":
        P, Q = hb.convert(P, "poincare", "klein"), hb.convert(Q, "poincare", "klein")
    X = torch.tensor(Q, requires_grad=True)
    Pt = torch.tensor(P, requires_grad=True)
    c = hb.barycentric_coordinates(X, Pt, kind, model)
    assert torch.isfinite(c).all()
    (c ** 2).sum().backward()
    assert torch.isfinite(X.grad).all() and torch.isfinite(Pt.grad).all()


def test_torch_complex_refused_and_blocks_agree():
    torch = pytest.importorskip("torch", reason="PyTorch is an optional array library")
    P = 0.5 * np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    with pytest.raises(TypeError, match="real"):
        hb.mean_value_coordinates(torch.tensor([[0.1 + 0j, 0.0]]), torch.tensor(P))
    X = np.random.default_rng(5).uniform(-0.3, 0.3, (20000, 2))       # several blocks
    got = hb.mean_value_coordinates(torch.tensor(X), torch.tensor(P)).numpy()
    np.testing.assert_allclose(got, hb.mean_value_coordinates(X, P), atol=1e-13)
