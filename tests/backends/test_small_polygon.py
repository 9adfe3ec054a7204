"""Polygon coordinates of small polygons on the compiled path (triangle_kernels.small_polygon_*),
and of larger ones over windows of SMALL_POLYGON_WINDOW vertices (triangle_kernels.chunked_polygon_*).

For 4 <= n <= SMALL_POLYGON_MAX_VERTICES the compiled path computes each family in a
form without the gnomonic division, in straight-line code per point, and leaves to the
polygon kernel every row where that kernel has a boundary value, NaN or an error bound to
apply; past it, the same statements over windows.  Held here, for n = 4 and the largest n
in every family and model, for the n between in some, for n = 13 (a window going round)
and 23 (overlapping windows) in every family and model and n = 16 in four shapes: the
kernel to its NumPy statement (bit for bit), the results to the general polygon path
(NumPy backend), the routing to cover every vertex, edge, outside and bad row, and the
accuracy to a 50-digit evaluation of the definition near the rim.
"""

import threading

import numpy as np
import pytest

import hyperbary as hb
from hyperbary import _tolerances as tol
from hyperbary._backends import kernels as _kernels, numba_module, triangle_kernels as tk
from hyperbary._backends.formulas import sphere_frame
from hyperbary.coordinates import check_planar_polygon, check_polygon, check_sphere_polygon

pytestmark = pytest.mark.skipif(not _kernels.available(), reason="numba is part of the [test] extra")

MODELS = ("poincare", "hyperboloid", "klein", "euclidean", "sphere")


def _ngon(radius, angles, centre=(0.0, 0.0)):
    a = np.asarray(angles)
    return radius * np.c_[np.cos(a), np.sin(a)] + centre


NMAX = tol.SMALL_POLYGON_MAX_VERTICES
KW = tol.SMALL_POLYGON_WINDOW


def _jittered(n, radius, centre=(0.0, 0.0), seed=0, clockwise=False):
    """A convex polygon of n vertices on a circle, at jittered angles."""
    a = np.sort(2 * np.pi * (np.arange(n) + np.random.default_rng(seed).uniform(-0.3, 0.3, n)) / n)
    return _ngon(radius, -a if clockwise else a, centre)


QUADS = {
    "square": _ngon(0.5, [0.2, 1.77, 3.34, 4.91]),
    "kite": np.array([[0.6, 0.0], [0.05, 0.35], [-0.3, 0.02], [0.0, -0.4]]),
    "clockwise": _ngon(0.4, [0.3, -1.5, -3.0, -4.4], (0.1, 0.2)),
    "small": _ngon(1e-5, [0.0, 1.4, 3.1, 4.6], (0.3, -0.2)),
}
# the largest n: a regular polygon, an irregular one (not on a circle), clockwise, small
LARGEST = {
    "regular": _ngon(0.6, np.arange(NMAX) * 2 * np.pi / NMAX + 0.1),
    "irregular": _jittered(NMAX, 0.5, (0.05, -0.1), seed=1) * np.linspace(1.0, 0.8, NMAX)[:, None],
    "clockwise": _jittered(NMAX, 0.4, (0.1, 0.2), seed=2, clockwise=True),
    "small": _jittered(NMAX, 1e-5, (0.3, -0.2), seed=3),
}
POLYGONS = {**{(4, k): v for k, v in QUADS.items()}, **{(NMAX, k): v for k, v in LARGEST.items()}}
# Each (n, kind, model) is a kernel of its own, ~10 s to compile at n = 8: n = 4 is held in
# every family and model, the largest n in every family (Poincare) and every model, and each
# n between in one model and family; the statements are the same loops for every n.
AT_NMAX = {"poincare": hb.KINDS, "hyperboloid": ("mean_value",), "klein": ("wachspress",),
           "euclidean": ("discrete_harmonic", "mean_value"), "sphere": ("mean_value", "wachspress")}
BETWEEN = [(5, "poincare", "mean_value"), (6, "euclidean", "wachspress"), (7, "sphere", "discrete_harmonic")]
BETWEEN = [c for c in BETWEEN if c[0] < NMAX]
DART = np.array([[0.5, 0.0], [-0.3, 0.4], [0.0, 0.0], [-0.3, -0.4]])     # not convex (mean value only)


def _on_sphere(A):
    S = np.c_[A, np.ones(len(A))]
    return S / np.linalg.norm(S, axis=1)[:, None]


def _in_model(Q, X, model):
    """The disk polygon ``Q`` and disk points ``X`` in ``model`` (the plane and the
    sphere take them as planar points, the sphere through the gnomonic chart at the pole)."""
    if model == "sphere":
        return _on_sphere(Q), _on_sphere(X)
    if model in ("poincare", "euclidean"):
        return Q, X
    return hb.convert(Q, "poincare", model), hb.convert(X, "poincare", model)


def _arguments(P, model, convex=True):
    if model == "sphere":
        return check_sphere_polygon(P, convex, return_centre=True)
    if model == "euclidean":
        Z = check_planar_polygon(P, "polygon", convex)
        return Z, Z[:, 0]
    return check_polygon(P, model, convex)


def _constants(P, model, convex=True):
    make = tk.small_polygon_constants if len(P) <= NMAX else tk.chunked_polygon_constants
    return make(*_arguments(P, model, convex), model)


def _windowed(C):
    """Whether ``C`` is of :func:`chunked_polygon_constants` (arrays), not of the small path (floats)."""
    return not np.isscalar(C[0])


def _statement(X, C, kind, model):
    """The NumPy statement of the small path (n <= NMAX) or of the windowed one."""
    f = tk.chunked_polygon_coordinates if _windowed(C) else tk.small_polygon_coordinates
    return f(X, C, kind, model)


def _kernel(X, C, Z, S, kind, model, out):
    f = tk.chunked_polygon_kernel if _windowed(C) else tk.small_polygon_kernel
    return f(X, C, Z, S, kind, model, out)


def _sample(rng, Q, model):
    """Interior points (convex combinations in the model's straight chart: Klein, plane,
    gnomonic), points on the edges and at the vertices, a few within 1e-9 of an edge, and
    outside points; as disk points (the plane's and the sphere's as planar points)."""
    flat = model in ("euclidean", "sphere")
    K = Q if flat else hb.convert(Q, "poincare", "klein")
    n = len(Q)
    w = rng.dirichlet([1.0] * n, 400)
    t = rng.uniform(0, 1, (60, 1))
    j = rng.integers(0, n, 60)
    edge = (1 - t) * K[j] + t * K[(j + 1) % n]
    thin = edge + 1e-9 * np.ptp(K, axis=0).max() * rng.standard_normal(edge.shape)
    c = K.mean(axis=0)
    out = c + (K[rng.integers(0, n, 40)] - c) * rng.uniform(1.05, 1.3, (40, 1))
    big = np.hypot(*out.T) > 0.99
    out[big] *= 0.99 / np.hypot(*out[big].T)[:, None]
    pts = np.vstack([w @ K, edge, thin, K, out])
    return pts if flat else hb.convert(pts, "klein", "poincare")


# Past NMAX the windowed path (windows of KW): one kernel per family and model for every
# n, held in all of them at n = 13 (one window going round the polygon more than once) and
# n = 23 (its last window overlaps the one before), and in the four shapes at n = 16.
WINDOWED = {
    "regular": _ngon(0.6, np.arange(16) * 2 * np.pi / 16 + 0.1),
    "irregular": _jittered(16, 0.5, (0.05, -0.1), seed=4),
    "clockwise": _jittered(16, 0.4, (0.1, 0.2), seed=5, clockwise=True),
    "small": _jittered(16, 1e-5, (0.3, -0.2), seed=6),
}
POLYGONS.update({(16, k): v for k, v in WINDOWED.items()})
CASES = ([(4, shape, model, kind) for shape in sorted(QUADS) for model in MODELS for kind in hb.KINDS]
         + [(NMAX, shape, model, kind) for shape in sorted(LARGEST) for model in MODELS for kind in AT_NMAX[model]]
         + [(n, "jittered", model, kind) for n, model, kind in BETWEEN]
         + [(n, "jittered", model, kind) for n in (13, 23) for model in MODELS for kind in hb.KINDS]
         + [(16, shape, model, kind) for shape in sorted(WINDOWED) for model in MODELS for kind in AT_NMAX[model]])


def _polygon(n, shape):
    return POLYGONS[n, shape] if (n, shape) in POLYGONS else _jittered(n, 0.5, (0.1, 0.0), seed=n)


@pytest.mark.parametrize("n, shape, model, kind", CASES)
def test_kernel_is_its_numpy_statement(rng, n, shape, model, kind):
    P = _polygon(n, shape)
    Q, X = _in_model(P, _sample(rng, P, model), model)
    C = _constants(Q, model)
    ref, settled = _statement(X, C, kind, model)
    out = np.empty((len(X), n))
    Z, S = _arguments(Q, model)
    flags, counts, left = _kernel(np.ascontiguousarray(X), C, Z, S, kind, model, out)
    np.testing.assert_array_equal(flags == 0, settled)
    assert left == np.count_nonzero(~settled) == np.count_nonzero(flags & _kernels.CAREFUL)
    assert counts[0] == len(X) and not counts[1:].any()
    np.testing.assert_array_equal(out[settled], ref[settled])
    assert settled[:400].mean() > 0.9                 # the interior sample takes the small-polygon path
    assert not settled[400:520 + n].any()             # every edge, near-edge and vertex point is left
    if kind != "mean_value":
        assert not settled[520 + n:].any()            # and, for these families, every outside point


@pytest.mark.parametrize("n, shape, model, kind", CASES)
def test_every_family_is_the_polygon_paths(rng, n, shape, model, kind):
    P = _polygon(n, shape)
    Q, X = _in_model(P, _sample(rng, P, model), model)
    got = hb.barycentric_coordinates(X, Q, kind, model)
    with hb.use_backend("numpy"):
        ref = hb.barycentric_coordinates(X, Q, kind, model)
    # the rows left to the polygon kernel are its values, NaN included
    Z, S = _arguments(Q, model)
    _, settled = _statement(X, _constants(Q, model), kind, model)
    assert settled.mean() > 0.5
    general = _kernels.coordinates_kernel(X[~settled], Z, S, kind, model)[0]
    np.testing.assert_array_equal(got[~settled], general)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(ref))
    fin = np.isfinite(ref).all(axis=1)
    scale = np.abs(ref[fin]).max(axis=1, keepdims=True)
    assert (np.abs(got[fin] - ref[fin]) / scale).max() <= 2e-14
    if model in ("euclidean", "sphere"):                 # sum lambda_j v_j = v
        np.testing.assert_allclose(got[settled] @ Q, X[settled], rtol=0, atol=1e-14)
    if model == "euclidean":
        np.testing.assert_allclose(got[settled].sum(axis=1), 1.0, rtol=0, atol=1e-14)


@pytest.mark.parametrize("model", MODELS)
def test_a_non_convex_quadrilateral_takes_mean_value_coordinates(rng, model):
    Q, X = _in_model(DART, rng.uniform(-0.6, 0.6, (3000, 2)), model)
    got = hb.mean_value_coordinates(X, Q, model)
    with hb.use_backend("numpy"):
        ref = hb.mean_value_coordinates(X, Q, model)
    _, settled = tk.small_polygon_coordinates(X, _constants(Q, model, convex=False), "mean_value", model)
    assert settled.mean() > 0.9                       # the reflex vertex does not send rows away
    np.testing.assert_array_equal(np.isnan(got), np.isnan(ref))
    fin = np.isfinite(ref).all(axis=1)
    # the weights of a reflex quadrilateral cancel (sum |w| / |sum w| up to 3 here): each path
    # is within ~1e-14 of a 50-digit evaluation on its worst rows, so they differ by up to twice that
    assert (np.abs(got[fin] - ref[fin]) / np.abs(ref[fin]).max(axis=1, keepdims=True)).max() <= 5e-14


@pytest.mark.parametrize("Q", [QUADS["square"], LARGEST["regular"], WINDOWED["regular"]],
                         ids=["n=4", f"n={NMAX}", "n=16"])
def test_boundary_values_and_nan_come_from_the_polygon_kernel(Q):
    n = len(Q)
    K = hb.convert(Q, "poincare", "klein")
    mid = hb.convert(0.5 * (K[0] + K[1]), "klein", "poincare")[None]
    outside = np.array([[0.0, -0.7]])
    for kind in hb.KINDS:
        np.testing.assert_array_equal(hb.barycentric_coordinates(Q, Q, kind), np.eye(n))    # Lagrange, exactly
        on = hb.barycentric_coordinates(mid, Q, kind)[0]
        assert not on[2:].any() and abs(on[0] - on[1]) < 1e-15     # the edge's segment values
    assert np.isnan(hb.wachspress_coordinates(outside, Q)).all()
    assert np.isnan(hb.discrete_harmonic_coordinates(outside, Q)).all()
    with hb.use_backend("numpy"):
        ref = hb.mean_value_coordinates(outside, Q)
    assert np.isfinite(ref).all()
    np.testing.assert_allclose(hb.mean_value_coordinates(outside, Q), ref, rtol=0, atol=1e-14)


def test_a_read_only_polygon_takes_the_same_careful_pass():
    """The rows left to the careful path (here a vertex's) with the polygon
    as a read-only array: the same values, and the careful pass's one compiled signature
    (a read-only array is another type to numba: another 34 s compile)."""
    Q = QUADS["square"]
    Z, S = _arguments(Q, "poincare")
    C = _constants(Q, "poincare")
    X = np.vstack([Q[1:2], [[0.05, 0.02]]])
    ref = np.empty((2, 4))
    flags, _, left = _kernel(X, C, Z, S, "mean_value", "poincare", ref)
    assert left == 1
    Zr, Sr = Z.copy(), S.copy()
    Zr.flags.writeable = Sr.flags.writeable = False
    out = np.empty((2, 4))
    _kernel(X, C, Zr, Sr, "mean_value", "poincare", out)
    np.testing.assert_array_equal(out, ref)
    assert len(tk._careful_pass().signatures) == 1


@pytest.mark.parametrize("model", MODELS)
def test_bad_points_raise_the_polygon_paths_error(model):
    Q, X = _in_model(QUADS["square"], np.array([[0.0, 0.0], [0.1, 0.1]]), model)
    bad = X.copy()
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match="points contains NaN"):
        hb.mean_value_coordinates(bad, Q, model=model)
    if model in ("poincare", "klein"):
        with pytest.raises(ValueError, match="points"):
            hb.wachspress_coordinates(np.array([[0.0, 0.0], [1.2, 0.0]]), Q, model=model)


def _direction(polar, azimuth):
    return np.array([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth), np.cos(polar)])


def test_the_sphere_leaves_queries_near_its_horizon():
    # a vertex within arccos(SMALL_POLYGON_SPHERE_COS) of 90 degrees from the query: the polygon
    # kernel's own images are too far from the gnomonic ones for the routing's margin
    t = np.array([0.0, 1.57, 3.14, 4.71])
    V = np.stack([_direction(np.radians(60), a) for a in t])
    Z, centre = check_sphere_polygon(V, return_centre=True)
    C = tk.small_polygon_constants(Z, centre, "sphere")
    near = np.stack([_direction(np.radians(25), 0.0)])            # 85 degrees from the opposite vertex
    inner = np.stack([_direction(np.radians(10), 0.0)])           # 70 degrees
    assert np.arccos(near @ V[2]) > np.arccos(tol.SMALL_POLYGON_SPHERE_COS) > np.arccos(inner @ V[2])
    for kind in hb.KINDS:
        assert not tk.small_polygon_coordinates(near, C, kind, "sphere")[1].any()
        assert tk.small_polygon_coordinates(inner, C, kind, "sphere")[1].all()
        np.testing.assert_array_equal(hb.barycentric_coordinates(near, V, kind, "sphere"),
                                      _kernels.coordinates_kernel(near, Z, centre, kind, "sphere")[0])


@pytest.mark.parametrize("kind", hb.KINDS)
def test_the_sphere_frame_is_as_accurate_where_it_is_shortest(rng, kind):
    # the small path's tangent frame at v has length |v|^2 sin(v, a), a the axis orthogonal to
    # the hemisphere centre (tk._centre_axis): least (down to SMALL_POLYGON_SPHERE_COS) for
    # queries near 90 degrees from the centre, towards the axis.  A valid centre tilted 80
    # degrees from a small polygon (within 90 degrees of every vertex), turned so that its
    # axis points at the polygon, puts every query there.
    V = np.stack([_direction(np.radians(8), a) for a in np.arange(6) * np.pi / 3 + 0.2])
    Z = check_sphere_polygon(V, convex=True)
    tilted = [_direction(np.radians(80), b) for b in np.linspace(0.0, 2 * np.pi, 720, endpoint=False)]
    centre = max(tilted, key=lambda m: sphere_frame(m)[0][2])
    assert (Z @ centre).min() > 0.0
    C = tk.small_polygon_constants(Z, centre, "sphere")
    axis = np.array(tk._centre_axis(*centre))
    np.testing.assert_allclose(axis, sphere_frame(centre)[0], rtol=0, atol=1e-15)
    K = Z[:, :2] / Z[:, 2:]                                        # the gnomonic chart at the pole
    # off the unit sphere by up to the defect it accepts (SPHERE_TOL): the frame's two lengths
    # are equal for every |v| (without |v| in e1 they would differ by |v|, 2e-10 here)
    X = _on_sphere(rng.dirichlet(np.ones(6), 3000) @ K) * (1.0 + rng.uniform(-0.4, 0.4, (3000, 1)) * tol.SPHERE_TOL)
    got, settled = tk.small_polygon_coordinates(X, C, kind, "sphere")
    sine = np.linalg.norm(np.cross(X, axis), axis=1)
    assert settled.mean() > 0.5 and sine[settled].min() < 0.15      # the shortest frames are reached
    with hb.use_backend("numpy"):
        ref = hb.barycentric_coordinates(X[settled], V, kind, "sphere")
    err = np.abs(got[settled] - ref) / np.abs(ref).max(axis=1, keepdims=True)
    assert err.max() <= 2e-14
    np.testing.assert_allclose(got[settled] @ Z, X[settled], rtol=0, atol=1e-14)     # sum lambda_j v_j = v


def _reference(mp, X, Q, kind):
    """The definition in 50 digits (eq. 9, the planar families of the gnomonic images of the
    exact disk inputs, eq. 15), per point."""
    P = [(mp.mpf(float(x)), mp.mpf(float(y))) for x, y in Q]
    res = []
    for ux, uy in X:
        u = mp.mpc(float(ux), float(uy))
        s = 1 - abs(u) ** 2
        k, c = [], []
        for x, y in P:
            z = mp.mpc(x, y)
            w = (z - u) / (1 - mp.conj(u) * z)                  # the Moebius translate taking u to 0
            k.append(2 * w / (1 + abs(w) ** 2))                 # its Klein (gnomonic) image
            c.append(1 / (abs(1 - mp.conj(u) * z) ** 2 + abs(z - u) ** 2))
        lam = _planar_reference(mp, k, kind)
        res.append([float(lam[j] * s * s * c[j]) for j in range(len(k))])
    return np.array(res)


@pytest.mark.parametrize("kind", hb.KINDS)
@pytest.mark.parametrize("d", [0.0, 5.0, 15.0])
@pytest.mark.parametrize("P", [QUADS["kite"], LARGEST["irregular"]], ids=["kite", f"irregular {NMAX}-gon"])
def test_accuracy_against_a_50_digit_evaluation(P, kind, d):
    mp = pytest.importorskip("mpmath", reason="mpmath is part of the [test] extra")
    rng = np.random.default_rng(11)
    a = np.tanh(d / 2) * np.exp(0.7j)
    m = hb.Mobius(1 / np.sqrt(1 - abs(a) ** 2), a / np.sqrt(1 - abs(a) ** 2))      # takes 0 to a
    Q = m(P)
    X = m(hb.convert(rng.dirichlet([1.0] * len(P), 40) @ hb.convert(P, "poincare", "klein"), "klein", "poincare"))
    with mp.workdps(50):
        ref = _reference(mp, X, Q, kind)
    got = hb.barycentric_coordinates(X, Q, kind)
    with hb.use_backend("numpy"):
        general = hb.barycentric_coordinates(X, Q, kind)
    rel = np.abs(got - ref).max(axis=1) / np.abs(ref).max(axis=1)
    rel_general = np.abs(general - ref).max(axis=1) / np.abs(ref).max(axis=1)
    # as accurate as the general path (tests/test_accuracy.py holds it to 1e-14 at the rim)
    assert rel.max() <= max(2.0 * rel_general.max(), 1e-15) and rel.max() <= 1e-14


def test_the_constants_take_four_to_the_largest_n_vertices():
    for n in (3, NMAX + 1):
        Z = _ngon(0.5, np.arange(n) * 2 * np.pi / n)
        with pytest.raises(ValueError, match=f"Z must have 4 to {NMAX} vertices; got {n}"):
            tk.small_polygon_constants(*_arguments(Z, "poincare"), "poincare")
    C = tk.small_polygon_constants(*_arguments(LARGEST["regular"], "poincare"), "poincare")
    assert len(C) == 4 * NMAX + 4 and C[4 * NMAX] == 1.0          # counter-clockwise


def test_mean_value_outside_is_as_accurate_as_the_polygon_paths():
    # outside, near the rim, the weights cancel and every path keeps ~1e-13-1e-12 of the row
    # (the fast paths' error bound allows up to MVC_ERROR_TOL / 2): the small-polygon path
    # within a small factor of the general path's worst row, against a 50-digit evaluation
    mp = pytest.importorskip("mpmath", reason="mpmath is part of the [test] extra")
    P = LARGEST["irregular"]
    X = np.random.default_rng(5).uniform(-0.99, 0.99, (400, 2))
    X = X[np.hypot(*X.T) < 0.99]
    X = X[~_inside(hb.convert(X, "poincare", "klein"), hb.convert(P, "poincare", "klein"))][:120]
    got = hb.mean_value_coordinates(X, P)
    with hb.use_backend("numpy"):
        general = hb.mean_value_coordinates(X, P)
    fin = np.isfinite(general).all(axis=1)
    assert np.array_equal(np.isfinite(got).all(axis=1), fin) and fin.mean() > 0.9
    with mp.workdps(50):
        ref = _reference(mp, X[fin], P, "mean_value")
    scale = np.abs(ref).max(axis=1)
    rel = np.abs(got[fin] - ref).max(axis=1) / scale
    rel_general = np.abs(general[fin] - ref).max(axis=1) / scale
    assert rel.max() <= 3.0 * rel_general.max() and rel.max() <= 1e-11


def _inside(X, K):
    """Whether the planar points ``X`` are inside the convex counter-clockwise polygon ``K``."""
    e = np.roll(K, -1, axis=0) - K
    d = X[:, None, :] - K[None]
    return ((e[None, :, 0] * d[..., 1] - e[None, :, 1] * d[..., 0]) > 0).all(axis=1)


@pytest.mark.parametrize("kind", hb.KINDS)
@pytest.mark.parametrize("n", range(4, tol.SMALL_POLYGON_LOADED_MAX_VERTICES + 1))
def test_klein_loads_in_a_loop_of_their_own_with_the_same_bits(n, kind):
    """Klein polygons of a few vertices take the two loops of _small_rows_loaded_py (the
    loads, then the formulas): every row the one loop's, bit for bit, and its flags, over
    runs cut short and rows that are not finite or outside the disk; both loops vectorised
    (the conversion's square root and quotients, the formulas' quotients)."""
    import re
    import types

    numba = numba_module()
    assert tk._small_rows_for(n, "klein") is tk._small_rows_loaded_py
    assert tk._small_rows_for(n, "poincare") is tk._small_rows_py
    assert tk._small_rows_for(tol.SMALL_POLYGON_LOADED_MAX_VERTICES + 1, "klein") is tk._small_rows_py
    P = _jittered(n, 0.5, (0.1, 0.0), seed=n)
    Q, X = _in_model(P, _sample(np.random.default_rng(n), P, "klein"), "klein")
    run = tol.SMALL_POLYGON_LOAD_RUN_ROWS
    X = np.vstack([X] * (-(-(2 * run + 7) // len(X))))[:2 * run + 7]       # two runs and a short one
    X[3], X[run + 1], X[2 * run + 2] = np.nan, [0.8, 0.8], [np.inf, 0.0]
    C = _constants(Q, "klein")
    assert tk.compiled()
    g = tk._compiled_statements(n, kind, "klein")
    fresh = {}
    with tk._unrolled():
        for name in ("_small_rows_py", "_small_rows_loaded_py"):
            fresh[name] = numba.njit(nogil=True, error_model="numpy")(
                types.FunctionType(getattr(tk, name).__code__, g, name + "_fresh"))
        got = {}
        for name, f in fresh.items():
            out, care = np.empty(n * len(X)), np.empty(len(X), np.uint8)
            left = f(np.ascontiguousarray(X).reshape(-1), C, out, care)
            got[name] = out, care, left
    one, two = got["_small_rows_py"], got["_small_rows_loaded_py"]
    np.testing.assert_array_equal(two[1], one[1])
    assert two[2] == one[2] == np.count_nonzero(one[1])
    settled = one[1] == 0
    assert settled.mean() > 0.5 and not settled[[3, run + 1, 2 * run + 2]].any()
    np.testing.assert_array_equal(two[0].reshape(-1, n)[settled], one[0].reshape(-1, n)[settled])
    asm = "".join(fresh["_small_rows_loaded_py"].inspect_asm().values())
    wide_sqrt = len(re.findall(r"vsqrtpd\s+[^\n]*%[yz]mm", asm))
    wide_div = len(re.findall(r"vdivpd\s+[^\n]*%[yz]mm", asm))
    assert wide_sqrt >= 1 and wide_div >= 4, (wide_sqrt, wide_div)


def test_a_forked_child_runs_the_small_kernels():
    # the kernels run on a thread pool: a child forked after the parent used it has none of
    # its threads, and must make its own (not wait on the parent's forever)
    import multiprocessing

    P = LARGEST["regular"]
    X = np.random.default_rng(2).uniform(-0.2, 0.2, (3 * 4096, 2))      # three blocks: the pool runs
    want = hb.wachspress_coordinates(X, P)
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(1) as pool:
        got = pool.apply_async(hb.wachspress_coordinates, (X, P)).get(timeout=120)
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("nb, workers", [(1, 2), (2, 2), (7, 3), (489, 2), (1000, 8)])
def test_the_guided_pieces_cover_the_blocks_in_shrinking_ranges(nb, workers):
    pieces = tk.guided_pieces(nb, workers)
    lo, hi = np.array(pieces).T
    assert lo[0] == 0 and hi[-1] == nb and (lo[1:] == hi[:-1]).all()      # each block once, in order
    size = hi - lo
    assert (np.diff(size) <= 0).all()
    assert (size[:-1] >= tol.SMALL_KERNEL_LEAST_PIECE).all()
    # the first range is a 1 / (2 workers) share: the threads start on large ranges
    assert size[0] == max(min(nb, tol.SMALL_KERNEL_LEAST_PIECE), -(-nb // (2 * workers)))


@pytest.mark.parametrize("workers", [1, 2, 4])
def test_run_blocks_runs_every_block_once(workers):
    seen = np.zeros(300, dtype=int)
    lock = threading.Lock()

    def run(lo, hi):
        with lock:
            seen[lo:hi] += 1

    tk.run_blocks(run, 300, workers)
    assert (seen == 1).all()


def test_a_slow_thread_leaves_its_share_to_the_others():
    # the thread that takes block 0 stalls until every other block is done: it holds a
    # quarter of them at most (on halves, the schedule before, it held its half and the
    # call waited for it), and another thread takes all the rest meanwhile
    nb = 64
    stalled, done = [], []
    rest_done = threading.Event()
    lock = threading.Lock()

    def check():
        if stalled and sum(k for k, _ in done) == nb - stalled[0]:
            rest_done.set()

    def run(lo, hi):
        with lock:
            if lo == 0:
                stalled.append(hi)
            else:
                done.append((hi - lo, threading.get_ident()))
            check()
        if lo == 0 and not rest_done.wait(timeout=30):
            raise RuntimeError("the other blocks waited for the stalled thread")

    tk.run_blocks(run, nb, 2)
    assert stalled[0] <= nb // 4
    assert sum(k for k, _ in done) == nb - stalled[0] and len({t for _, t in done}) == 1


def test_a_busy_pool_does_not_hold_the_call():
    # every thread of the pool busy: the calling thread runs all the ranges, and the
    # helpers still queued are cancelled, not waited for
    release = threading.Event()
    pool = tk._threads()            # NUMBA_NUM_THREADS threads, as tk._threads makes it
    busy = [pool.submit(release.wait, 30) for _ in range(numba_module().config.NUMBA_NUM_THREADS)]
    seen = np.zeros(50, dtype=int)

    def run(lo, hi):
        seen[lo:hi] += 1

    caller = threading.Thread(target=tk.run_blocks, args=(run, 50, 2))
    try:
        caller.start()
        caller.join(timeout=20)
        assert not caller.is_alive(), "run_blocks waited for a helper the busy pool never started"
    finally:
        release.set()
        for b in busy:
            b.result()
    assert (seen == 1).all()


def test_an_error_in_a_range_reaches_the_caller():
    def run(lo, hi):
        if lo > 0:
            raise RuntimeError(f"range {lo}")

    with pytest.raises(RuntimeError, match="range"):
        tk.run_blocks(run, 50, 2)


# ---------------------------------------------------------------- the windowed path (n > NMAX)

@pytest.mark.parametrize("n", [NMAX + 1, 13, KW, KW + 1, 23, 64])
def test_the_windows_count_every_vertex_once(n):
    Z, S = _arguments(hb.convert(_jittered(n, 0.5, seed=n), "poincare", "hyperboloid"), "hyperboloid")
    Cw, F = tk.chunked_polygon_constants(Z, S, "hyperboloid")
    k, w = KW, KW + 2
    assert Cw.shape == (-(-n // k), 5 * w + tk._REST + 1)
    base = Cw[:, -1].astype(int)
    counts = Cw[:, 4 * w + tk._REST:5 * w + tk._REST]
    idx = (base[:, None] - 1 + np.arange(w)) % n
    np.testing.assert_array_equal(Cw[:, :w], Z[idx, 0])              # the window's vertices, in order
    times = np.bincount(idx.ravel(), weights=counts.ravel(), minlength=n)
    np.testing.assert_array_equal(times, 1.0)                         # each vertex (and its edge) once
    assert not counts[:, [0, w - 1]].any()                            # the neighbours only give images
    np.testing.assert_array_equal(F, S)                               # the hyperboloid's factors S_j
    with pytest.raises(ValueError, match=f"Z must have more than {NMAX} vertices; got {NMAX}"):
        tk.chunked_polygon_constants(*_arguments(Z[:NMAX], "poincare"), "poincare")


def _sphere_reference(mp, X, Q, kind):
    """The definition on the sphere in 50 digits: the planar family of the gnomonic images in
    the tangent plane at the query, ``lambda_j = w_j / <v, v_j>`` (then sum lambda_j v_j = v)."""
    res = []
    for x in X:
        v = [mp.mpf(float(c)) for c in x]
        nv = mp.sqrt(sum(c * c for c in v))
        v = [c / nv for c in v]
        a = [1, 0, 0] if abs(v[0]) < 0.9 else [0, 1, 0]
        e1 = [a[i] - sum(a[k] * v[k] for k in range(3)) * v[i] for i in range(3)]
        e1 = [c / mp.sqrt(sum(c * c for c in e1)) for c in e1]
        e2 = [v[1] * e1[2] - v[2] * e1[1], v[2] * e1[0] - v[0] * e1[2], v[0] * e1[1] - v[1] * e1[0]]
        V = [[mp.mpf(float(c)) for c in p] for p in Q]
        c = [sum(p[i] * v[i] for i in range(3)) for p in V]
        k = [mp.mpc(*[sum((p[i] / cj - v[i]) * e[i] for i in range(3)) for e in (e1, e2)]) for p, cj in zip(V, c)]
        w = _planar_reference(mp, k, kind)
        res.append([float(wj / cj) for wj, cj in zip(w, c)])
    return np.array(res)


def _planar_reference(mp, k, kind):
    """The planar family's coordinates of the origin w.r.t. the polygon ``k`` (mpc), in the
    working precision of ``mp``: the definitions, one term per vertex."""
    n = len(k)
    X_ = [(mp.conj(k[j]) * k[(j + 1) % n]).imag for j in range(n)]
    D_ = [(mp.conj(k[j]) * k[(j + 1) % n]).real for j in range(n)]
    r = [abs(kj) for kj in k]
    if kind == "mean_value":
        t = [mp.tan(mp.atan2(X_[j], D_[j]) / 2) for j in range(n)]
        w = [(t[j - 1] + t[j]) / r[j] for j in range(n)]
    elif kind == "wachspress":
        w = [(mp.conj(k[j] - k[j - 1]) * (k[(j + 1) % n] - k[j])).imag / (X_[j - 1] * X_[j]) for j in range(n)]
    else:
        w = [(r[j - 1] ** 2 - D_[j - 1]) / X_[j - 1] + (r[(j + 1) % n] ** 2 - D_[j]) / X_[j] for j in range(n)]
    W = sum(w)
    return [x / W for x in w]


@pytest.mark.parametrize("kind", hb.KINDS)
@pytest.mark.parametrize("n", [16, 64])
@pytest.mark.parametrize("where", ["disk d=0", "disk d=5", "sphere"])
def test_the_windowed_path_is_as_accurate_as_the_polygon_paths(where, n, kind):
    # against 50 digits, relative to the row's largest coordinate: the general path keeps
    # ~5e-15 at n = 16 (up to 1.5e-14 in 200 rows near the rim) and ~1e-13 at n = 64
    # (Wachspress and discrete harmonic: thin triangles of consecutive images); the
    # windowed path as well, within a factor 2
    mp = pytest.importorskip("mpmath", reason="mpmath is part of the [test] extra")
    P = _jittered(n, 0.5, (0.05, -0.1), seed=1)
    W = np.random.default_rng(11).dirichlet([1.0] * n, 30)
    if where == "sphere":
        Q, X = _on_sphere(P), _on_sphere(W @ P)
        with mp.workdps(50):
            ref = _sphere_reference(mp, X, Q, kind)
        model = "sphere"
    else:
        a = np.tanh(float(where[-1]) / 2) * np.exp(0.7j)
        m = hb.Mobius(1 / np.sqrt(1 - abs(a) ** 2), a / np.sqrt(1 - abs(a) ** 2))      # takes 0 to a
        Q = m(P)
        X = m(hb.convert(W @ hb.convert(P, "poincare", "klein"), "klein", "poincare"))
        with mp.workdps(50):
            ref = _reference(mp, X, Q, kind)
        model = "poincare"
    got = hb.barycentric_coordinates(X, Q, kind, model)
    _, settled = _statement(X, _constants(Q, model), kind, model)
    assert settled.all()                                   # every row is the windowed path's
    with hb.use_backend("numpy"):
        general = hb.barycentric_coordinates(X, Q, kind, model)
    rel = np.abs(got - ref).max(axis=1) / np.abs(ref).max(axis=1)
    rel_general = np.abs(general - ref).max(axis=1) / np.abs(ref).max(axis=1)
    assert rel.max() <= 2.0 * rel_general.max() and rel.max() <= (2e-14 if n == 16 else 3e-13)
    if model == "sphere":
        np.testing.assert_allclose(got @ Q, X, rtol=0, atol=1e-14)


def test_the_disk_image_is_accurate_to_a_few_ulps_near_the_rim_and_the_query():
    # _disk_image writes m = delta conj(1 - conj(u) z) as s delta - u |delta|^2: against 50
    # digits, a relative error of a few ulps wherever the pair is, the rim included
    mp = pytest.importorskip("mpmath", reason="mpmath is part of the [test] extra")
    rng = np.random.default_rng(17)
    m = 3000
    ru = 1.0 - 10.0 ** rng.uniform(-13, 0, m)               # |u| up to 1 - 1e-13
    u = ru[:, None] * np.c_[np.cos(a := rng.uniform(0, 2 * np.pi, m)), np.sin(a)]
    far = rng.uniform(0, 1, m) < 0.5                        # z anywhere in the disk, or near u
    rz = np.where(far, 1.0 - 10.0 ** rng.uniform(-13, 0, m), 0.0)
    z = np.where(far[:, None], rz[:, None] * np.c_[np.cos(b := rng.uniform(0, 2 * np.pi, m)), np.sin(b)],
                 u * (1.0 - 10.0 ** rng.uniform(-12, -1, m))[:, None]
                 + 10.0 ** rng.uniform(-14, -2, m)[:, None] * rng.standard_normal((m, 2)))
    z = z / np.maximum(1.0, np.hypot(*z.T) / (1.0 - 1e-13))[:, None]
    s = np.array([float(1 - mp.mpf(x) ** 2 - mp.mpf(y) ** 2) for x, y in u])
    S = np.array([float(1 - mp.mpf(x) ** 2 - mp.mpf(y) ** 2) for x, y in z])
    mx, my, D = tk._disk_image(z[:, 0], z[:, 1], S, u[:, 0], u[:, 1], s)
    err = np.empty(m)
    with mp.workdps(50):
        for i in range(m):
            uu, zz = mp.mpc(*u[i]), mp.mpc(*z[i])
            ref = (zz - uu) * mp.conj(1 - mp.conj(uu) * zz)     # s, S as rounded: their error is the input's
            ref = ref + (zz - uu) * (mp.mpf(s[i]) - (1 - abs(uu) ** 2))
            err[i] = float(abs(mp.mpc(mx[i], my[i]) - ref) / abs(ref))
    assert err.max() <= 4 * np.finfo(float).eps, err.max()         # measured 1.7 (the old form's: 1.8)
    assert err[~far].max() > 0.0 and np.median(err) < np.finfo(float).eps


def test_the_bound_without_a_division_is_the_quotients():
    # kernels._mvc_cheap_bound_within_py is _mvc_cheap_bound_py(...) <= MVC_ERROR_TOL / 2
    # multiplied through by its denominators: the same decision away from the threshold
    rng = np.random.default_rng(11)
    m = 200_000
    n = rng.integers(3, 65, m).astype(float)
    atot = 10.0 ** rng.uniform(-3, 3, m)
    tot = atot * rng.choice([-1.0, 1.0], m) * 10.0 ** rng.uniform(-9, 0, m)     # |W| <= atot
    imax = 10.0 ** rng.uniform(-2, 4, m)
    escaled = n * 10.0 ** rng.uniform(0, 8, m)
    unit = _kernels.ANGLE_ERROR_UNIT
    bound = _kernels._mvc_cheap_bound_py(tot, atot, unit * escaled, 1.0 / imax, n)
    within = _kernels._mvc_cheap_bound_within_py(tot, atot, escaled, imax, n)
    away = np.abs(bound / (0.5 * tol.MVC_ERROR_TOL) - 1.0) > 1e-12
    assert 0.05 < within.mean() < 0.95                                 # both decisions are sampled
    np.testing.assert_array_equal(within[away], (bound <= 0.5 * tol.MVC_ERROR_TOL)[away])
    # a zero or NaN sum fails it, as the quotient's infinity or NaN fails the bound
    assert not _kernels._mvc_cheap_bound_within_py(0.0, 1.0, 4.0, 1.0, 4.0)
    assert not _kernels._mvc_cheap_bound_within_py(np.nan, 1.0, 4.0, 1.0, 4.0)
    assert not _kernels._mvc_cheap_bound_within_py(1.0, 1.0, np.nan, 1.0, 4.0)


def test_the_angle_errors_bound_bounds_their_sum():
    # the small path bounds sum_j _mvc_angle_error_py(t_j) from sum_j |t_j| alone: an upper
    # bound, within a few units of rounding of the sum for one tangent (no cross terms)
    rng = np.random.default_rng(12)
    t = rng.standard_normal((10_000, 8)) * 10.0 ** rng.uniform(-8, 4, (10_000, 1))
    unit = _kernels.ANGLE_ERROR_UNIT
    total = _kernels._mvc_angle_error_py(t).sum(axis=1)
    bound = unit * _kernels._mvc_angle_errors_bound_py(np.abs(t).sum(axis=1), 8.0)
    assert (bound >= total * (1 - 16 * np.finfo(float).eps)).all()
    assert (bound <= 8.0 * total).all()                  # at most n times: sum t^2 >= (sum |t|)^2 / n
    one = unit * _kernels._mvc_angle_errors_bound_py(np.abs(t[:, 0]), 1.0)
    want = _kernels._mvc_angle_error_py(t[:, 0])
    assert (np.abs(one - want) / want).max() <= 4 * np.finfo(float).eps


@pytest.mark.parametrize("n", [4, 16])
@pytest.mark.parametrize("exponent", [-140, 140])
def test_a_plane_polygon_far_from_the_units_scale_takes_the_careful_path(rng, n, exponent):
    # planar mean value coordinates do not change when the picture is scaled by a power of
    # two (an exact scaling): at 2^(+-140) the image lengths leave SMALL_POLYGON_SCALE, the
    # small path's products would over- or underflow, and every row takes the careful path
    assert 2.0 ** abs(exponent) > tol.SMALL_POLYGON_SCALE
    P = _jittered(n, 0.5, (0.1, 0.0), seed=n)
    X = rng.dirichlet([1.0] * n, 500) @ P
    C = _constants(P * 2.0 ** exponent, "euclidean")
    _, settled = _statement(X * 2.0 ** exponent, C, "mean_value", "euclidean")
    assert not settled.any()
    assert _statement(X, _constants(P, "euclidean"), "mean_value", "euclidean")[1].mean() > 0.9
    got = hb.mean_value_coordinates(X * 2.0 ** exponent, P * 2.0 ** exponent, "euclidean")
    want = hb.mean_value_coordinates(X, P, "euclidean")
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)
    np.testing.assert_allclose(got.sum(axis=1), 1.0, rtol=0, atol=1e-14)
