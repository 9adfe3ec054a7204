"""Topology of triangle meshes, the refusals of uniformize, and the cut graph."""

import numpy as np
import pytest

from hyperbary.surface import uniformize
from hyperbary.surface.examples import (annulus, disk, genus_surface, mobius_strip, octagon_surface, pants,
                                        sphere, torus)
from hyperbary.surface.topology import (_cycles, check_hyperbolic, cut_graph, half_edges, orient_faces,
                                        surface_topology)


def test_half_edge_twins_are_involutive():
    V, F = genus_surface(2, resolution=10)
    o, d, t = half_edges(F)
    assert (t >= 0).all()
    assert np.array_equal(t[t], np.arange(len(t)))
    assert np.array_equal(o[t], d) and np.array_equal(d[t], o)


@pytest.mark.parametrize("g", [1, 2, 3])
def test_genus_surface_is_a_closed_genus_g_manifold(g):
    V, F = genus_surface(g, resolution=10)
    topo = surface_topology(V, F)
    assert topo.is_manifold and topo.orientable and topo.consistently_oriented
    assert topo.n_components == 1 and topo.n_boundary_loops == 0
    assert topo.genus == g and topo.euler_characteristic == 2 - 2 * g
    assert len(topo.degenerate_faces) == 0
    # outward normals: the signed volume is positive
    vol = np.einsum("ij,ij->i", V[F[:, 0]], np.cross(V[F[:, 1]], V[F[:, 2]])).sum() / 6
    assert vol > 0


def test_genus_surface_is_deterministic_and_well_shaped():
    V1, F1 = genus_surface(2, resolution=12)
    V2, F2 = genus_surface(2, resolution=12)
    assert np.array_equal(F1, F2) and np.array_equal(V1, V2)
    e = np.linalg.norm(V1[F1[:, [1, 2, 0]]] - V1[F1], axis=2)
    s = e.sum(1) / 2
    area = np.sqrt(np.maximum(s * (s - e[:, 0]) * (s - e[:, 1]) * (s - e[:, 2]), 0))
    quality = 4 * np.sqrt(3) * area / (e ** 2).sum(1)      # 1 for an equilateral triangle
    assert np.median(quality) > 0.8 and quality.min() > 0.2


def test_examples_topology():
    assert surface_topology(*torus()).genus == 1
    assert surface_topology(*sphere()).euler_characteristic == 2
    assert surface_topology(*disk()).n_boundary_loops == 1
    assert surface_topology(*annulus()).n_boundary_loops == 2
    t = surface_topology(*pants())
    assert (t.genus, t.n_boundary_loops, t.euler_characteristic) == (0, 3, -1)
    F, X, _ = octagon_surface(3)
    t = surface_topology(np.zeros((F.max() + 1, 3)) + np.arange(F.max() + 1)[:, None] * [1, 0, 0], F)
    assert t.genus == 2 and t.is_manifold


def test_boundary_loops_are_ordered_cycles():
    V, F = pants()
    topo = surface_topology(V, F)
    o, d, t = half_edges(F)
    bset = set(zip(o[t < 0].tolist(), d[t < 0].tolist()))
    for loop in topo.boundary_loops:
        assert all((int(a), int(b)) in bset for a, b in zip(loop, np.roll(loop, -1)))


def test_list_ranking_orders_cycles():
    rng = np.random.default_rng(3)
    perm = rng.permutation(50)
    succ = np.empty(50, np.int64)
    succ[perm] = np.roll(perm, -1)           # one cycle visiting perm in order
    (c,) = _cycles(succ)
    assert c[0] == 0 and np.array_equal(succ[c[:-1]], c[1:])


def test_mobius_strip_is_non_orientable_not_just_inconsistent():
    topo = surface_topology(*mobius_strip())
    assert topo.orientable is False
    with pytest.raises(ValueError, match="non-orientable"):
        orient_faces(mobius_strip()[1])


def test_inconsistent_orientation_is_detected_and_repaired():
    V, F = genus_surface(2, resolution=10)
    rng = np.random.default_rng(7)
    G = F.copy()
    flip = rng.random(len(F)) < 0.3
    G[flip] = G[flip][:, ::-1]
    topo = surface_topology(V, G)
    assert topo.orientable and not topo.consistently_oriented
    with pytest.raises(ValueError, match="not consistently oriented"):
        check_hyperbolic(topo)
    H = orient_faces(G)
    assert surface_topology(V, H).consistently_oriented
    assert np.array_equal(H, F) or np.array_equal(H, F[:, ::-1])


@pytest.mark.parametrize("mesh, message", [
    (sphere, "sphere .*no hyperbolic metric"),
    (torus, "torus .*flat"),
])
def test_hyperbolic_check_refuses_sphere_and_torus(mesh, message):
    with pytest.raises(ValueError, match=message):
        check_hyperbolic(surface_topology(*mesh()))


def test_uniformize_sends_sphere_and_torus_to_their_geometries():
    from hyperbary.surface.flat import FlatUniformization
    from hyperbary.surface.spherical import SphericalUniformization

    S = uniformize(*sphere(200))
    assert isinstance(S, SphericalUniformization) and S.geometry == "spherical" and S.converged
    assert np.abs(np.linalg.norm(S.positions, axis=1) - 1).max() < 1e-12
    assert abs(S.quality["area"] - 4 * np.pi) < 1e-9
    T = uniformize(*torus())
    assert isinstance(T, FlatUniformization) and T.geometry == "euclidean" and T.converged
    tau = complex(T.modulus)
    assert tau.imag > 0 and abs(tau) >= 1 - 1e-12 and abs(tau.real) <= 0.5 + 1e-12
    U = uniformize(*genus_surface(2, resolution=10))
    assert U.geometry == "hyperbolic"


@pytest.mark.parametrize("mesh, message", [
    (disk, "disk .*use hyperbary.parameterize"),
    (mobius_strip, "non-orientable"),
])
def test_refusals(mesh, message):
    V, F = mesh()
    with pytest.raises(ValueError, match=message):
        uniformize(V, F)


def test_the_annulus_has_no_hyperbolic_metric_but_a_flat_cylinder():
    from hyperbary.surface import CylinderUniformization

    V, F = annulus()
    with pytest.raises(ValueError, match="annulus .*flat"):
        check_hyperbolic(surface_topology(V, F))
    C = uniformize(V, F)
    assert isinstance(C, CylinderUniformization) and C.geometry == "euclidean" and C.converged


def test_refuses_non_manifold_edge_and_vertex():
    V, F = genus_surface(2, resolution=10)
    # an extra triangle on an existing edge: three faces around it
    n = len(V)
    V2 = np.vstack([V, V[F[0]].mean(0) + 1.0])
    F2 = np.vstack([F, [[F[0, 0], F[0, 1], n]]])
    with pytest.raises(ValueError, match="non-manifold"):
        uniformize(V2, F2)
    # two copies of a pants glued at one vertex (a bow tie): a non-manifold vertex
    Vp, Fp = pants()
    m = len(Vp)
    V3 = np.vstack([Vp, Vp + [3.0, 0, 0]])
    F3b = Fp + m
    F3b[F3b == m] = 0                              # identify vertex m with vertex 0
    topo = surface_topology(V3, np.vstack([Fp, F3b]))
    assert 0 in topo.non_manifold_vertices
    with pytest.raises(ValueError, match="non-manifold"):
        uniformize(V3, np.vstack([Fp, F3b]))


def test_refuses_several_components_degenerate_and_unreferenced():
    V, F = genus_surface(2, resolution=10)
    n = len(V)
    with pytest.raises(ValueError, match="2 connected components"):
        uniformize(np.vstack([V, V + 10]), np.vstack([F, F + n]))
    Vd = V.copy()
    Vd[F[5, 2]] = 0.5 * (Vd[F[5, 0]] + Vd[F[5, 1]])   # a flat triangle
    with pytest.raises(ValueError, match="degenerate"):
        uniformize(Vd, F)
    with pytest.raises(ValueError, match="unreferenced"):
        uniformize(np.vstack([V, [[9.0, 9, 9]]]), F)


def test_refuses_other_boundary_conditions():
    with pytest.raises(ValueError, match="boundary must be 'geodesic'"):
        uniformize(*pants(), boundary="circle")


@pytest.mark.parametrize("mesh", ["genus2", "pants"])
def test_cut_graph_cuts_into_a_disk(mesh):
    V, F = genus_surface(2, resolution=10) if mesh == "genus2" else pants()
    topo = surface_topology(V, F)
    cg = cut_graph(F, len(V))
    # the dual tree spans the faces
    assert (cg.parent >= 0).sum() == len(F) - 1
    # chi(cut graph) = chi - 1, it contains the boundary, and no vertex of degree 1
    ce = np.flatnonzero(cg.is_cut)
    verts = np.unique(cg.edges[ce])
    assert len(verts) - len(ce) == topo.euler_characteristic - 1
    assert cg.is_cut[cg.is_boundary].all()
    deg = np.bincount(cg.edges[ce].ravel())
    assert deg[verts].min() >= 2
    assert len(cg.generator_edges) == 2 - topo.euler_characteristic          # 2g + b
