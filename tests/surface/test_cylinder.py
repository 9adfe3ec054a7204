"""The annulus on its flat cylinder: the modulus against exact values, its convergence, the
layout's angle sums, seams and boundary lines, conformal invariance, refusals."""

import math

import numpy as np
import pytest

from hyperbary.surface import uniformize
from hyperbary.surface.cylinder import (CylinderUniformization, circular_cylinder, circular_cylinder_modulus,
                                        round_annulus, round_annulus_modulus, uniformize_annulus)
from hyperbary.surface.euclidean import half_edge_twins
from hyperbary.surface.examples import disk, mobius_strip, pants, torus


def check_layout(C, V, F, tol=1e-11):
    """Every property of the layout, measured from uv and faces_uv alone."""
    P = C.uv[C.faces_uv]
    e1, e2 = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
    assert (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] > 0).all()          # no flipped triangle
    a = P[:, [1, 2, 0]] - P
    b = P[:, [2, 0, 1]] - P
    ang = np.arctan2(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0], (a * b).sum(axis=-1))
    sums = np.bincount(F.ravel(), weights=ang.ravel(), minlength=len(V))
    bnd = np.zeros(len(V), bool)
    bnd[np.concatenate(C.boundary_loops)] = True
    np.testing.assert_allclose(sums[~bnd], 2 * math.pi, atol=tol)          # flat inside
    np.testing.assert_allclose(sums[bnd], math.pi, atol=tol)               # geodesic boundary
    # the two loops on the lines y = 0 and y = modulus, everything between them
    row_of = np.full(len(V), -1)
    row_of[C.vertex_of_uv] = np.arange(len(C.uv))
    np.testing.assert_allclose(C.uv[np.isin(C.vertex_of_uv, C.boundary_loops[0]), 1], 0.0, atol=1e-12)
    np.testing.assert_allclose(C.uv[np.isin(C.vertex_of_uv, C.boundary_loops[1]), 1], C.modulus, atol=1e-12)
    assert C.uv[:, 1].min() > -1e-12 and C.uv[:, 1].max() < C.modulus + 1e-12
    # across every edge of F the two faces' copies agree or differ by the generator (1, 0)
    tw = half_edge_twins(F, len(V))
    h = np.flatnonzero(tw > np.arange(3 * len(F)))
    f, k, g, kk = h // 3, h % 3, tw[h] // 3, tw[h] % 3
    d1 = C.uv[C.faces_uv[f, (k + 1) % 3]] - C.uv[C.faces_uv[g, (kk + 2) % 3]]
    d2 = C.uv[C.faces_uv[f, (k + 2) % 3]] - C.uv[C.faces_uv[g, (kk + 1) % 3]]
    word = np.rint(d1[:, 0])
    assert set(np.unique(word)) <= {-1.0, 0.0, 1.0} and (word != 0).any()
    shift = word[:, None] * C.generators[0, :2, 2]
    assert np.abs(d1 - shift).max() < 1e-12 and np.abs(d2 - shift).max() < 1e-12
    np.testing.assert_array_equal(C.generators[0], [[1, 0, 1], [0, 1, 0], [0, 0, 1]])
    # the seams reported are the edges with word != 0
    assert len(C.seam_edges) == int((word != 0).sum())


def test_round_annulus_modulus_converges_at_second_order():
    exact = round_annulus_modulus(0.5, 1.0)
    errs = []
    for k in (1, 2, 4, 8):
        V, F = round_annulus(4 * k + 1, 24 * k, 0.5, 1.0)
        C = uniformize_annulus(V, F)
        assert isinstance(C, CylinderUniformization) and C.converged and C.geometry == "euclidean"
        check_layout(C, V, F)
        errs.append(C.modulus - exact)
    errs = np.array(errs)
    # measured 4.70e-4, 1.18e-4, 2.94e-5, 7.35e-6: ratio 4.00 per refinement
    assert (errs > 0).all() and errs[-1] < 1e-5
    np.testing.assert_allclose(errs[:-1] / errs[1:], 4.0, rtol=0.02)
    # Richardson extrapolation of the last two is the exact value to O(h^4)
    assert abs((4 * errs[-1] - errs[-2]) / 3) < 1e-8


def test_circular_cylinder_is_its_unrolled_rectangle():
    for radius, height, nr, nt in ((1.0, 1.0, 5, 32), (0.5, 3.0, 40, 24)):
        V, F = circular_cylinder(nr, nt, radius, height)
        C = uniformize(V, F)                                   # through uniformize
        assert isinstance(C, CylinderUniformization) and C.converged
        check_layout(C, V, F)
        # the mesh is developable: its flat metric is its own, the circumference the polygon's
        chord = 2 * nt * radius * math.sin(math.pi / nt)
        assert C.iterations == 0
        assert abs(C.modulus - height / chord) < 1e-12
        assert abs(C.modulus - circular_cylinder_modulus(radius, height)) < 2.1 * (math.pi / nt) ** 2 / 6 \
            * circular_cylinder_modulus(radius, height)
        assert C.quality["distortion_max"] < 1 + 1e-9              # the isometry is conformal


def test_modulus_is_invariant_under_similarities_and_inversion(rng):
    V, F = round_annulus(9, 48, 0.4, 1.0, spacing="log")
    m0 = uniformize_annulus(V, F).modulus
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    Q *= np.sign(np.linalg.det(Q))
    assert abs(uniformize_annulus(3.7 * V @ Q.T + [1.0, -2.0, 0.5], F).modulus - m0) < 1e-12
    # inversion in the unit circle scales every chord vertex-wise (|a' - b'| = |a - b| / |a| |b|):
    # the same discrete conformal class, exactly, although the mesh is another one
    W = V / (V ** 2).sum(axis=1, keepdims=True)
    C = uniformize_annulus(W, F[:, ::-1])                     # inversion reverses the orientation
    assert abs(C.modulus - m0) < 1e-11
    assert abs(m0 - round_annulus_modulus(0.4, 1.0)) < 2e-3


def test_a_noisy_annulus_needs_flips_and_still_lays_out(rng):
    V, F = round_annulus(17, 96, 0.3, 1.0)
    r = np.hypot(V[:, 0], V[:, 1])
    inner = (r > 0.31) & (r < 0.99)
    V[inner, :2] += rng.normal(scale=0.003, size=(int(inner.sum()), 2))
    C = uniformize_annulus(V, F)
    assert C.converged and C.flips > 0
    check_layout(C, V, F, tol=1e-10)
    assert abs(C.modulus - round_annulus_modulus(0.3, 1.0)) < 1e-3


def test_refusals_name_what_the_mesh_is():
    with pytest.raises(ValueError, match="disk"):
        uniformize_annulus(*disk())
    with pytest.raises(ValueError, match="3 boundary loops"):
        uniformize_annulus(*pants(200))
    with pytest.raises(ValueError, match="non-orientable"):
        uniformize_annulus(*mobius_strip())
    with pytest.raises(ValueError, match="closed"):
        uniformize_annulus(*torus())
    V, F = round_annulus(4, 12)
    with pytest.raises(ValueError, match="consistently oriented"):
        uniformize_annulus(V, np.concatenate([F[:1, ::-1], F[1:]]))
    with pytest.raises(ValueError, match="parameterize"):
        uniformize(*disk())                                    # the disk keeps its refusal


def test_the_batch_writes_an_annulus_cylinder(tmp_path):
    import json

    from hyperbary.batch import parameterize_batch
    from hyperbary.io.meshes import write_obj

    V, F = round_annulus(7, 36, 0.5, 1.0)
    (tmp_path / "in").mkdir()
    write_obj(tmp_path / "in" / "ring.obj", V, F)
    (row,) = parameterize_batch(tmp_path / "in", tmp_path / "out")
    assert row["status"] == "ok" and "euclidean" in row["kind"], row
    js = json.loads(next((tmp_path / "out").glob("ring*.json")).read_text())
    C = uniformize_annulus(V, F)
    assert js["modulus"] == C.modulus and js["generators"] == C.generators.tolist()
    assert js["boundary_loops"] == [b.tolist() for b in C.boundary_loops]
