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


# --------------------------------------------------------------------------
# The compiled disk certificate (numba) against mesh_topology


def _mutations(rng):
    """Faces of small meshes near a disk, most of them not disks: faces dropped,
    flipped or repeated, vertices merged, closed pieces added or glued at vertices."""
    F0 = grid(6)
    n0 = 36
    tet = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    torus = grid(5, True, True)
    out = [(F0, n0), (grid(6, periodic_i=True), n0), (torus, 25), (torus[1:], 25)]
    out.append((np.concatenate([F0, tet + n0]), n0 + 4))                       # a disk and a sphere
    out.append((np.concatenate([torus[1:], tet + 25]), 29))                    # one-holed torus + sphere: chi 1
    # a sphere glued to the disk at two interior vertices: chi 1, one boundary, two fans there
    out.append((np.concatenate([F0, np.where(tet == 0, 14, np.where(tet == 1, 21, tet + n0))]), n0 + 4))
    # two disks sharing one vertex (a bowtie): one boundary walk impossible
    out.append((np.concatenate([F0, np.where(F0 == 0, 35, F0 + n0)]), 2 * n0))
    for _ in range(60):
        F = F0.copy()
        kind = rng.integers(5)
        if kind == 0:
            F = np.delete(F, rng.choice(len(F), rng.integers(1, 6), replace=False), axis=0)
        elif kind == 1:
            k = rng.choice(len(F), rng.integers(1, 3), replace=False)
            F[k] = F[k][:, ::-1]
        elif kind == 2:
            F = np.concatenate([F, F[rng.choice(len(F), 1)]])
        elif kind == 3:
            a, b = rng.choice(n0, 2, replace=False)
            F = np.where(F == a, b, F)
            F = F[(F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 2] != F[:, 0])]
        else:
            F = F[rng.permutation(len(F))]
            perm = rng.permutation(n0)
            F = perm[F]
        out.append((F, n0))
    return out


def test_compiled_disk_certificate_agrees_with_mesh_topology(monkeypatch):
    pytest.importorskip("numba")
    monkeypatch.setattr("hyperbary._tolerances.PARAM_COMPILED_MIN_FACES", 0)   # compiled for small meshes too
    from hyperbary import use_backend
    from hyperbary.mesh import DiskMesh, checked_faces

    rng = np.random.default_rng(13)
    verdicts = []
    for F, n in _mutations(rng):
        V = rng.normal(size=(n, 3))
        t = mesh_topology(F, n)
        with use_backend("numba"):
            try:
                mesh = validated_disk_mesh(V, F)
                message = None
            except ValueError as exc:
                mesh, message = None, str(exc)
        with use_backend("numpy"):
            try:
                ref = validated_disk_mesh(V, F)
                ref_message = None
            except ValueError as exc:
                ref, ref_message = None, str(exc)
        assert message == ref_message                          # the same verdict, the same words
        assert (mesh is not None) == bool(t.is_disk)
        verdicts.append(mesh is not None)
        if mesh is not None:
            assert isinstance(ref, DiskMesh)
            for name in ("F", "loop", "interior", "unreferenced", "twin"):
                assert np.array_equal(getattr(mesh, name), getattr(ref, name)), name
            offsets, out = mesh.out_half_edges()
            a = checked_faces(F, n).reshape(-1)
            for v in range(n):                                 # the half-edges leaving each vertex
                assert out[offsets[v]:offsets[v + 1]].tolist() == np.flatnonzero(a == v).tolist()
            with use_backend("numba"):
                assert np.array_equal(boundary_loop(F), ref.loop)
    assert 5 < sum(verdicts) < len(verdicts) - 20                # both verdicts are exercised


def test_compiled_path_only_for_large_meshes(monkeypatch):
    """Small meshes take the NumPy path (numba's first call costs more than they do)."""
    pytest.importorskip("numba")
    from hyperbary import _tolerances, use_backend
    from hyperbary._backends import mesh_kernels

    with use_backend("numba"):
        assert mesh_kernels.active(_tolerances.PARAM_COMPILED_MIN_FACES - 1) is None
        assert mesh_kernels.active(_tolerances.PARAM_COMPILED_MIN_FACES) is not None
    with use_backend("numpy"):
        assert mesh_kernels.active(10 ** 9) is None
