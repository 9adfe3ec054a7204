"""Topology of triangle meshes (hyperbary.mesh): Euler characteristic,
boundary loops, components and the manifold/orientation findings, on small
generated meshes."""

import numpy as np
import pytest

from hyperbary.mesh import MeshTopology, boundary_loop, mesh_topology, next_half_edges, validated_disk_mesh


def grid(k, periodic_i=False, periodic_j=False):
    """Faces of a k x k vertex grid (counterclockwise), optionally glued into a
    cylinder (one direction) or a torus (both)."""
    ni, nj = (k, k)
    i, j = np.meshgrid(np.arange(ni if periodic_i else ni - 1), np.arange(nj if periodic_j else nj - 1),
                       indexing="ij")
    idx = lambda a, b: (a % ni) * nj + (b % nj)  # noqa: E731
    a, b, c, d = idx(i, j), idx(i + 1, j), idx(i, j + 1), idx(i + 1, j + 1)
    return np.concatenate([np.column_stack([a.ravel(), b.ravel(), d.ravel()]),
                           np.column_stack([a.ravel(), d.ravel(), c.ravel()])])


def walk_loops(F):
    """Boundary loops by a plain walk, as a reference (slow, fine for tests)."""
    succ = {}
    for f in F.tolist():
        for c in range(3):
            succ[(f[c], f[(c + 1) % 3])] = True
    nxt = {a: b for (a, b) in succ if (b, a) not in succ}
    loops, seen = [], set()
    for s in sorted(nxt):
        if s in seen:
            continue
        loop, v = [], s
        while v not in seen:
            seen.add(v)
            loop.append(v)
            v = nxt[v]
        loops.append(loop)
    return loops


def test_disk():
    F = grid(5)
    t = mesh_topology(F, 25)
    assert isinstance(t, MeshTopology)
    assert t.euler_characteristic == 1 and t.n_components == 1 and t.genus == 0
    assert t.is_manifold and t.is_oriented and t.is_disk
    assert [b.tolist() for b in t.boundary_loops] == walk_loops(F)
    assert t.boundary_loops[0].tolist() == [0, 5, 10, 15, 20, 21, 22, 23, 24, 19, 14, 9, 4, 3, 2, 1]
    assert t.boundary_lengths.tolist() == [16]
    assert np.array_equal(t.boundary_loops[0], boundary_loop(F))
    assert len(t.edge_keys) == 25 + len(F) - 1
    # twins are mutual and reverse the edge
    h = np.flatnonzero(t.twin >= 0)
    a, b = F.reshape(-1), F[:, [1, 2, 0]].reshape(-1)
    assert np.array_equal(t.twin[t.twin[h]], h) and np.array_equal(a[t.twin[h]], b[h])
    assert next_half_edges(2).tolist() == [1, 2, 0, 4, 5, 3]


def test_closed_surfaces():
    tet = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    t = mesh_topology(tet)
    assert (t.euler_characteristic, t.boundary_loops, t.genus, t.is_disk) == (2, [], 0.0, False)
    torus = grid(6, True, True)
    t = mesh_topology(torus, 36)
    assert t.euler_characteristic == 0 and t.boundary_loops == [] and t.genus == 1.0 and t.n_components == 1
    with pytest.raises(ValueError, match="closed"):
        validated_disk_mesh(np.zeros((36, 3)), torus)


def test_several_boundary_loops_and_holes():
    # an annulus (cylinder): two loops, Euler characteristic 0
    F = grid(6, periodic_i=True)
    t = mesh_topology(F, 36)
    assert t.euler_characteristic == 0 and len(t.boundary_loops) == 2 and t.genus == 0.0
    assert [b.tolist() for b in t.boundary_loops] == walk_loops(F)
    assert t.boundary_lengths.tolist() == [6, 6]
    # a disk with three holes (remove the faces around three interior vertices)
    F = grid(9)
    holes = [20, 24, 56]
    Fh = F[~np.isin(F, holes).any(axis=1)]
    t = mesh_topology(Fh, 81)
    assert len(t.boundary_loops) == 4 and t.euler_characteristic == 1 - 3
    assert [b.tolist() for b in t.boundary_loops] == walk_loops(Fh)
    assert sorted(t.boundary_lengths.tolist()) == [6, 6, 6, 32]
    assert t.genus == 0.0 and not t.is_disk
    # a torus with a hole: one loop, genus 1
    T = grid(6, True, True)[1:]
    t = mesh_topology(T, 36)
    assert len(t.boundary_loops) == 1 and t.euler_characteristic == -1 and t.genus == 1.0 and not t.is_disk


def test_components():
    F = grid(4)
    F2 = np.concatenate([F, F + 16, F + 32])
    t = mesh_topology(F2, 48)
    assert t.n_components == 3 and t.euler_characteristic == 3 and t.genus is None
    assert len(np.unique(t.face_components)) == 3
    assert np.array_equal(t.face_components[:len(F)], np.full(len(F), t.face_components[0]))
    assert len(t.boundary_loops) == 3 and [b.tolist() for b in t.boundary_loops] == walk_loops(F2)
    # unreferenced vertices count in n but not in chi
    t = mesh_topology(F, 20)
    assert t.n == 20 and t.referenced.sum() == 16 and t.euler_characteristic == 1


def test_findings_instead_of_refusals():
    F = grid(4)
    # non-manifold edge: a third face on the interior edge (0, 5)
    t = mesh_topology(np.concatenate([F, [[0, 5, 16]]]))
    assert t.edge_vertices(t.nonmanifold_edges).tolist() == [[0, 5]]
    assert t.twin is None and not t.is_manifold and t.genus is None
    with pytest.raises(ValueError, match=r"non-manifold edge.*expected a manifold surface"):
        t.raise_if_not_manifold("surface")
    # inconsistent orientation
    F5 = F.copy()
    F5[0] = F5[0, ::-1]
    t = mesh_topology(F5)
    assert t.is_oriented is False and len(t.misoriented_edges) == 2 and t.fans is None
    with pytest.raises(ValueError, match="not consistently oriented"):
        t.raise_unless_disk()
    # non-manifold vertex: two squares sharing one corner
    F4 = np.concatenate([F, np.where(F == 0, 15, F + 15)])
    t = mesh_topology(F4)
    assert t.nonmanifold_vertices.tolist() == [15] and t.fans[15] == 2
    assert t.n_components == 2 and t.boundary_loops is None and not t.is_manifold   # faces across edges
