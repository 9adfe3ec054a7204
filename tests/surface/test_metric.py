"""hyperbary.surface.metric: the discrete conformal hyperbolic metric."""

from pathlib import Path

import numpy as np
import pytest

import hyperbary as hb

from hyperbary.surface import metric as M
from hyperbary.surface.metric import hyperbolic_metric, hyperbolic_triangle_angles
from hyperbary.surface.examples import disk_with_holes

trimesh = pytest.importorskip("trimesh")

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"
SHARED_MESHES = ROOT.parent / "shared" / "data" / "meshes"


def load(name):
    for folder in (DATA, SHARED_MESHES):
        if (folder / name).is_file():
            m = trimesh.load(folder / name, process=False)
            return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)
    pytest.skip(f"needs ../shared/data/meshes/{name} (not in a clone)")


def plate_with_holes(nx=10, ny=6, nz=2, holes=((2, 2, 2, 2), (6, 2, 2, 2))):
    """Boundary of a voxel plate with two square holes: a closed genus-2 surface
    (test-local; surface/examples.py will have the project's genus_surface)."""
    occ = np.ones((nx, ny, nz), dtype=bool)
    for x0, y0, wx, wy in holes:
        occ[x0:x0 + wx, y0:y0 + wy, :] = False
    diff = [np.diff(np.pad(occ, 1).astype(np.int8), axis=a) for a in range(3)]
    quads = []
    for axis in range(3):
        u, v = (axis + 1) % 3, (axis + 2) % 3
        for sign in (1, -1):
            for p in np.argwhere(diff[axis] == sign):
                base = p - 1
                base[axis] += 1
                c = np.array([base] * 4, dtype=np.float64)
                c[1, u] += 1
                c[2, u] += 1
                c[2, v] += 1
                c[3, v] += 1
                quads.append(c[::-1] if sign == 1 else c)
    Q = np.array(quads)
    tris = np.concatenate([Q[:, [0, 1, 2]], Q[:, [0, 2, 3]]]).reshape(-1, 3)
    m = trimesh.Trimesh(tris, np.arange(len(tris)).reshape(-1, 3), process=True)
    V, F = trimesh.remesh.subdivide(m.vertices, m.faces)
    return np.asarray(V), np.asarray(F, dtype=np.int64)


def euler_characteristic(F):
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    return len(np.unique(F)) - len(np.unique(e, axis=0)) + len(F)


def angle_sums(res):
    n = len(res.is_boundary)
    return np.bincount(res.faces.ravel(), weights=res.angles.ravel(), minlength=n)


def check_solution(res, F, atol=1e-10, delaunay=None):
    """Angle sums, Gauss-Bonnet, finiteness, validity and (on a flipped
    triangulation, or with ``delaunay=True``) the Delaunay condition."""
    assert res.converged
    assert res.angle_error <= atol
    used = np.zeros(len(res.is_boundary), dtype=bool)
    used[F.ravel()] = True
    target = np.where(res.is_boundary, np.pi, 2 * np.pi)
    np.testing.assert_allclose(angle_sums(res)[used], target[used], rtol=0, atol=atol)
    assert np.isfinite(res.log_scale[used]).all()
    assert ((res.angles > 0) & (res.angles < np.pi)).all()
    chi = euler_characteristic(F)
    area = (np.pi - res.angles.sum(axis=1)).sum()
    assert abs(area + 2 * np.pi * chi) <= 1e-8 * 2 * np.pi * abs(chi)
    # The lengths are those of the conformal factors on the final triangulation
    # (same unordered edges as F's vertex set) and reproduce the angles.
    np.testing.assert_allclose(hyperbolic_triangle_angles(res.lengths), res.angles, rtol=0, atol=1e-12)
    if res.flips > 0 if delaunay is None else delaunay:
        check_delaunay(res)


def check_on_F(res, F):
    """The default (flips="auto") needed no flip: the metric lives on F itself."""
    assert res.flips == 0
    np.testing.assert_array_equal(res.faces, F)
    assert not any(h.get("plain") for h in res.history)     # no plain run was given up


def check_delaunay(res, tol=1e-8):
    twin = M._twins(res.faces, len(res.is_boundary))
    a = res.angles
    beta = (0.5 * (np.pi + a - a[:, [1, 2, 0]] - a[:, [2, 0, 1]])).ravel()
    h = np.flatnonzero(twin >= 0)
    bad = beta[h] + beta[twin[h]] > np.pi + tol
    assert not bad.any(), f"{bad.sum()} interior edges are not Delaunay"


# --- the triangle -------------------------------------------------------------------

def law_of_cosines_angles(l):
    a, b, c = l
    ch = np.cosh
    return np.array([np.arccos((ch(b) * ch(c) - ch(a)) / (np.sinh(b) * np.sinh(c))),
                     np.arccos((ch(c) * ch(a) - ch(b)) / (np.sinh(c) * np.sinh(a))),
                     np.arccos((ch(a) * ch(b) - ch(c)) / (np.sinh(a) * np.sinh(b)))])


def test_triangle_angles_match_law_of_cosines():
    rng = np.random.default_rng(1)
    for _ in range(200):
        l = rng.uniform(0.05, 3.0, 3)
        if 2 * l.max() >= l.sum() * 0.999:
            continue
        np.testing.assert_allclose(hyperbolic_triangle_angles(l), law_of_cosines_angles(l), rtol=0, atol=1e-9)


def test_triangle_angles_equilateral_and_extremes():
    for side in (1e-6, 0.3, 2.0, 30.0, 300.0, 1000.0):
        # cos(alpha) = cosh(l) / (1 + cosh(l)), i.e. tan^2(alpha/2) = 1 / (1 + 2 cosh l).
        expect = 2 * np.arctan(np.exp(-0.5 * np.logaddexp(0.0, np.log(2.0) + np.logaddexp(side, -side) - np.log(2.0))))
        np.testing.assert_allclose(hyperbolic_triangle_angles([side] * 3), [expect] * 3, rtol=1e-12)
    # Tiny triangles are Euclidean: 3-4-5 has a right angle.
    a = hyperbolic_triangle_angles(1e-9 * np.array([3.0, 4.0, 5.0]))
    np.testing.assert_allclose(a, [np.arctan2(3, 4), np.arctan2(4, 3), np.pi / 2], atol=1e-12)


def test_triangle_angles_degenerate_convention():
    np.testing.assert_array_equal(hyperbolic_triangle_angles([3.0, 1.0, 1.0]), [np.pi, 0.0, 0.0])
    np.testing.assert_array_equal(hyperbolic_triangle_angles([1.0, 1.0, 2.0]), [0.0, 0.0, np.pi])
    out = hyperbolic_triangle_angles(np.array([[1.0, 1.0, 1.0], [1.0, 5.0, 1.0]]))
    np.testing.assert_array_equal(out[1], [0.0, np.pi, 0.0])
    with pytest.raises(ValueError, match="lengths must have shape"):
        hyperbolic_triangle_angles([1.0, 2.0])
    with pytest.raises(ValueError, match="finite and positive"):
        hyperbolic_triangle_angles([1.0, 0.0, 1.0])


def test_lobachevsky_function_against_quadrature():
    from scipy.integrate import quad
    x = np.array([-2.5, -0.4, 1e-8, 0.3, 1.0, np.pi / 2, 2.0, 3.0, 7.0])
    ref = []
    for xx in x:
        lo, hi = sorted((0.0, xx))
        pts = [k * np.pi for k in range(-3, 4) if lo < k * np.pi < hi]
        val = quad(lambda t: -np.log(abs(2 * np.sin(t))), lo, hi, points=pts or None, limit=200)[0]
        ref.append(val if xx > 0 else -val)
    np.testing.assert_allclose(M._lobachevsky(x), ref, rtol=0, atol=1e-10)
    out = np.empty_like(x)
    M._lobachevsky_numpy(x, M._CL2, out)
    np.testing.assert_allclose(out, M._lobachevsky(x), rtol=0, atol=1e-15)


# --- energy, gradient, Hessian ------------------------------------------------------

def small_problem(seed=0, spread=0.3):
    V, F = disk_with_holes(radius=0.05, h=0.15, ring_points=10)
    Va, Fa, lam, _ = M._check_input(V, F)
    n = len(Va)
    twin = M._twins(Fa, n)
    bd = np.zeros(n, dtype=bool)
    h = np.flatnonzero(twin < 0)
    bd[Fa[:, [1, 2, 0]].ravel()[h]] = True
    tri = M._Triangulation(Fa.copy(), lam, twin, n, bd)
    theta = np.where(bd, np.pi, 2 * np.pi)
    rng = np.random.default_rng(seed)
    u = 2.5 + spread * rng.standard_normal(n)
    return tri, theta, u, n, rng


def test_gradient_is_the_derivative_of_the_energy():
    tri, theta, u, n, rng = small_problem()
    _, x, ang, deg = tri.geometry(u)
    assert not deg.any()
    g = M._gradient(tri, ang, theta, n)
    for _ in range(3):
        d = rng.standard_normal(n)
        eps = 1e-5
        fd = (M._energy_terms(tri, u + eps * d, theta)[0] - M._energy_terms(tri, u - eps * d, theta)[0]) / (2 * eps)
        assert abs(fd - g @ d) <= 1e-6 * (1 + abs(g @ d))


def test_hessian_is_the_derivative_of_the_gradient_and_positive_definite():
    tri, theta, u, n, rng = small_problem(seed=1)
    _, x, ang, deg = tri.geometry(u)
    H = M._hessian(tri, x, ang, deg, n)
    np.testing.assert_allclose((H - H.T).toarray(), 0, atol=1e-14)
    for _ in range(3):
        d = rng.standard_normal(n)
        eps = 1e-6
        gp = M._gradient(tri, tri.geometry(u + eps * d)[2], theta, n)
        gm = M._gradient(tri, tri.geometry(u - eps * d)[2], theta, n)
        np.testing.assert_allclose((gp - gm) / (2 * eps), H @ d, rtol=0, atol=1e-7 * np.abs(H @ d).max())
    assert np.linalg.eigvalsh(H.toarray()).min() > 0


def test_energy_is_convex_extension_across_degenerate_triangles():
    # Push one vertex far out: its triangles degenerate; the energy stays C^1.
    tri, theta, u, n, rng = small_problem(seed=2, spread=0.0)
    v = tri.faces[0, 0]
    d = np.zeros(n)
    d[v] = 1.0
    ts = np.linspace(-8, 8, 161)
    e = np.array([M._energy_terms(tri, u + t * d, theta)[0] for t in ts])
    assert any(tri.geometry(u + t * d)[3].any() for t in (ts[0], ts[-1]))
    # Convex: second differences >= 0; C^1: derivative equals -(angle sum) + target.
    assert (np.diff(e, 2) >= -1e-9).all()
    for t in (-7.0, 7.0):
        eps = 1e-5
        fd = (M._energy_terms(tri, u + (t + eps) * d, theta)[0]
              - M._energy_terms(tri, u + (t - eps) * d, theta)[0]) / (2 * eps)
        g = M._gradient(tri, tri.geometry(u + t * d)[2], theta, n)
        assert abs(fd - g[v]) <= 1e-6


# --- flips --------------------------------------------------------------------------

def hyperboloid_point(r, t):
    return np.array([np.sinh(r) * np.cos(t), np.sinh(r) * np.sin(t), np.cosh(r)])


def hdist(p, q):
    return np.arccosh(max(1.0, p[2] * q[2] - p[0] * q[0] - p[1] * q[1]))


def log_len(p, q):
    return 2 * np.log(np.sinh(hdist(p, q) / 2))


def cyclic_octagon(seed):
    """Eight points on a hyperbolic circle, zigzag triangulated (every vertex
    of the two middle diagonals' quads in three faces)."""
    rng = np.random.default_rng(seed)
    R = rng.uniform(0.3, 2.5)
    P = [hyperboloid_point(R, t) for t in np.sort(rng.uniform(0, 2 * np.pi, 8))]
    F = np.array([[0, 1, 7], [1, 2, 7], [7, 2, 6], [2, 3, 6], [6, 3, 5], [3, 4, 5]], dtype=np.int64)
    lam = np.array([[log_len(P[f[(k + 1) % 3]], P[f[(k + 2) % 3]]) for k in range(3)] for f in F])
    n = 8
    bd = np.ones(n, dtype=bool)
    return P, M._Triangulation(F.copy(), lam, M._twins(F, n), n, bd)


@pytest.mark.parametrize("seed", range(5))
def test_ptolemy_flip_of_a_cyclic_quad_is_the_other_diagonal(seed):
    P, tri = cyclic_octagon(seed)
    # Edge 2-7 between faces (1, 2, 7) (corner 0 is 1, opposite 2-7) and (7, 2, 6).
    h = 3 * 1 + 0
    assert tri.twin[h] >= 0
    # A cyclic quad sits exactly on the Delaunay boundary; the flip is forced.
    assert flip_one(tri, h, np.zeros(8))[0] == 1
    f = 1
    assert sorted(tri.faces[f].tolist()) == [1, 2, 6] or sorted(tri.faces[f].tolist()) == [1, 6, 7]
    # Every stored log-length, the new one included, is the distance in H^2.
    for face, lam in zip(tri.faces, tri.lam):
        for k in range(3):
            assert abs(lam[k] - log_len(P[face[(k + 1) % 3]], P[face[(k + 2) % 3]])) <= 1e-12 * max(1, abs(lam[k]))
    # The twins are consistent again.
    np.testing.assert_array_equal(tri.twin, M._twins(tri.faces, 8))


def flip_one(tri, h, u):
    queue = np.zeros(len(tri.twin), dtype=np.int64)
    queue[0] = h
    inq = np.zeros(len(tri.twin), dtype=np.bool_)
    inq[h] = True
    # tol = -1 forces the flip; max_flips = 1 stops the kernel after it.
    return M._delaunay_kernel(tri.faces, tri.lam, tri.twin, u, tri.degree, tri.boundary, queue, inq, 1, -1.0, 1)


def delaunay_excess(tri, u, h):
    ang = tri.geometry(u)[2]
    beta = (0.5 * (np.pi + ang - ang[:, [1, 2, 0]] - ang[:, [2, 0, 1]])).ravel()
    return beta[h] + beta[tri.twin[h]] - np.pi


def on_delaunay_locus(tri, seed, h=3, moved=6):
    """Random scale factors, then u[moved] adjusted until the edge h is on the
    Delaunay boundary b_k + b_l = pi (where the flow flips it)."""
    from scipy.optimize import brentq
    u = np.random.default_rng(seed).normal(0, 0.5, 8)
    d = np.zeros(8)
    d[moved] = 1.0
    t = brentq(lambda t: delaunay_excess(tri, u + t * d, h), -6, 6, xtol=1e-15, rtol=1e-15)
    return u + t * d


@pytest.mark.parametrize("seed", range(3))
def test_flip_on_the_delaunay_boundary_keeps_energy_and_metric(seed):
    P, tri = cyclic_octagon(seed)
    u = on_delaunay_locus(tri, seed)
    theta = np.full(8, np.pi)
    e0 = M._energy_terms(tri, u, theta)[0]
    # Lay out the quad (1, 2, 7) + (7, 2, 6) around the edge 2-7 in H^2 and
    # measure the other diagonal 1-6.
    lt = tri.log_lengths(u)
    length = 2 * np.arcsinh(np.exp(0.5 * lt))
    a1 = hyperbolic_triangle_angles(length[1])          # face (1, 2, 7): corner 1 is vertex 2
    a2 = hyperbolic_triangle_angles(length[2])          # face (7, 2, 6): corner 1 is vertex 2
    p1 = hyperboloid_point(length[1, 0 + 2], a1[1])     # |2-1| is opposite vertex 7 (corner 2)
    p6 = hyperboloid_point(length[2, 0], -a2[1])        # |2-6| is opposite vertex 7 (corner 0)
    geometric = hdist(p1, p6)
    assert flip_one(tri, 3, u)[0] == 1
    f = [r for r in range(len(tri.faces)) if sorted(tri.faces[r].tolist()) == [1, 2, 6]][0]
    k = [c for c in range(3) if tri.faces[f, c] == 2][0]      # edge 1-6 is opposite vertex 2
    flipped = 2 * np.arcsinh(np.exp(0.5 * tri.log_lengths(u)[f, k]))
    assert abs(flipped - geometric) <= 1e-12
    assert abs(M._energy_terms(tri, u, theta)[0] - e0) <= 1e-12 * (1 + abs(e0))


def test_flip_refusals_keep_the_triangulation_valid():
    # A boundary vertex in two faces must not be left in one: vertex 0 of the octagon.
    P, tri = cyclic_octagon(0)
    h = 3 * 0 + 0                    # edge 1-7 of face (0, 1, 7): boundary? no, interior (face 1)
    assert tri.twin[h] >= 0
    faces0 = tri.faces.copy()
    queue = np.array([h] + [0] * (len(tri.twin) - 1), dtype=np.int64)
    inq = np.zeros(len(tri.twin), dtype=np.bool_)
    inq[h] = True
    flips, refused = M._delaunay_kernel(tri.faces, tri.lam, tri.twin, np.zeros(8), tri.degree, tri.boundary,
                                        queue, inq, 1, -1.0, 10)
    # Vertex 1 is in two faces: flipping 1-7 would leave it in one.
    assert (flips, refused) == (0, 1)
    np.testing.assert_array_equal(tri.faces, faces0)


def _needs_numba():
    from hyperbary._backends import numba_module

    if numba_module() is None:
        pytest.skip("numba absent: only the NumPy path exists")


def test_numpy_flip_kernel_matches_compiled():
    _needs_numba()
    tri, theta, u, n, rng = small_problem(seed=3, spread=1.5)
    a, b = tri.copy(), tri.copy()
    with hb.use_backend("numba"):
        na = a.make_delaunay(u)
    with hb.use_backend("numpy"):                 # the Python statement of the flip loop
        nb = b.make_delaunay(u)
    assert na == nb > 0
    np.testing.assert_array_equal(a.faces, b.faces)
    np.testing.assert_array_equal(a.lam, b.lam)


def test_numpy_geometry_and_energy_match_compiled():
    _needs_numba()
    tri, theta, u, n, rng = small_problem(seed=4, spread=2.0)
    with hb.use_backend("numba"):
        fast = tri.geometry(u)
        e_fast = M._energy_terms(tri, u, theta, fast)
    assert fast[3].any()                       # some degenerate triangles too
    with hb.use_backend("numpy"):
        slow = tri.geometry(u)
        e_slow = M._energy_terms(tri, u, theta, slow)
    for a, b in zip(fast, slow):
        np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-15)
    assert abs(e_fast[0] - e_slow[0]) <= 1e-13 * e_fast[1]


def test_import_does_not_compile_and_numpy_backend_never_imports_numba():
    import subprocess
    import sys

    code = ("import sys, hyperbary as hb; from hyperbary.surface.examples import genus_surface; "
            "hb.uniformize(*genus_surface(2, resolution=6)); print('numba' in sys.modules)")
    env = dict(__import__("os").environ, HYPERBARY_BACKEND="numpy")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.strip() == "False"


# --- the solver on meshes -----------------------------------------------------------

@pytest.fixture(scope="module")
def halftunnel():
    return load("halftunnel.off")


def test_halftunnel(halftunnel):
    V, F = halftunnel
    res = hyperbolic_metric(V, F)
    check_solution(res, F)
    check_on_F(res, F)
    assert res.iterations <= 10


def test_fertility():
    V, F = load("fertility.off")
    res = hyperbolic_metric(V, F)
    check_solution(res, F)
    check_on_F(res, F)
    assert res.iterations <= 10


def test_genus_two_surface_from_examples():
    from hyperbary.surface.examples import genus_surface
    V, F = genus_surface(2)
    assert euler_characteristic(F) == -2
    res = hyperbolic_metric(V, F)
    check_solution(res, F)
    check_on_F(res, F)


@pytest.mark.parametrize("name", ["halftunnel", "fertility", "genus2"])
def test_forced_flips_give_the_delaunay_triangulation_of_the_same_metric(name, halftunnel):
    from hyperbary.surface.examples import genus_surface
    V, F = halftunnel if name == "halftunnel" else (genus_surface(2) if name == "genus2" else load("fertility.off"))
    res = hyperbolic_metric(V, F, flips=True)
    check_solution(res, F, delaunay=True)
    assert res.flips > 0 and res.iterations <= 10


def test_genus_two_plate():
    V, F = plate_with_holes()
    assert euler_characteristic(F) == -2
    res = hyperbolic_metric(V, F)
    check_solution(res, F)


def test_disk_with_two_small_holes():
    V, F = disk_with_holes(radius=0.02)
    assert euler_characteristic(F) == -1 and len(V) > 2000
    res = hyperbolic_metric(V, F)
    check_solution(res, F)
    check_on_F(res, F)
    assert np.ptp(res.log_scale) > 3          # the scale really varies


def test_disk_with_tiny_holes_and_far_start():
    V, F = disk_with_holes(radius=1e-4, ring_points=12, h=0.08)
    for shift in (-50.0, 50.0):
        res = hyperbolic_metric(V, F, initial=np.full(len(V), shift))
        check_solution(res, F)


def test_beetle_eleven_boundary_loops():
    V, F = load("beetle.off")
    res = hyperbolic_metric(V, F)
    check_solution(res, F, delaunay=True)
    assert res.flips > 0
    # flips="auto" gave plain Newton up at its first degenerate triangle (the
    # boundary "ears", alone at a boundary vertex) and flipped from then on
    plain = [h for h in res.history if h.get("plain")]
    assert 1 <= len(plain) < len(res.history)
    without = hyperbolic_metric(V, F, flips=False)
    assert not without.converged and (without.angles.max(axis=1) >= np.pi).sum() == 10


def test_without_flips_is_plain_newton_on_F(halftunnel):
    V, F = halftunnel
    res = hyperbolic_metric(V, F, flips=False)
    assert res.converged and res.flips == 0
    np.testing.assert_array_equal(res.faces, F)
    np.testing.assert_allclose(angle_sums(res), np.where(res.is_boundary, np.pi, 2 * np.pi), atol=1e-10)


def test_conformal_invariance_under_scaling_and_rotation(halftunnel):
    V, F = halftunnel
    rng = np.random.default_rng(7)
    Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    a = hyperbolic_metric(V, F)
    b = hyperbolic_metric(10.0 * V @ Q.T + rng.standard_normal(3), F)
    np.testing.assert_array_equal(a.faces, b.faces)
    np.testing.assert_allclose(a.lengths, b.lengths, rtol=0, atol=1e-8)
    # lambda grows by 2 log 10, so u drops by log 10.
    np.testing.assert_allclose(b.log_scale, a.log_scale - np.log(10.0), rtol=0, atol=1e-8)


def test_unreferenced_vertices_get_nan(halftunnel):
    V, F = halftunnel
    V2 = np.concatenate([V[:5], [[9.0, 9.0, 9.0]], V[5:]])
    F2 = np.where(F >= 5, F + 1, F)
    res = hyperbolic_metric(V2, F2)
    assert res.converged and np.isnan(res.log_scale[5])
    ref = hyperbolic_metric(V, F)
    np.testing.assert_allclose(np.delete(res.log_scale, 5), ref.log_scale, rtol=0, atol=1e-10)


def test_not_converged_is_reported(halftunnel):
    V, F = halftunnel
    res = hyperbolic_metric(V, F, max_iter=1)
    assert not res.converged and res.iterations == 1 and res.angle_error > 1e-6
    assert len(res.history) == 1


# --- refusals -----------------------------------------------------------------------

def test_refusals(halftunnel):
    V, F = halftunnel
    with pytest.raises(ValueError, match=r"V must have shape \(n, 3\)"):
        hyperbolic_metric(V[:, :2], F)
    with pytest.raises(TypeError, match="V must be a float array"):
        hyperbolic_metric("mesh", F)
    bad = V.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match=r"V has 1 vertex\(es\) with NaN"):
        hyperbolic_metric(bad, F)
    with pytest.raises(TypeError, match="F must be an integer array"):
        hyperbolic_metric(V, F.astype(float))
    with pytest.raises(ValueError, match=r"F must have shape \(m, 3\)"):
        hyperbolic_metric(V, F[:, :2])
    with pytest.raises(ValueError, match="out of range"):
        hyperbolic_metric(V, np.where(F == 0, len(V), F))
    dup = V.copy()
    dup[F[0, 1]] = dup[F[0, 0]]
    with pytest.raises(ValueError, match="zero-length edge"):
        hyperbolic_metric(dup, F)
    flat = V.copy()
    f = F[0]
    flat[f[2]] = 0.5 * (flat[f[0]] + flat[f[1]])
    with pytest.raises(ValueError, match="degenerate triangle"):
        hyperbolic_metric(flat, F)
    with pytest.raises(ValueError, match="initial must have shape"):
        hyperbolic_metric(V, F, initial=np.zeros(3))
    with pytest.raises(ValueError, match="tol must be"):
        hyperbolic_metric(V, F, tol=0)
    with pytest.raises(ValueError, match="flips must be 'auto', True or False"):
        hyperbolic_metric(V, F, flips="always")


def test_refuses_nonnegative_euler_characteristic_and_bad_topology():
    torus = trimesh.creation.torus(major_radius=1.0, minor_radius=0.3, major_sections=12, minor_sections=8)
    with pytest.raises(ValueError, match="chi = 0"):
        hyperbolic_metric(torus.vertices, torus.faces)
    for holes in ((), ((0.0, 0.0),)):          # disk (chi = 1), annulus (chi = 0)
        V, F = disk_with_holes(centers=holes, radius=0.1, h=0.2, ring_points=8)
        with pytest.raises(ValueError, match="Euler characteristic < 0"):
            hyperbolic_metric(V, F)
    V, F = disk_with_holes(radius=0.05, h=0.15, ring_points=10)
    flipped = F.copy()
    flipped[0] = flipped[0, [0, 2, 1]]
    with pytest.raises(ValueError, match="consistently oriented"):
        hyperbolic_metric(V, flipped)
    nonmanifold = np.concatenate([F, [[F[0, 0], F[0, 1], F[5, 2]]]])
    with pytest.raises(ValueError, match="manifold|consistently"):
        hyperbolic_metric(V, nonmanifold)
    two = np.concatenate([F, F + len(V)])
    with pytest.raises(ValueError, match="connected"):
        hyperbolic_metric(np.concatenate([V, V + 5]), two)


def test_the_same_input_gives_the_same_metric_to_the_last_bit():
    # no timing-dependent choice inside the solver: two runs agree exactly
    V, F = disk_with_holes(radius=0.02)
    a, b = hyperbolic_metric(V, F), hyperbolic_metric(V, F)
    np.testing.assert_array_equal(a.log_scale, b.log_scale)
    np.testing.assert_array_equal(a.lengths, b.lengths)
