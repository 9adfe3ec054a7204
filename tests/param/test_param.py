"""Hyperbolic mesh parameterization (issue 3): topology checks, weights,
solvers, boundary placement, quality figures, file formats and the CLI."""

import warnings

import numpy as np
import pytest
import scipy.sparse as sp

from hyperbary.data import disk_surface
from hyperbary.io.meshes import read_mesh, write_obj
from hyperbary.mesh import validated_disk_mesh
from hyperbary.models import convert, distance
from hyperbary.param import (
    TutteSolver,
    boundary_loop,
    boundary_positions,
    parameterization_quality,
    parameterize,
    tutte_weights,
)

REAL = ["lilium.obj", "bump-domain.obj"]


@pytest.fixture(scope="module")
def real_meshes():
    from tests.conftest import TEST_DATA

    return {name: read_mesh(TEST_DATA / name) for name in REAL}


def flat_disk(rng, n=600, jitter=0.25):
    """A planar disk mesh (z = 0) inside the unit disk with jittered interior vertices."""
    V, F = disk_surface(n)
    V = V.copy()
    V[:, 2] = 0.0
    V[:, :2] *= 0.85
    interior = validated_disk_mesh(V, F).interior
    h = 0.85 / np.sqrt(n)
    V[interior, :2] += rng.uniform(-jitter * h, jitter * h, size=(len(interior), 2))
    return V, F


def hyperbolic_triangle_area(a, b, c):
    """pi minus the angle sum, from the hyperbolic law of cosines (independent of the code)."""
    la, lb, lc = distance(b, c), distance(c, a), distance(a, b)

    def angle(opp, s1, s2):
        return np.arccos((np.cosh(s1) * np.cosh(s2) - np.cosh(opp)) / (np.sinh(s1) * np.sinh(s2)))

    return np.pi - angle(la, lb, lc) - angle(lb, lc, la) - angle(lc, la, lb)


def geodesic_polygon_area(P):
    """Area of a convex geodesic polygon P (k, 2) containing 0: fan from the origin."""
    Q = np.roll(P, -1, axis=0)
    return float(sum(hyperbolic_triangle_area(np.zeros(2), P[i], Q[i]) for i in range(len(P))))


# --------------------------------------------------------------------------
# Injectivity on the real meshes

@pytest.mark.parametrize("name", REAL)
@pytest.mark.parametrize("boundary", ["circle", "square"])
def test_klein_is_injective_on_real_meshes(real_meshes, name, boundary):
    V, F = real_meshes[name]
    UV = parameterize(V, F, boundary=boundary, method="klein")
    q = parameterization_quality(V, F, UV, boundary=boundary)
    assert q.flipped == 0 and q.degenerate == 0
    assert np.all(np.hypot(*UV.T) < 1.0)
    # no flips and total area = area of the boundary polygon: the geodesic triangles
    # cover the target exactly once
    loop = boundary_loop(F)
    assert q.hyperbolic_area == pytest.approx(geodesic_polygon_area(UV[loop]), rel=1e-9)
    assert q.boundary_error < 1e-12


def test_poincare_square_can_flip_where_klein_cannot(real_meshes):
    """The paper's Euclidean-linear system has no guarantee on a square (edges bow
    inward in D); at a large radius it does flip on lilium, the Klein system does not."""
    V, F = real_meshes["lilium.obj"]
    with pytest.warns(UserWarning, match=r"method='poincare' .* flipped \d+ of the \d+ triangles"):
        bad = parameterization_quality(V, F, parameterize(V, F, "square", radius=3.0, method="poincare"))
    good = parameterization_quality(V, F, parameterize(V, F, "square", radius=3.0, method="klein"))
    assert bad.flipped > 0
    assert good.flipped == 0


def test_poincare_flips_are_reported_with_their_count():
    """The paper's system flips triangles without negative weights (square, radius 8): a
    UserWarning gives the count parameterization_quality finds; the Klein system stays silent."""
    V, F = disk_surface(300)
    with pytest.warns(UserWarning, match=r"method='poincare' .* flipped (\d+) of the 486 triangles") as rec:
        UV = parameterize(V, F, boundary="square", radius=8.0, method="poincare")
    flipped = parameterization_quality(V, F, UV).flipped
    assert flipped == 64
    assert [w for w in rec if f"flipped {flipped} of the 486" in str(w.message)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        UV = parameterize(V, F, boundary="square", radius=8.0, method="klein")
        assert parameterization_quality(V, F, UV).flipped == 0
        parameterize(V, F, boundary="square", radius=1.0, method="poincare")   # no flips: no warning


# --------------------------------------------------------------------------
# Boundary placement

def _arc_fractions(V, loop):
    P = V[loop]
    seg = np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)
    return np.r_[0.0, np.cumsum(seg)[:-1]] / seg.sum()


@pytest.mark.parametrize("radius", [0.5, 2.0, 6.0])
def test_circle_boundary_exactly_on_the_circle(real_meshes, radius):
    V, F = real_meshes["lilium.obj"]
    UV = parameterize(V, F, boundary="circle", radius=radius)
    loop = boundary_loop(F)
    B = UV[loop]
    # on the hyperbolic circle: hyperbolic distance to 0 is the radius
    assert np.allclose(distance(np.zeros(2), B), radius, rtol=0, atol=1e-12 * max(1, radius))
    # arc length: angle fraction = fraction of the mesh boundary's length
    ang = np.mod(np.arctan2(B[:, 1], B[:, 0]), 2 * np.pi) / (2 * np.pi)
    assert np.allclose(ang, _arc_fractions(V, loop), atol=1e-13)


@pytest.mark.parametrize("boundary,sides", [("square", None), ("polygon", 5), ("polygon", 3)])
def test_polygon_boundary_on_geodesic_edges(real_meshes, boundary, sides):
    V, F = real_meshes["bump-domain.obj"]
    R = 1.5
    UV = parameterize(V, F, boundary=boundary, sides=sides, radius=R)
    loop = boundary_loop(F)
    B = UV[loop]
    k = sides or 4
    s = _arc_fractions(V, loop)
    corners = [int(np.argmin(np.abs(s - j / k))) for j in range(k)]
    ang = 2 * np.pi * np.arange(k) / k
    Q = np.tanh(R / 2) * np.column_stack([np.cos(ang), np.sin(ang)])
    assert np.allclose(B[corners], Q, atol=1e-15)          # corners of the regular polygon
    K = convert(B, "poincare", "klein")
    KQ = convert(Q, "poincare", "klein")
    side_len = distance(Q[0], Q[1])
    for j in range(k):
        lo, hi = corners[j], corners[(j + 1) % k] if j + 1 < k else len(loop)
        idx = np.arange(lo, hi)
        a, b = KQ[j], KQ[(j + 1) % k]
        # geodesic = chord in Klein: every vertex of the side is on the chord ...
        cross = (b[0] - a[0]) * (K[idx, 1] - a[1]) - (b[1] - a[1]) * (K[idx, 0] - a[0])
        assert np.abs(cross).max() < 1e-14
        # ... at the fraction of the side's hyperbolic length given by arc length
        s_hi = s[hi] if hi < len(loop) else 1.0
        tau = (s[idx] - s[lo]) / (s_hi - s[lo])
        assert np.allclose(distance(Q[j], B[idx]), tau * side_len, atol=1e-12)
    # and geodesic edges bow inward in the Poincare disk: a side midpoint is closer to 0
    # than the Euclidean midpoint of the corners
    mid = (Q[0] + Q[1]) / 2
    on = B[np.argmin(np.abs(s - 0.5 / k))]
    assert np.hypot(*on) < np.hypot(*mid)


def test_boundary_positions_given_as_array(rng):
    V, F = flat_disk(rng)
    loop = boundary_loop(F)
    ang = 2 * np.pi * np.arange(len(loop)) / len(loop)
    B = 0.5 * np.column_stack([np.cos(ang), np.sin(ang)])
    UV = parameterize(V, F, boundary=B)
    assert np.array_equal(UV[loop], B)
    with pytest.raises(ValueError, match=r"shape \(%d, 2\)" % len(loop)):
        parameterize(V, F, boundary=B[:-1])
    with pytest.raises(ValueError, match="inside the unit disk"):
        parameterize(V, F, boundary=2 * B)
    with pytest.warns(UserWarning, match="geodesically convex"):
        star = B * np.where(np.arange(len(loop)) % 2, 0.6, 1.0)[:, None]
        parameterize(V, F, boundary=star)


def test_boundary_argument_checks(rng):
    V, F = flat_disk(rng, n=200)
    with pytest.raises(ValueError, match="boundary must be one of"):
        parameterize(V, F, boundary="triangle")
    with pytest.raises(ValueError, match="sides"):
        parameterize(V, F, boundary="polygon")
    with pytest.raises(ValueError, match="sides must be >= 3"):
        parameterize(V, F, boundary="polygon", sides=2)
    with pytest.raises(ValueError, match="radius must be >"):
        parameterize(V, F, radius=0.0)
    with pytest.raises(ValueError, match="radius must be <="):
        parameterize(V, F, radius=40.0)
    with pytest.raises(ValueError, match="method must be one of"):
        parameterize(V, F, method="euclid")
    with pytest.raises(ValueError, match="kind must be one of"):
        tutte_weights(V, F, "harmonic")


# --------------------------------------------------------------------------
# Weights

def _ring_reference(V, F, i):
    """Ordered 1-ring of interior vertex i with, per neighbour j, the angles at i of the
    triangles (i, j, j+1) - a slow, loop-based reference."""
    faces = [f for f in F.tolist() if i in f]
    nxt = {}
    for f in faces:
        c = f.index(i)
        nxt[f[(c + 1) % 3]] = f[(c + 2) % 3]
    ring = [next(iter(nxt))]
    while len(ring) < len(nxt):
        ring.append(nxt[ring[-1]])
    P = V[ring] - V[i]
    r = np.linalg.norm(P, axis=1)
    Pn = np.roll(P, -1, axis=0)
    ang = np.arccos(np.clip(np.sum(P * Pn, axis=1) / (r * np.roll(r, -1)), -1, 1))
    return ring, r, ang


def test_mean_value_and_paper_weights_match_a_loop_reference(rng):
    V, F = disk_surface(120)
    V = V + rng.normal(scale=0.01, size=V.shape)
    mesh = validated_disk_mesh(V, F)
    t = 1e-2
    Wm = tutte_weights(V, F, "mean_value").toarray()
    Wp = tutte_weights(V, F, "paper", t=t).toarray()
    for i in mesh.interior:
        ring, r, ang = _ring_reference(V, F, i)
        # mean value (Floater 2003): (tan(a_{j-1}/2) + tan(a_j/2)) / r_j, 3-D angles
        w = (np.tan(np.roll(ang, 1) / 2) + np.tan(ang / 2)) / r
        lam_hat = w / w.sum()
        assert np.allclose(Wm[i, ring], lam_hat, rtol=1e-12)
        # paper: flatten the ring (angles scaled to 2 pi, lengths kept), unsigned areas
        phi = np.r_[0.0, np.cumsum(ang * 2 * np.pi / ang.sum())[:-1]]
        p = r[:, None] * np.column_stack([np.cos(phi), np.sin(phi)])

        def area(a, b, c):
            return 0.5 * abs((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))

        k = len(ring)
        o = np.zeros(2)
        c = np.array([1 + t * area(p[j], p[j - 1], p[(j + 1) % k])
                      / (area(o, p[j], p[(j + 1) % k]) + area(o, p[j - 1], p[j])) for j in range(k)])
        assert np.allclose(Wp[i, ring], lam_hat / c, rtol=1e-10)
    assert not Wm[mesh.loop].any() and not Wp[mesh.loop].any()     # boundary rows empty


@pytest.mark.parametrize("t", [1e-5, 1e-3, 1e-1])
def test_paper_weights_sum_strictly_below_one(real_meshes, t):
    for V, F in real_meshes.values():
        W = tutte_weights(V, F, "paper", t=t)
        interior = validated_disk_mesh(V, F).interior
        rows = np.asarray(W.sum(axis=1)).ravel()[interior]
        assert np.all(rows < 1.0)
        assert np.all(W.data > 0)
        assert rows.max() > 1 - 5 * t                         # and not absurdly small
    with pytest.raises(ValueError, match="t must be"):
        tutte_weights(V, F, "paper", t=0.5)
    with pytest.raises(ValueError, match="t must be"):
        tutte_weights(V, F, "paper", t=1e-7)


def test_other_weights_rows_sum_to_one_and_cotan_warns(real_meshes):
    V, F = real_meshes["lilium.obj"]
    interior = validated_disk_mesh(V, F).interior
    for kind in ("mean_value", "uniform", "cotan"):
        W = tutte_weights(V, F, kind)
        assert np.allclose(np.asarray(W.sum(axis=1)).ravel()[interior], 1.0, atol=1e-13)
    assert tutte_weights(V, F, "mean_value").data.min() > 0
    Wc = tutte_weights(V, F, "cotan")
    assert Wc.data.min() < 0                                  # lilium has obtuse angles
    with pytest.warns(UserWarning, match=r"negative.*flipped"):
        UV = parameterize(V, F, weights="cotan")
    assert np.all(np.isfinite(UV))


def test_poincare_method_solves_system_20(real_meshes):
    V, F = real_meshes["bump-domain.obj"]
    UV = parameterize(V, F, boundary="square", method="poincare", weights="paper", t=1e-2)
    W = tutte_weights(V, F, "paper", t=1e-2)
    interior = validated_disk_mesh(V, F).interior
    res = UV[interior] - (W @ UV)[interior]                  # z_i - sum_j lambda_ij z_j
    assert np.abs(res).max() < 1e-13
    with pytest.raises(ValueError, match=r"sum to <= 1"):
        TutteSolver(V, F, weights=2.0 * W, method="poincare")


# --------------------------------------------------------------------------
# The solver

@pytest.mark.parametrize("weights", ["mean_value", "cotan"])
def test_solver_reproduces_the_known_klein_embedding(rng, weights):
    """A flat mesh inside the unit disk, its boundary put at its own positions read as
    Klein coordinates: weights with linear precision reproduce every vertex."""
    V, F = flat_disk(rng)
    mesh = validated_disk_mesh(V, F)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)      # cotan may be negative
        solver = TutteSolver(V, F, weights=weights)
    loop = solver.loop
    UV = solver.solve(convert(V[loop, :2], "klein", "poincare"))
    assert np.allclose(convert(UV, "poincare", "klein"), V[:, :2], atol=1e-13)
    # solve again, same factorization, new boundary: an affine image of the mesh
    A = np.array([[0.7, 0.2], [-0.1, 0.5]])
    b = np.array([0.05, -0.1])
    K = V[:, :2] @ A.T + b
    lu = solver.linear_solver
    UV2 = solver.solve(convert(K[loop], "klein", "poincare"))
    assert solver.linear_solver is lu
    assert np.allclose(convert(UV2, "poincare", "klein"), K, atol=1e-13)
    assert np.array_equal(UV2[mesh.loop], convert(K[loop], "klein", "poincare"))


def test_solver_new_weights_and_custom_matrix(rng):
    V, F = flat_disk(rng)
    solver = TutteSolver(V, F, weights="uniform")
    target = convert(V[solver.loop, :2], "klein", "poincare")
    err_uniform = np.abs(convert(solver.solve(target), "poincare", "klein") - V[:, :2]).max()
    assert err_uniform > 1e-3                                 # no linear precision
    W = tutte_weights(V, F, "mean_value")
    solver.set_weights(W * 3.0)                               # rows renormalized by klein
    assert np.allclose(convert(solver.solve(target), "poincare", "klein"), V[:, :2], atol=1e-13)
    with pytest.raises(ValueError, match="shape"):
        solver.set_weights(sp.identity(5))
    with pytest.raises(TypeError, match="weights must be"):
        solver.set_weights([1, 2])


def test_parameterize_matches_solver_and_circle_and_square_reuse(real_meshes):
    V, F = real_meshes["lilium.obj"]
    solver = TutteSolver(V, F, weights="paper", method="poincare")
    for b in ("circle", "square"):
        assert np.array_equal(solver.solve(b), parameterize(V, F, b, weights="paper", method="poincare"))


# --------------------------------------------------------------------------
# Quality

def test_hyperbolic_areas_and_flips(rng):
    from hyperbary.param.quality import signed_hyperbolic_areas

    U = rng.uniform(-0.6, 0.6, size=(50, 3, 2))
    A = signed_hyperbolic_areas(U)
    ref = hyperbolic_triangle_area(U[:, 0], U[:, 1], U[:, 2])
    K = convert(U, "poincare", "klein")                   # geodesic triangles are straight there
    d = K[:, 1] - K[:, 0]
    e = K[:, 2] - K[:, 0]
    orient = np.sign(d[:, 0] * e[:, 1] - d[:, 1] * e[:, 0])
    ok = np.abs(ref) > 1e-3
    assert np.allclose(np.abs(A[ok]), ref[ok], rtol=1e-10)
    assert np.array_equal(np.sign(A), orient)
    # the straight Poincare triangle can have the other orientation: not a valid flip test
    d, e = U[:, 1] - U[:, 0], U[:, 2] - U[:, 0]
    assert np.any(np.sign(d[:, 0] * e[:, 1] - d[:, 1] * e[:, 0]) != orient)


def test_quality_counts_flips_and_measures_distortion(rng):
    V, F = flat_disk(rng, n=400, jitter=0.0)
    UV = parameterize(V, F)
    q = parameterization_quality(V, F, UV, boundary="circle")
    assert q.flipped == 0 and q.degenerate == 0 and q.boundary_error < 1e-12
    assert q.conformal_distortion[0] >= 1.0
    assert q.area_distortion[0] > 0
    mirrored = UV * np.array([1.0, -1.0])                    # every triangle flipped
    assert parameterization_quality(V, F, mirrored).flipped == len(F)
    # a conformal map: the disk's own positions scaled (Poincare coordinates) -> distortion 1
    q2 = parameterization_quality(V, F, 0.5 * V[:, :2])
    assert q2.conformal_distortion[2] == pytest.approx(1.0, abs=1e-9)
    # boundary error against another target
    q3 = parameterization_quality(V, F, UV, boundary="circle", radius=2.5)
    assert q3.boundary_error == pytest.approx(0.5, abs=1e-12)
    lines = str(q)
    assert "flipped triangles    0" in lines and "conformal distortion" in lines
    with pytest.raises(ValueError, match="inside the unit disk"):
        parameterization_quality(V, F, 3 * UV)


# --------------------------------------------------------------------------
# Refusals

def _square_grid(k=4):
    i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
    V = np.column_stack([i.ravel(), j.ravel(), np.zeros(i.size)]).astype(float)
    idx = (k + 1) * i + j
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel()
    F = np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])
    return V, F


@pytest.mark.parametrize("name,message", [
    ("bunny.off", "closed"),
    ("cow.off", "closed"),
    ("beetle.off", r"11 boundary loops"),
])
def test_real_meshes_refused(meshes_dir, name, message):
    V, F = read_mesh(meshes_dir / name)
    with pytest.raises(ValueError, match=message):
        parameterize(V, F)
    with pytest.raises(ValueError, match=message):
        boundary_loop(F)


def test_refusals_topology():
    V, F = _square_grid()
    n = len(V)
    # several components
    V2 = np.concatenate([V, V + [10, 0, 0]])
    F2 = np.concatenate([F, F + n])
    with pytest.raises(ValueError, match="2 connected components"):
        parameterize(V2, F2)
    # non-manifold edge: a third face on an interior edge
    F3 = np.concatenate([F, [[F[0, 0], F[0, 2], n]]])          # the diagonal 0-6 is interior
    with pytest.raises(ValueError, match="non-manifold edge"):
        parameterize(np.concatenate([V, [[0, 0, 1.0]]]), F3)
    # non-manifold vertex: two squares sharing one corner
    V4 = np.concatenate([V, V + [4, 4, 0]])
    F4 = np.concatenate([F, np.where(F + n == n, len(V) - 1, F + n)])
    with pytest.raises(ValueError, match="non-manifold vertex"):
        parameterize(V4, F4)
    # inconsistent orientation
    F5 = F.copy()
    F5[0] = F5[0, ::-1]
    with pytest.raises(ValueError, match="not consistently oriented"):
        parameterize(V, F5)
    # several boundary loops: a hole
    hole = np.flatnonzero(np.isin(F, [12]).any(axis=1))
    with pytest.raises(ValueError, match="2 boundary loops"):
        parameterize(V, np.delete(F, hole, axis=0))
    # one boundary loop but not a disk: a torus grid with one face removed
    k = 6
    i, j = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    idx = k * i + j
    a, b, c, d = idx, np.roll(idx, -1, 0), np.roll(idx, -1, 1), np.roll(np.roll(idx, -1, 0), -1, 1)
    FT = np.concatenate([np.column_stack([a.ravel(), b.ravel(), d.ravel()]),
                         np.column_stack([a.ravel(), d.ravel(), c.ravel()])])[1:]
    u, v = 2 * np.pi * i.ravel() / k, 2 * np.pi * j.ravel() / k
    VT = np.column_stack([(2 + np.cos(v)) * np.cos(u), (2 + np.cos(v)) * np.sin(u), np.sin(v)])
    with pytest.raises(ValueError, match=r"Euler characteristic -1 \(genus 1\)"):
        parameterize(VT, FT)


def test_refusals_arrays():
    V, F = _square_grid()
    F_rep = F.copy()
    F_rep[3, 2] = F_rep[3, 0]
    with pytest.raises(ValueError, match=r"1 face\(s\) with a repeated vertex index \(first: face 3"):
        parameterize(V, F_rep)
    F_out = F.copy()
    F_out[5, 1] = len(V) + 7
    with pytest.raises(ValueError, match=r"out of range.*found 0\.\.32"):
        parameterize(V, F_out)
    F_neg = F.copy()
    F_neg[0, 0] = -1
    with pytest.raises(ValueError, match="out of range"):
        parameterize(V, F_neg)
    V_nan = V.copy()
    V_nan[[4, 9], 1] = np.nan
    with pytest.raises(ValueError, match=r"2 vertex\(es\) with NaN.*first: vertex 4"):
        parameterize(V_nan, F)
    with pytest.raises(TypeError, match="integer"):
        parameterize(V, F.astype(float))
    with pytest.raises(ValueError, match=r"shape \(m, 3\)"):
        parameterize(V, F[:, :2])
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        parameterize(V[:, :1], F)
    V_deg = V.copy()
    V_deg[6] = V_deg[5]                                        # a zero-area face
    with pytest.raises(ValueError, match="degenerate"):
        parameterize(V_deg, F)


def test_unreferenced_vertices_are_ignored_and_reported(rng):
    V, F = flat_disk(rng, n=200)
    extra = np.array([[5.0, 5.0, 5.0], [6.0, 6.0, 6.0]])
    V2 = np.concatenate([V[:10], extra, V[10:]])
    F2 = np.where(F >= 10, F + 2, F)
    mesh = validated_disk_mesh(V2, F2)
    assert mesh.unreferenced.tolist() == [10, 11]
    with pytest.warns(UserWarning, match="2 unreferenced"):
        UV2 = parameterize(V2, F2)
    UV = parameterize(V, F)
    assert np.all(np.isnan(UV2[10:12]))
    assert np.allclose(np.delete(UV2, [10, 11], axis=0), UV, atol=1e-14)
    assert parameterization_quality(V2, F2, UV2).flipped == 0


# --------------------------------------------------------------------------
# Files and CLI

def test_read_formats_and_obj_roundtrip(tmp_path):
    import trimesh

    V, F = disk_surface(100)
    tm = trimesh.Trimesh(V, F, process=False)
    for ext in ("ply", "stl", "off"):
        p = tmp_path / f"m.{ext}"
        tm.export(p)
        V2, F2 = read_mesh(p)
        assert len(F2) == len(F)
        assert np.allclose(np.sort(V2[F2].reshape(-1, 3), axis=0), np.sort(V[F].reshape(-1, 3), axis=0))
        assert len(boundary_loop(F2)) == len(boundary_loop(F))
    # OBJ with a quad, negative indices and texture/normal references
    p = tmp_path / "q.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nvt 0 0\nf 1/1 2/1 3/1 4/1\nf -4 -1 -3\n")
    V3, F3 = read_mesh(p)
    assert F3.tolist() == [[0, 1, 2], [0, 2, 3], [1, 4, 2]]
    UV = parameterize(V3, F3)
    out = write_obj(tmp_path / "o.obj", V3, F3, UV)
    text = out.read_text()
    assert text.count("\nvt ") == 5 and "f 1/1 2/2 3/3" in text
    V4, F4 = read_mesh(out)
    assert np.array_equal(V4, V3) and np.array_equal(F4, F3)
    with pytest.raises(ValueError, match="must end in"):
        read_mesh(tmp_path / "x.txt") if (tmp_path / "x.txt").write_text("") is not None else None
    with pytest.raises(FileNotFoundError):
        read_mesh(tmp_path / "missing.obj")


def test_cli_param(meshes_dir, tmp_path):
    from click.testing import CliRunner

    from hyperbary.cli import cli

    runner = CliRunner()
    out = tmp_path / "lil.obj"
    res = runner.invoke(cli, ["param", str(meshes_dir / "lilium.obj"), "--boundary", "square",
                              "-o", str(out), "--png", str(tmp_path / "lil.png")])
    assert res.exit_code == 0, res.output
    assert "flipped triangles    0" in res.output
    V, F = read_mesh(meshes_dir / "lilium.obj")
    assert out.read_text().count("\nvt ") == len(V)
    V2, F2 = read_mesh(out)
    assert np.array_equal(V2, V) and np.array_equal(F2, F)
    from PIL import Image

    for name in ("lil.png", "lil-surface.png"):
        img = Image.open(tmp_path / name)
        assert img.size[0] > 300 and len(np.unique(np.asarray(img.convert("RGB")).reshape(-1, 3), axis=0)) > 50
    res = runner.invoke(cli, ["param", str(meshes_dir / "bunny.off"), "-o", str(tmp_path / "b.obj")])
    assert res.exit_code == 2 and "closed" in res.output and "Traceback" not in res.output
    res = runner.invoke(cli, ["param", str(meshes_dir / "lilium.obj"), "-o", str(meshes_dir / "lilium.obj")])
    assert res.exit_code == 2 and "refusing to overwrite" in res.output
    res = runner.invoke(cli, ["param", "--vertices", "400", "--method", "poincare", "--weights", "paper",
                              "-o", str(tmp_path / "s.obj")])
    assert res.exit_code == 0 and (tmp_path / "s.obj").exists()


def test_disk_surface_is_a_curved_disk():
    V, F = disk_surface(500)
    mesh = validated_disk_mesh(V, F)
    assert len(mesh.unreferenced) == 0
    assert np.ptp(V[:, 2]) > 0.5                             # real shape, not flat
    # counterclockwise seen from above, boundary loop counterclockwise
    P = V[F]
    cz = (P[:, 1, 0] - P[:, 0, 0]) * (P[:, 2, 1] - P[:, 0, 1]) - (P[:, 1, 1] - P[:, 0, 1]) * (P[:, 2, 0] - P[:, 0, 0])
    assert np.all(cz > 0)
    L = V[mesh.loop, :2]
    assert np.sum(L[:, 0] * np.roll(L[:, 1], -1) - np.roll(L[:, 0], -1) * L[:, 1]) > 0


# --------------------------------------------------------------------------
# Linear solvers (issue 6): optional PARDISO and AMG agree with SuperLU

OPTIONAL_SOLVERS = ["pardiso", "amg"]


def _need(solver):
    from hyperbary.param import available_solvers

    if solver not in available_solvers():
        pytest.skip(f"{solver} is not installed (pip install 'hyperbary[solvers]')")


@pytest.mark.parametrize("solver", OPTIONAL_SOLVERS)
@pytest.mark.parametrize("name", REAL)
@pytest.mark.parametrize("boundary", ["circle", "square"])
def test_optional_solvers_agree_with_superlu_and_keep_the_embedding(real_meshes, solver, name, boundary):
    _need(solver)
    V, F = real_meshes[name]
    ref = parameterize(V, F, boundary=boundary, solver="superlu")
    UV = parameterize(V, F, boundary=boundary, solver=solver)
    assert np.abs(UV - ref).max() < 1e-10
    q = parameterization_quality(V, F, UV, boundary=boundary)
    assert q.flipped == 0 and q.degenerate == 0
    loop = boundary_loop(F)
    assert np.array_equal(UV[loop], boundary_positions(V, F, boundary))   # boundary exact


@pytest.mark.parametrize("solver", OPTIONAL_SOLVERS)
def test_optional_solvers_on_the_paper_system(real_meshes, solver):
    _need(solver)
    V, F = real_meshes["lilium.obj"]
    kw = dict(boundary="square", method="poincare", weights="paper", t=1e-2)
    assert np.abs(parameterize(V, F, solver=solver, **kw) - parameterize(V, F, solver="superlu", **kw)).max() < 1e-10


def test_auto_solver_and_the_scipy_path_without_optional_solvers(monkeypatch, rng):
    import hyperbary.linalg as param

    V, F = disk_surface(400)
    assert "superlu" in param.available_solvers()
    assert TutteSolver(V, F).solver == "superlu"              # small: SuperLU
    monkeypatch.setattr(param, "AUTO_PARDISO_MIN_INTERIOR", 0)
    big = "pardiso" if "pardiso" in param.available_solvers() else "superlu"
    assert TutteSolver(V, F).solver == big
    # as if neither pypardiso nor pyamg were installed
    monkeypatch.setattr(param, "solver_installed", lambda name: False)
    assert param.available_solvers() == ("superlu",)
    solver = TutteSolver(V, F)
    assert solver.solver == "superlu"
    assert parameterization_quality(V, F, solver.solve("square")).flipped == 0
    for name in OPTIONAL_SOLVERS:
        with pytest.raises(ValueError, match=rf"solver='{name}' is not installed"):
            parameterize(V, F, solver=name)
    with pytest.raises(ValueError, match="solver"):
        parameterize(V, F, solver="cholmod")


def test_a_failed_solve_raises_instead_of_returning_garbage(monkeypatch):
    V, F = disk_surface(400)
    solver = TutteSolver(V, F, solver="superlu")
    good = solver.linear_solver.solve
    monkeypatch.setattr(solver.linear_solver, "solve", lambda b, x0=None: 1.01 * good(b))
    with pytest.raises(RuntimeError, match="failed its check"):
        solver.solve("circle")


def test_amg_non_convergence_is_an_error_and_warm_start(monkeypatch):
    _need("amg")
    import hyperbary.linalg as param

    V, F = disk_surface(2000)
    solver = TutteSolver(V, F, solver="amg")
    UV = solver.solve("circle")
    first = list(solver.linear_solver.iterations)
    assert all(0 < k < 40 for k in first)
    UV2 = solver.solve("circle")                              # warm start from the last solution
    assert max(solver.linear_solver.iterations) < min(first) and np.abs(UV2 - UV).max() < 1e-10
    monkeypatch.setattr(param, "PARAM_ITER_MAXITER", 1)
    with pytest.raises(RuntimeError, match="not converged"):
        TutteSolver(V, F, solver="amg").solve("square")


def test_solver_from_checked_mesh_and_weights_attribute(rng):
    V, F = disk_surface(400)
    mesh = validated_disk_mesh(V, F)
    a = TutteSolver.from_mesh(mesh, weights="paper", method="poincare")
    b = TutteSolver(V, F, weights="paper", method="poincare")
    assert np.array_equal(a.solve("square"), b.solve("square"))
    assert np.allclose(a.W.toarray(), tutte_weights(V, F, "paper").toarray(), rtol=0, atol=1e-15)
    with pytest.raises(TypeError, match="DiskMesh"):
        TutteSolver.from_mesh((V, F))


def test_cli_param_solver_option_and_folder(data_dir, tmp_path):
    from click.testing import CliRunner

    from hyperbary.cli import cli

    runner = CliRunner()
    res = runner.invoke(cli, ["param", str(data_dir / "lilium.obj"), "--solver", "superlu",
                              "-o", str(tmp_path / "l.obj")])
    assert res.exit_code == 0 and "flipped triangles    0" in res.output
    res = runner.invoke(cli, ["param", str(data_dir), "-o", str(tmp_path / "x.obj")])
    assert res.exit_code == 2 and "param-batch" in res.output


def test_compiled_weights_and_system_equal_numpy(monkeypatch):
    """The compiled mean value weights and the direct CSR assembly (numba) against
    the NumPy statement, on a shuffled mesh (no locality in the indices)."""
    pytest.importorskip("numba")
    monkeypatch.setattr("hyperbary._tolerances.PARAM_COMPILED_MIN_FACES", 0)
    import scipy.sparse as sp

    from hyperbary import use_backend
    from hyperbary.mesh import validated_disk_mesh
    from hyperbary.param import TutteSolver
    from hyperbary.param.weights import weight_entries

    rng = np.random.default_rng(5)
    V, F = disk_surface(2000)
    perm = rng.permutation(len(V))
    Vs = np.empty_like(V)
    Vs[perm] = V
    V, F = Vs * 1e150, perm[F][rng.permutation(len(F))]      # huge coordinates: the unit frame
    V = np.insert(V, [7, 700, len(V)], 1e150, axis=0)         # three vertices no face uses
    F = F + (F >= 7) + (F >= 700)
    mats = {}
    for backend in ("numba", "numpy"):
        with use_backend(backend):
            mesh = validated_disk_mesh(V, F)
            i, j, w = weight_entries(mesh, "mean_value", 1e-3)
            mats[backend] = sp.csr_matrix((w, (i, j)), shape=(mesh.n, mesh.n))
            s = TutteSolver(V, F, solver="superlu")
            mats[backend + "_M"], mats[backend + "_B"] = s._M, s._W_IB
            mats[backend + "_UV"] = s.solve("circle")
    assert abs(mats["numba"] - mats["numpy"]).max() < 1e-14
    assert np.all(mats["numba"].data > 0)
    for key in ("_M", "_B"):
        A, B = mats["numba" + key], mats["numpy" + key]
        assert A.has_sorted_indices and A.shape == B.shape
        assert np.array_equal(A.indptr, B.indptr) and np.array_equal(A.indices, B.indices)
        assert np.abs(A.data - B.data).max() < 1e-14
    unused = np.isnan(mats["numpy_UV"][:, 0])
    assert np.flatnonzero(unused).tolist() == [7, 701, len(V) - 1]
    assert np.array_equal(np.isnan(mats["numba_UV"]), np.isnan(mats["numpy_UV"]))
    assert np.abs(mats["numba_UV"][~unused] - mats["numpy_UV"][~unused]).max() < 1e-12


def _shuffled_disk(n, seed):
    rng = np.random.default_rng(seed)
    V, F = disk_surface(n)
    perm = rng.permutation(len(V))
    Vs = np.empty_like(V)
    Vs[perm] = V
    return Vs, perm[F][rng.permutation(len(F))]


def test_compiled_mean_value_system_is_the_assembly_of_its_entries(monkeypatch):
    """The mean value weights compiled straight into the Tutte system (what TutteSolver
    uses) are, to the bit, what the compiled CSR assembly makes of the system's entries
    (system_entries, its inverse: weight_entries' compiled path); those weights and the
    solver's W equal the NumPy statement's."""
    pytest.importorskip("numba")
    monkeypatch.setattr("hyperbary._tolerances.PARAM_COMPILED_MIN_FACES", 0)
    from hyperbary import use_backend
    from hyperbary.mesh import validated_disk_mesh
    from hyperbary.param import TutteSolver, tutte_weights
    from hyperbary.param import tutte as tutte_module
    from hyperbary.param.weights import mean_value_system, system_entries, weight_entries

    for n, seed in ((40, 1), (3000, 2)):
        V, F = _shuffled_disk(n, seed)
        V = V * 1e-140                                        # tiny coordinates: the unit frame
        mesh = validated_disk_mesh(V, F)
        *csr, negative = mean_value_system(mesh)
        M1, B1 = tutte_module._csr_system(mesh, *csr)
        i, j, w = system_entries(mesh, *csr)
        assert negative == 0 and np.all(w > 0)
        assert np.array_equal((i, j, w), weight_entries(mesh, "mean_value", 1e-3))
        rng = np.random.default_rng(seed)
        order = rng.permutation(len(i))                       # the assembly must not lean on the order
        M0, B0 = tutte_module._tutte_system(mesh, i[order], j[order], w[order])
        for A, B in ((M0, M1), (B0, B1)):
            assert A.shape == B.shape and B.has_sorted_indices
            for part in ("indptr", "indices", "data"):
                assert np.array_equal(getattr(A, part), getattr(B, part)), part
        s = TutteSolver(mesh, None, solver="superlu")
        assert s._entries is None
        with use_backend("numpy"):
            W = tutte_weights(V, F, "mean_value")
        assert abs(s.W - W).max() < 1e-14 and s.W.nnz == W.nnz
        assert np.allclose(np.asarray(s.W.sum(axis=1)).ravel()[mesh.interior], 1.0, rtol=0, atol=1e-14)


@pytest.mark.parametrize("method", ["klein", "poincare"])
def test_compiled_solve_places_the_same_bits(monkeypatch, method):
    """TutteSolver.solve's compiled right-hand side, check and placing give the NumPy
    path's UV to the bit (same system, same solver); a solution off the disk and one
    that fails the residual check raise as there."""
    pytest.importorskip("numba")
    monkeypatch.setattr("hyperbary._tolerances.PARAM_COMPILED_MIN_FACES", 0)
    from hyperbary._backends import mesh_kernels
    from hyperbary.param import TutteSolver

    V, F = _shuffled_disk(2500, 3)
    s = TutteSolver(V, F, method=method, solver="superlu")
    compiled = s.solve("square", radius=3.0)
    with monkeypatch.context() as m:
        m.setattr(mesh_kernels, "active", lambda faces: None)
        reference = s.solve("square", radius=3.0)
    assert np.array_equal(compiled, reference, equal_nan=True)
    assert np.isfinite(compiled).all()

    import scipy.sparse as sp

    class Scaled:                              # x = factor * rhs: exact for M = I where factor = 1
        def __init__(self, factor):
            self.factor = factor

        def solve(self, b, x0=None):
            return b * self.factor

    k, L = s._W_IB.shape
    s._M = sp.identity(k, format="csr")
    s._W_IB = sp.csr_matrix((np.full(k, 2.0), (np.arange(k), np.zeros(k, dtype=int))), shape=(k, L))
    s.linear_solver = Scaled(1.0)              # every interior point at twice the first boundary point's
    with pytest.raises(ValueError, match="left the disk"):
        s.solve("circle", radius=3.0)
    s.linear_solver = Scaled(1.1)
    with pytest.raises(RuntimeError, match="failed its check"):
        s.solve("circle", radius=3.0)


def test_compiled_weights_refuse_degenerate_faces_as_numpy(monkeypatch):
    pytest.importorskip("numba")
    monkeypatch.setattr("hyperbary._tolerances.PARAM_COMPILED_MIN_FACES", 0)
    from hyperbary import use_backend
    from hyperbary.param import tutte_weights

    V, F = disk_surface(200)
    V = V.copy()
    V[F[3, 2]] = 0.5 * (V[F[3, 0]] + V[F[3, 1]])             # face 3 collapses onto an edge
    V[F[3, 2]] = V[F[3, 0]]                                  # exactly: a zero cross product
    from hyperbary.param import TutteSolver

    from hyperbary._backends import mesh_kernels

    calls = []
    real = mesh_kernels.compiled

    class Counted:
        """The compiled kernels, counting the mean value systems asked of them."""

        def __init__(self, k):
            self.k = k

        def __getattr__(self, name):
            return getattr(self.k, name)

        def mean_value_system(self, *args):
            calls.append(1)
            return self.k.mean_value_system(*args)

    monkeypatch.setattr(mesh_kernels, "compiled", lambda: Counted(real()))
    msgs = []
    for backend in ("numba", "numpy"):
        for make in (lambda: tutte_weights(V, F, "mean_value"), lambda: TutteSolver(V, F)):  # entries, system
            calls.clear()
            with use_backend(backend), pytest.raises(ValueError, match="degenerate") as info:
                make()
            msgs.append(str(info.value))
            # the compiled system refuses the face once; the NumPy statements then name it
            assert len(calls) == (1 if backend == "numba" else 0), (backend, len(calls))
    assert len(set(msgs)) == 1
