"""Combinatorial topology of surfaces, on top of :func:`hyperbary.mesh.mesh_topology`.

Half-edge ``h = 3 f + c`` goes from ``F[f, c]`` to ``F[f, (c + 1) % 3]`` (as in
:mod:`hyperbary.mesh`); its face is ``h // 3`` and the next half-edge of the
same face is ``next_half_edges(m)[h]``.  ``twin[h]`` is the opposite half-edge
of the neighbouring face (``-1`` on the boundary).

:func:`hyperbary.mesh.mesh_topology` finds edges, twins, fans, components and
boundary loops of an oriented mesh.  What a hyperbolic uniformization needs
besides is here: whether a mesh that is not consistently oriented can be
oriented (:func:`orient_faces`, by a breadth-first search over the faces),
degenerate triangles, a description (:func:`surface_topology`), the refusals
(:func:`check_hyperbolic`), and the cut graph along which the surface is
opened into a disk (:func:`cut_graph`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from .._tolerances import SURFACE_DEGENERATE_TRIANGLE_TOL
from ..mesh import checked_faces, mesh_topology, permutation_cycles

__all__ = [
    "SurfaceTopology",
    "checked_surface_vertices",
    "surface_topology",
    "check_hyperbolic",
    "half_edges",
    "orient_faces",
    "degenerate_triangles",
    "CutGraph",
    "cut_graph",
]


def _edge_pairs(F, n):
    """Pairs of half-edges on the same undirected edge, orientation-agnostic
    (what :func:`~hyperbary.mesh.mesh_topology` stops at): consecutive
    half-edges in the order of their edges, so every face around an edge with
    more than two is paired with the next one.  Returns (h1, h2, same
    direction, the number of faces of each pair's edge)."""
    a = F.ravel()
    b = F[:, [1, 2, 0]].ravel()
    key = np.minimum(a, b) * np.int64(n) + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    sk = key[order]
    same = sk[1:] == sk[:-1]
    _, inv, count = np.unique(sk, return_inverse=True, return_counts=True)
    h1, h2 = order[:-1][same], order[1:][same]
    return h1, h2, a[h1] == a[h2], count[inv[:-1][same]]


def half_edges(F, n=None):
    """Origins, destinations and twins of the half-edges of ``F``.

    Parameters
    ----------
    F : array_like, shape (m, 3), int
    n : int, optional
        Number of vertices (default ``F.max() + 1``).

    Returns
    -------
    orig, dest, twin : ndarray, shape (3m,), int64
        ``twin[h] = -1`` for a boundary half-edge, and also where the
        neighbour traverses the edge in the same direction (inconsistent
        orientation) or the edge is non-manifold.

    Examples
    --------
    >>> o, d, t = half_edges([[0, 1, 2], [0, 2, 3]])
    >>> t.tolist()
    [-1, -1, 3, 2, -1, -1]
    """
    F = checked_faces(F, n)
    n = int(F.max()) + 1 if n is None else int(n)
    h1, h2, same, count = _edge_pairs(F, n)
    ok = ~same & (count == 2)
    twin = np.full(F.size, -1, dtype=np.int64)
    twin[h1[ok]], twin[h2[ok]] = h2[ok], h1[ok]
    return F.ravel(), F[:, [1, 2, 0]].ravel(), twin


def _cycles(succ, items=None):
    """The cycles of the permutation ``succ`` as a list of ordered index
    arrays (of ``items`` where given), each from its smallest element."""
    return [c if items is None else items[c] for c in permutation_cycles(succ)]


def _tree_parity(pred, rel, root_mask):
    """Parity of ``rel`` summed along tree paths to the roots (pointer doubling)."""
    anc = np.where(root_mask, np.arange(len(pred)), pred)
    par = np.where(root_mask, 0, rel).astype(np.int8)
    for _ in range(int(np.ceil(np.log2(len(pred) + 1))) + 1):
        par = par ^ par[anc]
        anc = anc[anc]
    return par


def _orientation(m, h1, h2, same, count):
    """Which faces to flip so that the faces across every two-face edge
    traverse it in opposite directions: a breadth-first tree per component of
    the face graph (each keeps the orientation of its first face), the
    parities propagated along it.  Returns (flip (m,) int8, orientable)."""
    two = count == 2
    f1, f2, sd = h1[two] // 3, h2[two] // 3, same[two]
    gd = sp.csr_matrix((np.r_[sd, sd].astype(float) + 1.0, (np.r_[f1, f2], np.r_[f2, f1])), shape=(m, m))
    _, comp = csgraph.connected_components(gd, directed=False)
    pred = np.full(m, -1)
    roots = np.zeros(m, dtype=bool)
    for r in np.unique(comp, return_index=True)[1]:       # one BFS per component (refused if several)
        _, p = csgraph.breadth_first_order(gd, int(r), directed=False, return_predecessors=True)
        pred[p >= 0] = p[p >= 0]
        roots[r] = True
    # relation between f and its BFS parent: 1 when they must have opposite flips
    rel = np.zeros(m, dtype=np.int8)
    nr = np.flatnonzero(~roots)
    rel[nr] = np.asarray(gd[nr, pred[nr]]).ravel() == 2.0
    flip = _tree_parity(pred, rel, roots)
    return flip, bool(np.all((flip[f1] ^ flip[f2]) == sd))


def degenerate_triangles(V, F):
    """Squared edge lengths and the degenerate triangles of a mesh.

    A triangle is degenerate when twice its area is at most
    ``SURFACE_DEGENERATE_TRIANGLE_TOL`` times the square of its longest edge
    (the sine of its largest angle is ~0; this includes zero-length edges).

    Parameters
    ----------
    V : ndarray, shape (n, 3), float
    F : ndarray, shape (m, 3), int

    Returns
    -------
    l2 : ndarray, shape (m, 3)
        Squared length of the edge opposite each corner.
    degenerate : ndarray, shape (m,), bool

    Examples
    --------
    >>> V = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]])
    >>> degenerate_triangles(V, np.array([[0, 1, 2], [0, 1, 3]]))[1].tolist()
    [True, False]
    """
    e = V[F[:, [2, 0, 1]]] - V[F[:, [1, 2, 0]]]
    l2 = np.einsum("fkd,fkd->fk", e, e)
    area2 = np.linalg.norm(np.cross(e[:, 0], e[:, 1]), axis=1)
    return l2, area2 <= SURFACE_DEGENERATE_TRIANGLE_TOL * l2.max(axis=1)


@dataclass(frozen=True)
class SurfaceTopology:
    """What a triangle mesh is, topologically (see :func:`surface_topology`).

    Attributes
    ----------
    n_vertices, n_edges, n_faces : int
        Referenced vertices, undirected edges, faces.
    euler_characteristic : int
        ``n_vertices - n_edges + n_faces``.
    genus : int or None
        ``(2 - chi - b) / 2`` for an orientable manifold, else None.
    boundary_loops : tuple of ndarray
        Each loop's vertices in order (the surface on the left; of the
        oriented faces, see :func:`orient_faces`, where F is not consistently
        oriented), from its smallest vertex; as vertex sets on a
        non-orientable surface.
    n_components : int
    non_manifold_edges : ndarray, shape (k, 2)
        Edges with more than two faces.
    non_manifold_vertices : ndarray
        Vertices whose faces form more than one fan (not examined where an
        edge is non-manifold or the surface is non-orientable: empty).
    orientable : bool or None
        None when the mesh is not a manifold (the question is moot).
    consistently_oriented : bool
    degenerate_faces : ndarray
        Indices of zero-area faces.
    unreferenced_vertices : ndarray
    """

    n_vertices: int
    n_edges: int
    n_faces: int
    euler_characteristic: int
    genus: int | None
    boundary_loops: tuple
    n_components: int
    non_manifold_edges: np.ndarray
    non_manifold_vertices: np.ndarray
    orientable: bool | None
    consistently_oriented: bool
    degenerate_faces: np.ndarray
    unreferenced_vertices: np.ndarray

    @property
    def is_manifold(self):
        return len(self.non_manifold_edges) == 0 and len(self.non_manifold_vertices) == 0

    @property
    def n_boundary_loops(self):
        return len(self.boundary_loops)

    def _non_manifold(self):
        if len(self.non_manifold_edges):
            return (f"{len(self.non_manifold_edges)} edges with more than two faces "
                    f"(e.g. edge {self.non_manifold_edges[0].tolist()})")
        return (f"{len(self.non_manifold_vertices)} vertices whose faces form several fans "
                f"(e.g. vertex {int(self.non_manifold_vertices[0])})")

    def describe(self):
        """A one-line description, e.g. ``'closed orientable surface of genus 2'``."""
        if not self.is_manifold:
            return f"non-manifold mesh ({self._non_manifold()})"
        if self.n_components != 1:
            return f"mesh with {self.n_components} connected components"
        if not self.orientable:
            return f"non-orientable surface (chi = {self.euler_characteristic}, {self.n_boundary_loops} boundary loops)"
        b = self.n_boundary_loops
        kind = "closed orientable surface" if b == 0 else f"orientable surface with {b} boundary loop{'s' * (b > 1)}"
        return f"{kind} of genus {self.genus} (chi = {self.euler_characteristic})"



def checked_surface_vertices(V):
    """``V`` as a finite float64 array of shape (n, 3), or the TypeError/ValueError saying what
    it is instead (the vertex check of the genus-0 and annulus uniformizations).

    Examples
    --------
    >>> checked_surface_vertices([[0, 0, 1]]).dtype
    dtype('float64')
    """
    if isinstance(V, (str, bytes)) or V is None:
        raise TypeError(f"V must be an (n, 3) array of floats; got {type(V).__name__}")
    Va = np.asarray(V)
    if Va.dtype == object or not np.issubdtype(Va.dtype, np.number) or np.iscomplexobj(Va):
        raise TypeError(f"V must be an (n, 3) array of real numbers; got dtype {Va.dtype}")
    Va = Va.astype(np.float64)
    if Va.ndim != 2 or Va.shape[1] != 3:
        raise ValueError(f"V must have shape (n, 3); got shape {Va.shape}")
    if not np.isfinite(Va).all():
        raise ValueError("V contains NaN or infinite values")
    return Va

def surface_topology(V, F):
    """Euler characteristic, genus, boundary, manifoldness and orientability of a mesh.

    Parameters
    ----------
    V : array_like, shape (n, 3)
    F : array_like, shape (m, 3), int
        Checked with :func:`hyperbary.mesh.checked_faces` (a face repeating
        an index is refused: it is no triangle).

    Returns
    -------
    SurfaceTopology

    Notes
    -----
    Edges, fans, components and boundary loops are those of
    :func:`hyperbary.mesh.mesh_topology` -- of F, or, where F is not
    consistently oriented, of F oriented by :func:`orient_faces`.
    Orientability is decided by that breadth-first orientation: a Moebius
    strip cannot be oriented and is reported ``orientable=False``, while a
    mesh that merely has some faces flipped is ``orientable=True,
    consistently_oriented=False`` (:func:`orient_faces` repairs it).

    Examples
    --------
    >>> from hyperbary.surface.examples import torus
    >>> surface_topology(*torus()).describe()
    'closed orientable surface of genus 1 (chi = 0)'
    """
    V = np.asarray(V, dtype=np.float64)
    if V.ndim != 2 or V.shape[1] != 3:
        raise ValueError(f"V must have shape (n, 3); got {V.shape}")
    n = len(V)
    F = checked_faces(F, n)
    m = len(F)
    topo = mesh_topology(F, n)
    used = np.bincount(F.ravel(), minlength=n) > 0
    nm_edges = topo.edge_vertices(topo.nonmanifold_edges)
    consistent = topo.twin is not None
    orientable = None
    nm_vertices = np.zeros(0, dtype=np.int64)
    h1, h2, same, count = _edge_pairs(F, n)
    if len(nm_edges) == 0:
        if not consistent:
            flip, orientable = _orientation(m, h1, h2, same, count)
            if orientable:
                G = F.copy()
                G[flip == 1] = G[flip == 1][:, ::-1]
                topo = mesh_topology(G, n)
        else:
            orientable = True
    if topo.fans is not None:
        nm_vertices = topo.nonmanifold_vertices
    if topo.n_components is not None:
        ncomp = int(topo.n_components)
    else:                          # faces joined across any shared edge, whatever its faces or directions
        g = sp.csr_matrix((np.ones(len(h1)), (h1 // 3, h2 // 3)), shape=(m, m))
        ncomp = int(csgraph.connected_components(g, directed=False)[0])
    manifold = len(nm_edges) == 0 and len(nm_vertices) == 0
    if topo.boundary_loops is not None:
        loops = tuple(topo.boundary_loops)
    elif len(nm_edges) == 0:
        # non-orientable: the loops as vertex sets only (their order needs an orientation)
        be = topo.edge_vertices(topo.edge_keys[topo.edge_faces == 1])
        gb = sp.csr_matrix((np.ones(len(be)), (be[:, 0], be[:, 1])), shape=(n, n))
        _, lab = csgraph.connected_components(gb, directed=False)
        vs = np.unique(be)
        loops = tuple(vs[lab[vs] == k] for k in np.unique(lab[vs]))
    else:
        loops = ()
    if not manifold:
        orientable = None
    chi = topo.euler_characteristic
    genus = (2 - chi - len(loops)) // 2 if (manifold and orientable) else None
    return SurfaceTopology(
        n_vertices=int(used.sum()), n_edges=len(topo.edge_keys), n_faces=int(m), euler_characteristic=chi,
        genus=genus, boundary_loops=loops, n_components=ncomp,
        non_manifold_edges=nm_edges, non_manifold_vertices=nm_vertices,
        orientable=orientable, consistently_oriented=bool(consistent and manifold),
        degenerate_faces=np.flatnonzero(degenerate_triangles(V, F)[1]), unreferenced_vertices=np.flatnonzero(~used))


def orient_faces(F):
    """Flip faces so that an orientable manifold mesh is consistently oriented.

    Each component keeps the orientation of its first face.

    Raises
    ------
    ValueError
        If the mesh is non-manifold or non-orientable.

    Examples
    --------
    >>> orient_faces([[0, 1, 2], [0, 2, 3], [0, 3, 4][::-1]]).tolist()
    [[0, 1, 2], [0, 2, 3], [0, 3, 4]]
    """
    F = checked_faces(F)
    n = int(F.max()) + 1
    h1, h2, same, count = _edge_pairs(F, n)
    if (count > 2).any():
        raise ValueError("cannot orient a non-manifold mesh (edges with more than two faces)")
    flip, orientable = _orientation(len(F), h1, h2, same, count)
    if not orientable:
        raise ValueError("the mesh is non-orientable (e.g. a Moebius strip): no consistent orientation exists")
    out = F.copy()
    out[flip == 1] = out[flip == 1][:, ::-1]
    return out


def check_hyperbolic(topo):
    """Raise ValueError unless ``topo`` is a surface that carries a hyperbolic metric.

    Accepted: connected, orientable, consistently oriented manifolds without
    degenerate triangles or unreferenced vertices, with ``chi < 0``.

    Examples
    --------
    >>> from hyperbary.surface.examples import sphere
    >>> check_hyperbolic(surface_topology(*sphere()))
    Traceback (most recent call last):
    ...
    ValueError: the mesh is a sphere (closed, chi = 2): a sphere has no hyperbolic metric (its metrics of constant curvature are spherical)
    """
    if not topo.is_manifold:
        raise ValueError(f"the mesh is non-manifold: {topo._non_manifold()}")
    if topo.n_components != 1:
        raise ValueError(f"the mesh has {topo.n_components} connected components; uniformize one at a time")
    if not topo.orientable:
        raise ValueError("the mesh is non-orientable (a Moebius strip or a surface containing one): "
                         "the hyperbolic uniformization needs an orientable surface")
    if not topo.consistently_oriented:
        raise ValueError("the faces are not consistently oriented (the surface is orientable): "
                         "fix them with hyperbary.surface.orient_faces(F)")
    if len(topo.degenerate_faces):
        raise ValueError(f"the mesh has {len(topo.degenerate_faces)} degenerate (zero-area) triangles, "
                         f"e.g. face {int(topo.degenerate_faces[0])}")
    if len(topo.unreferenced_vertices):
        raise ValueError(f"the mesh has {len(topo.unreferenced_vertices)} unreferenced vertices, e.g. "
                         f"{int(topo.unreferenced_vertices[0])}: remove them (scale factors are per vertex)")
    chi, b = topo.euler_characteristic, topo.n_boundary_loops
    if chi >= 0:
        if b == 0 and chi == 2:
            raise ValueError("the mesh is a sphere (closed, chi = 2): a sphere has no hyperbolic metric "
                             "(its metrics of constant curvature are spherical)")
        if b == 0 and chi == 0:
            raise ValueError("the mesh is a torus (closed, genus 1, chi = 0): its constant-curvature metric is "
                             "flat, not hyperbolic")
        if b == 1 and chi == 1:
            raise ValueError("the mesh is a disk (chi = 1): it has no hyperbolic metric with geodesic boundary; "
                             "use hyperbary.parameterize to map it into the Poincare disk")
        if b == 2 and chi == 0:
            raise ValueError("the mesh is an annulus (chi = 0): its metric with geodesic boundary is flat; "
                             "use parameterize (after cutting it open) for a map into the disk")
        raise ValueError(f"chi = {chi} >= 0: no hyperbolic metric")
    return topo


# ---------------------------------------------------------------------------
# cut graph


@dataclass(frozen=True)
class CutGraph:
    """A cut graph: the surface cut along it is a topological disk.

    Attributes
    ----------
    faces : ndarray (m, 3)
    twin : ndarray (3m,)
        Half-edge twins (-1 on the boundary).
    edge_of : ndarray (3m,)
        Undirected edge index of each half-edge.
    edges : ndarray (E, 2)
    is_cut : ndarray (E,) bool
        Edges of the cut graph: the seams and the mesh boundary.
    is_boundary : ndarray (E,) bool
    root : int
        Root face of the dual tree.
    parent : ndarray (m,)
        Parent face in the dual spanning tree (-1 at the root).
    parent_half_edge : ndarray (m,)
        Half-edge of each face shared with its parent (-1 at the root).
    depth : ndarray (m,)
        Depth of each face in the dual tree.
    tree_edges : ndarray
        A spanning tree of the cut graph (edge indices).
    generator_edges : ndarray
        The edges of the cut graph outside its spanning tree
        (``2g + b`` of them; ``2g`` for a closed surface): their dual loops
        generate the fundamental group.
    """

    faces: np.ndarray
    twin: np.ndarray
    edge_of: np.ndarray
    edges: np.ndarray
    is_cut: np.ndarray
    is_boundary: np.ndarray
    root: int
    parent: np.ndarray
    parent_half_edge: np.ndarray
    depth: np.ndarray
    tree_edges: np.ndarray
    generator_edges: np.ndarray


def _tree_depth(parent, root):
    anc = parent.copy()
    anc[root] = root
    d = (np.arange(len(parent)) != root).astype(np.int64)
    for _ in range(int(np.ceil(np.log2(len(parent) + 1))) + 1):
        d = d + d[anc]
        anc = anc[anc]
    return d


def cut_graph(F, n, weights=None):
    """Tree-cotree cut graph of a mesh, with the boundary loops joined to it.

    The dual spanning tree is a shortest-path tree (hyperbolic lengths of the
    dual edges given by ``weights``) from a face near the middle of the mesh,
    so that the domain laid out across it is compact; the cut graph is the set
    of edges not crossed by it, with its dangling branches pruned (the
    primal tree's branches that lead nowhere).  The surface cut along it is a
    disk.

    Parameters
    ----------
    F : ndarray (m, 3)
        Consistently oriented faces of a connected manifold.
    n : int
        Number of vertices.
    weights : ndarray (m, 3), optional
        Length of each face's edges (edge opposite corner k); a dual edge
        weighs the mean edge length of its two faces.  Default: 1.

    Returns
    -------
    CutGraph

    Examples
    --------
    >>> from hyperbary.surface.examples import genus_surface
    >>> V, F = genus_surface(2, resolution=8)
    >>> cg = cut_graph(F, len(V))
    >>> len(cg.generator_edges)              # 2 g
    4
    """
    F = checked_faces(F, n)
    m = len(F)
    topo = mesh_topology(F, n)
    topo.raise_if_not_manifold("surface")
    twin = topo.twin
    edges = topo.edge_vertices(topo.edge_keys)
    a, b = F.ravel(), F[:, [1, 2, 0]].ravel()
    eof = np.searchsorted(topo.edge_keys, np.minimum(a, b) * np.int64(n) + np.maximum(a, b))
    E = len(edges)
    is_boundary = np.zeros(E, dtype=bool)
    is_boundary[eof[twin < 0]] = True
    hin = np.flatnonzero(twin >= 0)
    fa, fb = hin // 3, twin[hin] // 3
    w = np.ones(m) if weights is None else np.asarray(weights, dtype=float).mean(axis=1)
    ww = 0.5 * (w[fa] + w[fb]) + 1e-300
    # keep one half-edge per (face, face) pair: csgraph would add duplicate weights
    key = fa * m + fb
    ukey, first = np.unique(key, return_index=True)
    hsel = hin[first]
    G = sp.csr_matrix((ww[first], (fa[first], fb[first])), shape=(m, m))

    def far(src):
        d, p = csgraph.dijkstra(G, directed=True, indices=src, return_predecessors=True)
        return d, p

    d0, _ = far(0)
    A = int(np.argmax(np.where(np.isfinite(d0), d0, -1)))
    dA, pA = far(A)
    B = int(np.argmax(np.where(np.isfinite(dA), dA, -1)))
    # the face halfway along the path A -> B (a cheap approximate centre)
    path = [B]
    while path[-1] != A:                        # one path, O(diameter) steps
        path.append(int(pA[path[-1]]))
    path = np.array(path)
    root = int(path[np.argmin(np.abs(dA[path] - 0.5 * dA[B]))])
    dist, parent = csgraph.dijkstra(G, directed=True, indices=root, return_predecessors=True)
    parent = parent.astype(np.int64)
    parent[parent < 0] = -1
    if np.any(parent[np.arange(m) != root] < 0):
        raise ValueError("the face graph is disconnected")
    nonroot = np.flatnonzero(np.arange(m) != root)
    # half-edge of f shared with its parent
    k = nonroot * m + parent[nonroot]
    pos = np.searchsorted(ukey, k)
    ph = np.full(m, -1)
    ph[nonroot] = hsel[pos]
    in_tree = np.zeros(E, dtype=bool)
    in_tree[eof[ph[nonroot]]] = True
    is_cut = ~in_tree
    # prune dangling branches: repeatedly drop cut edges with an endpoint of degree 1
    ce = np.flatnonzero(is_cut)
    deg = np.bincount(edges[ce].ravel(), minlength=n).astype(np.int64)
    ssum = np.bincount(edges[ce].ravel(), weights=np.repeat(ce, 2).astype(float), minlength=n).astype(np.int64)
    leaves = np.flatnonzero(deg == 1)
    while len(leaves):                         # one round per branch length, each round vectorized
        e = np.unique(ssum[leaves])
        is_cut[e] = False
        ends = edges[e].ravel()
        np.subtract.at(deg, ends, 1)
        np.subtract.at(ssum, ends, np.repeat(e, 2))
        leaves = np.unique(ends[deg[ends] == 1])
    # spanning tree of the cut graph; the edges outside it generate homology.  Greedy system of
    # loops (Erickson & Whittlesey 2005): the tree keeps the edges whose dual loops through the
    # root are longest, so the generator edges left out have the shortest loops, and the deck
    # transformations built from them stay small (well-conditioned products).
    ce = np.flatnonzero(is_cut)
    hf = np.arange(3 * m) // 3
    sigma = np.zeros(E)
    np.add.at(sigma, eof, dist[hf])
    sigma[is_boundary] *= 2.0
    wmax = sigma[ce].max() + 1.0
    T = csgraph.minimum_spanning_tree(
        sp.csr_matrix((wmax - sigma[ce] + 1.0, (edges[ce, 0], edges[ce, 1])), shape=(n, n)))
    T = T.tocoo()
    lo, hi = np.minimum(T.row, T.col), np.maximum(T.row, T.col)
    ekey = edges[:, 0] * n + edges[:, 1]
    tree_e = np.searchsorted(ekey, lo.astype(np.int64) * n + hi)
    gen = np.setdiff1d(ce, tree_e)
    return CutGraph(faces=F, twin=twin, edge_of=eof, edges=edges, is_cut=is_cut, is_boundary=is_boundary,
                    root=root, parent=parent, parent_half_edge=ph, depth=_tree_depth(parent, root),
                    tree_edges=tree_e, generator_edges=gen)
