"""The compiled triangle kernel (hyperbary._backends.triangle_kernels, numba) against the
NumPy path, which runs the same formulas on arrays: one parametrization over every method
and model, at interior points, the vertices, edge points, outside points (Cramer) and the
refusals (same errors, same messages); and the ``out=`` keyword."""

import numpy as np
import pytest

import hyperbary as hb
from hyperbary import triangle_coordinates

METHODS = ("cramer", "sinh", "area")
MODELS = ("hyperboloid", "poincare", "klein")
TK = np.array([[0.7, 0.05], [-0.3, 0.6], [-0.35, -0.55]])        # Klein vertices


def _cases(rng):
    inside = rng.dirichlet([1, 1, 1], 2000) @ TK
    t = rng.uniform(0, 1, (300, 1))
    edges = np.concatenate([(1 - t) * TK[i] + t * TK[(i + 1) % 3] for i in range(3)])
    near = TK[rng.integers(0, 3, 300)] + 1e-9 * rng.normal(size=(300, 2))
    near = near[(np.linalg.solve(np.c_[TK, np.ones(3)].T, np.c_[near, np.ones(len(near))].T) > 0).all(0)]
    outside = 0.95 * rng.uniform(-1, 1, (4000, 2))
    outside = outside[np.hypot(*outside.T) < 0.95][:1000]
    return {"inside": inside, "vertices": TK, "edges": edges, "near_vertices": near, "outside": outside}


def _both(X, T, method, model, **kw):
    pytest.importorskip("numba", reason="numba is the [fast] extra")
    with hb.use_backend("numpy"):
        ref = triangle_coordinates(X, T, method, model, **kw)
    with hb.use_backend("numba"):
        got = triangle_coordinates(X, T, method, model, **kw)
    return ref, got


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("where", ["inside", "vertices", "edges", "near_vertices", "outside"])
def test_compiled_equals_numpy(rng, method, model, where):
    K = _cases(rng)[where]
    X, T = hb.convert(K, "klein", model), hb.convert(TK, "klein", model)
    if where == "outside" and method != "cramer":
        errs = []
        for name in ("numpy", "numba"):
            pytest.importorskip("numba", reason="numba is the [fast] extra")
            with hb.use_backend(name), pytest.raises(ValueError, match="must lie in the triangle") as e:
                triangle_coordinates(X, T, method, model)
            errs.append(str(e.value))
        assert errs[0] == errs[1]
        return
    ref, got = _both(X, T, method, model)
    assert np.isfinite(ref).all()
    np.testing.assert_allclose(got, ref, rtol=0, atol=2e-15 * max(1.0, np.abs(ref).max()))
    if where == "vertices":
        np.testing.assert_allclose(got, np.eye(3), atol=1e-12)
    # and both reproduce the points (the area form loses half its digits on an edge: documented)
    tol = 1e-7 if method == "area" and where == "edges" else 1e-11
    np.testing.assert_allclose(hb.reconstruct(got, T, model), X, atol=tol)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("method", METHODS)
def test_refusals_have_the_same_messages(method, model):
    pytest.importorskip("numba", reason="numba is the [fast] extra")
    T = hb.convert(TK, "klein", model)
    good = hb.convert(np.array([[0.0, 0.0], [0.1, 0.1]]), "klein", model)
    bad = {"nan": good.copy(), "inf": good.copy(), "domain": good.copy()}
    bad["nan"][1, 0] = np.nan
    bad["inf"][0, 1] = np.inf
    if model == "hyperboloid":
        bad["domain"][1, 2] = 5.0                      # off the hyperboloid
        bad["lower"] = -good
    else:
        bad["domain"][1] = [0.8, 0.8]                  # outside the disk
    for name, X in bad.items():
        msgs = []
        for backend in ("numpy", "numba"):
            with hb.use_backend(backend), pytest.raises(ValueError) as e:
                triangle_coordinates(X, T, method, model)
            msgs.append(str(e.value))
        assert msgs[0] == msgs[1], name
        assert "points" in msgs[0]


def test_outside_count_is_reported():
    pytest.importorskip("numba", reason="numba is the [fast] extra")
    T = hb.convert(TK, "klein", "poincare")
    X = hb.convert(np.array([[0.0, 0.0], [0.9, 0.3], [0.0, 0.9], [0.05, 0.0]]), "klein", "poincare")
    for backend in ("numpy", "numba"):
        with hb.use_backend(backend), pytest.raises(ValueError, match=r"\(2 outside\)"):
            triangle_coordinates(X, T, "sinh", "poincare")


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_out_keyword(rng, backend):
    if backend == "numba":
        pytest.importorskip("numba", reason="numba is the [fast] extra")
    T = hb.convert(TK, "klein", "hyperboloid")
    X = hb.convert((rng.dirichlet([1, 1, 1], 24) @ TK).reshape(2, 12, 2), "klein", "hyperboloid")
    with hb.use_backend(backend):
        ref = triangle_coordinates(X, T)
        buf = np.full((2, 12, 3), np.nan)
        assert triangle_coordinates(X, T, out=buf) is buf
        np.testing.assert_array_equal(buf, ref)
        with pytest.raises(TypeError, match="positional"):
            triangle_coordinates(X, T, "cramer", "hyperboloid", buf)          # keyword only
        with pytest.raises(TypeError, match="out"):
            triangle_coordinates(X, T, out=[[0.0] * 3] * 24)
        with pytest.raises(TypeError, match="out"):
            triangle_coordinates(X, T, out=np.empty((2, 12, 3), dtype=np.float32))
        with pytest.raises(ValueError, match="out"):
            triangle_coordinates(X, T, out=np.empty((24, 3)))
        with pytest.raises(ValueError, match="out"):
            triangle_coordinates(X, T, out=np.empty((2, 3, 12)).transpose(0, 2, 1))
        ro = np.empty((2, 12, 3))
        ro.flags.writeable = False
        with pytest.raises(ValueError, match="out"):
            triangle_coordinates(X, T, out=ro)
        P = np.zeros((4, 3))
        P[:, 2] = 1.0                                                        # the origin, 4 times
        with pytest.raises(ValueError, match="out must not overlap points"):
            triangle_coordinates(P, T, out=P)
        np.testing.assert_array_equal(triangle_coordinates(np.zeros((0, 3)), T, out=np.empty((0, 3))),
                                      np.zeros((0, 3)))


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_bad_points_are_named_before_a_degenerate_triangle(backend):
    if backend == "numba":
        pytest.importorskip("numba", reason="numba is the [fast] extra")
    T = hb.convert(TK, "klein", "poincare")
    with hb.use_backend(backend):
        with pytest.raises(ValueError, match="points contains NaN"):
            triangle_coordinates([[np.nan, 0.0]], T[[0, 0, 1]], model="poincare")
        with pytest.raises(ValueError, match="degenerate"):
            triangle_coordinates([[0.0, 0.0]], T[[0, 0, 1]], model="poincare")


@pytest.mark.parametrize("model", MODELS)
def test_sinh_vertex_tolerance_compiled_equals_numpy(rng, model):
    # the compiled "sinh" kernel runs its vertex test only where a cheap bound allows it:
    # points straddling the vertex tolerance (VERTEX_TOL times the longest side, ~3e-14)
    # snap to the Lagrange vector in both paths alike
    v = np.repeat(np.arange(3), 400)
    toward = TK[(v + 1) % 3] + TK[(v + 2) % 3] - 2 * TK[v]                # into the triangle
    delta = 10.0 ** rng.uniform(-17, -11, len(v))
    K = TK[v] + delta[:, None] * toward / np.linalg.norm(toward, axis=1, keepdims=True)
    X, T = hb.convert(K, "klein", model), hb.convert(TK, "klein", model)
    ref, got = _both(X, T, "sinh", model)
    snapped_ref = (ref == np.eye(3)[v]).all(axis=1)
    snapped_got = (got == np.eye(3)[v]).all(axis=1)
    assert snapped_ref.any() and not snapped_ref.all()        # the sample straddles the tolerance
    np.testing.assert_array_equal(snapped_got, snapped_ref)
    np.testing.assert_allclose(got, ref, rtol=0, atol=2e-15)


def _run_sizes():
    from hyperbary._tolerances import TRIANGLE_KERNEL_BLOCK_ROWS as B, TRIANGLE_KERNEL_RUN_ROWS as R
    return R, (1, R - 1, R, R + 1, 3 * R + 5, B + 2 * R + 3)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("method", METHODS)
def test_runs_of_rows_meet_every_row(rng, method, model):
    # the compiled kernel runs its two loops over runs of TRIANGLE_KERNEL_RUN_ROWS rows (but
    # "cramer" in the Poincare model: one loop): every size about a run's and a block's edges
    # gives the NumPy path's coordinates and its count of points outside (put on the runs'
    # first and last rows), and a NaN and a point off the domain are counted alike by the
    # kernel of every method
    pytest.importorskip("numba", reason="numba is the [fast] extra")
    from hyperbary._backends import triangle_kernels as tk
    from hyperbary.triangle import _numpy_rows, _triangle_constants
    R, sizes = _run_sizes()
    T = hb.convert(TK, "klein", model)
    C = _triangle_constants(T, model)
    off = np.array([0.0, 0.0, -1.0]) if model == "hyperboloid" else np.array([0.0, 1.5])  # lower sheet; |x| > 1
    for m in sizes:
        K = rng.dirichlet([1, 1, 1], m) @ TK
        X = np.ascontiguousarray(hb.convert(K, "klein", model))
        ref, got = _both(X, T, method, model)
        np.testing.assert_allclose(got, ref, rtol=0, atol=2e-15)
        far = sorted({0, R - 1, R, m - 1} & set(range(m)))
        K[far] = [0.0, -0.9]                                        # outside the triangle
        X = np.ascontiguousarray(hb.convert(K, "klein", model))
        ref, got = np.empty((m, 3)), np.empty((m, 3))
        counts = tk.triangle_kernel(X, C, method, model, got)
        outside = _numpy_rows(X, C, method, model, ref)
        assert list(counts) == [0, 0, outside], (m, counts)
        assert outside == (0 if method == "cramer" else len(far))
        np.testing.assert_allclose(got, ref, rtol=0, atol=2e-15)
        if m > 2 * R:
            X[R + 7], X[2 * R] = np.nan, off
            counts = tk.triangle_kernel(X, C, method, model, np.empty((m, 3)))
            assert counts[0] == 1 and counts[1] >= 1, (m, counts)
            for other in METHODS:
                np.testing.assert_array_equal(tk.triangle_kernel(X, C, other, model, np.empty((m, 3)))[:2],
                                              counts[:2])


@pytest.mark.parametrize("method", ["sinh", "area"])
def test_two_loops_vectorise(method):
    """Both loops of the compiled kernel are vectorised: the divisions and square roots of a
    point as packed instructions (a fresh compilation: numba's cache holds no assembly)."""
    import re
    import types

    numba = pytest.importorskip("numba", reason="numba is the [fast] extra")
    from hyperbary._backends import triangle_kernels as tk
    from hyperbary.triangle import _triangle_constants
    assert tk.compiled()
    rows, g = tk._rows_for(method, "klein")                    # what the kernel binds
    fresh = numba.njit(nogil=True, error_model="numpy")(types.FunctionType(rows.__code__, g, "_rows_fresh"))
    T = hb.convert(TK, "klein", "klein")
    X = np.random.default_rng(0).dirichlet([1, 1, 1], 300) @ TK
    fresh(np.ascontiguousarray(X).reshape(-1), _triangle_constants(T, "klein"), np.empty(3 * len(X)))
    asm = "".join(fresh.inspect_asm().values())
    wide_sqrt = len(re.findall(r"vsqrtpd\s+[^\n]*%[yz]mm", asm))
    wide_div = len(re.findall(r"vdivpd\s+[^\n]*%[yz]mm", asm))
    # Klein: the load's square root and quotient; "sinh": the frame's and the quotients'
    # divisions; "area": the ten square roots and four divisions of its two loops
    need = (10, 4) if method == "area" else (1, 3)
    assert wide_sqrt >= need[0] and wide_div >= need[1], (wide_sqrt, wide_div)
