"""uniformize: layout, group, map_points and universal cover, on real and generated meshes.

Real meshes are read from ../shared/data/meshes (beside the project's root) and
the tests that need them are skipped, with the reason, when they are absent.
Fertility subdivided twice (72k vertices) takes ~15 s (on a shared 2-core
machine); ``HYPERBARY_SKIP_SLOW=1`` skips it.
"""

import os
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from hyperbary.isometries import lorentz_to_mobius, mobius_to_lorentz
from hyperbary.models import distance
from hyperbary.triangle import triangle_coordinates
from hyperbary.surface import genus_surface, translation_length, uniformize, universal_cover
from hyperbary.surface.examples import octagon_surface, pants
from hyperbary.surface.group import commutator_product, lorentz_inverse
from hyperbary.surface.layout import _dist, corner_angles
from hyperbary.surface.uniformize import _from_metric

MESHES = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "meshes"

# --- tolerances of the checks ------------------------------------------------
AREA_TOL = 1e-8           # relative
ANGLE_TOL = 1e-8          # radians, from the laid-out positions
# the two below carry the linear solver's rounding through the layout, which depends on the
# CPU's BLAS code path: the largest seen were 1.1e-9 (beetle's seams) and 2.0e-8 (fertility's
# commutator) on an AMD EPYC (Zen 3, AVX2) machine, below 1e-9 and 1e-8 on an AVX-512 one
SEAM_TOL = 3e-9           # hyperbolic distance
COMMUTATOR_TOL = 5e-8
LENGTH_TOL = 1e-8         # conformal invariance of the hyperbolic lengths


def _load(name):
    path = MESHES / f"{name}.off"
    if not path.exists():
        pytest.skip(f"{path} is absent (the shared test meshes are not installed)")
    trimesh = pytest.importorskip("trimesh")
    m = trimesh.load(path, process=False)
    return np.asarray(m.vertices, dtype=float), np.asarray(m.faces, dtype=np.int64)


def _octagon(level=4):
    F, X, _ = octagon_surface(level)
    n = int(F.max()) + 1
    L = _dist(X[:, [1, 2, 0]], X[:, [2, 0, 1]])
    metric = SimpleNamespace(faces=F, lengths=L, log_scale=np.zeros(n), angles=corner_angles(L),
                             is_boundary=np.zeros(n, bool), iterations=0, angle_error=0.0, converged=True,
                             flips=0, history=())
    return _from_metric(None, F, metric, -2, 2, {})


_CACHE = {}


def _get(name):
    if name not in _CACHE:
        if name == "octagon":
            _CACHE[name] = (None, None, _octagon())
        else:
            V, F = genus_surface(2) if name == "genus2" else (pants() if name == "pants" else _load(name))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                _CACHE[name] = (V, F, uniformize(V, F))
    return _CACHE[name]


ALL = ["octagon", "genus2", "pants", "halftunnel", "fertility", "beetle"]
CLOSED = ["octagon", "genus2", "fertility"]
WITH_BOUNDARY = ["pants", "halftunnel", "beetle"]


@pytest.fixture(params=ALL)
def case(request):
    return request.param, *_get(request.param)


def test_area_is_minus_two_pi_chi(case):
    name, V, F, U = case
    want = -2 * np.pi * U.euler_characteristic
    T = U.X[U.faces_uv]
    ang = corner_angles(_dist(T[:, [1, 2, 0]], T[:, [2, 0, 1]]))
    area = np.sum(np.pi - ang.sum(1))
    assert abs(area - want) <= AREA_TOL * want
    assert abs(U.quality["area"] - want) <= AREA_TOL * want


def test_angle_sums_from_the_layout(case):
    name, V, F, U = case
    T = U.X[U.faces_uv]
    ang = corner_angles(_dist(T[:, [1, 2, 0]], T[:, [2, 0, 1]]))
    n = len(U.scale_factors)
    s = np.bincount(U.faces.ravel(), ang.ravel(), minlength=n)
    bnd = np.zeros(n, bool)
    for loop in U.boundary_loops:
        bnd[loop] = True
    target = np.where(bnd, np.pi, 2 * np.pi)
    assert np.abs(s - target).max() <= ANGLE_TOL
    assert U.quality["angle_error"] <= ANGLE_TOL


def test_layout_is_an_oriented_embedding_of_each_face(case):
    name, V, F, U = case
    assert U.quality["flipped"] == 0
    u = U.uv[U.faces_uv]
    cross = ((u[:, 1, 0] - u[:, 0, 0]) * (u[:, 2, 1] - u[:, 0, 1])
             - (u[:, 1, 1] - u[:, 0, 1]) * (u[:, 2, 0] - u[:, 0, 0]))
    assert (cross > 0).all()                                   # positive signed area in D
    assert (np.hypot(U.uv[:, 0], U.uv[:, 1]) < 1).all()
    assert np.array_equal(U.uv_vertex[U.faces_uv], U.faces)    # corners are copies of the face's vertices
    if U.flips == 0 and F is not None:
        assert np.array_equal(U.faces, F)


def _apply_disk(L, u):
    m = lorentz_to_mobius(L)
    return m(u)


def test_every_seam_edge_is_carried_onto_its_partner(case):
    name, V, F, U = case
    worst = 0.0
    for k, (A, B) in enumerate(zip(U.side_a, U.side_b)):
        assert len(A) == len(B) > 0
        fa, ca = A // 3, A % 3
        fb, cb = B // 3, B % 3
        xa, ya = U.faces_uv[fa, ca], U.faces_uv[fa, (ca + 1) % 3]
        yb, xb = U.faces_uv[fb, cb], U.faces_uv[fb, (cb + 1) % 3]
        assert np.array_equal(U.uv_vertex[xa], U.uv_vertex[xb])       # the same mesh vertices
        g = U.generators[k]
        worst = max(worst, distance(_apply_disk(g, U.uv[xb]), U.uv[xa]).max(),
                    distance(_apply_disk(g, U.uv[yb]), U.uv[ya]).max())
        # and the inverse carries side A back onto side B
        worst = max(worst, distance(_apply_disk(lorentz_inverse(g), U.uv[xa]), U.uv[xb]).max())
    assert worst <= SEAM_TOL
    assert U.quality["seam_mismatch"] <= SEAM_TOL


def test_generators_are_orientation_preserving_lorentz(case):
    name, V, F, U = case
    J = np.diag([1.0, 1.0, -1.0])
    G = U.generators
    err = np.abs(np.swapaxes(G, 1, 2) @ J @ G - J).max(axis=(1, 2)) / np.abs(G).max(axis=(1, 2)) ** 2
    assert err.max() < 1e-12
    assert (G[:, 2, 2] > 0).all()
    # orientation-preserving: the matrix has a Moebius form (det(G) in float64 is too ill-conditioned
    # for matrices with entries ~1e5 to say it)
    for g in G:
        back = mobius_to_lorentz(lorentz_to_mobius(g))
        assert np.abs(back - g).max() <= 1e-9 * np.abs(g).max()
    # s side pairings: 6g - 3 for a closed surface with trivalent branch points, at least 2g
    if U.boundary_holonomies is None:
        assert 2 * U.genus <= len(G) <= 6 * U.genus - 3


@pytest.mark.parametrize("name", CLOSED)
def test_canonical_basis_commutator_relation(name):
    V, F, U = _get(name)
    B = U.canonical_basis
    assert B.shape == (2 * U.genus, 3, 3)
    assert np.abs(commutator_product(B) - np.eye(3)).max() <= COMMUTATOR_TOL
    # a basis of hyperbolic elements
    assert (np.trace(B, axis1=1, axis2=2) > 3).all()


@pytest.mark.parametrize("name", WITH_BOUNDARY)
def test_boundary_holonomy_translates_along_the_boundary_geodesic(name):
    V, F, U = _get(name)
    H = U.boundary_holonomies
    assert U.canonical_basis is None and len(H) == len(U.boundary_loops)
    tri = U.faces
    # length of each boundary loop: the lengths of its edges (opposite the third corner)
    for Hk, loop in zip(H, U.boundary_loops):
        nxt = dict(zip(loop.tolist(), np.roll(loop, -1).tolist()))
        lsum = 0.0
        for c in range(3):                                   # boundary edges F[f,c] -> F[f,c+1]
            a, b = tri[:, c], tri[:, (c + 1) % 3]
            on = np.array([nxt.get(int(x)) == int(y) for x, y in zip(a, b)])
            lsum += U.edge_lengths[on, (c + 2) % 3].sum()
        ell = float(translation_length(Hk))
        assert abs(ell - lsum) <= 1e-8 * max(1.0, lsum)


def test_boundary_vertices_lie_on_the_holonomy_axis():
    # the displacement d(x, H x) equals the translation length exactly on the axis
    V, F, U = _get("pants")
    for Hk, loop in zip(U.boundary_holonomies, U.boundary_loops):
        ell = float(translation_length(Hk))
        copies = np.flatnonzero(np.isin(U.uv_vertex, loop))
        disp = distance(_apply_disk(Hk, U.uv[copies]), U.uv[copies])
        assert disp.min() == pytest.approx(ell, abs=1e-8)


@pytest.mark.parametrize("name", ["halftunnel", "genus2"])
def test_conformal_invariance(name):
    V, F = genus_surface(2, resolution=10) if name == "genus2" else _load(name)
    c, s = np.cos(0.7), np.sin(0.7)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ np.array([[1, 0, 0], [0, c, s], [0, -s, c]])
    U1 = uniformize(V, F)
    U2 = uniformize(10 * V @ R.T + [1.0, -2.0, 3.0], F)
    assert np.array_equal(U1.faces, U2.faces)
    assert np.abs(U1.edge_lengths - U2.edge_lengths).max() <= LENGTH_TOL


@pytest.mark.parametrize("name", ["genus2", "pants", "halftunnel", "fertility"])
def test_default_needs_no_flips_where_plain_newton_converges(name):
    V, F, U = _get(name)
    assert U.flips == 0 and U.converged
    assert np.array_equal(U.faces, F)                          # faces_uv is in the order of F
    assert U.quality["distortion_faces"] == len(F)


def test_default_flips_where_plain_newton_degenerates():
    V, F, U = _get("beetle")
    assert U.flips > 0 and U.converged
    assert not np.array_equal(U.faces, F)


def test_distortion_on_fertility_as_given():
    V, F = _load("fertility")
    U = uniformize(V, F)                           # flips="auto": plain Newton, the layout is on F itself
    assert U.flips == 0 and np.array_equal(U.faces, F)
    assert U.quality["distortion_median"] <= 1.1
    assert U.quality["distortion_faces"] == len(F)


@pytest.mark.skipif(bool(os.environ.get("HYPERBARY_SKIP_SLOW")), reason="HYPERBARY_SKIP_SLOW is set (72k vertices, ~15 s)")
@pytest.mark.filterwarnings("ignore:the canonical basis satisfies")   # 5e-9 .. 1.5e-8 at 72k vertices
def test_distortion_on_fertility_subdivided_twice():
    trimesh = pytest.importorskip("trimesh")
    V, F = _load("fertility")
    for _ in range(2):
        V, F = trimesh.remesh.subdivide(V, F)
    U = uniformize(V, F)
    assert U.flips == 0 and np.array_equal(U.faces, F)
    assert U.quality["distortion_median"] <= 1.02
    assert U.quality["flipped"] == 0 and U.quality["angle_error"] <= ANGLE_TOL


# --- map_points --------------------------------------------------------------

@pytest.mark.parametrize("name", ["genus2", "pants"])
def test_map_points(name):
    V, F, U = _get(name)
    rng = np.random.default_rng(11)
    m = len(U.faces)
    f = rng.integers(0, m, 200)
    b = rng.dirichlet([1.0, 1.0, 1.0], 200)
    X = U.map_points(f, b, model="hyperboloid")
    u = U.map_points(f, b)
    assert np.allclose(u, X[:, :2] / (1 + X[:, 2:]))
    # vertices to vertices
    assert np.allclose(U.map_points(f, np.tile([0.0, 1.0, 0.0], (200, 1))), U.uv[U.faces_uv[f, 1]], atol=1e-14)
    # hyperbolic barycentric coordinates (Prop. 4.1) proportional to b
    for k in range(0, 200, 20):
        lam = triangle_coordinates(X[k], U.X[U.faces_uv[f[k]]], method="sinh")
        assert np.allclose(lam / lam.sum(), b[k], atol=1e-10)
    # inside the geodesic triangle: positive Cramer coordinates
    lam = np.array([triangle_coordinates(X[k], U.X[U.faces_uv[f[k]]]) for k in range(200)])
    assert (lam > 0).all()


def test_map_points_is_continuous_across_uncut_edges():
    V, F, U = _get("genus2")
    # two faces sharing an edge with the same copies of its vertices
    W = U.faces_uv
    e = {}
    for f in range(len(W)):
        for c in range(3):
            e.setdefault((W[f, c], W[f, (c + 1) % 3]), (f, c))
    pairs = [(e[k], e[(k[1], k[0])]) for k in list(e)[:300] if (k[1], k[0]) in e]
    assert pairs
    t = 0.3
    for (f1, c1), (f2, c2) in pairs[:50]:
        b1 = np.zeros(3)
        b1[c1], b1[(c1 + 1) % 3] = 1 - t, t
        b2 = np.zeros(3)
        b2[(c2 + 1) % 3], b2[c2] = 1 - t, t                  # the same point from the other side
        assert np.allclose(U.map_points(f1, b1), U.map_points(f2, b2), atol=1e-13)


def test_map_points_rejects_bad_input():
    V, F, U = _get("genus2")
    with pytest.raises(ValueError, match="bary"):
        U.map_points(0, [[0.5, 0.6, 0.1]])
    with pytest.raises(ValueError, match="face indices"):
        U.map_points(len(U.faces), [[1.0, 0.0, 0.0]])


# --- universal cover ---------------------------------------------------------

@pytest.mark.parametrize("name", ["genus2", "pants"])
def test_universal_cover(name):
    V, F, U = _get(name)
    s = len(U.generators)
    covers = [universal_cover(U, d) for d in range(3)]
    sizes = [len(c) for c in covers]
    assert sizes[0] == 1 and sizes[1] == 1 + 2 * s and sizes[2] > sizes[1]
    C = covers[2]
    assert np.allclose(C.matrices[0], np.eye(3))
    # distinct copies: the images of an interior point are far apart
    p = U.X[U.faces_uv[U.root_face]].mean(0)
    p = p / np.sqrt(p[2] ** 2 - p[0] ** 2 - p[1] ** 2)
    img = np.einsum("nij,j->ni", C.matrices, p)
    d = distance(img[:, None], img[None], model="hyperboloid")
    assert (d[~np.eye(len(d), dtype=bool)] > 1e-3).all()
    # adjacent copies share edges: g_k D meets D along side A
    uvs = C.uv(U)
    for k in range(s):
        i = int(np.flatnonzero((C.letter == k + 1) & (C.word_length == 1))[0])
        A, B = U.side_a[k], U.side_b[k]
        fa, ca = A // 3, A % 3
        fb, cb = B // 3, B % 3
        xa, xb = U.faces_uv[fa, ca], U.faces_uv[fb, (cb + 1) % 3]
        assert distance(uvs[i][xb], U.uv[xa]).max() < 1e-8
    assert uvs.shape == (len(C), len(U.uv), 2)


def test_universal_cover_refuses_too_many_copies():
    V, F, U = _get("genus2")
    with pytest.raises(ValueError, match="would examine up to .* words"):
        universal_cover(U, 8)
    with pytest.raises(ValueError, match="depth must be >= 0"):
        universal_cover(U, -1)


def test_copies_are_consistent_in_every_model(case):
    name, V, F, U = case
    s = 1 - (U.uv ** 2).sum(1)
    assert np.allclose(U.uv_s, s, rtol=1e-9, atol=0)
    assert np.allclose(U.uv, U.X[:, :2] / (1 + U.X[:, 2:]), rtol=0, atol=1e-14)
    assert np.allclose(U.X[:, 2] ** 2 - (U.X[:, :2] ** 2).sum(1), 1.0, rtol=0, atol=1e-12 * U.X[:, 2].max() ** 2)
