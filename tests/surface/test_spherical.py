"""uniformize_sphere: genus 0 onto S^2 (vertex at infinity, stereographic projection, Moebius centring)."""

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from hyperbary.surface.examples import sphere, torus, disk
from hyperbary.surface.euclidean import euclidean_metric, half_edge_twins
from hyperbary.surface.spherical import mean_value_weights, mobius_centre, uniformize_sphere, ball_translate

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


@pytest.fixture(scope="module")
def bunny_result():
    if not BUNNY.exists():
        pytest.skip("shared mesh bunny.off absent (/work/shared/data/meshes)")
    trimesh = pytest.importorskip("trimesh")
    m = trimesh.load(str(BUNNY), process=False)
    V, F = np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)
    return V, F, uniformize_sphere(V, F)


def test_bunny(bunny_result):
    V, F, S = bunny_result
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


def outward(P, F):
    """Per face, det(A, B - A, C - A) > 0: counterclockwise seen from outside."""
    return np.einsum("ij,ij->i", P[F[:, 0]], np.cross(P[F[:, 1]] - P[F[:, 0]], P[F[:, 2]] - P[F[:, 0]])) > 0


def angle_sums(P, F):
    """Per vertex, the sum of the geodesic corner angles of F at it (acos of unit tangents:
    an independent formula from the atan2 one of spherical_quality)."""
    s = np.zeros(len(P))
    for k in range(3):
        X, Y, Z = P[F[:, k]], P[F[:, (k + 1) % 3]], P[F[:, (k + 2) % 3]]
        ty = Y - np.einsum("ij,ij->i", X, Y)[:, None] * X
        tz = Z - np.einsum("ij,ij->i", X, Z)[:, None] * X
        c = np.einsum("ij,ij->i", ty, tz) / (np.linalg.norm(ty, axis=1) * np.linalg.norm(tz, axis=1))
        s += np.bincount(F[:, k], weights=np.arccos(np.clip(c, -1, 1)), minlength=len(P))
    return s


def cross_ratio_change_away_from(P, Q, F, moved):
    """Max |log cr(P) - log cr(Q)| over the edges of F whose quad avoids the moved vertices
    (cr = l_il l_jk / (l_ki l_lj), invariant under Moebius maps)."""
    tw = half_edge_twins(F, len(P))
    h = np.arange(3 * len(F))
    t = tw[h]
    f, g = h // 3, t // 3
    quad = np.concatenate([F[f], F[g]], axis=1)
    keep = ~np.isin(quad, moved).any(axis=1)

    def logcr(X):
        ll = np.log(np.linalg.norm(X[F[:, [2, 0, 1]]] - X[F[:, [1, 2, 0]]], axis=2)).ravel()
        nx, pv = 3 * f + (h % 3 + 1) % 3, 3 * f + (h % 3 + 2) % 3
        tn, tp = 3 * g + (t % 3 + 1) % 3, 3 * g + (t % 3 + 2) % 3
        return ll[nx] + ll[tn] - ll[pv] - ll[tp]
    return float(np.abs(logcr(P) - logcr(Q))[keep].max()), int(keep.sum())


def degenerate_at_minimiser_on_F(V, F, v):
    """The Dirichlet problem of the module docstring on F itself (no flips), vertex v at
    infinity, solved on the extended convex energy: the number of degenerate triangles at
    its minimiser (0 when F has an exact flat vertex scaling)."""
    star = (F == v).any(axis=1)
    fixed = np.zeros(len(V), dtype=bool)
    fixed[F[star].ravel()] = True
    lam = 2 * np.log(np.linalg.norm(V[F[:, [2, 0, 1]]] - V[F[:, [1, 2, 0]]], axis=2))
    u0 = -2 * np.log(np.maximum(np.linalg.norm(V - V[v], axis=1), 1e-300))
    met = euclidean_metric(F[~star], lam[~star], np.full(len(V), 2 * np.pi), fixed=fixed, initial=u0,
                           flips=False, tol=1e-11, max_iter=300)
    assert met.angle_error < 1e-9                      # at the minimiser ...
    assert met.converged == (met.angles.max(axis=1) < np.pi - 1e-6).all()
    return int((met.angles.max(axis=1) > np.pi - 1e-6).sum())     # ... these degenerate


def test_bunny_embeds_F(bunny_result):
    """Issue 15: no flipped triangle of F on the sphere, angle sums 2 pi everywhere."""
    V, F, S = bunny_result
    P, q = S.positions, S.quality
    # the exactly conformal positions invert the sliver F[6890]; the untangling re-places
    # its three vertices (one ring) and nothing else
    assert q["flipped_conformal"] == 1 and q["flipped_conformal_off_metric"] == 1
    assert not outward(S.conformal_positions, F)[6890]
    assert q["flipped"] == 0 and outward(P, F).all()
    assert q["untangle_passes"] == 1 and q["untangle_rings"] == 1
    assert sorted(S.untangled.tolist()) == sorted(F[6890].tolist()) and q["untangle_moved"] == 3
    assert 0 < q["untangle_max_displacement"] < 0.02 and q["untangle_recentre_displacement"] < 1e-4
    # on S^2, centred, one sheet
    assert np.abs(np.linalg.norm(P, axis=1) - 1).max() < 1e-12
    assert np.linalg.norm(P.mean(axis=0)) < 1e-12
    assert q["angle_error"] < 1e-9 and np.abs(angle_sums(P, F) - 2 * np.pi).max() < 1e-9
    assert abs(q["area"] - 4 * np.pi) < 1e-9
    assert q["distortion_median"] <= 1.1
    assert abs(q["distortion_median"] - q["distortion_median_conformal"]) < 1e-4
    # away from the three moved vertices the result is the conformal map (up to the
    # re-centring, a Moebius map): the length cross-ratios of F's edges are unchanged
    change, edges = cross_ratio_change_away_from(P, S.conformal_positions, F, S.untangled)
    assert change < 1e-8 and edges > 0.99 * 3 * len(F)
    assert q["untangle_cross_ratio_change"] > 0.1        # ... and they are not near the sliver
    # no exactly conformal per-vertex embedding of F exists: the problem on F itself is
    # solved only with triangles degenerate
    assert degenerate_at_minimiser_on_F(V, F, S.infinity) >= 1


def hull_of_ellipsoid_points(n=100, axes=(1.0, 0.3, 3.0), seed=0):
    """The convex hull of n random points of an ellipsoid, faces oriented outward: slivers
    where the points fall close together, and a conformal factor that varies strongly
    towards the long axis's ends."""
    from scipy.spatial import ConvexHull

    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, 3))
    X = X / np.linalg.norm(X, axis=1, keepdims=True) * axes
    F = ConvexHull(X).simplices.copy()
    inward = np.einsum("ij,ij->i", np.cross(X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]]),
                       X[F].mean(axis=1)) < 0
    F[inward] = F[inward][:, ::-1]
    assert len(np.unique(F)) == n          # every point is a hull vertex (strictly convex)
    return X, F


@pytest.fixture(scope="module")
def sliver_result():
    V, F = hull_of_ellipsoid_points()
    return V, F, uniformize_sphere(V, F)


def test_constructed_mesh_needs_a_flip(sliver_result):
    """No vertex scaling of the lengths of F is a flat metric with angle sums 2 pi on the
    mesh minus the star of the vertex at infinity, with the link data that stereographic
    projection forces: the extended convex energy (angles (pi, 0, 0) on violated triangles,
    Bobenko, Pinkall, Springborn 2015) is minimised with a triangle degenerate, and its
    minimiser is unique where a non-degenerate one exists (the Hessian is definite there).
    So no per-vertex map of F onto S^2 is exactly conformal and embedded."""
    V, F, S = sliver_result
    assert degenerate_at_minimiser_on_F(V, F, S.infinity) >= 1
    # and the discrete conformal map (intrinsic Delaunay flips) inverts triangles of F
    q = S.quality
    assert S.converged and q["metric_flipped"] == 0 and q["metric_angle_error"] < 1e-9
    assert q["flipped_conformal"] >= 1 and q["flipped_conformal"] == q["flipped_conformal_off_metric"]
    assert not outward(S.conformal_positions, F).all()


def test_constructed_mesh_untangled(sliver_result):
    V, F, S = sliver_result
    P, q = S.positions, S.quality
    assert q["flipped"] == 0 and outward(P, F).all()
    assert q["untangle_passes"] >= 1 and 1 <= q["untangle_rings"] <= 2
    assert 0 < q["untangle_moved"] == len(S.untangled) <= 12
    assert np.abs(np.linalg.norm(P, axis=1) - 1).max() < 1e-12
    assert np.linalg.norm(P.mean(axis=0)) < 1e-12
    assert q["angle_error"] < 1e-9 and np.abs(angle_sums(P, F) - 2 * np.pi).max() < 1e-9
    assert abs(q["area"] - 4 * np.pi) < 1e-9
    change, _ = cross_ratio_change_away_from(P, S.conformal_positions, F, S.untangled)
    assert change < 1e-8
    # without the untangling: the conformal positions, flipped triangles and all
    S0 = uniformize_sphere(V, F, untangle=False)
    assert np.array_equal(S0.positions, S.conformal_positions)
    assert S0.quality["flipped"] == q["flipped_conformal"] and len(S0.untangled) == 0


def test_untangling_deterministic_and_invariant(sliver_result):
    V, F, S = sliver_result
    again = uniformize_sphere(V, F)
    assert np.array_equal(again.positions, S.positions)
    rng = np.random.default_rng(11)
    Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]                 # a rotation: a reflection reverses the orientation
    S2 = uniformize_sphere(0.37 * V @ Q.T + [2.0, 0.5, -1.0], F)
    assert S2.infinity == S.infinity and np.array_equal(S2.untangled, S.untangled)
    assert S2.quality["flipped"] == 0
    assert procrustes_residual(S.positions, S2.positions) < 1e-8


def test_no_flip_needed_is_untouched(blob_result):
    V, F, S = blob_result
    q = S.quality
    assert q["flipped_conformal"] == 0 and q["untangle_moved"] == 0 and len(S.untangled) == 0
    assert q["untangle_passes"] == 0 and q["untangle_cross_ratio_change"] == 0.0
    assert S.positions is S.conformal_positions
    assert np.array_equal(uniformize_sphere(V, F, untangle=False).positions, S.positions)


def test_mean_value_weights_positive_and_reproduce_planar():
    # a flat disk, jittered inside: the Tutte map with the boundary held at the mesh's own
    # positions reproduces every interior vertex (mean value coordinates reproduce linear
    # functions, Floater 2003)
    V, F = disk(6, 20)
    rng = np.random.default_rng(5)
    n = len(V)
    boundary = np.isclose(np.linalg.norm(V[:, :2], axis=1), 1.0)
    V = V.copy()
    V[~boundary, :2] += 0.02 * rng.standard_normal((int((~boundary).sum()), 2))
    W = mean_value_weights(V, F, n)
    assert (W.data > 0).all()
    # symmetric support (an edge has a weight each way), the values themselves not symmetric
    assert (abs((W != 0).astype(int) - (W.T != 0).astype(int))).sum() == 0
    I, B = np.flatnonzero(~boundary), np.flatnonzero(boundary)
    A = (sp.diags(np.asarray(W[I].sum(axis=1)).ravel()) - W[I][:, I]).tocsc()
    x = spsolve(A, W[I][:, B] @ V[B, :2])
    assert np.abs(x - V[I, :2]).max() < 1e-12
    # and on a curved mesh: positive, scale- and rotation-invariant
    X, G = blob(200)
    W1 = mean_value_weights(X, G, len(X))
    assert (W1.data > 0).all()
    Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    W2 = mean_value_weights(2.5 * X @ Q.T, G, len(X))
    assert abs(W1 - 2.5 * W2).max() < 1e-10 * abs(W1).max()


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


BEETLE = BUNNY.parent / "beetle.off"


@pytest.mark.skipif(not BEETLE.exists(), reason="shared mesh beetle.off absent (/work/shared/data/meshes)")
def test_capped_beetle_untangles_each_local_cluster():
    """beetle.off with its 11 holes closed by fans: the conformal positions invert 6 faces,
    5 of them fan triangles at the centre of the 512-edge hole's cap (a star spanning nearly
    a hemisphere: no gnomonic chart fits it), one elsewhere.  That one is untangled on its
    own; the fan's centre is moved alone into the spherical kernel of its link (a linear
    program), which makes all 512 fan triangles positive: none stays inverted (there were 5
    before the kernel placement)."""
    trimesh = pytest.importorskip("trimesh")
    from hyperbary.mesh import mesh_topology

    m = trimesh.load(str(BEETLE), process=False)
    V, F = np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)
    directed = set(map(tuple, np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]).tolist()))
    Vs, Fs, n = [V], [F], len(V)
    for loop in mesh_topology(F, len(V)).boundary_loops:
        loop = np.asarray(loop)
        if (int(loop[0]), int(loop[1])) in directed:
            loop = loop[::-1]
        Vs.append(V[loop].mean(axis=0)[None])
        Fs.append(np.stack([loop, np.roll(loop, -1), np.full(len(loop), n)], axis=1))
        n += 1
    V, F = np.concatenate(Vs), np.concatenate(Fs)
    S = uniformize_sphere(V, F)
    q = S.quality
    assert S.converged and q["flipped_conformal"] == 6
    deg = np.bincount(F.ravel())
    left = ~outward(S.positions, F)
    assert q["flipped"] == left.sum() == 0
    bad = ~outward(S.conformal_positions, F)
    assert bad.sum() == 6 and (deg[F[bad]].max(axis=1) == 512).sum() == 5
    centre = int(np.argmax(deg))
    assert deg[centre] == 512 and centre in S.untangled
    assert 0 < q["untangle_moved"] <= 12
    change, _ = cross_ratio_change_away_from(S.positions, S.conformal_positions, F, S.untangled)
    assert change < 1e-8
    assert np.abs(np.linalg.norm(S.positions, axis=1) - 1).max() < 1e-12
    assert np.linalg.norm(S.positions.mean(axis=0)) < 1e-12


def sqrt3_subdivide(V, F):
    """One sqrt(3) subdivision without smoothing (Kobbelt 2000): a vertex at each face's
    centroid, the old edges flipped (as benchmarks/bench_uniformize_closed.py)."""
    n, m = len(V), len(F)
    tw = half_edge_twins(F, n)
    h = np.arange(3 * m)
    h = h[h < tw]
    f, k, g = h // 3, h % 3, tw[h] // 3
    i, j = F[f, (k + 1) % 3], F[f, (k + 2) % 3]
    return (np.vstack([V, V[F].mean(axis=1)]),
            np.concatenate([np.stack([i, n + g, n + f], 1), np.stack([j, n + f, n + g], 1)]))


def metric_runs(monkeypatch):
    """Record every EuclideanMetric that uniformize_sphere computes."""
    from hyperbary.surface import spherical

    runs = []
    inner = spherical.euclidean_metric

    def recording(*args, **kwargs):
        runs.append(inner(*args, **kwargs))
        return runs[-1]
    monkeypatch.setattr(spherical, "euclidean_metric", recording)
    return runs


@pytest.fixture(scope="module")
def sqrt3_blob():
    from hyperbary.surface.examples import bumpy_sphere

    V, F = bumpy_sphere(300)
    for _ in range(3):
        V, F = sqrt3_subdivide(V, F)
    return V, F


def test_sqrt3_refined_mesh_converges_at_the_first_vertex_at_infinity(sqrt3_blob, monkeypatch):
    """bumpy_sphere(300) refined by three unsmoothed sqrt(3) subdivisions (8048 vertices): the
    line search judged each trial point on the triangulation of the current one, whose energy
    differs from the Delaunay one (the function Newton minimises) by either sign; Newton
    cycled, the angle error grew past the give-up rule's 3x at all 8 candidates and nothing
    converged (630 faces flipped).  Judged on its own Delaunay triangulation, the energy goes
    down at every step and the first candidate converges."""
    V, F = sqrt3_blob
    runs = metric_runs(monkeypatch)
    S = uniformize_sphere(V, F)
    q = S.quality
    assert len(V) == 8048
    assert S.converged and q["infinity_candidates_tried"] == 1 and S.iterations <= 25
    assert q["flipped"] == 0 and q["area_error"] < 1e-9 and q["angle_error"] < 1e-9
    assert np.abs(np.linalg.norm(S.positions, axis=1) - 1).max() < 1e-12
    # the Delaunay energy never goes up (where it is evaluated: outside the quadratic regime)
    assert runs[0].iterations > 5
    for met in runs:
        e = np.array([h["energy"] for h in met.history])
        e = e[np.isfinite(e)]
        assert (np.diff(e) <= 1e-9 * np.abs(e).max(initial=0.0)).all()
        assert not any(h["singular"] for h in met.history)


def test_sqrt3_refined_mesh_deterministic(sqrt3_blob):
    V, F = sqrt3_blob
    a, b = uniformize_sphere(V, F), uniformize_sphere(V, F)
    assert a.infinity == b.infinity and a.iterations == b.iterations and a.flips == b.flips
    assert np.array_equal(a.positions, b.positions)


@pytest.mark.skipif(not BUNNY.exists(), reason="shared mesh bunny.off absent (/work/shared/data/meshes)")
def test_bunny_sqrt3_three_times_converges():
    """bunny.off refined by three sqrt(3) subdivisions (94 043 vertices): no candidate
    converged under the former line search and give-up rule; now the first does."""
    trimesh = pytest.importorskip("trimesh")
    m = trimesh.load(str(BUNNY), process=False)
    V, F = np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)
    for _ in range(3):
        V, F = sqrt3_subdivide(V, F)
    S = uniformize_sphere(V, F)
    q = S.quality
    assert len(V) == 94043
    assert S.converged and q["infinity_candidates_tried"] == 1
    assert q["flipped"] == 0 and q["area_error"] < 1e-8
    assert np.linalg.norm(S.positions.mean(axis=0)) < 1e-12


def test_singular_hessian_takes_the_fallback(monkeypatch):
    """A backend that finds the Hessian singular raises SingularMatrixError (every backend
    alike); euclidean_metric takes a steepest-descent step instead and still converges."""
    from hyperbary.linalg import SingularMatrixError, SuperLUSolver
    from hyperbary.surface import euclidean

    real = SuperLUSolver.factor
    calls = []

    def failing_once(self, M):
        calls.append(M.shape)
        if len(calls) == 1:
            # what SuperLU says of an exactly singular matrix, through the solver layer
            return real(self, sp.csc_matrix((M.shape[0], M.shape[1])))
        return real(self, M)
    monkeypatch.setattr(SuperLUSolver, "factor", failing_once)
    monkeypatch.setattr(euclidean, "_solver", lambda size: "superlu")
    V, F = blob(300)
    lam = 2 * np.log(np.linalg.norm(V[F[:, [2, 0, 1]]] - V[F[:, [1, 2, 0]]], axis=2))
    with pytest.raises(SingularMatrixError):
        SuperLUSolver(spd=True).factor(sp.csc_matrix((3, 3)))
    calls.clear()
    theta = np.full(len(V), 2 * np.pi)
    theta[:4] = 2 * np.pi - np.pi              # four cones of angle pi (Gauss-Bonnet: 4 pi)
    met = euclidean_metric(F, lam, theta)
    assert met.history[0]["singular"] and not any(h["singular"] for h in met.history[1:])
    assert met.converged and met.angle_error < 1e-11
