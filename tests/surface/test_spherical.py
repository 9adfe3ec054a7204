"""uniformize_sphere: genus 0 onto S^2 (vertex at infinity, stereographic projection, Moebius centring)."""

from pathlib import Path

import numpy as np
import pytest

from hyperbary.surface.examples import sphere, torus, disk
from hyperbary.surface.spherical import mobius_centre, uniformize_sphere, ball_translate

BUNNY = Path(__file__).resolve().parents[3] / "shared" / "data" / "meshes" / "bunny.off"
if not BUNNY.exists():
    BUNNY = Path("/work/shared/data/meshes/bunny.off")


def blob(n=400):
    """A star-shaped deformation of the Fibonacci sphere (not inscribed in any sphere)."""
    V, F = sphere(n)
    r = 1.0 + 0.25 * V[:, 0] * V[:, 1] + 0.2 * V[:, 2] ** 2 + 0.1 * np.sin(3 * V[:, 0])
    return V * r[:, None] * [1.0, 1.3, 0.8], F


def procrustes_residual(A, B):
    """min over rotations R of max |A R - B| (A, B: (n, 3))."""
    U, _, Wt = np.linalg.svd(A.T @ B)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Wt))])
    R = U @ D @ Wt
    return float(np.abs(A @ R - B).max())


@pytest.fixture(scope="module")
def blob_result():
    V, F = blob()
    return V, F, uniformize_sphere(V, F)


def test_blob_on_sphere_centred_and_tiling(blob_result):
    V, F, S = blob_result
    assert S.geometry == "spherical" and S.genus == 0 and S.euler_characteristic == 2
    assert S.converged and S.angle_error < 1e-10
    P = S.positions
    assert P.shape == V.shape
    assert np.abs(np.linalg.norm(P, axis=1) - 1).max() < 1e-12
    assert np.linalg.norm(P.mean(axis=0)) < 1e-12
    q = S.quality
    assert q["flipped"] == 0
    assert abs(q["area"] - 4 * np.pi) < 1e-9
    assert q["angle_error"] < 1e-8
    # the chords of the result are a vertex scaling of the metric's lengths (cross-ratios exact)
    assert q["metric_cross_ratio_error"] < 1e-8
    for k in ("metric", "layout", "sphere", "total"):
        assert S.timings[k] >= 0


def test_blob_measured_independently(blob_result):
    V, F, S = blob_result
    P = S.positions
    # signed areas by l'Huilier's theorem (an independent formula) sum to 4 pi
    a = np.arccos(np.clip(np.einsum("ij,ij->i", P[F[:, 1]], P[F[:, 2]]), -1, 1))
    b = np.arccos(np.clip(np.einsum("ij,ij->i", P[F[:, 2]], P[F[:, 0]]), -1, 1))
    c = np.arccos(np.clip(np.einsum("ij,ij->i", P[F[:, 0]], P[F[:, 1]]), -1, 1))
    s = 0.5 * (a + b + c)
    E = 4 * np.arctan(np.sqrt(np.maximum(np.tan(s / 2) * np.tan((s - a) / 2) * np.tan((s - b) / 2)
                                         * np.tan((s - c) / 2), 0)))
    assert abs(E.sum() - 4 * np.pi) < 1e-8
    # outward orientation
    det = np.einsum("ij,ij->i", P[F[:, 0]], np.cross(P[F[:, 1]] - P[F[:, 0]], P[F[:, 2]] - P[F[:, 0]]))
    assert (det > 0).all()


def test_inscribed_mesh_is_its_own_map_up_to_moebius():
    """A mesh inscribed in the unit sphere, moved by a Moebius map, maps back onto the
    Moebius-centred original up to a rotation (the discrete conformal map is unique up
    to Moebius maps, and the centring up to rotations)."""
    X, F = sphere(300)
    Y = ball_translate(X, np.array([0.3, -0.2, 0.4]))
    S = uniformize_sphere(Y * 2.5, F)
    assert S.converged and S.quality["cross_ratio_error"] < 1e-9
    Xc, _, res = mobius_centre(X)
    assert res < 1e-12
    assert procrustes_residual(S.positions, Xc) < 1e-8


def test_invariant_under_scaling_and_rotation(blob_result):
    V, F, S = blob_result
    rng = np.random.default_rng(7)
    Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    S2 = uniformize_sphere(3.7 * V @ Q.T + [1.0, -2.0, 0.5], F)
    assert S2.infinity == S.infinity
    assert procrustes_residual(S.positions, S2.positions) < 1e-8


def test_mobius_centre_reaches_the_origin():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(500, 3)) * [1, 1, 0.3] + [0.0, 0.0, 3.0]
    X /= np.linalg.norm(X, axis=1, keepdims=True)
    assert np.linalg.norm(X.mean(axis=0)) > 0.9
    Y, it, c = mobius_centre(X)
    assert c < 1e-12 and np.linalg.norm(Y.mean(axis=0)) < 1e-12
    assert np.abs(np.linalg.norm(Y, axis=1) - 1).max() < 1e-14
    # Moebius maps preserve the cross-ratios of chords (|a-b||c-d| / (|a-c||b-d|))
    i = rng.integers(0, 500, size=(200, 4))
    i = i[np.all(i[:, [0, 0, 0, 1, 1, 2]] != i[:, [1, 2, 3, 2, 3, 3]], axis=1)]

    def cr(Z):
        d = lambda p, q: np.linalg.norm(Z[i[:, p]] - Z[i[:, q]], axis=1)   # noqa: E731
        return d(0, 1) * d(2, 3) / (d(0, 2) * d(1, 3))
    assert len(i) > 150 and np.allclose(cr(X), cr(Y), rtol=1e-9)


@pytest.mark.skipif(not BUNNY.exists(), reason="shared mesh bunny.off absent (/work/shared/data/meshes)")
def test_bunny():
    trimesh = pytest.importorskip("trimesh")
    m = trimesh.load(str(BUNNY), process=False)
    V, F = np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)
    S = uniformize_sphere(V, F)
    q = S.quality
    assert S.converged
    assert np.abs(np.linalg.norm(S.positions, axis=1) - 1).max() < 1e-12
    assert q["distortion_median"] <= 1.1
    assert abs(q["area"] - 4 * np.pi) < 1e-9
    # on the intrinsic Delaunay triangulation of the metric: exact; on F, the one
    # obtuse sliver (145 degrees, face 6890) of bunny.off comes out flipped
    assert q["metric_flipped"] == 0 and q["metric_angle_error"] < 1e-8
    assert q["metric_cross_ratio_error"] < 1e-8
    assert q["flipped"] <= 1
    # and every triangle of F that comes out flipped is one the intrinsic Delaunay flips
    # replaced (its long edge is not an edge of the metric): none of the metric's own
    assert q["flipped"] == q["flipped_off_metric"]
    assert 0 < q["faces_off_metric"] < len(F)


def test_refusals():
    V, F = torus(12, 6)
    with pytest.raises(ValueError, match="genus 0"):
        uniformize_sphere(V, F)
    V, F = disk()
    with pytest.raises(ValueError, match="boundary"):
        uniformize_sphere(V, F)
    V, F = sphere(50)
    with pytest.raises(ValueError, match="shape"):
        uniformize_sphere(V[:, :2], F)
    with pytest.raises(TypeError, match="integers"):
        uniformize_sphere(V, F.astype(float))
    with pytest.raises(ValueError, match="infinity"):
        uniformize_sphere(V, F, infinity=len(V))


def test_star_irregularity_zero_on_regular_stars():
    from hyperbary.surface.spherical import _star_irregularity

    # the octahedron: every star regular (four equal link edges)
    V = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    F = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    assert np.abs(_star_irregularity(V, F)).max() < 1e-15
    # lifting one pole: the equator vertices' links (through the poles) become irregular
    # (two edges sqrt 5, two sqrt 2), the poles' links (the equator square) stay regular
    W = V.copy()
    W[4, 2] = 2.0
    s = _star_irregularity(W, F)
    assert s[4] < 1e-15 and s[5] < 1e-15 and (s[:4] > 0.1).all()
