"""The compiled (numba) coordinate kernel against the NumPy reference path."""

import numpy as np
import pytest

import hyperbary as hb
from hyperbary._backends import kernels as _kernels
from hyperbary.coordinates import _LIFTED

pytestmark = pytest.mark.skipif(not _kernels.available(), reason="numba is part of the [test] extra")


def _with(backend, fn, *args):
    with hb.use_backend(backend):
        return fn(*args)


def cases(rng):
    t = np.linspace(0, 2 * np.pi, 7, endpoint=False) + 0.1
    P = 0.6 * np.c_[np.cos(t), np.sin(t)] * (1 + 0.1 * np.sin(3 * t))[:, None]
    inside = rng.uniform(-0.3, 0.3, (500, 2))
    outside = rng.uniform(-0.99, 0.99, (500, 2))
    outside = outside[np.hypot(*outside.T) < 0.99]
    edge = hb.geodesic(P, np.roll(P, -1, 0), 0.37)
    far = np.array([[np.tanh(10.0) * np.cos(2.0), np.tanh(10.0) * np.sin(2.0)]])
    return P, np.vstack([inside, outside, P, edge, far])


@pytest.mark.parametrize("kind", hb.KINDS)
@pytest.mark.parametrize("model", ["poincare", "hyperboloid", "klein", "euclidean"])
def test_kernel_matches_numpy(rng, kind, model):
    P, X = cases(rng)
    if model == "klein":
        X = X[:-1]                         # the far point has no float64 Klein image
    if model not in ("poincare", "euclidean"):
        P, X = hb.convert(P, "poincare", model), hb.convert(X, "poincare", model)
    a = _with("numba", _LIFTED[kind], X, P, model)
    b = _with("numpy", _LIFTED[kind], X, P, model)
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
    # relative to each row's largest coordinate; the heptagon takes the small-polygon path
    # (other formulas than the NumPy path's): outside, near the rim, the mean value weights
    # cancel and each path is ~1e-12 from a 50-digit evaluation (the small path held to the
    # general one's accuracy there: tests/backends/test_small_polygon.py), so they differ by that
    fin = np.isfinite(b).all(axis=1)
    rel = np.abs(a[fin] - b[fin]).max(axis=1) / np.abs(b[fin]).max(axis=1)
    assert rel[:500].max() <= 1e-13                      # the interior sample
    assert rel.max() <= (1e-11 if kind == "mean_value" else 1e-13)
    if kind != "mean_value":
        assert np.isnan(a).any()           # outside points exist in the sample
    assert np.isfinite(a[:500]).all()      # the interior sample


def test_kernel_keeps_rim_accuracy():
    far = hb.Mobius(np.cosh(10.0), np.sinh(10.0))
    t = np.linspace(0, 2 * np.pi, 5, endpoint=False)
    P = far(0.3 * np.c_[np.cos(t), np.sin(t)])
    u = far(np.array([[0.01, -0.02], [0.1, 0.05]]))
    for kind in hb.KINDS:
        a = _with("numba", _LIFTED[kind], u, P, "poincare")
        b = _with("numpy", _LIFTED[kind], u, P, "poincare")
        np.testing.assert_allclose(a, b, rtol=1e-13)
        np.testing.assert_allclose(hb.reconstruct(a, P), u, atol=1e-16)


# ---------------------------------------------------------------------------
# The vectorised fast path against the careful scalar path it stands in for

MODELS = ("poincare", "hyperboloid", "klein", "euclidean", "sphere")


def _sphere(A):
    S = np.c_[A, np.ones(len(A))]
    return S / np.linalg.norm(S, axis=1)[:, None]


def _validated(P, kind, model):
    """The polygon as the kernel takes it (what lift_planar hands it)."""
    from hyperbary.coordinates import _check_sphere, check_polygon
    from hyperbary.planar import check_planar_polygon
    if model == "sphere":
        return _check_sphere(P, kind != "mean_value", "polygon")
    if model == "euclidean":
        Z = check_planar_polygon(P, "polygon", kind != "mean_value")
        return Z, Z[:, 0]
    return check_polygon(P, model, kind != "mean_value")


def _sample(n, model, rng):
    """A regular n-gon and points of every case: inside, outside (near and far, the rim
    included), the vertices, the edges (inside the rounding, and just off it), non-finite
    and outside the domain; as disk points (or plane points, or sphere points)."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False) + 0.2
    P = 0.6 * np.c_[np.cos(t), np.sin(t)]
    inside = 0.5 * np.cos(np.pi / n) * np.sqrt(rng.uniform(0, 1, (300, 1))) * np.c_[np.cos(a := rng.uniform(
        0, 2 * np.pi, 300)), np.sin(a)]
    outside = rng.uniform(-0.99, 0.99, (300, 2))
    outside = outside[np.hypot(*outside.T) < 0.99]
    geo = model not in ("euclidean", "sphere")
    if geo:
        edge = np.concatenate([hb.geodesic(P, np.roll(P, -1, 0), s) for s in (0.3, 0.5, 1e-9)])
    else:
        edge = np.concatenate([(1 - s) * P + s * np.roll(P, -1, 0) for s in (0.3, 0.5, 1e-9)])
    near = edge[:n] * (1 + 1e-13)                                # just off an edge
    far = np.tanh(np.linspace(0.8, 18.0, 40))[:, None] * np.c_[np.cos(np.linspace(0, 6, 40)),
                                                               np.sin(np.linspace(0, 6, 40))]
    X = np.vstack([inside, outside, P, edge, near] + ([far] if model == "poincare" else []))
    if model == "sphere":
        P, X = _sphere(P), _sphere(X)
    elif model in ("hyperboloid", "klein"):
        P, X = hb.convert(P, "poincare", model), hb.convert(X, "poincare", model)
    return P, X, len(inside)


def test_a_read_only_polygon_takes_the_same_compiled_kernel(rng):
    """A read-only polygon (a cage deformation keeps its cages so) gives the same values
    through the polygon kernel's one compiled signature (a read-only array is another type
    to numba: another compile)."""
    P, X, _ = _sample(4, "poincare", rng)
    Z, S = _validated(P, "mean_value", "poincare")
    ref = _kernels.coordinates_kernel(X, Z, S, "mean_value", "poincare")[0]
    Zr, Sr = Z.copy(), S.copy()
    Zr.flags.writeable = Sr.flags.writeable = False
    got = _kernels.coordinates_kernel(X, Zr, Sr, "mean_value", "poincare")[0]
    np.testing.assert_array_equal(got, ref)
    assert len(_kernels._compiled.signatures) == 1


@pytest.mark.parametrize("kind", hb.KINDS)
@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("n", [3, 4, 8, 16, 64])
def test_fast_path_is_the_careful_path_bit_for_bit(rng, n, kind, model):
    P, X, n_in = _sample(n, model, rng)
    Z, S = _validated(P, kind, model)
    fast, flags, counts = _kernels.coordinates_kernel(X, Z, S, kind, model)
    slow, sflags, scounts = _kernels.coordinates_kernel(X, Z, S, kind, model, fast=False)
    same = (fast.view(np.int64) == slow.view(np.int64)) | (np.isnan(fast) & np.isnan(slow))
    assert same.all(), np.flatnonzero(~same.all(axis=1))
    np.testing.assert_array_equal(flags & 3, sflags & 3)
    np.testing.assert_array_equal(counts, scounts)
    careful = (flags & _kernels.CAREFUL) != 0
    assert (sflags & _kernels.CAREFUL).all()                     # fast=False: every row careful
    assert not careful[:n_in].any()                              # the interior: all on the fast path
    tail = len(X) - (40 if model == "poincare" else 0) - n       # [P, edge (3 n), near (n), far]
    vertices = slice(tail - 4 * n, tail - 3 * n)
    assert careful[vertices].all()                               # the vertices: Lagrange vectors
    np.testing.assert_array_equal(fast[vertices], slow[vertices])
    on_edge = slice(vertices.stop, vertices.stop + 3 * n)
    assert careful[on_edge].all()                                # the edges (1e-9 from a vertex too)
    if kind == "mean_value":
        # every NaN of mean value coordinates is decided by the careful path's full bound
        assert careful[np.isnan(fast).any(axis=1)].all()
        if model == "poincare":
            assert np.isnan(fast[-40:]).any() and np.isfinite(fast[-40:]).any()
    else:
        assert np.isnan(fast[~careful]).any()                    # outside rows: NaN on the fast path


def test_fast_path_flags_bad_input_for_the_careful_path():
    P, X, _ = _sample(5, "poincare", np.random.default_rng(3))
    X = np.vstack([X[:10], [[np.nan, 0.0], [np.inf, 0.1], [1.0, 0.0], [0.8, 0.8]]])
    for model, pts in (("poincare", X), ("euclidean", X[:-2])):
        Z, S = _validated(P, "mean_value", model)
        out, flags, counts = _kernels.coordinates_kernel(pts, Z, S, "mean_value", model)
        bad = flags & 3
        assert list(bad[10:]) == ([1, 1, 2, 2] if model == "poincare" else [1, 1])
        assert ((flags[10:] & _kernels.CAREFUL) != 0).all() and np.isnan(out[10:]).all()
        assert counts[0] == 10 and counts[1:].sum() == len(pts) - 10


def test_cheap_mean_value_bound_dominates_the_full_one(rng):
    """The fast path's screen (accept where the cheap bound is <= MVC_ERROR_TOL / 2) never
    accepts a row the careful path's full bound refuses: the cheap bound is above the full
    one on every kind of point, inside, near edges and vertices, far outside."""
    from hyperbary._tolerances import MVC_ERROR_TOL
    for n in (3, 4, 8, 16, 64):
        P, X, _ = _sample(n, "poincare", rng)
        Z, S = _validated(P, "mean_value", "poincare")
        X = np.vstack([X, X[:200] * (1 - rng.uniform(0, 1e-6, (200, 1)))])
        kx, ky, cc, r, Xs, D, T, w = (np.empty(n) for _ in range(8))
        checked = []
        for u in X:
            s = float(_kernels._one_minus_norm2_py(*u))
            if not s > 0.0:
                continue
            _kernels._point_weights_py(u[0], u[1], s, Z, S, 0, False, kx, ky, cc, r, Xs, D, T, w)
            if not (r > 0).all():
                continue
            rr = r * np.roll(r, -1)
            if ((D < 0) & (Xs == 0)).any():
                continue                          # on an edge: the careful path's boundary case
            t = np.where(D >= 0, Xs, rr - D) / np.where(D >= 0, rr + D, Xs)
            wu = (np.roll(t, 1) + t) / r
            tot, atot = wu.sum(), np.abs(wu).sum()
            if not abs(tot) > 0:
                continue
            full = _kernels._mvc_error_bound_py(t, wu, r, tot, atot, n)
            esum = sum(_kernels._mvc_angle_error_py(tj) for tj in t)
            cheap = _kernels._mvc_cheap_bound_py(tot, atot, esum, r.min(), n)
            assert cheap >= full, (n, u, cheap, full)
            if cheap <= 0.5 * MVC_ERROR_TOL:
                assert full <= MVC_ERROR_TOL
            checked.append(cheap <= 0.5 * MVC_ERROR_TOL)
        assert sum(checked) > 0.5 * len(checked)  # and it screens most points


def test_fast_path_vectorises():
    """LLVM vectorised the lanes of the fast path: packed divisions and square roots (a fresh
    compilation: what numba's cache holds has no assembly to inspect)."""
    import re

    import numba
    fresh = numba.njit(nogil=True, error_model="numpy")(_kernels._fast_block_py)
    P, X, _ = _sample(5, "poincare", np.random.default_rng(0))
    Z, S = _validated(P, "mean_value", "poincare")
    out = np.empty((len(X), 5))
    fresh(X, 0, 64, Z, S, 0, 2, out, np.empty((4, 64), np.uint8),
          np.empty((_kernels._NLANE, 64)), np.empty((_kernels._NVERT, 5, 64)))
    asm = "".join(fresh.inspect_asm().values())
    # the division sites of the lanes (the frame, the tangents, the weights, the bound, the
    # normalisation and scales) as packed instructions on 256- or 512-bit registers (the scalar
    # ones left are the loops' remainders, which run no iteration on a full block)
    wide_div = len(re.findall(r"vdivpd\s+[^\n]*%[yz]mm", asm))
    wide_sqrt = len(re.findall(r"vsqrtpd\s+[^\n]*%[yz]mm", asm))
    assert wide_div >= 20 and wide_sqrt >= 4, (wide_div, wide_sqrt)
