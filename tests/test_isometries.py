import numpy as np
import pytest

import hyperbary as hb
from hyperbary.isometries import disk_translate


def random_mobius(rng):
    w = 0.9 * rng.uniform(-0.7, 0.7, 2)
    return hb.Mobius.rotation(rng.uniform(0, 6.28)) @ hb.mobius_translation(complex(*w))


def test_lorentz_maps_are_isometries(rng):
    u = rng.uniform(-0.6, 0.6, (50, 2))
    X = hb.convert(u, "poincare", "hyperboloid")
    for L in (hb.rotation(0.7), hb.boost(1.3, 0.4), hb.boost_to_apex(X[3]), hb.boost(2.0) @ hb.rotation(1.0)):
        assert hb.is_lorentz(L)
        Y = hb.apply_lorentz(L, X)
        np.testing.assert_allclose(hb.lorentz_inner(Y, Y), -1, atol=1e-11)
        np.testing.assert_allclose(hb.distance(Y[:-1], Y[1:], "hyperboloid"),
                                   hb.distance(X[:-1], X[1:], "hyperboloid"), rtol=1e-10)


def test_boost_to_apex_and_batches(rng):
    X = hb.convert(rng.uniform(-0.6, 0.6, (7, 2)), "poincare", "hyperboloid")
    B = hb.boost_to_apex(X)
    assert B.shape == (7, 3, 3)
    np.testing.assert_allclose(hb.apply_lorentz(B, X), np.tile([0, 0, 1.0], (7, 1)), atol=1e-13)
    np.testing.assert_allclose(hb.apply_lorentz(hb.boost(np.arange(3.0)), [0, 0, 1.0])[:, 2], np.cosh(np.arange(3.0)))


def test_mobius_group_laws(rng):
    m1, m2 = random_mobius(rng), random_mobius(rng)
    u = rng.uniform(-0.6, 0.6, (20, 2))
    np.testing.assert_allclose((m1 @ m2)(u), m1(m2(u)), atol=1e-13)
    np.testing.assert_allclose(m1.inverse()(m1(u)), u, atol=1e-13)
    np.testing.assert_allclose(hb.distance(m1(u[:-1]), m1(u[1:])), hb.distance(u[:-1], u[1:]), rtol=1e-10)
    assert np.allclose(hb.mobius_translation([0.3, -0.4])([[0.3, -0.4]]), 0)


def test_mobius_lorentz_correspondence(rng):
    u = rng.uniform(-0.6, 0.6, (30, 2))
    X = hb.convert(u, "poincare", "hyperboloid")
    for _ in range(5):
        m = random_mobius(rng)
        L = hb.mobius_to_lorentz(m)
        assert hb.is_lorentz(L) and np.linalg.det(L) == pytest.approx(1.0)
        # Pi(L X) = m(Pi(X)): the defining property, independent of the closed form
        np.testing.assert_allclose(hb.convert(hb.apply_lorentz(L, X), "hyperboloid", "poincare"), m(u), atol=1e-12)
        back = hb.lorentz_to_mobius(L)
        np.testing.assert_allclose(back(u), m(u), atol=1e-12)
        np.testing.assert_allclose(hb.mobius_to_lorentz(back), L, atol=1e-12)
    # a group homomorphism
    m1, m2 = random_mobius(rng), random_mobius(rng)
    np.testing.assert_allclose(hb.mobius_to_lorentz(m1 @ m2), hb.mobius_to_lorentz(m1) @ hb.mobius_to_lorentz(m2),
                               atol=1e-11)


def test_reflection():
    R = hb.reflection([1.0, 0.0, 0.0])
    assert hb.is_lorentz(R) and np.linalg.det(R) == pytest.approx(-1)
    np.testing.assert_allclose(R @ R, np.eye(3), atol=1e-15)
    with pytest.raises(ValueError, match="reverses orientation"):
        hb.lorentz_to_mobius(R)
    with pytest.raises(ValueError, match="space-like"):
        hb.reflection([0.0, 0.0, 1.0])


def test_disk_translate_matches_mobius_and_is_accurate(rng):
    u = rng.uniform(-0.6, 0.6, (10, 2))
    c = np.array([0.2, -0.5])
    w, sw = disk_translate(u, 1 - (u ** 2).sum(1), c, 1 - c @ c)
    np.testing.assert_allclose(w, hb.mobius_translation(c)(u), atol=1e-14)
    np.testing.assert_allclose(sw, 1 - (w ** 2).sum(1), atol=1e-14)


def test_bad_isometries():
    with pytest.raises(ValueError, match=r"\|a\|\^2 - \|b\|\^2 = 1"):
        hb.Mobius(1.0, 0.5)
    with pytest.raises(ValueError, match="O\\+\\(2,1\\)"):
        hb.lorentz_to_mobius(np.diag([1.0, 1.0, 2.0]))
    with pytest.raises(ValueError, match="inside the unit disk"):
        hb.mobius_translation(1.0)
    with pytest.raises(ValueError, match=r"\(\.\.\., 3, 3\)"):
        hb.apply_lorentz(np.eye(2), [0, 0, 1])
    with pytest.raises(TypeError):
        hb.mobius_to_lorentz(np.eye(3))
