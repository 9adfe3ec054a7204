"""Every path of the coordinates against the others, from one parametrization:
{numpy, numba, array-api-strict} x kinds x models (the sphere, curvature +1, included).

The NumPy and array-API paths run the same statements
(:mod:`hyperbary._backends.formulas`); the numba kernels are their scalar
statement.  These properties hold every path to the same results, boundary
cases, NaN cases and error messages, so that the paths cannot drift.
"""

import itertools
import os
import subprocess
import sys

import numpy as np
import pytest

import hyperbary as hb
from hyperbary._backends import formulas

PATHS = ("numpy", "numba", "array_api_strict")
MODELS = ("poincare", "hyperboloid", "klein", "euclidean", "sphere")
SEED = 20240915


class Path:
    """Calls of the public API on one path: a backend choice and an array library."""

    def __init__(self, name):
        self.name = name
        self.backend = "numba" if name == "numba" else "numpy"
        if name == "array_api_strict":
            import array_api_strict as xps
            self.to, self.back = xps.asarray, np.from_dlpack
        else:
            self.to = self.back = lambda a: a

    def coords(self, X, P, kind, model):
        with hb.use_backend(self.backend):
            return self.back(hb.barycentric_coordinates(self.to(np.asarray(X, dtype=np.float64)),
                                                        self.to(np.asarray(P, dtype=np.float64)), kind, model))

    def error(self, X, P, kind, model):
        with pytest.raises(ValueError) as info:
            self.coords(X, P, kind, model)
        return str(info.value)


def reference(X, P, kind, model):
    with hb.use_backend("numpy"):
        return hb.barycentric_coordinates(X, P, kind, model)


@pytest.fixture(params=list(itertools.product(PATHS, hb.KINDS, MODELS)), ids="-".join)
def case(request):
    name, kind, model = request.param
    if name == "numba":
        pytest.importorskip("numba", reason="numba is the [fast] extra")
    if name == "array_api_strict":
        pytest.importorskip("array_api_strict", reason="array-api-strict is part of the [test] extra")
        pytest.importorskip("array_api_compat", reason="array-api-compat is part of the [test] extra")
    return Path(name), kind, model


#: The polygon's vertices: six, as test_coordinates' and the dask tests' polygons, whose
#: compiled kernels (one per n, family and model, 5-10 s each to compile) are then the same.
N = 6


def polygon():
    """A convex hexagon of the disk, irregular (no symmetry hides an index error)."""
    t = np.linspace(0, 2 * np.pi, N, endpoint=False) + 0.1 + np.array([0.0, 0.12, -0.08, 0.15, -0.1, 0.05])
    return 0.6 * np.c_[np.cos(t), np.sin(t)] * (1 + 0.1 * np.sin(3 * t))[:, None]


def in_model(A, model):
    """Disk points in ``model`` (the plane takes them as they are; the sphere as a gnomonic chart
    at the pole, whose straight lines are great circles)."""
    if model == "sphere":
        S = np.concatenate([A, np.ones(A.shape[:-1] + (1,))], axis=-1)
        return S / np.linalg.norm(S, axis=-1, keepdims=True)
    return A if model in ("poincare", "euclidean") else hb.convert(A, "poincare", model)


def edge_points(P, model, t):
    """Points of every edge (geodesic, or straight in the plane) at parameters ``t``."""
    a, b = P, np.roll(P, -1, axis=0)
    if model == "euclidean":
        return np.concatenate([(1 - s) * a + s * b for s in t])
    return np.concatenate([hb.geodesic(a, b, s) for s in t])


def test_reproduction_and_agreement_inside(case):
    path, kind, model = case
    rng = np.random.default_rng(SEED)
    P, X = in_model(polygon(), model), in_model(rng.uniform(-0.3, 0.3, (300, 2)), model)
    c = path.coords(X, P, kind, model)
    assert c.shape == (300, N) and np.isfinite(c).all()
    np.testing.assert_allclose(c, reference(X, P, kind, model), rtol=0, atol=1e-13)
    np.testing.assert_allclose(hb.reconstruct(c, P, model), X, atol=1e-13)
    if model in ("klein", "euclidean"):
        np.testing.assert_allclose(c.sum(axis=1), 1.0, atol=1e-13)


def test_lagrange_at_the_vertices(case):
    path, kind, model = case
    P = in_model(polygon(), model)
    c = path.coords(P, P, kind, model)
    assert (c[~np.eye(N, dtype=bool)] == 0.0).all()
    np.testing.assert_allclose(np.diag(c), 1.0, rtol=0, atol=4e-16)     # the model's scale, rounded


def test_edge_points_get_the_edge_coordinates(case):
    path, kind, model = case
    P = in_model(polygon(), model)
    t = np.array([1e-6, 0.37, 0.5, 1 - 1e-6])
    E = edge_points(polygon(), "euclidean" if model in ("euclidean", "sphere") else "poincare", t)
    E = in_model(E, model)
    c = path.coords(E, P, kind, model)
    np.testing.assert_allclose(c, reference(E, P, kind, model), rtol=0, atol=1e-13)
    i = np.tile(np.arange(N), len(t))
    support = np.zeros_like(c, dtype=bool)
    support[np.arange(len(c)), i] = support[np.arange(len(c)), (i + 1) % N] = True
    assert (c[~support] == 0.0).all() and (c[support] > 0.0).all()
    np.testing.assert_allclose(hb.reconstruct(c, P, model), E, atol=1e-13)
    # every family has the same 1-D coordinates on the boundary
    np.testing.assert_allclose(c, reference(E, P, "mean_value", model), atol=1e-9)


def test_outside_points(case):
    path, kind, model = case
    rng = np.random.default_rng(SEED)
    a = rng.uniform(0, 2 * np.pi, 200)
    out = 0.9 * np.c_[np.cos(a), np.sin(a)]                    # outside the hexagon (radius <= 0.66)
    P, X = in_model(polygon(), model), in_model(out, model)
    c = path.coords(X, P, kind, model)
    ref = reference(X, P, kind, model)
    np.testing.assert_array_equal(np.isnan(c), np.isnan(ref))
    if kind == "mean_value":
        assert np.isfinite(c).all()
        np.testing.assert_allclose(c, ref, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(hb.reconstruct(c, P, model), X, rtol=1e-12, atol=1e-13)
    else:
        assert np.isnan(c).all()


# translations that carry the polygon to 1 - |x| ~ 1e-8 in the model's own coordinates
RIM_TRANSLATION = {"poincare": 9.5, "hyperboloid": 9.5, "klein": 4.75}


def test_rim(case):
    path, kind, model = case
    if model in ("euclidean", "sphere"):
        pytest.skip("the plane and the sphere have no rim (the sphere's accuracy: tests/test_sphere.py)")
    far = hb.Mobius(np.cosh(RIM_TRANSLATION[model]), np.sinh(RIM_TRANSLATION[model]))
    rng = np.random.default_rng(SEED)
    Pd, Xd = far(0.3 * polygon()), far(rng.uniform(-0.1, 0.1, (50, 2)))
    if model != "hyperboloid":
        assert 1e-9 < 1 - np.hypot(*in_model(Pd, model).T).max() < 1e-7
    P, X = in_model(Pd, model), in_model(Xd, model)
    c = path.coords(X, P, kind, model)
    assert np.isfinite(c).all()
    # relative to each row's largest coordinate, the accuracy measure of tests/test_accuracy.py:
    # a small coordinate that cancels (discrete harmonic, -5e-4 here) is ~1e-13 from its 50-digit
    # value in its own terms on every path (8e-14 NumPy, 1.6e-13 the small-polygon path), ~1e-15
    # in the row's
    ref = reference(X, P, kind, model)
    assert (np.abs(c - ref) / np.abs(ref).max(axis=1, keepdims=True)).max() <= 1e-14
    # in the disk the points reproduce to rounding; on the hyperboloid (|<X, X> + 1| ~ eps z^2) and
    # in Klein (radially compressed) the rounded inputs themselves leave ~1e-12: accuracy there is
    # tests/test_accuracy.py's business (against mpmath)
    if model == "poincare":
        np.testing.assert_allclose(hb.reconstruct(c, P, model), X, rtol=0, atol=1e-15)


# far outside, near the rim: mean value weights that cancel beyond float64 are NaN
FAR = {"poincare": np.tanh(10.0), "hyperboloid": np.tanh(10.0), "klein": 1 - 1e-14}


def test_cancellation_far_outside_is_nan(case):
    path, kind, model = case
    if model in ("euclidean", "sphere"):
        pytest.skip("the plane and the sphere have no query far enough for float64 to flag")
    P = in_model(0.5 * polygon(), model)      # the hexagon: its compiled kernels are built above
    x = FAR[model] * np.array([[np.cos(2.0), np.sin(2.0)]])
    X = x if model == "klein" else in_model(x, model)       # the Klein point is given in Klein
    c = path.coords(X, P, kind, model)
    ref = reference(X, P, kind, model)
    np.testing.assert_array_equal(np.isnan(c), np.isnan(ref))
    np.testing.assert_allclose(c, ref, rtol=1e-12, equal_nan=True)
    # Wachspress / discrete harmonic too: the inside test no longer rests on the polygon's
    # orientation summed in the query's frame (which cancelled to 0 this far out)
    assert np.isnan(c).all()


def bad_inputs(model):
    """(points, polygon) pairs that every path refuses, for ``model``."""
    P = in_model(polygon(), model)
    d = P.shape[1]
    star = np.array([[0.6, 0], [0.1, 0.1], [0, 0.6], [-0.1, 0.1], [-0.6, 0], [0, -0.6]])
    bowtie = np.array([[0.2, 0.2], [-0.2, -0.2], [0.2, -0.2], [-0.2, 0.2]])
    out = [(np.full((2, d), np.nan), P), (np.zeros((2, d + 1)), P),
           (np.zeros((1, d)) if model != "hyperboloid" else in_model(np.zeros((1, 2)), model),
            in_model(bowtie, model)),
           (in_model(np.zeros((1, 2)), model), np.vstack([P, P[:1]]))]
    if model in ("poincare", "klein"):
        out.append((np.array([[1.0, 0.0], [0.3, 0.2], [2.0, 1.0]]), P))
    if model == "hyperboloid":
        X = in_model(np.array([[0.1, 0.2], [0.3, 0.0]]), model)
        out.append((X * np.array([1.0, 1.0, 1.1]), P))               # off the sheet
        out.append((-X, P))                                          # the lower sheet
    if model == "sphere":
        X = in_model(np.array([[0.1, 0.2], [0.3, 0.0]]), model)
        out.append((X * 1.001, P))                                   # off the sphere
        equator = np.array([[1.0, 0, 0], [-0.5, 0.75 ** 0.5, 0], [-0.5, -0.75 ** 0.5, 0]])
        out.append((X, equator))                                     # in no open hemisphere
        out.append((X, np.vstack([P[:3], -P[:1]])))                  # antipodal vertices
    return out, in_model(star, model) if model != "euclidean" else star


def test_error_messages_are_the_same_on_every_path(case):
    path, kind, model = case
    numpy = Path("numpy")
    pairs, star = bad_inputs(model)
    for X, P in pairs:
        assert path.error(X, P, kind, model) == numpy.error(X, P, kind, model)
    X0 = in_model(np.zeros((1, 2)), model)
    if kind != "mean_value":
        msg = path.error(X0, star, kind, model)
        assert "strictly convex" in msg and msg == numpy.error(X0, star, kind, model)


def test_formulas_one_minus_norm2_is_exact_for_float32_too():
    xps = pytest.importorskip("array_api_strict", reason="array-api-strict is part of the [test] extra")
    x = np.float32(1 - 2.0 ** -20)
    got = formulas.one_minus_norm2(xps.asarray([[x, 0.0]], dtype=xps.float32), xps)
    assert got.dtype == xps.float32
    assert float(got[0]) == 2.0 ** -19 - 2.0 ** -40          # exact in float32 (the naive form gives 2^-19)
    assert float(formulas.one_minus_norm2(np.array([1 - 2.0 ** -40, 0.0]))) == 2.0 ** -39 - 2.0 ** -80


def _python(code, **env):
    run_env = {k: v for k, v in os.environ.items() if k not in ("HYPERBARY_BACKEND", "HYPERBARY_DISABLE_NUMBA")}
    run_env.update(env)
    return subprocess.run([sys.executable, "-c", code], env=run_env, capture_output=True, text=True,
                          timeout=300, check=True).stdout.strip()


@pytest.mark.parametrize("backend", ["numpy", "auto"])
def test_import_does_not_import_numba(backend):
    assert _python("import sys, hyperbary; print('numba' in sys.modules)", HYPERBARY_BACKEND=backend) == "False"


def test_numba_chosen_after_start_with_numpy_is_used():
    pytest.importorskip("numba", reason="numba is the [fast] extra")
    code = ("import sys, numpy as np, hyperbary as hb\n"
            "from hyperbary._backends import kernels\n"
            "print(kernels.available(), 'numba' in sys.modules)\n"
            "hb.set_backend('numba')\n"
            "hb.mean_value_coordinates(np.zeros((3, 2)), [[0.5, 0], [0, 0.5], [-0.5, -0.5]])\n"
            "print(kernels.available(), 'numba' in sys.modules)")
    assert _python(code, HYPERBARY_BACKEND="numpy").split() == ["False", "False", "True", "True"]
