"""Triangle-mesh topology: half-edges, twins, fans, components, boundary
loops, Euler characteristic, and the checks that make a mesh a disk.

:func:`mesh_topology` describes any triangle mesh (closed, of any genus, with
any number of boundary loops) and records what makes it non-manifold or
non-orientable instead of refusing it; :func:`validated_disk_mesh` builds on
it and refuses everything that is not a topological disk, with a message
that says what it found.  Vertices that no face uses are not an error: they
are ignored and listed in :attr:`DiskMesh.unreferenced`.

Half-edge ``h = 3 f + c`` runs from ``F[f, c]`` to ``F[f, (c + 1) % 3]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from ._backends import mesh_kernels

__all__ = [
    "DiskMesh",
    "MeshTopology",
    "boundary_loop",
    "checked_faces",
    "checked_vertices",
    "mesh_topology",
    "next_half_edges",
    "permutation_cycles",
    "validated_disk_mesh",
    "weak_components",
]


# --------------------------------------------------------------------------
# Arrays

def checked_faces(F, n=None, name="F"):
    """``F`` as an int64 array of shape (m, 3), with every index in
    ``range(n)`` and no face repeating an index, or a ValueError/TypeError
    saying what was found.

    Parameters
    ----------
    F : array_like, shape (m, 3), int
    n : int, optional
        Number of vertices; without it only negative indices are refused.
    name : str
        The argument's name in the messages.

    Returns
    -------
    ndarray, shape (m, 3), int64

    Examples
    --------
    >>> checked_faces([[0, 1, 2]], n=3).dtype
    dtype('int64')
    >>> checked_faces([[0, 1, 1]], n=3)
    Traceback (most recent call last):
    ...
    ValueError: F has 1 face(s) with a repeated vertex index (first: face 0 = [0, 1, 1])
    """
    if isinstance(F, (str, bytes)) or F is None:
        raise TypeError(f"{name} must be an integer array of shape (m, 3); got {type(F).__name__}")
    F = np.asarray(F)
    if F.size == 0:
        raise ValueError(f"{name} has no faces; expected an integer array of shape (m, 3), m >= 1")
    if not np.issubdtype(F.dtype, np.integer) or F.dtype == bool:
        raise TypeError(f"{name} must be an integer array of vertex indices; got dtype {F.dtype}")
    if F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"{name} must have shape (m, 3) (triangles); got shape {F.shape}")
    F = F.astype(np.int64, copy=False)
    lo, hi = int(F.min()), int(F.max())
    if lo < 0 or (n is not None and hi >= n):
        bad = (F < 0) | (F >= (n if n is not None else np.iinfo(np.int64).max))
        rows = np.flatnonzero(bad.any(axis=1))
        rng = f"0..{n - 1}" if n is not None else ">= 0"
        raise ValueError(
            f"{name} has {len(rows)} face(s) with vertex indices out of range (expected {rng}"
            f"{f' for {n} vertices' if n is not None else ''}; found {lo}..{hi}; "
            f"first: face {rows[0]} = {F[rows[0]].tolist()})")
    rep = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])
    if np.any(rep):
        rows = np.flatnonzero(rep)
        raise ValueError(f"{name} has {len(rows)} face(s) with a repeated vertex index "
                         f"(first: face {rows[0]} = {F[rows[0]].tolist()})")
    return F


def checked_vertices(V):
    """``V`` as a float64 array of shape (n, 3) with finite rows (an (n, 2)
    planar mesh gets z = 0), or a ValueError/TypeError saying what was found.

    Parameters
    ----------
    V : array_like, shape (n, 3) or (n, 2)

    Returns
    -------
    ndarray, shape (n, 3), float64

    Examples
    --------
    >>> checked_vertices([[0, 0], [1, 0]]).tolist()
    [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
    """
    if isinstance(V, (str, bytes)) or V is None:
        raise TypeError(f"V must be a float array of shape (n, 3); got {type(V).__name__}")
    try:
        V = np.asarray(V)
    except Exception as exc:
        raise ValueError(f"V must be a rectangular array of numbers ({exc})") from None
    if V.dtype == object or not (np.issubdtype(V.dtype, np.number)) or np.iscomplexobj(V):
        raise TypeError(f"V must be an array of real numbers; got dtype {V.dtype}")
    if V.ndim != 2 or V.shape[1] not in (2, 3):
        raise ValueError(f"V must have shape (n, 3) (or (n, 2) for a planar mesh); got shape {V.shape}")
    V = V.astype(np.float64, copy=False)
    if V.shape[1] == 2:
        V = np.column_stack([V, np.zeros(len(V))])
    bad = ~np.all(np.isfinite(V), axis=1)
    if np.any(bad):
        rows = np.flatnonzero(bad)
        raise ValueError(f"V has {len(rows)} vertex(es) with NaN or infinite coordinates "
                         f"(first: vertex {rows[0]} = {V[rows[0]].tolist()})")
    return V


# --------------------------------------------------------------------------
# Graph helpers

def next_half_edges(m):
    """The half-edge after each half-edge in its face.

    A table, since gathers are much cheaper than ``%`` on int64.

    Parameters
    ----------
    m : int
        Number of faces.

    Returns
    -------
    ndarray, shape (3 m,), int64
        ``nxt[3 f + c] = 3 f + (c + 1) % 3``.

    Examples
    --------
    >>> next_half_edges(2).tolist()
    [1, 2, 0, 4, 5, 3]
    """
    return np.arange(3 * m, dtype=np.int64) + np.tile(np.array([1, 1, -2], dtype=np.int64), m)


def weak_components(succ):
    """Weakly connected components of the graph ``k -> succ[k]``.

    Parameters
    ----------
    succ : ndarray, shape (k,), int
        The successor of each node, -1 for none.

    Returns
    -------
    count : int
    labels : ndarray, shape (k,), int32

    Examples
    --------
    >>> count, labels = weak_components(np.array([1, 0, -1, 2]))
    >>> count, labels.tolist()
    (2, [0, 0, 1, 1])
    """
    k = len(succ)
    has = succ >= 0
    indptr = np.zeros(k + 1, dtype=np.int64)
    np.cumsum(has, out=indptr[1:])
    G = sp.csr_matrix((np.ones(int(indptr[-1]), dtype=np.int8), succ[has], indptr), shape=(k, k))
    return csgraph.connected_components(G, directed=True, connection="weak")


def _cycles_from_smallest(succ, nodes, labels):
    """The disjoint cycles of ``succ`` through ``nodes`` (``labels``: the
    cycle of each node), each from its smallest node, the cycles in the order
    of their smallest nodes.  List ranking by pointer doubling: log2(length)
    vectorized steps for all cycles at once."""
    _, lab = np.unique(labels, return_inverse=True)
    lab = lab.reshape(-1)
    counts = np.bincount(lab)
    order = np.lexsort((nodes, lab))                        # by cycle, then by vertex index
    starts = order[np.r_[0, np.cumsum(counts)[:-1]]]        # the smallest node of each cycle
    pos = np.full(int(nodes.max()) + 1, -1, dtype=np.int64)
    pos[nodes] = np.arange(len(nodes))
    p = pos[succ[nodes]]                                    # successor, as a position in `nodes`
    # cut each cycle before its start: the start's predecessor ends the list
    is_start = np.zeros(len(nodes), dtype=bool)
    is_start[starts] = True
    last = is_start[p]
    p = np.where(last, np.arange(len(nodes)), p)
    r = (~last).astype(np.int64)                            # steps to the end of the list
    for _ in range(int(np.ceil(np.log2(max(len(nodes), 2))))):
        r = r + r[p]
        p = p[p]
    ranked = nodes[np.lexsort((-r, lab))]                   # by cycle, then from the start on
    bounds = np.r_[0, np.cumsum(counts)]
    by_start = np.argsort(nodes[starts], kind="stable")
    return [ranked[bounds[k]:bounds[k + 1]] for k in by_start], counts[by_start]


def permutation_cycles(succ):
    """The cycles of a permutation, each from its smallest element, in the
    order of those (list ranking by pointer doubling, no loop per element).

    Parameters
    ----------
    succ : ndarray, shape (k,), int
        A permutation of ``range(k)``: the successor of each element.

    Returns
    -------
    list of ndarray

    Examples
    --------
    >>> [c.tolist() for c in permutation_cycles(np.array([2, 3, 0, 4, 1]))]
    [[0, 2], [1, 3, 4]]
    """
    succ = np.asarray(succ, dtype=np.int64)
    if len(succ) == 0:
        return []
    _, labels = weak_components(succ)
    return _cycles_from_smallest(succ, np.arange(len(succ)), labels)[0]


# --------------------------------------------------------------------------
# Topology of any triangle mesh

def _sorted_keys(keys, n):
    """``(order, keys[order])`` with ``order`` sorting the edge keys (< n^2), ties by
    index.  Where key and index fit in 63 bits, the sort is of the values with the
    index in their low bits: NumPy sorts values (SIMD) about 4x faster than it
    argsorts them."""
    bits = max(int(len(keys) - 1).bit_length(), 1)
    if int(n) ** 2 <= 1 << (63 - bits):
        packed = (keys << bits) | np.arange(len(keys), dtype=np.int64)
        packed.sort()
        return packed & ((1 << bits) - 1), packed >> bits
    order = np.argsort(keys, kind="stable")
    return order, keys[order]


def _edge_name(n, key):
    return f"({int(key // n)}, {int(key % n)})"


@dataclass(frozen=True)
class MeshTopology:
    """What :func:`mesh_topology` found in a triangle mesh.

    The checks build on each other: a finding that makes the later ones
    undefined leaves them ``None`` (e.g. no twins across non-manifold edges,
    no fans across edges traversed the same way by both faces, no boundary
    loops through a vertex where several fans meet).

    Attributes
    ----------
    n : int
        Number of vertices (referenced or not).
    F : ndarray, shape (m, 3), int64
    referenced : ndarray, shape (n,), bool
        The vertices that some face uses.
    edge_keys : ndarray, shape (E,), int64
        Undirected edges ``min * n + max``, sorted.
    edge_faces : ndarray, shape (E,), int64
        How many faces each edge has (1: boundary, 2: interior, more:
        non-manifold).
    misoriented_edges : ndarray, shape (k,), int64 or None
        Keys of edges with two faces that traverse them the same way.
    twin : ndarray, shape (3 m,), int64 or None
        ``twin[h]``: the opposite half-edge, -1 on the boundary.
    fans : ndarray, shape (n,), int64 or None
        Number of fans of faces at each vertex (1 for a manifold vertex, 0
        for an unreferenced one).
    n_components : int or None
        Connected components (faces across edges).
    face_components : ndarray, shape (m,), int32 or None
        Component of each face.
    boundary_loops : list of ndarray or None
        The boundary loops, each in order with the mesh on its left, from its
        smallest vertex; the loops ordered by their smallest vertex.
    boundary_lengths : ndarray, shape (b,), int64 or None
        Edges of each loop.

    Examples
    --------
    >>> t = mesh_topology([[0, 1, 2], [0, 2, 3]], 4)
    >>> t.euler_characteristic, t.n_components, [b.tolist() for b in t.boundary_loops]
    (1, 1, [[0, 1, 2, 3]])
    """

    n: int
    F: np.ndarray
    referenced: np.ndarray
    edge_keys: np.ndarray
    edge_faces: np.ndarray
    misoriented_edges: np.ndarray | None
    twin: np.ndarray | None
    fans: np.ndarray | None
    n_components: int | None
    face_components: np.ndarray | None
    boundary_loops: list | None
    boundary_lengths: np.ndarray | None

    @property
    def euler_characteristic(self):
        """``V - E + F`` over the referenced vertices."""
        return int(self.referenced.sum()) - len(self.edge_keys) + len(self.F)

    @property
    def nonmanifold_edges(self):
        """Keys of the edges shared by more than two faces, shape (k,)."""
        return self.edge_keys[self.edge_faces > 2]

    @property
    def nonmanifold_vertices(self):
        """Vertices where several fans meet, shape (k,) (None if undefined)."""
        return None if self.fans is None else np.flatnonzero(self.fans > 1)

    @property
    def is_manifold(self):
        """Every edge with at most two faces and every vertex one fan."""
        return self.fans is not None and not np.any(self.fans > 1)

    @property
    def is_oriented(self):
        """No edge traversed the same way by both of its faces (None if undefined)."""
        return None if self.misoriented_edges is None else len(self.misoriented_edges) == 0

    @property
    def genus(self):
        """``(2 - chi - b) / 2`` of a connected, oriented manifold with ``b``
        boundary loops; None otherwise."""
        if not self.is_manifold or not self.is_oriented or self.n_components != 1:
            return None
        return (2 - self.euler_characteristic - len(self.boundary_loops)) / 2

    def edge_vertices(self, keys):
        """The vertex pairs ``(i, j)``, ``i < j``, of edge keys, shape (k, 2)."""
        keys = np.asarray(keys, dtype=np.int64)
        return np.column_stack([keys // self.n, keys % self.n])

    def raise_if_not_manifold(self, what="disk"):
        """ValueError for a non-manifold edge or vertex or an inconsistent
        orientation, each message ending in "expected a manifold/an oriented
        {what}"."""
        n = self.n
        count = self.edge_faces
        if np.any(count > 2):
            bad = np.flatnonzero(count > 2)
            raise ValueError(
                f"the mesh has {len(bad)} non-manifold edge(s) shared by more than two faces "
                f"(first: edge {_edge_name(n, self.edge_keys[bad[0]])} in {count[bad[0]]} faces); "
                f"expected a manifold {what}")
        if len(self.misoriented_edges):
            raise ValueError(
                f"the faces are not consistently oriented: {len(self.misoriented_edges)} edge(s) are traversed "
                f"in the same direction by both of their faces (first: edge "
                f"{_edge_name(n, self.misoriented_edges[0])}); expected an oriented {what}")
        fans = self.fans
        if np.any(fans > 1):
            bad = np.flatnonzero(fans > 1)
            raise ValueError(
                f"the mesh has {len(bad)} non-manifold vertex(es) where several fans of faces meet "
                f"(first: vertex {bad[0]} with {fans[bad[0]]} fans); expected a manifold {what}")


    @property
    def is_disk(self):
        """Manifold, oriented, connected, one boundary loop, Euler characteristic 1."""
        return (self.is_manifold and self.is_oriented and self.n_components == 1
                and len(self.boundary_loops) == 1 and self.euler_characteristic == 1)

    def raise_unless_disk(self):
        """``self`` if a topological disk, else a ValueError saying what was
        found (checked in the order: edges, orientation, vertices,
        components, boundary, Euler characteristic)."""
        self.raise_if_not_manifold("disk")
        if self.n_components > 1:
            ncomp, flab = self.n_components, self.face_components
            vlab = np.empty(self.n, dtype=np.int64)
            vlab[self.F.reshape(-1)] = np.repeat(flab, 3)
            sizes = np.bincount(vlab[self.referenced], minlength=ncomp)
            big = ", ".join(str(s) for s in np.sort(sizes)[::-1][:5])
            raise ValueError(f"the mesh has {ncomp} connected components (vertex counts {big}"
                             f"{', ...' if ncomp > 5 else ''}); expected one disk")
        loops = self.boundary_loops
        chi = self.euler_characteristic
        # a surface of negative Euler characteristic has a home of its own: the hyperbolic plane
        hyperbolic = (f" (Euler characteristic {chi} < 0: hyperbary.uniformize, or the command "
                      "'hyperbary uniformize', lays it out in the hyperbolic plane)") if chi < 0 else ""
        if len(loops) == 0:
            raise ValueError("the mesh is closed (it has no boundary edges); a disk-like mesh with one "
                             "boundary loop is needed: cut it open first" + hyperbolic)
        if len(loops) > 1:
            big = ", ".join(str(s) for s in np.sort(self.boundary_lengths)[::-1][:5])
            raise ValueError(f"the mesh has {len(loops)} boundary loops (of {big}"
                             f"{', ...' if len(loops) > 5 else ''} edges); expected exactly one (a disk): "
                             "fill the holes or cut them together" + hyperbolic)
        if chi != 1:
            raise ValueError(f"the mesh is not a topological disk: it has one boundary loop but Euler "
                             f"characteristic {chi} (genus {(1 - chi) / 2:g}); expected 1" + hyperbolic)
        return self


def mesh_topology(F, n=None):
    """The topology of a triangle mesh: edges, twins, fans, components,
    boundary loops and Euler characteristic, with what is not manifold or
    not oriented recorded instead of refused.

    Parameters
    ----------
    F : array_like, shape (m, 3), int
        Checked with :func:`checked_faces`.
    n : int, optional
        Number of vertices (default ``F.max() + 1``).

    Returns
    -------
    MeshTopology

    Examples
    --------
    A tetrahedron is closed, with Euler characteristic 2:

    >>> t = mesh_topology([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    >>> t.euler_characteristic, t.boundary_loops, t.genus
    (2, [], 0.0)
    """
    F = checked_faces(F, n)
    n = int(F.max()) + 1 if n is None else int(n)
    m = len(F)
    a = F.reshape(-1)
    b = F[:, [1, 2, 0]].reshape(-1)
    # --- edges
    ukey = np.minimum(a, b) * n + np.maximum(a, b)
    order, sk = _sorted_keys(ukey, n)
    new = np.empty(len(sk), dtype=bool)
    new[0] = True
    np.not_equal(sk[1:], sk[:-1], out=new[1:])
    start = np.flatnonzero(new)
    count = np.diff(np.r_[start, len(sk)])
    result = dict(n=n, F=F, edge_keys=sk[start], edge_faces=count, misoriented_edges=None, twin=None,
                  fans=None, n_components=None, face_components=None, boundary_loops=None,
                  boundary_lengths=None)
    if np.any(count > 2):
        result["referenced"] = np.bincount(a, minlength=n) > 0
        return MeshTopology(**result)
    pair = start[count == 2]
    h1, h2 = order[pair], order[pair + 1]
    same = a[h1] == a[h2]
    result["misoriented_edges"] = ukey[h1[same]]
    if np.any(same):
        result["referenced"] = np.bincount(a, minlength=n) > 0
        return MeshTopology(**result)
    twin = np.full(3 * m, -1, dtype=np.int64)
    twin[h1], twin[h2] = h2, h1
    result["twin"] = twin
    # --- vertices: one fan each.  Across the edge h = (i -> j), the corner of h (at i)
    # is linked to the corner at i of the twin's face, i.e. of next(twin(h)).
    has = twin >= 0
    succ = np.where(has, next_half_edges(m)[twin], -1)    # twin = -1 reads a value that is masked
    nfan, clab = weak_components(succ)
    fan_vertex = np.empty(nfan, dtype=np.int64)
    fan_vertex[clab] = a
    fans = np.bincount(fan_vertex, minlength=n)
    result["fans"] = fans
    result["referenced"] = fans > 0
    # --- connected components (faces across edges; with one fan per vertex this is
    # also the vertices' connectivity)
    fsucc = np.where(has, np.where(has, twin, 0) // 3, -1).reshape(m, 3)
    indptr = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(has.reshape(m, 3).sum(axis=1), out=indptr[1:])
    G = sp.csr_matrix((np.ones(int(indptr[-1]), dtype=np.int8), fsucc[fsucc >= 0], indptr), shape=(m, m))
    result["n_components"], result["face_components"] = csgraph.connected_components(
        G, directed=True, connection="weak")
    if np.any(fans > 1):
        return MeshTopology(**result)
    # --- boundary: with one fan per vertex every boundary vertex has one outgoing
    # boundary half-edge, so the boundary is a union of disjoint loops
    bh = np.flatnonzero(~has)
    if len(bh) == 0:
        result["boundary_loops"], result["boundary_lengths"] = [], np.zeros(0, dtype=np.int64)
        return MeshTopology(**result)
    ba = a[bh]
    nxt = np.full(n, -1, dtype=np.int64)
    nxt[ba] = b[bh]
    _, blab = weak_components(nxt)
    result["boundary_loops"], result["boundary_lengths"] = _cycles_from_smallest(nxt, ba, blab[ba])
    return MeshTopology(**result)


# --------------------------------------------------------------------------
# Disks

@dataclass(frozen=True)
class DiskMesh:
    """A triangle mesh checked to be a topological disk.

    Attributes
    ----------
    V : ndarray, shape (n, 3), float64
    F : ndarray, shape (m, 3), int64
    loop : ndarray, shape (L,), int64
        The boundary vertices in order, the mesh on the left of the loop
        (counterclockwise when the faces are).
    interior : ndarray, shape (k,), int64
        The referenced vertices that are not on the boundary.
    unreferenced : ndarray, shape (r,), int64
        Vertices that no face uses (ignored).
    twin : ndarray, shape (3 m,), int64
        Half-edge ``h = 3 f + c`` runs from ``F[f, c]`` to ``F[f, (c + 1) % 3]``;
        ``twin[h]`` is the opposite half-edge, -1 on the boundary.
    """

    V: np.ndarray
    F: np.ndarray
    loop: np.ndarray
    interior: np.ndarray
    unreferenced: np.ndarray
    twin: np.ndarray
    # (offsets, out) of out_half_edges(), when the check already built them
    _by_vertex: tuple | None = field(default=None, repr=False, compare=False)

    @property
    def n(self):
        return len(self.V)

    def out_half_edges(self):
        """The half-edges leaving each vertex: ``out[offsets[v]:offsets[v + 1]]``
        are those leaving ``v``, in increasing order.

        Returns
        -------
        offsets : ndarray, shape (n + 1,), int64
        out : ndarray, shape (3 m,), int64

        Examples
        --------
        >>> mesh = validated_disk_mesh([[0, 0], [1, 0], [0, 1], [1, 1]], [[0, 1, 2], [1, 3, 2]])
        >>> offsets, out = mesh.out_half_edges()
        >>> out[offsets[1]:offsets[2]].tolist()     # 1 -> 2 in face 0, 1 -> 3 in face 1
        [1, 3]
        """
        if self._by_vertex is None:
            a = self.F.reshape(-1)
            offsets = np.zeros(self.n + 1, dtype=np.int64)
            np.cumsum(np.bincount(a, minlength=self.n), out=offsets[1:])
            object.__setattr__(self, "_by_vertex", (offsets, np.argsort(a, kind="stable")))
        return self._by_vertex

    @classmethod
    def from_topology(cls, V, topology):
        """The disk of checked vertices ``V`` (n, 3) and the
        :func:`mesh_topology` of its faces (refused unless a disk)."""
        loop = topology.raise_unless_disk().boundary_loops[0]
        on_loop = np.zeros(len(V), dtype=bool)
        on_loop[loop] = True
        ref = topology.referenced
        return cls(V=V, F=topology.F, loop=loop, interior=np.flatnonzero(ref & ~on_loop),
                   unreferenced=np.flatnonzero(~ref), twin=topology.twin)


def boundary_loop(F):
    """The ordered boundary loop of a disk-like triangle mesh.

    The loop follows the faces' orientation (the mesh is on its left), so it
    runs counterclockwise when the faces do, and starts at the smallest
    boundary vertex index.

    Parameters
    ----------
    F : array_like, shape (m, 3), int

    Returns
    -------
    ndarray, shape (L,), int64

    Raises
    ------
    ValueError
        If the faces do not form a disk: repeated or negative indices,
        non-manifold edges or vertices, inconsistent orientation, several
        components, no boundary (closed mesh) or several boundary loops.

    Examples
    --------
    >>> boundary_loop([[0, 1, 2], [0, 2, 3]]).tolist()
    [0, 1, 2, 3]
    """
    if mesh_kernels.active(_length(F)) is not None:
        F = checked_faces(F)
        mesh = _certified_disk(np.zeros((int(F.max()) + 1, 3)), F)
        if mesh is not None:
            return mesh.loop
    return mesh_topology(F).raise_unless_disk().boundary_loops[0]


def validated_disk_mesh(V, F):
    """Check that ``(V, F)`` is a disk-like triangle mesh and return it with
    its boundary loop.

    Refused, each with a message that says what was found: NaN or infinite
    coordinates, faces with indices out of range or repeated, non-manifold
    edges or vertices, inconsistent orientation, several connected
    components, a closed mesh (no boundary), several boundary loops, and
    other topology (Euler characteristic not 1).  Vertices that no face uses
    are allowed and listed in ``unreferenced``.

    Parameters
    ----------
    V : array_like, shape (n, 3) (or (n, 2) for a planar mesh), float
    F : array_like, shape (m, 3), int

    Returns
    -------
    DiskMesh

    Examples
    --------
    >>> V = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]
    >>> validated_disk_mesh(V, [[0, 1, 2], [1, 3, 2]]).loop.tolist()
    [0, 1, 3, 2]
    """
    V = checked_vertices(V)
    if mesh_kernels.active(_length(F)) is not None:
        mesh = _certified_disk(V, checked_faces(F, len(V)))
        if mesh is not None:
            return mesh
    return DiskMesh.from_topology(V, mesh_topology(F, len(V)))


def _length(F):
    """``len(F)``, 0 for what has none (refused later by :func:`checked_faces`)."""
    try:
        return len(F)
    except TypeError:
        return 0


def _certified_disk(V, F):
    """The DiskMesh of checked ``V``, ``F`` from the compiled disk certificate, or
    None (no numba, or not certified: :func:`mesh_topology` then says what is
    wrong; both accept exactly the disks)."""
    kernels = mesh_kernels.active(len(F))
    if kernels is None:
        return None
    n = len(V)
    ok, twin, loop, offsets, out = kernels.disk(F, n)
    if not ok:
        return None
    counts = np.diff(offsets)
    interior = counts > 0
    interior[loop] = False
    return DiskMesh(V=V, F=F, loop=loop, interior=np.flatnonzero(interior),
                    unreferenced=np.flatnonzero(counts == 0), twin=twin, _by_vertex=(offsets, out))
