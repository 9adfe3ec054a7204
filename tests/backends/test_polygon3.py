"""Polygon coordinates of a triangle on the compiled path (triangle_kernels.polygon3_*).

For n = 3 every family is the unique barycentric coordinates, so the compiled path
computes them as one quotient of cross products in the query's frame and leaves to
the polygon kernel every row where that kernel has a boundary value, NaN or an error
bound to apply.  Held here: the kernel to its NumPy statement (bit for bit), the
results to the general polygon path (NumPy backend) in every model and family, the
routing to cover every vertex, edge, outside and bad row, and the accuracy to a
50-digit Cramer solution near the rim.
"""

import numpy as np
import pytest

import hyperbary as hb
from hyperbary import _tolerances as tol
from hyperbary._backends import kernels as _kernels, triangle_kernels as tk
from hyperbary.coordinates import check_planar_polygon, check_polygon, check_sphere_polygon

pytestmark = pytest.mark.skipif(not _kernels.available(), reason="numba is part of the [test] extra")

MODELS = ("poincare", "hyperboloid", "klein", "euclidean", "sphere")


def _on_sphere(A):
    S = np.c_[A, np.ones(len(A))]
    return S / np.linalg.norm(S, axis=1)[:, None]


def _in_model(T, X, model):
    """The disk triangle ``T`` and disk points ``X`` in ``model`` (the plane and the sphere
    take them as planar points, the sphere through the gnomonic chart at the pole)."""
    if model == "sphere":
        return _on_sphere(T), _on_sphere(X)
    if model in ("poincare", "euclidean"):
        return T, X
    return hb.convert(T, "poincare", model), hb.convert(X, "poincare", model)


def _arguments(P, model):
    if model == "sphere":
        return check_sphere_polygon(P, return_centre=True)
    if model == "euclidean":
        Z = check_planar_polygon(P)
        return Z, Z[:, 0]
    return check_polygon(P, model)


def _constants(P, model):
    return tk.polygon3_constants(*_arguments(P, model), model, P)


def _sample(rng, T, model):
    """Interior points (in the model's own straight chart: Klein, plane, gnomonic), points on
    the edges and at the vertices (exact convex combinations there), a few near an edge
    and outside; as disk points."""
    if model in ("euclidean", "sphere"):
        K = T
    else:
        K = hb.convert(T, "poincare", "klein")
    w = rng.dirichlet([1.0, 1.0, 1.0], 400)
    t = rng.uniform(0, 1, (60, 1))
    j = rng.integers(0, 3, 60)
    edge = (1 - t) * K[j] + t * K[(j + 1) % 3]
    thin = edge + 1e-9 * np.ptp(K, axis=0).max() * rng.standard_normal(edge.shape)
    out = K.mean(axis=0) + (K[rng.integers(0, 3, 40)] - K.mean(axis=0)) * rng.uniform(1.05, 1.3, (40, 1))
    big = np.hypot(*out.T) > 0.99
    out[big] *= 0.99 / np.hypot(*out[big].T)[:, None]        # still in the disk (the plane's too)
    pts = np.vstack([w @ K, edge, thin, K, out])
    if model in ("euclidean", "sphere"):
        return pts
    return hb.convert(pts, "klein", "poincare")


TRIANGLES = {
    "centred": 0.5 * np.c_[np.cos([0.3, 2.4, 4.5]), np.sin([0.3, 2.4, 4.5])],
    "thin": np.array([[-0.4, 0.01], [0.45, -0.02], [0.05, 0.06]]),
    "clockwise": 0.4 * np.c_[np.cos([0.3, -1.8, -3.9]), np.sin([0.3, -1.8, -3.9])] + [0.1, 0.2],
    "small": 1e-5 * np.c_[np.cos([0.0, 2.0, 4.0]), np.sin([0.0, 2.0, 4.0])] + [0.3, -0.2],
}


@pytest.mark.parametrize("shape", sorted(TRIANGLES))
@pytest.mark.parametrize("model", MODELS)
def test_kernel_is_its_numpy_statement(rng, model, shape):
    T, X = _in_model(TRIANGLES[shape], _sample(rng, TRIANGLES[shape], model), model)
    C = _constants(T, model)
    ref, settled = tk.polygon3_coordinates(X, C, model)
    out = np.empty((len(X), 3))
    Z, S = _arguments(T, model)
    flags, counts, left = tk.polygon3_kernel(np.ascontiguousarray(X), C, Z, S, "mean_value", model, out)
    np.testing.assert_array_equal(flags == 0, settled)
    assert left == np.count_nonzero(~settled) == np.count_nonzero(flags & _kernels.CAREFUL)
    assert counts[0] == len(X) and not counts[1:].any()
    np.testing.assert_array_equal(out[settled], ref[settled])
    assert settled[:400].mean() > 0.9                 # the interior sample takes the triangle path
    assert not settled[400:520].any()                 # every edge point and near-edge point is left


@pytest.mark.parametrize("shape", sorted(TRIANGLES))
@pytest.mark.parametrize("kind", hb.KINDS)
@pytest.mark.parametrize("model", MODELS)
def test_every_family_is_the_polygon_paths(rng, model, kind, shape):
    T, X = _in_model(TRIANGLES[shape], _sample(rng, TRIANGLES[shape], model), model)
    got = hb.barycentric_coordinates(X, T, kind, model)
    with hb.use_backend("numpy"):
        ref = hb.barycentric_coordinates(X, T, kind, model)
    # the rows left to the polygon kernel are its values, NaN included
    Z, S = _arguments(T, model)
    _, settled = tk.polygon3_coordinates(X, _constants(T, model), model)
    general = _kernels.coordinates_kernel(X[~settled], Z, S, kind, model)[0]
    np.testing.assert_array_equal(got[~settled], general)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(ref))
    fin = np.isfinite(ref).all(axis=1)
    scale = np.abs(ref[fin]).max(axis=1, keepdims=True)
    # the hyperboloid and Klein formulas take the points as given, the polygon path their
    # disk images: its conversion's rounding, eps |u| over the triangle's size, is the gap
    size = np.ptp(TRIANGLES[shape], axis=0).max()
    cond = 1.0 + np.abs(TRIANGLES[shape]).max() / size if model in ("hyperboloid", "klein") else 1.0
    assert (np.abs(got[fin] - ref[fin]) / scale).max() <= 2e-14 * cond
    # and the triangle path reproduces the point and sums to the model's value
    if model in ("euclidean", "sphere"):
        np.testing.assert_allclose((got[settled, :, None] * T[None]).sum(axis=1), X[settled], rtol=0, atol=1e-14)


def test_boundary_values_and_nan_come_from_the_polygon_kernel():
    T = TRIANGLES["centred"]
    K = hb.convert(T, "poincare", "klein")
    mid = hb.convert(0.5 * (K[0] + K[1]), "klein", "poincare")[None]
    outside = np.array([[0.0, -0.6]])
    for kind in hb.KINDS:
        at = hb.barycentric_coordinates(T, T, kind)
        np.testing.assert_array_equal(at, np.eye(3))                 # Lagrange, exactly
        on = hb.barycentric_coordinates(mid, T, kind)[0]
        assert on[2] == 0.0 and abs(on[0] - on[1]) < 1e-15          # the edge's segment values
    assert np.isnan(hb.wachspress_coordinates(outside, T)).all()
    assert np.isnan(hb.discrete_harmonic_coordinates(outside, T)).all()
    with hb.use_backend("numpy"):
        ref = hb.mean_value_coordinates(outside, T)
    np.testing.assert_array_equal(hb.mean_value_coordinates(outside, T), ref)


@pytest.mark.parametrize("model", MODELS)
def test_bad_points_raise_the_polygon_paths_error(model):
    T, X = _in_model(TRIANGLES["centred"], np.array([[0.0, 0.0], [0.1, 0.1]]), model)
    bad = X.copy()
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match="points contains NaN"):
        hb.mean_value_coordinates(bad, T, model=model)
    if model in ("poincare", "klein"):
        with pytest.raises(ValueError, match="points"):
            hb.mean_value_coordinates(np.array([[0.0, 0.0], [1.2, 0.0]]), T, model=model)
    if model == "sphere":
        with pytest.raises(ValueError, match="points"):
            hb.mean_value_coordinates(2.0 * X, T, model=model)


def test_non_float64_points_take_the_same_path():
    T = TRIANGLES["centred"]
    X = np.random.default_rng(5).uniform(-0.2, 0.2, (1000, 2)).astype(np.float32)
    np.testing.assert_array_equal(hb.mean_value_coordinates(X, T), hb.mean_value_coordinates(X.astype(np.float64), T))


def test_the_routing_tolerances_imply_the_polygon_kernels_tests():
    eps = np.finfo(float).eps
    # edge test: |X| <= ON_EDGE_TOL (r_j + r_n) r_max with r_j, r_n > NEAR r_max
    assert 2.0 * tol.ON_EDGE_TOL / tol.POLYGON3_NEAR < tol.POLYGON3_SINE
    # rounding test: |X| <= FRAME eps r_j r_n + T_j r_n + T_n r_j with T_j < r_j / BLUR
    assert tol.FRAME_ROUNDING_UNITS * eps + 2.0 / tol.POLYGON3_BLUR < tol.POLYGON3_SINE
    # vertex tests: r_j <= VERTEX_TOL r_max, r_j <= 2 T_j
    assert tol.VERTEX_TOL <= tol.POLYGON3_NEAR and tol.POLYGON3_BLUR >= 2.0


@pytest.mark.parametrize("d", [5.0, 15.0, 20.0])
def test_accuracy_near_the_rim_against_a_50_digit_cramer_solution(d):
    mp = pytest.importorskip("mpmath", reason="mpmath is part of the [test] extra")
    mp.mp.dps = 50
    rng = np.random.default_rng(11)
    a = np.tanh(d / 2) * np.exp(0.7j)
    m = hb.Mobius(1 / np.sqrt(1 - abs(a) ** 2), a / np.sqrt(1 - abs(a) ** 2))      # takes 0 to a
    T = m(TRIANGLES["centred"])
    K = hb.convert(TRIANGLES["centred"], "poincare", "klein")
    X = m(hb.convert(rng.dirichlet([1.0, 1.0, 1.0], 40) @ K, "klein", "poincare"))

    def lift(u):
        x, y = mp.mpf(float(u[0])), mp.mpf(float(u[1]))
        s = 1 - x * x - y * y
        return mp.matrix([2 * x / s, 2 * y / s, (1 + x * x + y * y) / s]), s

    L = [lift(p) for p in T]
    M = mp.matrix(3, 3)
    for j in range(3):
        for k in range(3):
            M[k, j] = L[j][0][k]
    ref = []
    for x in X:
        v, s = lift(x)
        lam = mp.lu_solve(M, v)
        ref.append([float(lam[j] * s / L[j][1]) for j in range(3)])        # eq. (15)
    ref = np.array(ref)
    got = hb.barycentric_coordinates(X, T)
    rel = np.abs(got - ref).max(axis=1) / np.abs(ref).max(axis=1)
    assert rel.max() <= 1e-14                      # what the polygon path achieves (tests/test_accuracy.py)


@pytest.mark.parametrize("shape", ["centred", "small"])
def test_klein_takes_the_points_as_given(shape):
    # a triangle's Klein coordinates are the planar barycentric coordinates of the point in
    # the Klein triangle: against that, in 50 digits of the float inputs, the Klein formula
    # keeps every digit, where the disk route (the polygon path) loses eps |u| / size
    mp = pytest.importorskip("mpmath", reason="mpmath is part of the [test] extra")
    mp.mp.dps = 50
    K = hb.convert(TRIANGLES[shape], "poincare", "klein")
    X = np.random.default_rng(4).dirichlet([1.0, 1.0, 1.0], 200) @ K
    got = hb.barycentric_coordinates(X, K, "mean_value", "klein")
    P = [[mp.mpf(float(c)) for c in k] for k in K]
    ref = []
    for x in X:
        d = [[p[0] - mp.mpf(float(x[0])), p[1] - mp.mpf(float(x[1]))] for p in P]
        N = [d[(i + 1) % 3][0] * d[(i + 2) % 3][1] - d[(i + 1) % 3][1] * d[(i + 2) % 3][0] for i in range(3)]
        ref.append([float(n / sum(N)) for n in N])
    ref = np.array(ref)
    rel = np.abs(got - ref).max(axis=1) / np.abs(ref).max(axis=1)
    assert rel.max() <= 2e-15


@pytest.mark.parametrize("d", [3.0, 12.0, 17.0, 19.0, 21.0])
def test_each_model_leaves_the_same_rows(d):
    # the routing tests are geometric (sines, relative lengths, the input rounding seen in
    # the query's frame): on the same points, given in each hyperbolic model, the formulas
    # leave the same rows, the rim's included (near it the rounding test leaves them all;
    # the Klein model refuses points beyond ~18)
    rng = np.random.default_rng(8)
    a = np.tanh(d / 2) * np.exp(0.3j)
    m = hb.Mobius(1 / np.sqrt(1 - abs(a) ** 2), a / np.sqrt(1 - abs(a) ** 2))
    T = m(TRIANGLES["centred"])
    K = hb.convert(TRIANGLES["centred"], "poincare", "klein")
    X = m(hb.convert(rng.dirichlet([1.0, 1.0, 1.0], 2000) @ K, "klein", "poincare"))
    left = {}
    for model in ("poincare", "hyperboloid", "klein"):
        if model == "klein" and d > 18:
            continue
        Tm, Xm = _in_model(T, X, model)
        left[model] = ~tk.polygon3_coordinates(Xm, _constants(Tm, model), model)[1]
    # the hyperboloid's tests are the disk's, scaled: the same rows; the Klein chart's are
    # bounds through the isometry (q = sqrt(1 - |x|^2)): at least the same rows
    np.testing.assert_array_equal(left["hyperboloid"], left["poincare"])
    if "klein" in left:
        assert not (left["poincare"] & ~left["klein"]).any()
    assert left["poincare"].all() if d > 20 else not left["poincare"].all()
