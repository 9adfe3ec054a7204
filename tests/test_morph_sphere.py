"""The morph on the sphere: the intrinsic method (lengths and turning angles on S^2, the walk
by rotations closed by Gauss-Newton) and the helpers (resampling, alignment, crossings, cages)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hyperbary import barycentric_coordinates, geodesic, sphere_distance
from hyperbary.data import blob_curve, glyph_curve, star_curve
from hyperbary.morph import (align_curves, enclosing_cage, intrinsic_description, morph_curves, resample_curve,
                             self_intersecting_frames, self_intersections)

T = np.linspace(0.0, 1.0, 9)


def lift(k, scale=1.0, centre=None):
    """Planar points (n, 2) scaled, as unit vectors through the north pole's gnomonic chart
    (optionally rotated so that the pole goes to ``centre``)."""
    v = np.c_[scale * np.asarray(k), np.ones(len(k))]
    v = v / np.linalg.norm(v, axis=1, keepdims=True)
    return v if centre is None else v @ centre.T


def chart(X):
    """The north pole's gnomonic chart of unit vectors (n, 3)."""
    return X[..., :2] / X[..., 2:]


@pytest.fixture(scope="module")
def pair():
    c0 = lift(star_curve(80, inner=0.2, outer=0.45), 2.0)        # about 25 to 42 degrees across
    c1 = lift(blob_curve(80, seed=7, radius=0.35), 2.0)
    return align_curves(c0, c1, model="sphere", orientation="same")


def test_description_of_the_octant_and_gauss_bonnet():
    lengths, turning = intrinsic_description(np.eye(3), model="sphere")
    np.testing.assert_allclose(lengths, np.pi / 2, atol=1e-15)
    np.testing.assert_allclose(turning, np.pi / 2, atol=1e-15)     # 3 pi/2 = 2 pi - area (pi/2)
    _, rev = intrinsic_description(np.eye(3)[::-1], model="sphere")
    np.testing.assert_allclose(rev, -np.pi / 2, atol=1e-15)


def test_intrinsic_endpoints_and_interpolated_description(pair):
    c0, c1 = pair
    cage = enclosing_cage([c0, c1], model="sphere")
    F = morph_curves(c0, c1, cage, T, model="sphere", method="intrinsic")
    assert F.shape == (len(T), len(c0), 3)
    np.testing.assert_allclose(np.linalg.norm(F, axis=-1), 1.0, atol=1e-14)
    np.testing.assert_allclose(F[0], c0, atol=1e-12)
    np.testing.assert_allclose(F[-1], c1, atol=1e-12)
    l0, k0 = intrinsic_description(c0, "sphere")
    l1, k1 = intrinsic_description(c1, "sphere")
    for t, frame in zip(T, F):
        lt, kt = intrinsic_description(frame, "sphere")
        # the turning angles are exactly the interpolated ones, except at the anchor vertex 0
        np.testing.assert_allclose(kt[1:], ((1 - t) * k0 + t * k1)[1:], atol=1e-9)
        ref = (1 - t) * l0 + t * l1                 # closing changes the edge lengths, but little
        assert np.abs(lt - ref).max() <= 0.15 * ref.mean()
        assert np.sqrt(np.mean((lt - ref) ** 2)) <= 0.08 * ref.mean()
    assert not self_intersecting_frames(F, model="sphere").any()


def test_intrinsic_morph_is_rotation_equivariant(pair, rng):
    c0, c1 = pair
    cage = enclosing_cage([c0, c1], model="sphere")
    R = Rotation.random(random_state=rng.integers(1 << 31)).as_matrix()
    F = morph_curves(c0, c1, cage, T, model="sphere", method="intrinsic")
    G = morph_curves(c0 @ R.T, c1 @ R.T, cage @ R.T, T, model="sphere", method="intrinsic")
    np.testing.assert_allclose(G, F @ R.T, atol=1e-10)


def test_intrinsic_morph_of_congruent_curves_is_rigid(rng):
    c0 = lift(glyph_curve("F", 60, radius=0.35), 1.5)
    R = Rotation.from_rotvec([0.3, -0.5, 0.9]).as_matrix()
    c1 = c0 @ R.T                                      # same shape, same indexing
    cage = enclosing_cage([c0, c1], model="sphere")
    l0, k0 = intrinsic_description(c0, "sphere")
    for frame in morph_curves(c0, c1, cage, T, model="sphere", method="intrinsic"):
        lt, kt = intrinsic_description(frame, "sphere")
        np.testing.assert_allclose(lt, l0, atol=1e-10)
        np.testing.assert_allclose(kt, k0, atol=1e-9)
    lp, _ = intrinsic_description(morph_curves(c0, c1, cage, [0.5], model="sphere")[0], "sphere")
    assert np.abs(lp - l0).max() > 1e-3               # the paper's (slerp) frames are not congruent


def planar_intrinsic_morph(p0, p1, t):
    """An independent planar (Euclidean) intrinsic morph of complex polygons p0, p1: lengths and
    turning angles interpolated, the walk closed by the least-norm change of the lengths (linear
    in the plane: one exact step), placed by Procrustes (centroid and rotation) on the linear
    interpolation (Sederberg et al. 1993 with the closing of hyperbary's H^2 and S^2 versions)."""
    def describe(p):
        e = np.roll(p, -1) - p
        return np.abs(e), np.angle(e / np.roll(e, 1))
    (l0, k0), (l1, k1) = describe(p0), describe(p1)
    out = []
    for s in t:
        lengths, turning = (1 - s) * l0 + s * l1, (1 - s) * k0 + s * k1
        theta = np.concatenate([[0.0], np.cumsum(turning[1:])])          # heading of edge j
        u = np.exp(1j * theta)
        gap = (lengths * u).sum()
        A = np.stack([u.real, u.imag])                                    # A dl = -gap, least norm
        dl = A.T @ np.linalg.solve(A @ A.T, -np.array([gap.real, gap.imag]))
        w = np.concatenate([[0.0], np.cumsum((lengths + dl) * u)[:-1]])
        q = (1 - s) * p0 + s * p1
        wc, qc = w - w.mean(), q - q.mean()
        rot = np.exp(1j * np.angle((np.conj(wc) * qc).sum()))
        out.append(q.mean() + rot * wc)
    return np.array(out)


def test_small_curves_agree_with_the_planar_intrinsic_morph():
    k0 = star_curve(40, inner=0.2, outer=0.45)
    k1 = blob_curve(40, seed=3, radius=0.35)
    p0, p1 = k0[:, 0] + 1j * k0[:, 1], k1[:, 0] + 1j * k1[:, 1]
    ref = planar_intrinsic_morph(p0, p1, T)
    errs = []
    for eps in (1e-2, 1e-3, 1e-4):
        c0, c1 = lift(k0, eps), lift(k1, eps)
        F = morph_curves(c0, c1, enclosing_cage([c0, c1], model="sphere"), T, model="sphere", method="intrinsic")
        K = chart(F) / eps
        errs.append(np.abs(K[..., 0] + 1j * K[..., 1] - ref).max())
    # the sphere's departure from the plane is O(eps^2): the error falls 100x per decade
    assert errs[0] < 5e-6 and errs[1] < 5e-8 and errs[2] < 5e-10, errs      # measured 1.9e-6, 1.9e-8, 1.9e-10
    assert 30 < errs[0] / errs[1] < 300, errs


def test_intrinsic_frames_do_not_depend_on_the_other_times(pair):
    c0, c1 = pair
    cage = enclosing_cage([c0, c1], model="sphere")
    together = morph_curves(c0, c1, cage, T, model="sphere", method="intrinsic")
    for k in (2, 5):
        alone = morph_curves(c0, c1, cage, [T[k]], model="sphere", method="intrinsic")[0]
        np.testing.assert_allclose(alone, together[k], atol=1e-12)


def test_intrinsic_refusals(pair):
    c0, c1 = pair
    cage = enclosing_cage([c0, c1], model="sphere")
    with pytest.raises(ValueError, match="opposite orientations"):
        morph_curves(c0, c1[::-1], cage, T, model="sphere", method="intrinsic")
    with pytest.raises(ValueError, match="unit sphere"):
        morph_curves(2 * c0, c1, cage, T, model="sphere", method="intrinsic")
    with pytest.raises(ValueError, match="antipodal"):
        morph_curves(c0, -c0, cage, T, model="sphere", method="intrinsic")
    with pytest.raises(ValueError, match="method"):
        morph_curves(c0, c1, cage, T, model="sphere", method="linear")


def test_intrinsic_avoids_self_intersections_of_a_turned_glyph():
    c0 = lift(glyph_curve("F", 120, radius=0.4), 1.5)
    R = Rotation.from_rotvec([0.0, 0.0, 2.0]).as_matrix()
    c0, c1 = align_curves(c0, c0 @ R.T, model="sphere")
    cage = enclosing_cage([c0, c1], model="sphere")
    t = np.linspace(0, 1, 11)
    paper = self_intersecting_frames(morph_curves(c0, c1, cage, t, model="sphere"), model="sphere")
    intr = self_intersecting_frames(morph_curves(c0, c1, cage, t, model="sphere", method="intrinsic"),
                                    model="sphere")
    assert paper.sum() >= 2 and intr.sum() == 0


# ---------------------------------------------------------------- helpers on the sphere

def test_resample_by_great_circle_arc_length():
    r = resample_curve(np.eye(3), 12, model="sphere")
    d = sphere_distance(r, np.roll(r, -1, axis=0))
    np.testing.assert_allclose(d, np.pi / 8, atol=1e-14)            # 3 quarter circles / 12
    np.testing.assert_allclose(r[::4], np.eye(3), atol=1e-15)


def test_align_recovers_a_shift_and_a_reversal(pair):
    c0, _ = pair
    _, back = align_curves(c0, np.roll(c0[::-1], 11, axis=0), model="sphere")
    np.testing.assert_array_equal(back, c0)
    _, same = align_curves(c0, np.roll(c0[::-1], 11, axis=0), model="sphere", orientation="same")
    np.testing.assert_array_equal(same, c0)


def test_self_intersections_of_a_spherical_bowtie():
    bowtie = lift(0.5 * np.array([[0, 0], [1, 1], [1, 0], [0, 1.0]]))
    np.testing.assert_array_equal(self_intersections(bowtie, model="sphere"), [[0, 2]])
    assert len(self_intersections(np.eye(3), model="sphere")) == 0


def test_enclosing_cage_contains_the_curves(pair, rng):
    c0, c1 = pair
    R = Rotation.random(random_state=rng.integers(1 << 31)).as_matrix()
    for curves in ([c0, c1], [c0 @ R.T, c1 @ R.T]):
        cage = enclosing_cage(curves, sides=7, model="sphere")
        assert cage.shape == (7, 3)
        lam = barycentric_coordinates(np.concatenate(curves), cage, "wachspress", model="sphere")
        assert np.isfinite(lam).all() and (lam > 0).all()
    wide = geodesic(np.array([0.0, 0, 1]), np.eye(3)[:2], 0.999, model="sphere")   # near the horizon
    with pytest.raises(ValueError, match="open hemisphere"):
        enclosing_cage([np.r_[wide, -wide[:1]]], model="sphere")
