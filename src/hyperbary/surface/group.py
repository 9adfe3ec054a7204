"""The deck group of a uniformized surface: side pairings, a canonical basis,
boundary holonomies.

The surface cut along its cut graph is laid out as a disk ``D`` in H^2; each
seam of the cut graph (a chain of cut edges between branch points) appears
twice on the boundary of ``D``, as sides ``A`` (met first walking around the
boundary of D counter-clockwise) and ``B``.  Its *side pairing* is the
Lorentz matrix ``g`` with ``g(B) = A``: the copy ``g D`` of the domain is
the neighbour of ``D`` across ``A``.  An orientation-preserving isometry is
fixed by the images of a point and a direction, so ``g`` is computed from the
two copies of one seam edge (:func:`isometry_from_frames`) and checked on
every other edge of the seam.

Canonical basis (closed surfaces)
---------------------------------
The ``2g`` cut edges outside a spanning tree ``T`` of the cut graph
(``CutGraph.generator_edges``, a greedy, shortest system of loops) have as
side pairings the holonomies of their dual loops.  Walking once around the
thickened tree ``T`` (a contractible loop) crosses each of them twice, in
opposite directions: the crossings spell a one-vertex surface word of length
``4g`` whose product is the identity (the dual complex with the dual tree
contracted has one vertex and, with ``T``'s vertex cells merged, one face).
Note that the boundary word of ``D`` itself is *not* such a relation: ``D``
has ``4g - 2`` or so vertex classes, not one.  The classical cut-and-paste
normalisation (Nielsen substitutions ``x -> x A``, ``y -> y B A``, ...)
brings the word to ``a1 b1 a1^-1 b1^-1 ... ag bg ag^-1 bg^-1``, every new
letter tracked as a product of the old matrices (in SU(1, 1)).  Which linked
pair to take at each step is free; the matrices' entries grow like
exp(word length) and float64 loses the relation with them, so a beam search
looks for a well-conditioned sequence (genus 4, fertility: 5e-9).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from .._tolerances import (
    SURFACE_COMMUTATOR_MARGIN,
    SURFACE_COMMUTATOR_TOL,
    SURFACE_NORMALISE_BEAMS,
    SURFACE_SEAM_CANDIDATES,
    SURFACE_SEAM_GROSS_TOL,
    SURFACE_SEAM_TOL,
)
from ..isometries import Mobius, lorentz_to_mobius, mobius_to_lorentz
from ..mesh import next_half_edges
from .layout import _translate_to_zero
from .topology import _cycles

__all__ = ["isometry_from_frames", "lorentz_inverse", "translation_length", "SurfaceGroup",
           "surface_group", "canonical_basis", "commutator_product"]

_J = np.diag([1.0, 1.0, -1.0])


def lorentz_inverse(L):
    """Inverse of Lorentz matrices, ``J L^T J`` (exact).

    Examples
    --------
    >>> from hyperbary.isometries import boost
    >>> bool(np.allclose(lorentz_inverse(boost(1.0)) @ boost(1.0), np.eye(3)))
    True
    """
    L = np.asarray(L, dtype=np.float64)
    return _J @ np.swapaxes(L, -1, -2) @ _J


def _su_from_frames(ua, sa, ub, ua2, sa2, ub2):
    """SU(1, 1) coefficients ``(alpha, beta)`` of the isometry a -> a2, direction a->b -> a2->b2.

    ``T_{a2}^-1 o R_theta o T_{a1}`` with ``T_a(z) = (z - a) / (1 - conj(a) z)``,
    written out; everything from disk points with their accurate ``1 - |u|^2``.
    """
    w1 = _translate_to_zero(ua, sa, ub)
    w2 = _translate_to_zero(ua2, sa2, ub2)
    e = np.sqrt((w2 / np.abs(w2)) / (w1 / np.abs(w1)))         # e^{i theta / 2}
    r = 1.0 / np.sqrt(sa * sa2)
    alpha = (e - ua2 * np.conj(ua) / e) * r
    beta = (ua2 / e - ua * e) * r
    return alpha, beta


def _lorentz_from_su(a, b):
    """Vectorized ``mobius_to_lorentz`` (same closed form)."""
    ap, am, ab, abc = a * a + b * b, a * a - b * b, a * b, a * np.conj(b)
    rows = [np.stack([ap.real, -am.imag, 2.0 * ab.real], -1),
            np.stack([ap.imag, am.real, 2.0 * ab.imag], -1),
            np.stack([2.0 * abc.real, -2.0 * abc.imag, np.abs(a) ** 2 + np.abs(b) ** 2], -1)]
    return np.stack(rows, -2)


def _disk(X):
    X = np.asarray(X, dtype=np.float64)
    return (X[..., 0] + 1j * X[..., 1]) / (1.0 + X[..., 2]), 2.0 / (1.0 + X[..., 2])


def isometry_from_frames(a, b, a2, b2):
    """The orientation-preserving isometry taking ``a`` to ``a2`` and the direction ``a -> b`` to ``a2 -> b2``.

    When ``d(a, b) = d(a2, b2)`` it takes ``b`` to ``b2``.  Computed as a
    Moebius map (translations to 0 and a rotation) from the disk images with
    their ``1 - |u|^2``, which keeps the digits near the rim, then written as
    a Lorentz matrix.

    Parameters
    ----------
    a, b, a2, b2 : ndarray (..., 3)
        Hyperboloid points, ``a != b`` and ``a2 != b2``.

    Returns
    -------
    ndarray (..., 3, 3)

    Examples
    --------
    >>> from hyperbary.isometries import boost, rotation, apply_lorentz
    >>> L = boost(0.7, 1.0) @ rotation(0.3)
    >>> a, b = np.array([0.0, 0.0, 1.0]), np.array([np.sinh(0.5), 0.0, np.cosh(0.5)])
    >>> bool(np.allclose(isometry_from_frames(a, b, L @ a, L @ b), L))
    True
    """
    ua, sa = _disk(a)
    ub, _ = _disk(b)
    ua2, sa2 = _disk(a2)
    ub2, _ = _disk(b2)
    return _lorentz_from_su(*_su_from_frames(ua, sa, ub, ua2, sa2, ub2))


def translation_length(L):
    """Translation length ``acosh((tr L - 1) / 2)`` of hyperbolic elements of SO+(2, 1).

    Examples
    --------
    >>> from hyperbary.isometries import boost
    >>> round(float(translation_length(boost(1.25))), 12)
    1.25
    """
    tr = np.trace(np.asarray(L, float), axis1=-2, axis2=-1)
    return np.arccosh(np.maximum((tr - 1.0) / 2.0, 1.0))


def _su(L):
    """SU(1, 1) matrix ``[[a, b], [conj b, conj a]]`` of a Lorentz matrix (sign arbitrary)."""
    with np.errstate(all="ignore"):                  # huge matrices: report, don't warn
        m = lorentz_to_mobius(L)                      # raises ValueError when the digits are gone
    return np.array([[m.a, m.b], [np.conj(m.b), np.conj(m.a)]])


def _su_inv(S):
    return np.array([[np.conj(S[0, 0]), -S[0, 1]], [-S[1, 0], S[0, 0]]]) if S.shape == (2, 2) else None


#: Extended precision for the SU(1, 1) products (80-bit on x86-64; float64 where the platform has none).
_XC = np.clongdouble


def _lorentz(S):
    a, b = complex(S[0, 0]), complex(S[0, 1])
    q = abs(a) ** 2 - abs(b) ** 2
    if not q > 0:
        raise ValueError("the SU(1, 1) product lost all its digits")
    nrm = np.sqrt(q)                                  # rounding only: keep |a|^2 - |b|^2 = 1
    return mobius_to_lorentz(Mobius(a / nrm, b / nrm))


def commutator_product(basis):
    """``prod_i [a_i, b_i]`` with ``[a, b] = a b a^-1 b^-1``, for ``basis (2g, 3, 3)``.

    The products are taken in SU(1, 1) (the exact double cover, whose
    entries are about the square roots of the Lorentz ones, so that rounding
    grows half as fast), in extended precision where the platform has it,
    and the result mapped back to a Lorentz matrix: this evaluates the
    product of the given float64 matrices, not the rounding of a float64
    evaluation (for a genus-4 basis with entries ~1e6, plain float64
    Lorentz products lose ~1e-2 to rounding alone).

    Examples
    --------
    >>> commutator_product(np.stack([np.eye(3)] * 2)).round(12).tolist() == np.eye(3).tolist()
    True
    """
    R = np.eye(2, dtype=_XC)
    for i in range(0, len(basis), 2):
        a, b = _su(basis[i]).astype(_XC), _su(basis[i + 1]).astype(_XC)
        R = R @ a @ b @ _su_inv(a) @ _su_inv(b)
    return _lorentz(R)


@dataclass(frozen=True)
class SurfaceGroup:
    """Side pairings of a laid-out cut surface (see :func:`surface_group`).

    Attributes
    ----------
    generators : ndarray (s, 3, 3)
        One side pairing per seam, ``g(B) = A``.
    side_a, side_b : tuple of ndarray
        Half-edges of each seam's sides A and B (faces on their left).
    seam_of_edge : ndarray (E,)
        Seam (generator) index of each edge; -1 off the seams.
    boundary_cycle : ndarray
        Half-edges around the boundary of the domain, counter-clockwise.
    seam_mismatch : float
        Largest hyperbolic distance between a seam vertex on side A and the
        image of its copy on side B.
    matrix_mismatch : float
        Largest ``|M_e - g| / |g|`` (max norm) over the seam edges ``e``.
    edge_pairing : ndarray (3m, 3, 3)
        For every half-edge ``h`` the matrix carrying the copy of the face
        across ``h`` to the copy adjacent to ``h``'s face (I off the seams).
    """

    generators: np.ndarray
    side_a: tuple
    side_b: tuple
    seam_of_edge: np.ndarray
    boundary_cycle: np.ndarray
    seam_mismatch: float
    matrix_mismatch: float
    seam_half_edges: np.ndarray
    seam_matrices: np.ndarray
    generators_su: np.ndarray = None


def _positions(lay, h):  # noqa: D401 (hyperboloid positions, for callers outside the hot path)
    """Laid-out positions of the origin and destination of half-edges ``h``."""
    f, c = h // 3, h % 3
    W = lay.wedge
    return lay.X[W[f, c]], lay.X[W[f, (c + 1) % 3]]


def surface_group(cut, lay):
    """Side pairings of the layout ``lay`` of the cut surface ``cut``.

    Returns
    -------
    SurfaceGroup

    Raises
    ------
    RuntimeError
        If the boundary of the domain is not one cycle (the cut graph does
        not cut the surface into a disk) or a seam is not carried onto its
        partner by one isometry (to :data:`SURFACE_SEAM_TOL`).
    """
    twin, eof = cut.twin, cut.edge_of
    cutm = cut.is_cut
    H = np.flatnonzero(cutm[eof])                       # the domain's boundary half-edges
    # successor around the domain: rotate about the destination inside the domain
    nxt = next_half_edges(len(cut.faces))
    cur = nxt[H]
    todo = ~cutm[eof[cur]]
    while todo.any():                                   # one round per step of the fans
        cur[todo] = nxt[twin[cur[todo]]]
        todo = ~cutm[eof[cur]]
    loc = np.full(3 * len(cut.faces), -1)
    loc[H] = np.arange(len(H))
    cycles = _cycles(loc[cur])
    if len(cycles) != 1:
        raise RuntimeError(f"the cut surface's boundary has {len(cycles)} cycles; it is not a disk")
    cyc = H[cycles[0]]
    # chains of the cut graph: cut edges joined at vertices of degree 2
    edges = cut.edges
    ce = np.flatnonzero(cutm)
    n = int(edges.max()) + 1
    deg = np.bincount(edges[ce].ravel(), minlength=n)
    ends = np.stack([edges[ce].ravel(), np.repeat(ce, 2)], 1)
    ends = ends[np.argsort(ends[:, 0], kind="stable")]
    two = deg[ends[:, 0]] == 2
    e2 = ends[two, 1].reshape(-1, 2)
    E = len(edges)
    G = sp.csr_matrix((np.ones(len(e2)), (e2[:, 0], e2[:, 1])), shape=(E, E))
    _, chain = csgraph.connected_components(G, directed=False)
    lab = chain[eof[cyc]]
    # start the cycle where the chain changes, so that no run wraps around
    change = np.flatnonzero(lab != np.roll(lab, 1))
    if len(change):
        cyc = np.roll(cyc, -change[0])
        lab = chain[eof[cyc]]
    pos = np.full(3 * len(cut.faces), -1)
    pos[cyc] = np.arange(len(cyc))
    seam = ~cut.is_boundary[eof[cyc]]
    sh = cyc[seam]
    first = pos[sh] < pos[twin[sh]]
    ha = sh[first]                                     # side-A half-edges, in boundary order
    # generators numbered by first appearance
    ch = chain[eof[ha]]
    uch, firstpos = np.unique(ch, return_index=True)
    uch = uch[np.argsort(firstpos)]
    gid = np.full(chain.max() + 1, -1)
    gid[uch] = np.arange(len(uch))
    seam_of_edge = np.full(E, -1)
    seam_of_edge[eof[ha]] = gid[ch]
    # one matrix per side-A edge: B copy -> A copy, as a Moebius map from the disk positions
    U = lay.uv[:, 0] + 1j * lay.uv[:, 1]
    S = lay.s
    W = lay.wedge

    def ends(h):
        f, c = h // 3, h % 3
        return W[f, c], W[f, (c + 1) % 3]

    xa, ya = ends(ha)
    yb, xb = ends(twin[ha])                            # the twin goes y -> x
    al, be = _su_from_frames(U[xb], S[xb], U[yb], U[xa], S[xa], U[ya])
    M = _lorentz_from_su(al, be)
    g = gid[ch]
    # representative edge of each seam: the one whose isometry misses the seam's other edges least.
    # An error of the matrix grows like sinh(distance) along the seam, so an edge in the middle of a
    # long seam is much better than one at an end; a few candidates spread along each seam are tried.

    def miss(alpha, beta, src, dst):
        den = np.conj(beta) * U[src] + np.conj(alpha)
        w = (alpha * U[src] + beta) / den
        sw = S[src] / np.abs(den) ** 2
        return 2.0 * np.arcsinh(np.abs(w - U[dst]) / np.sqrt(sw * S[dst]))

    ns = len(uch)
    rep = np.zeros(ns, dtype=np.int64)
    worst = np.zeros(ns)
    for k in range(ns):                                 # a loop over the seams (6g - 3 + ...)
        idx = np.flatnonzero(g == k)
        cands = idx[np.unique(np.linspace(0, len(idx) - 1, min(len(idx), SURFACE_SEAM_CANDIDATES)).astype(int))]
        best = (np.inf, idx[0])
        for c in cands:
            e = max(miss(al[c], be[c], xb[idx], xa[idx]).max(), miss(al[c], be[c], yb[idx], ya[idx]).max())
            if e < best[0]:
                best = (e, c)
        worst[k], rep[k] = best
    gens = M[rep]
    mis = float(worst.max()) if ns else 0.0
    Gx = gens[g]
    mm = float((np.abs(M - Gx).max(axis=(1, 2)) / np.abs(Gx).max(axis=(1, 2))).max()) if len(ha) else 0.0
    side_a = tuple(ha[g == k] for k in range(len(gens)))
    side_b = tuple(twin[ha[g == k]] for k in range(len(gens)))
    if mis > SURFACE_SEAM_GROSS_TOL:
        raise RuntimeError(f"a seam is not carried onto its partner by one isometry: mismatch {mis:.3g} "
                           f"(hyperbolic distance) > {SURFACE_SEAM_GROSS_TOL:g}")
    if mis > SURFACE_SEAM_TOL:
        warnings.warn(f"a seam is carried onto its partner only to {mis:.3g} (hyperbolic distance) > {SURFACE_SEAM_TOL:g}: "
                      "the domain reaches far towards the rim", RuntimeWarning, stacklevel=3)
    return SurfaceGroup(generators=gens, side_a=side_a, side_b=side_b, seam_of_edge=seam_of_edge,
                        boundary_cycle=cyc, seam_mismatch=mis, matrix_mismatch=mm,
                        seam_half_edges=ha, seam_matrices=M,
                        generators_su=np.stack([al[rep], be[rep]], -1) if len(ha) else np.zeros((0, 2), complex))


def _half_edge_pairing(cut, grp):
    """Crossing matrix per half-edge in SU(1, 1), ``(alpha, beta)`` (identity off the seams)."""
    m3 = 3 * len(cut.faces)
    X = np.zeros((m3, 2), dtype=complex)
    X[:, 0] = 1.0
    for k, (a, b) in enumerate(zip(grp.side_a, grp.side_b)):
        al, be = grp.generators_su[k]
        X[a] = [al, be]
        X[b] = [np.conj(al), -be]                   # the inverse
    return X


def _su_mul(P, Q):
    """Products of SU(1, 1) elements given as (..., 2) arrays (alpha, beta)."""
    a1, b1, a2, b2 = P[..., 0], P[..., 1], Q[..., 0], Q[..., 1]
    return np.stack([a1 * a2 + b1 * np.conj(b2), a1 * b2 + b1 * np.conj(a2)], -1)


def boundary_holonomies(cut, grp, loops_half_edges):
    """Holonomy of each boundary loop: the deck transformation along it.

    Parameters
    ----------
    loops_half_edges : list of ndarray
        Each mesh boundary loop as its half-edges in order.

    Returns
    -------
    ndarray (b, 3, 3)
        ``H`` maps the copy of the loop's first face to the copy reached by
        developing once around the loop; hyperbolic, its axis is the lift of
        the (geodesic) boundary loop and its translation length the loop's
        length.  Products are taken in SU(1, 1).
    """
    X = _half_edge_pairing(cut, grp)
    twin = cut.twin
    nxt = next_half_edges(len(cut.faces))
    out = []
    for hs in loops_half_edges:                     # a loop over the b boundary loops
        # fans at each loop vertex, from face(h_i) to face(h_{i+1}), vectorized over the loop
        T = np.zeros((len(hs), 2), dtype=complex)
        T[:, 0] = 1.0
        g = nxt[hs]
        todo = twin[g] >= 0
        while todo.any():
            T[todo] = _su_mul(T[todo], X[g[todo]])
            g[todo] = nxt[twin[g[todo]]]
            todo = twin[g] >= 0
        Hm = np.array([1.0 + 0j, 0j])
        for t in T[(T[:, 1] != 0) | (T[:, 0] != 1)]:     # only the fans that cross a seam
            Hm = _su_mul(Hm, t)
        out.append(_lorentz_from_su(Hm[0], Hm[1]))
    return np.array(out).reshape(-1, 3, 3)


def canonical_basis(cut, grp, genus):
    """A canonical basis ``a1, b1, ..., ag, bg`` with ``prod [a_i, b_i] = I``.

    The relator comes from the walk around the (thickened) spanning tree
    ``cut.tree_edges`` of the cut graph: it crosses each generator edge twice,
    in opposite directions, and the product of the crossing matrices along
    this contractible loop is the identity.  The dual complex with the dual
    tree contracted has one vertex, so the word is a one-vertex surface word
    of length 4g, normalised by :func:`_normalise`.

    Parameters
    ----------
    cut : CutGraph
    grp : SurfaceGroup
    genus : int

    Returns
    -------
    basis : ndarray (2g, 3, 3)
    error : float
        ``max |prod [a_i, b_i] - I|``.
    """
    gen_e = cut.generator_edges
    if len(gen_e) != 2 * genus:
        raise RuntimeError(f"the cut graph has {len(gen_e)} generator edges, expected 2g = {2 * genus}")
    eof, twin = cut.edge_of, cut.twin
    m3 = 3 * len(cut.faces)
    in_tree = np.zeros(len(cut.edges), dtype=bool)
    in_tree[cut.tree_edges] = True
    letter = np.full(len(cut.edges), -1)
    letter[gen_e] = np.arange(len(gen_e))
    is_a = np.zeros(m3, dtype=bool)
    is_a[grp.seam_half_edges] = True
    HT = np.flatnonzero(in_tree[eof])
    nxt = next_half_edges(m3 // 3)
    cur = nxt[HT]
    rec_i, rec_step, rec_h = [], [], []
    step = 0
    todo = ~in_tree[eof[cur]]
    while todo.any():                                   # rotate about each tree vertex, vectorized
        k = np.flatnonzero(todo)
        crossing = letter[eof[cur[k]]] >= 0
        rec_i.append(k[crossing]); rec_step.append(np.full(crossing.sum(), step)); rec_h.append(cur[k[crossing]])
        cur[k] = nxt[twin[cur[k]]]
        todo = ~in_tree[eof[cur]]
        step += 1
    loc = np.full(m3, -1)
    loc[HT] = np.arange(len(HT))
    cycles = _cycles(loc[cur])
    if len(cycles) != 1:
        raise RuntimeError("the walk around the cut graph's spanning tree is not one cycle")
    rank = np.empty(len(HT), np.int64)
    rank[cycles[0]] = np.arange(len(HT))
    ri, rs, rh = (np.concatenate(x) if x else np.zeros(0, np.int64) for x in (rec_i, rec_step, rec_h))
    o = np.lexsort((rs, rank[ri]))
    hs = rh[o]
    ids = letter[eof[hs]]
    sign = np.where(is_a[hs], 1, -1)
    mats = {}
    for h, i in zip(hs[sign > 0], ids[sign > 0]):      # 2g entries
        mats[int(i)] = grp.generators[grp.seam_of_edge[eof[h]]]
    word = [(int(i), int(s)) for i, s in zip(ids, sign)]
    best = None
    for beam in SURFACE_NORMALISE_BEAMS:                        # widen the search only when needed
        basis = _normalise(word, mats, beam)
        try:
            err = float(np.abs(commutator_product(basis) - np.eye(3)).max())
        except ValueError:                              # a matrix too large to be written in SU(1, 1)
            err = np.inf
        if best is None or err < best[1]:
            best = (basis, err)
        if err <= SURFACE_COMMUTATOR_MARGIN * SURFACE_COMMUTATOR_TOL:   # a margin: the search is greedy
            break
    return best


def _word_matrix(word, mats):
    R = np.eye(3)
    for i, s in word:
        R = R @ (mats[i] if s > 0 else lorentz_inverse(mats[i]))
    return R




def _normalise(word, mats, beam=SURFACE_NORMALISE_BEAMS[0]):
    """Bring a one-vertex orientable surface word to canonical form (tracked matrices).

    The relation is ``prod(word) = I`` read cyclically left to right, letter
    ``(i, +1)`` standing for ``mats[i]``.  One step takes a linked pair
    ``R = x A y B x^-1 C y^-1 D`` (cyclically) to ``[a, b] D C B A`` with
    ``x' = x A``, ``y' = y B A``, ``z = x'^-1 C B A``, ``a = z^-1``,
    ``b = y'`` (Nielsen substitutions: the new letters generate the same
    group, and the relation is the same element up to conjugation); the
    commutator becomes an opaque block and the relation stays cyclic, so no
    block is ever conjugated.

    Every linked pair gives a valid step, but the new matrices' entries grow
    like exp(word length), and the commutator check loses digits with them:
    a beam search keeps the ``beam`` states with the smallest matrices at
    each step, and the final basis is the one whose commutator product is
    nearest to I.  Every rotation of the cyclic relation conjugates it; the
    conjugator ``W`` is tracked and the final basis conjugated back by it,
    which is again a canonical basis, whose relation is then the boundary
    word's own (errors ~1e-9 instead of |W|^2 times that).  Products are
    taken in SU(1, 1).
    """
    base = {k: _su(v).astype(_XC) for k, v in mats.items()}
    start_id = max(base) + 1

    def mat(M, tok):
        i, s = tok
        return M[i] if s > 0 else _su_inv(M[i])

    def prod(M, toks):
        P = np.eye(2, dtype=_XC)
        for t in toks:
            P = P @ mat(M, t)
        return P

    # a state: (score, relation, new matrices, blocks, next id, conjugator W)
    I2 = np.eye(2, dtype=_XC)
    states = [(0.0, list(word), {}, {}, start_id, (I2,))]
    rev = [(i, -s) for i, s in word[::-1]]             # the inverse relation is a relation too
    states.append((0.0, rev, {}, {}, start_id, (I2,)))
    done = []
    while states:
        nxt = []
        for score, R, new, blocks, nid, W in states:
            M = {**base, **new}
            if all(i in blocks for i, _ in R):
                done.append((R, M, blocks, W))
                continue
            n = len(R)
            for p in range(n):                           # O(n^2) candidates, n <= 5 g
                if R[p][0] in blocks:
                    continue
                rot = R[p:] + R[:p]
                Up = prod(M, R[:p])                       # the rotation conjugates the relation by Up
                x = rot[0][0]
                j = next(k for k in range(1, n) if rot[k][0] == x)
                inner = [t[0] for t in rot[1:j]]
                for ky in range(1, j):
                    y = rot[ky][0]
                    if y in blocks or inner.count(y) != 1:
                        continue
                    ly = next(k for k in range(j + 1, n) if rot[k][0] == y)
                    Aw, Bw, Cw, Dw = rot[1:ky], rot[ky + 1:j], rot[j + 1:ly], rot[ly + 1:]
                    Am, Bm, Cm = prod(M, Aw), prod(M, Bw), prod(M, Cw)
                    Em = Cm @ Bm @ Am
                    a = _su_inv(Em) @ mat(M, rot[0]) @ Am          # z^-1
                    b = mat(M, rot[ky]) @ Bm @ Am
                    Wn = W[-1] @ Up @ Em
                    sc = max(score, float(np.abs(a).max()), float(np.abs(b).max()), float(np.abs(Wn).max()))
                    nxt.append((sc, (a, b, Dw + Cw + Bw + Aw), new, blocks, nid, W + (Wn,)))
        nxt.sort(key=lambda t: t[0])
        states = []
        for sc, (a, b, rest), new, blocks, nid, W in nxt[:beam]:
            new = dict(new)
            blocks = dict(blocks)
            new[nid], new[nid + 1] = a, b
            new[nid + 2] = a @ b @ _su_inv(a) @ _su_inv(b)
            blocks[nid + 2] = (nid, nid + 1)
            states.append((sc, [(nid + 2, 1)] + rest, new, blocks, nid + 3, W))
    if not done:
        raise RuntimeError("the boundary word is not a one-vertex surface word (a letter is unlinked)")
    best, best_err = None, np.inf
    for R, M, blocks, W in done:
        # the final relation is W^-1 (first relation) W: conjugating the basis by W gives a canonical
        # basis whose relation is the first one itself, without the conjugation's loss of digits
        # conjugating by W (the whole conjugator) undoes the amplification but may make the matrices
        # large; any partial conjugator W_k is valid too: try them all
        for C in W:
            Ci = _su_inv(C)
            # judged by the check of what is returned: the float64 Lorentz matrices
            try:
                with np.errstate(all="ignore"):
                    basis = np.array([_lorentz(C @ M[i] @ Ci) for k, _ in R for i in blocks[k]])
                    err = np.abs(commutator_product(basis) - np.eye(3)).max()
            except ValueError:                           # overflowed: |a|^2 - |b|^2 lost
                continue
            if err < best_err:
                best, best_err = basis, err
    if best is None:
        raise RuntimeError("every canonical basis found overflowed float64 (matrices too large)")
    return best
