"""uniformize_torus: genus 1 onto its flat torus; the Euclidean metric it rests on."""

import math

import numpy as np
import pytest

from hyperbary.surface import euclidean as E
from hyperbary.surface.examples import sphere, torus
from hyperbary.surface.flat import (reduce_lattice, torus_of_revolution, torus_of_revolution_modulus,
                                    uniformize_torus)

EXACT = torus_of_revolution_modulus(1.0, 0.4)          # i sqrt(1 - 0.16) / 0.4 = 2.2913 i


@pytest.fixture(scope="module")
def coarse():
    V, F = torus_of_revolution(40, 16, 1.0, 0.4)
    return V, F, uniformize_torus(V, F)


def test_exact_modulus_of_the_torus_of_revolution():
    # conformal to the rectangle 2 pi x 2 pi r / sqrt(R^2 - r^2), by hand:
    R, r = 3.0, 1.0
    p = np.linspace(0, 2 * np.pi, 200001)
    integral = np.trapezoid(r / (R + r * np.cos(p)), p)
    assert abs(integral - 2 * np.pi * r / math.sqrt(R * R - r * r)) < 1e-9
    assert abs(torus_of_revolution_modulus(R, r) - 1j * 2 * np.pi / integral) < 1e-8


def test_layout_is_a_flat_torus(coarse):
    V, F, T = coarse
    assert T.geometry == "euclidean" and T.genus == 1 and T.euler_characteristic == 0
    assert T.converged and T.angle_error < 1e-10
    q = T.quality
    assert q["angle_error"] < 1e-9          # measured on the laid-out triangles
    assert abs(q["area"] - 1.0) < 1e-9 and q["flipped"] == 0
    assert T.faces_uv.shape == F.shape and (T.vertex_of_uv[T.faces_uv] == F).all()
    # the lattice: area 1, omega_1 along +x and shortest, tau reduced
    w1, w2 = T.lattice
    assert abs(w1[1]) < 1e-12 and w1[0] > 0
    assert abs(w1[0] * w2[1] - w1[1] * w2[0] - 1.0) < 1e-12
    tau = T.modulus
    assert abs(tau) >= 1 - 1e-12 and abs(tau.real) <= 0.5 + 1e-12 and tau.imag > 0
    assert np.allclose(complex(*w2) / complex(*w1), tau)


def test_every_seam_edge_is_carried_by_a_generator(coarse):
    V, F, T = coarse
    assert len(T.seam_edges) > 0
    G = T.generators
    assert G.shape == (2, 3, 3)
    inv = np.linalg.inv(G)
    maps = np.concatenate([G, inv])
    # recover, for each seam edge, both copies of its end points from faces_uv (independently of seam_words)
    n = len(V)
    tw = E.half_edge_twins(F, n)
    h = np.flatnonzero(tw > np.arange(3 * len(F)))
    f, k, g, kk = h // 3, h % 3, tw[h] // 3, tw[h] % 3
    a1, b1 = T.uv[T.faces_uv[f, (k + 1) % 3]], T.uv[T.faces_uv[f, (k + 2) % 3]]
    a2, b2 = T.uv[T.faces_uv[g, (kk + 2) % 3]], T.uv[T.faces_uv[g, (kk + 1) % 3]]
    seam = (T.faces_uv[f, (k + 1) % 3] != T.faces_uv[g, (kk + 2) % 3]) | \
           (T.faces_uv[f, (k + 2) % 3] != T.faces_uv[g, (kk + 1) % 3])
    assert seam.sum() == len(T.seam_edges)
    H = lambda P: np.concatenate([P, np.ones((len(P), 1))], axis=1)   # noqa: E731
    best = np.full(int(seam.sum()), np.inf)
    for M in maps:                                     # four maps: a loop of 4 vectorized checks
        err = np.maximum(np.abs(H(a2[seam]) @ M.T - H(a1[seam])).max(axis=1),
                         np.abs(H(b2[seam]) @ M.T - H(b1[seam])).max(axis=1))
        best = np.minimum(best, err)
    assert best.max() < 1e-9
    assert T.quality["unit_words"] and T.quality["seam_mismatch"] < 1e-9


def test_modulus_converges_quadratically():
    errs = []
    for s in (1, 2, 4):
        V, F = torus_of_revolution(20 * s, 8 * s, 1.0, 0.4)
        T = uniformize_torus(V, F)
        assert T.converged
        errs.append(abs(T.modulus - EXACT))
        assert abs(T.modulus.real) < 1e-8          # the symmetric grid keeps the lattice rectangular
    assert errs[2] < 0.03
    assert errs[0] / errs[1] > 3.0 and errs[1] / errs[2] > 3.0     # ~4: second order


def test_other_triangulations_and_radii():
    # the project's own torus (all diagonals one way: a sheared discretisation), other radii
    V, F = torus(48, 20, R=1.0, r=0.4)
    T = uniformize_torus(V, F)
    assert T.converged and abs(T.modulus - EXACT) < 0.03
    V, F = torus_of_revolution(60, 30, 2.0, 1.5)
    T = uniformize_torus(V, F)
    ex = torus_of_revolution_modulus(2.0, 1.5)          # sqrt(4 - 2.25)/1.5 = 0.88 -> reduced 1/0.88 i
    assert ex.imag > 1 and abs(T.modulus - ex) < 0.03


def test_invariant_under_scaling_and_rotation(coarse):
    V, F, T = coarse
    rng = np.random.default_rng(11)
    Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    T2 = uniformize_torus(0.01 * V @ Q.T + [5.0, 1.0, -2.0], F)
    assert abs(T2.modulus - T.modulus) < 1e-9
    assert np.allclose(T2.lattice, T.lattice, atol=1e-9)


def test_reduce_lattice():
    w1, w2 = reduce_lattice(2 + 1j, 7 + 4j)              # det 1: the lattice Z[i]
    tau = w2 / w1
    assert abs(abs(tau) - 1) < 1e-12 and abs(tau.real) < 1e-12
    w1, w2 = reduce_lattice(1, 0.5 + 0.8660254037844386j + 3)
    assert abs(w2 / w1 - np.exp(1j * np.pi / 3)) < 1e-12 or abs(w2 / w1 - np.exp(2j * np.pi / 3)) < 1e-12
    with pytest.raises(ValueError, match="parallel"):
        reduce_lattice(1, 2)


def test_refusals():
    V, F = sphere(60)
    with pytest.raises(ValueError, match="genus 1"):
        uniformize_torus(V, F)
    V, F = torus(12, 6)
    with pytest.raises(ValueError, match="oriented"):
        uniformize_torus(V, np.concatenate([F[:1, ::-1], F[1:]]))


# ---- the Euclidean metric itself ------------------------------------------------------

def _energy(F, lam, theta, u):
    tri = E._Triangulation(F.copy(), lam.copy(), len(theta))
    lt = tri.log_lengths(u)
    ang = E._angles_from_lengths(lt)[0]
    return E._energy(tri, u, theta, lt, ang, np.zeros(len(theta), bool))[0]


def test_energy_gradient_and_hessian_by_finite_differences():
    V, F = torus_of_revolution(8, 5, 1.0, 0.45)
    lam = np.log(np.sum((V[F[:, [2, 0, 1]]] - V[F[:, [1, 2, 0]]]) ** 2, axis=2))
    n = len(V)
    theta = np.full(n, 2 * np.pi)
    rng = np.random.default_rng(5)
    u = 0.2 * rng.standard_normal(n)
    tri = E._Triangulation(F.copy(), lam.copy(), n)
    ang, t, bad = E._angles_from_lengths(tri.log_lengths(u))
    assert not bad.any()
    g = theta - np.bincount(F.ravel(), weights=ang.ravel(), minlength=n)
    H = E._hessian(tri, t, n).toarray()
    eps = 1e-5
    for i in rng.choice(n, 5, replace=False):         # five coordinates
        e = np.zeros(n)
        e[i] = eps
        fd = (_energy(F, lam, theta, u + e) - _energy(F, lam, theta, u - e)) / (2 * eps)
        assert abs(fd - g[i]) < 1e-6
        a1 = E._angles_from_lengths(tri.log_lengths(u + e))[0]
        a0 = E._angles_from_lengths(tri.log_lengths(u - e))[0]
        dg = -(np.bincount(F.ravel(), weights=a1.ravel(), minlength=n)
               - np.bincount(F.ravel(), weights=a0.ravel(), minlength=n)) / (2 * eps)
        assert np.abs(dg - H[:, i]).max() < 1e-6
    assert np.abs(H.sum(axis=1)).max() < 1e-12           # a Laplacian: constants in its kernel


def test_flips_repair_a_mesh_that_degenerates():
    """A sphere mesh pushed far from round (a thin needle-like ellipsoid) needs intrinsic flips:
    without them the metric ends with degenerate triangles, with them it converges."""
    V, F = sphere(300)
    V = V * [1.0, 1.0, 6.0]
    lam = np.log(np.sum((V[F[:, [2, 0, 1]]] - V[F[:, [1, 2, 0]]]) ** 2, axis=2))
    n = len(V)
    # four cones of angle pi at random vertices (Gauss-Bonnet: defects 4 x pi = 4 pi), flat elsewhere
    theta = np.full(n, 2 * np.pi)
    theta[np.random.default_rng(1).choice(n, 4, replace=False)] = np.pi
    with_flips = E.euclidean_metric(F, lam, theta, flips=True)
    assert with_flips.converged and with_flips.flips > 0 and with_flips.angle_error < 1e-10
    s = np.bincount(with_flips.faces.ravel(), weights=with_flips.angles.ravel(), minlength=n)
    assert np.abs(s - theta).max() < 1e-10
    plain = E.euclidean_metric(F, lam, theta, flips=False)
    assert not plain.converged
