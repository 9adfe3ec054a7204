"""The checked polygons the coordinates keep (coordinates._validated_polygon): a polygon met
before takes no second check, and nothing else changes: the same coordinates to the last
bit, a polygon changed in place is checked again, a bad one raises at every call, ``out``
may still not overlap it, and the cache stays within its bounds."""

import numpy as np
import pytest

import hyperbary as hb
from hyperbary import _tolerances as tol
from hyperbary import coordinates as co

MODELS = ("poincare", "hyperboloid", "klein", "euclidean", "sphere")


def _polygon(n, model, radius=0.5, phase=0.1):
    a = phase + 2 * np.pi * np.arange(n) / n
    P = radius * np.c_[np.cos(a), np.sin(a)]
    if model == "sphere":
        S = np.c_[P, np.ones(n)]
        return S / np.linalg.norm(S, axis=1)[:, None]
    return P if model in ("poincare", "euclidean") else hb.convert(P, "poincare", model)


def _points(model, m=5000, seed=0):
    X = np.random.default_rng(seed).uniform(-0.2, 0.2, (m, 2))
    if model == "sphere":
        S = np.c_[X, np.ones(m)]
        return S / np.linalg.norm(S, axis=1)[:, None]
    return X if model in ("poincare", "euclidean") else hb.convert(X, "poincare", model)


@pytest.fixture
def empty_cache():
    co._validated_bytes.cache_clear()
    yield co._validated_bytes
    co._validated_bytes.cache_clear()


@pytest.mark.parametrize("backend", ["numba", "numpy"])
@pytest.mark.parametrize("n", [3, 4, 12])
@pytest.mark.parametrize("model", MODELS)
def test_a_kept_polygon_gives_the_same_bits(empty_cache, backend, n, model):
    if backend == "numba":
        pytest.importorskip("numba")
    P, X = _polygon(n, model), _points(model)
    with hb.use_backend(backend):
        for kind in hb.KINDS:
            first = hb.barycentric_coordinates(X, P, kind, model)          # checked, then kept
            assert empty_cache.cache_info().currsize >= 1
            hits = empty_cache.cache_info().hits
            again = hb.barycentric_coordinates(X, P.tolist(), kind, model)  # the same values, as a list
            assert empty_cache.cache_info().hits == hits + 1
            np.testing.assert_array_equal(again, first)
            empty_cache.cache_clear()
            np.testing.assert_array_equal(hb.barycentric_coordinates(X, P, kind, model), first)


def test_a_polygon_changed_in_place_is_checked_again(empty_cache):
    P, X = _polygon(4, "poincare"), _points("poincare")
    before = hb.barycentric_coordinates(X, P)
    P[0] *= 0.9                                    # the same array, other values
    after = hb.barycentric_coordinates(X, P)
    empty_cache.cache_clear()
    np.testing.assert_array_equal(after, hb.barycentric_coordinates(X, P.copy()))
    assert np.abs(after - before).max() > 1e-3
    P[1] = P[3]                                    # now repeated vertices: refused, not the kept polygon
    with pytest.raises(ValueError, match="repeated vertices"):
        hb.barycentric_coordinates(X, P)


@pytest.mark.parametrize("model", MODELS)
def test_a_bad_polygon_raises_at_every_call_and_is_not_kept(empty_cache, model):
    P = _polygon(4, model)
    P[2] = P[0]                                    # repeated vertices
    X = _points(model, 10)
    messages = []
    for _ in range(2):
        with pytest.raises(ValueError) as info:
            hb.wachspress_coordinates(X, P, model)
        messages.append(str(info.value))
    assert messages[0] == messages[1] and "repeated vertices" in messages[0]
    assert empty_cache.cache_info().currsize == 0
    with pytest.raises(ValueError, match="rectangular"):                        # ragged: the checks' message
        hb.barycentric_coordinates(X, [[0.1, 0.2], [0.3]], model=model)
    with pytest.raises(TypeError, match="real numbers"):
        hb.barycentric_coordinates(X, [["a", "b"], ["c", "d"], ["e", "f"]], model=model)


def test_out_may_not_overlap_the_polygon_it_keeps(empty_cache):
    buf = np.zeros(64)
    P = buf[:8].reshape(4, 2)
    P[:] = _polygon(4, "poincare")
    X = _points("poincare", 10)
    hb.barycentric_coordinates(X[:2], P)                                     # kept
    out = buf[6:14].reshape(2, 4)                                            # overlaps P's last vertex
    with pytest.raises(ValueError, match="out must not overlap polygon"):
        hb.barycentric_coordinates(X[:2], P, out=out)


def test_the_kept_arrays_are_read_only_and_the_input_is_not_touched(empty_cache):
    P = _polygon(5, "hyperboloid")
    keep = P.copy()
    Z, S, Q, known = co._validated_polygon(P, "hyperboloid", True)
    assert not Z.flags.writeable and not S.flags.writeable and not Q.flags.writeable
    assert P.flags.writeable and np.array_equal(P, keep) and np.array_equal(Q, P)
    assert co._validated_polygon(P.copy(), "hyperboloid", True)[0] is Z
    assert co._validated_polygon(P, "hyperboloid", False)[0] is not Z       # convexity is part of the key
    D = _polygon(5, "poincare")                                              # the dtype is part of it too
    assert co._validated_polygon(D.astype(np.float32), "poincare", True)[0] is not \
        co._validated_polygon(D, "poincare", True)[0]


def test_the_cache_keeps_its_bounds(empty_cache):
    X = _points("poincare", 10)
    for k in range(tol.POLYGON_CACHE_SIZE + 5):
        hb.mean_value_coordinates(X, _polygon(4, "poincare", phase=0.01 * k))
    assert empty_cache.cache_info().currsize == tol.POLYGON_CACHE_SIZE
    n = tol.POLYGON_CACHE_MAX_BYTES // 16 + 1                               # past the size kept
    big = _polygon(n, "poincare", radius=0.9)
    assert big.nbytes > tol.POLYGON_CACHE_MAX_BYTES
    empty_cache.cache_clear()
    Z, S, Q, known = co._validated_polygon(big, "poincare", False)
    assert known is None and Q is big and empty_cache.cache_info().currsize == 0
