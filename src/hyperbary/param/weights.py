"""Tutte weights of the interior vertices' 1-rings: mean value, uniform,
cotangent and the paper's (Section 7.1)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .._backends import mesh_kernels
from .._tolerances import PARAM_T_RANGE
from .._validate import check_choice, check_real
from ..mesh import next_half_edges, validated_disk_mesh

__all__ = ["WEIGHT_KINDS", "matrix_entries", "normalized_entries", "tutte_weights", "weight_entries"]

#: Weight families of :func:`tutte_weights`.
WEIGHT_KINDS = ("paper", "mean_value", "uniform", "cotan")


def _unit_frame(V):
    """Centre and size by which the weights see ``V`` (scale-invariant weights:
    ``(V - c) / size`` is of unit size, so that squares of huge (1e160) or tiny
    coordinates neither overflow nor underflow); ``(0, 1)`` for a point cloud
    without a size."""
    if not len(V):
        return np.zeros(V.shape[1:]), 1.0
    c = V.mean(axis=0)
    # max |V - c| from the extremes: rounding is monotone and odd, so this is the
    # same number without two (n, 3) temporaries (fresh pages cost more than the flops)
    size = float(max(np.max(V.max(axis=0) - c), np.max(c - V.min(axis=0))))
    if size > 0 and np.isfinite(size):
        return c, size
    return np.zeros(V.shape[1:]), 1.0


def _unit_vertices(V):
    """``V`` (n, d) in its :func:`_unit_frame`: ``(V - c) / size``, in one new array."""
    c, size = _unit_frame(V)
    U = V - c
    U /= size
    return U


def _corner_geometry(V, F, with_angle=False):
    """Per corner (f, c) at vertex F[f, c]: the angle (if asked, else None),
    tan of half the angle, the cotangent, and the lengths to the next and the
    previous vertex, each of shape (m, 3), of ``V`` in its :func:`_unit_frame`."""
    V = _unit_vertices(V)
    P0, P1, P2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    d = np.stack([P1 - P0, P2 - P1, P0 - P2], axis=1)         # edge c runs F[c] -> F[c+1]
    L = np.sqrt(np.einsum("fci,fci->fc", d, d))
    cr = np.linalg.norm(np.cross(d[:, 0], d[:, 1]), axis=-1)   # twice the area, same at every corner
    dm = np.roll(d, 1, axis=1)                                # edge c-1 runs F[c-1] -> F[c]
    dot = -np.einsum("fci,fci->fc", d, dm)                    # (next - here) . (prev - here)
    l1, l2 = L, np.roll(L, 1, axis=1)
    if np.any(cr <= 0.0):
        bad = np.flatnonzero(cr <= 0.0)
        raise ValueError(f"the mesh has {len(bad)} degenerate (zero-area) face(s) (first: face {bad[0]} "
                         f"= {F[bad[0]].tolist()}); Tutte weights are undefined there")
    crc = cr[:, None]
    angle = np.arctan2(np.broadcast_to(crc, dot.shape), dot) if with_angle else None
    tan_half = crc / (l1 * l2 + dot)              # = sin/(1 + cos), exact for all angles < pi
    cot = dot / crc
    return angle, tan_half, cot, l1, l2


def _interior_half_edges(mesh):
    """Half-edges leaving interior vertices: (h, a[h], b[h], g) with g the
    corner at a[h] of the twin's face (the half-edge a[h] -> previous neighbour)."""
    a = mesh.F.reshape(-1)
    nxt = next_half_edges(len(mesh.F))
    interior = np.zeros(mesh.n, dtype=bool)
    interior[mesh.interior] = True
    h = np.flatnonzero(interior[a])
    nh = nxt[h]
    return h, a[h], a[nh], nxt[mesh.twin[h]]


def _paper_weights(n, angle, tan_half, l1, l2, he, t):
    """lambda_ij = lambda_hat_ij / c_ij on the half-edges leaving interior vertices."""
    h, i, j, g = he
    ang, th, la, lb = angle.reshape(-1), tan_half.reshape(-1), l1.reshape(-1), l2.reshape(-1)
    theta_sum = np.bincount(i, weights=ang[h], minlength=n)
    scale = 2.0 * np.pi / theta_sum[i]            # Floater's geodesic polar map at i
    tf, tg = ang[h] * scale, ang[g] * scale
    lij, lik, lil = la[h], lb[h], la[g]
    A_f = 0.5 * lij * lik * np.sin(tf)            # area(v_i, v_j, v_j+1), flattened
    A_g = 0.5 * lil * lij * np.sin(tg)            # area(v_i, v_j-1, v_j), flattened
    A_kl = 0.5 * lil * lik * np.sin(tf + tg)
    C = A_f + A_g - A_kl                          # area(v_j-1, v_j, v_j+1), flattened
    c = 1.0 + t * np.abs(C) / (np.abs(A_f) + np.abs(A_g))
    w_hat = (th[h] + th[g]) / lij                 # mean value, Floater (2003)
    row_sum = np.bincount(i, weights=w_hat, minlength=n)
    return w_hat / row_sum[i] / c


def tutte_weights(V, F, kind="mean_value", t=1e-3):
    """Sparse Tutte weights ``W[i, j]`` of the interior vertices' 1-rings.

    ``"mean_value"``
        Floater's (2003) mean value weights
        ``w_ij = (tan(delta_ij / 2) + tan(gamma_ij / 2)) / |v_j - v_i|``, with
        the 3-D angles at ``v_i`` of the two triangles on edge ``ij``; rows
        normalized to 1.  Always positive.
    ``"uniform"``
        ``1 / deg(i)``.
    ``"cotan"``
        ``(cot alpha_ij + cot beta_ij) / 2``, the angles opposite the edge;
        rows normalized to 1.  **May be negative** (at obtuse angles): then
        no embedding is guaranteed and :func:`parameterize` warns and
        reports the flipped triangles.
    ``"paper"``
        The paper's weights (Section 7.1), ``lambda_ij = lambda_hat_ij / c_ij``
        with ``lambda_hat`` the normalized mean value weights above and
        ``c_ij = 1 + t C_ij / (A_ij + A_ij-1)``, ``A_ij = area(v_i, v_j, v_j+1)``,
        ``C_ij = area(v_j, v_j-1, v_j+1)``.  The areas are taken in the
        1-ring's local flattening (Floater's geodesic polar map: lengths kept,
        angles at ``v_i`` scaled to sum to 2 pi), since a "signed area" of a
        3-D ring is undefined; they are taken **unsigned**, so that every
        ``c_ij >= 1`` and every row sums to strictly less than 1, as (18)
        requires (signed areas could push a row above 1 at a reflex ring
        vertex).

    Parameters
    ----------
    V : array_like, shape (n, 3), float
    F : array_like, shape (m, 3), int
        A disk-like mesh (checked).
    kind : {"paper", "mean_value", "uniform", "cotan"}
    t : float
        The paper's parameter, in [1e-5, 1e-1]; used by ``"paper"`` only.

    Returns
    -------
    scipy.sparse.csr_matrix, shape (n, n)
        Rows of boundary and unreferenced vertices are empty (their positions
        are prescribed or ignored).

    Examples
    --------
    >>> from hyperbary.data import disk_surface
    >>> V, F = disk_surface(200)
    >>> W = tutte_weights(V, F, "paper")
    >>> rows = W.sum(axis=1).A1[W.getnnz(axis=1) > 0]
    >>> bool(np.all(rows < 1.0)), bool(np.all(rows > 0.99))
    (True, True)
    """
    check_choice(kind, "kind", WEIGHT_KINDS)
    t = check_real(t, "t", lo=PARAM_T_RANGE[0], hi=PARAM_T_RANGE[1])
    mesh = validated_disk_mesh(V, F)
    return _weights(mesh, kind, t)


def weight_entries(mesh, kind, t):
    """The weights of a checked mesh as entries ``(i, j, w)``, one per
    half-edge leaving an interior vertex (in an order that depends on the
    backend); rows normalized to 1 except for ``"paper"`` (< 1).

    Parameters
    ----------
    mesh : hyperbary.mesh.DiskMesh
    kind : {"paper", "mean_value", "uniform", "cotan"}
    t : float
        The ``"paper"`` weights' parameter (not checked here).

    Returns
    -------
    i, j : ndarray, shape (k,), int64
    w : ndarray, shape (k,), float64

    Examples
    --------
    >>> from hyperbary.mesh import validated_disk_mesh
    >>> from hyperbary.data import disk_surface
    >>> i, j, w = weight_entries(validated_disk_mesh(*disk_surface(100)), "uniform", 1e-3)
    >>> bool(np.allclose(np.bincount(i, weights=w)[np.unique(i)], 1.0))
    True
    """
    if kind == "mean_value":
        system = mean_value_system(mesh)
        if system is not None:            # else the NumPy path says what is wrong
            return system_entries(mesh, *system[:-1])
    return numpy_weight_entries(mesh, kind, t)


def numpy_weight_entries(mesh, kind, t):
    """:func:`weight_entries` by the NumPy statements alone (what it falls back to where
    the compiled kernels are off or refuse the mesh, naming what is wrong)."""
    n = mesh.n
    he = _interior_half_edges(mesh)
    h, i, j, g = he
    if kind == "uniform":
        data = np.ones(len(h))
    else:
        angle, tan_half, cot, l1, l2 = _corner_geometry(mesh.V, mesh.F, with_angle=kind == "paper")
        if kind == "paper":
            return i, j, _paper_weights(n, angle, tan_half, l1, l2, he, t)
        if kind == "mean_value":
            # tan(half the angle at i) over |v_j - v_i|, from both faces on the edge
            th = tan_half.reshape(-1)
            data = th[h] / l1.reshape(-1)[h] + th[g] / l2.reshape(-1)[g]
        else:  # cotan: the corners opposite the edge in both faces
            ct = cot.reshape(-1)
            nxt = next_half_edges(len(mesh.F))
            prv = nxt[nxt]
            data = 0.5 * (ct[prv[h]] + ct[prv[mesh.twin[h]]])
    return i, j, normalized_entries(n, i, data)


def system_positions(mesh):
    """``pos`` (n,): the row of each interior vertex in a Tutte system, and ``bpos``
    (n,): the column of each boundary vertex in its ``W_IB`` (-1 for the others)."""
    pos = np.full(mesh.n, -1, dtype=np.int64)
    pos[mesh.interior] = np.arange(len(mesh.interior))
    bpos = np.full(mesh.n, -1, dtype=np.int64)
    bpos[mesh.loop] = np.arange(len(mesh.loop))
    return pos, bpos


def system_entries(mesh, mp, mi, md, bp, bi, bd):
    """The weights ``(i, j, w)`` of a Tutte system from the CSR arrays of ``M = I - W_II``
    (``mp``, ``mi``, ``md``) and ``W_IB`` (``bp``, ``bi``, ``bd``), rows in the order of
    ``mesh.interior``, columns in that of ``mesh.interior`` and of ``mesh.loop``: the
    inverse of their assembly (the diagonal dropped, ``M``'s entries negated back)."""
    rows = np.repeat(np.arange(len(mp) - 1), np.diff(mp))
    off = mi != rows
    brows = np.repeat(np.arange(len(bp) - 1), np.diff(bp))
    return (np.concatenate([mesh.interior[rows[off]], mesh.interior[brows]]),
            np.concatenate([mesh.interior[mi[off]], mesh.loop[bi]]),
            np.concatenate([-md[off], bd]))


def mean_value_system(mesh):
    """The Tutte system of a checked mesh's mean value weights straight from the
    compiled kernels, without the entries of :func:`weight_entries` between them:
    ``(mp, mi, md, bp, bi, bd, negative)``, the CSR arrays of ``M = I - W_II`` and
    ``W_IB`` as :func:`hyperbary._backends.mesh_kernels._py_tutte_csr` makes them
    from those entries (the same bits) and the number of negative weights; None
    when the kernels are off for this mesh or refuse it (a degenerate face, a row
    that sums to <= 0: :func:`numpy_weight_entries` then says what is wrong).  Rows
    and columns as :func:`system_positions` numbers them."""
    kernels = mesh_kernels.active(len(mesh.F))
    if kernels is None:
        return None
    pos, bpos = system_positions(mesh)
    offsets, out = mesh.out_half_edges()
    *system, bad, negative = kernels.mean_value_system(_unit_vertices(mesh.V), mesh.F, mesh.twin, offsets,
                                                       out, mesh.interior, pos, bpos)
    return None if bad else (*system, int(negative))


def normalized_entries(n, i, w):
    """``w`` divided by its row sums (rows given by ``i``); refuses sums <= 0.

    Parameters
    ----------
    n : int
        Number of rows.
    i : ndarray, shape (k,), int
    w : ndarray, shape (k,), float

    Returns
    -------
    ndarray, shape (k,)

    Examples
    --------
    >>> normalized_entries(2, np.array([0, 0, 1]), np.array([1.0, 3.0, 2.0])).tolist()
    [0.25, 0.75, 1.0]
    """
    s = np.bincount(i, weights=w, minlength=n)
    if np.any(s[i] <= 0.0):
        bad = np.unique(i[s[i] <= 0.0])
        raise ValueError(f"{len(bad)} vertex(es) have weights summing to <= 0 (first: vertex {bad[0]}); "
                         "the Tutte system is undefined there (use positive weights, e.g. 'mean_value')")
    return w / s[i]


def _weights(mesh, kind, t):
    i, j, w = weight_entries(mesh, kind, t)
    return sp.csr_matrix((w, (i, j)), shape=(mesh.n, mesh.n))


def matrix_entries(mesh, weights):
    """A weight matrix of one's own as entries ``(i, j, w)``: the nonzero
    off-diagonal entries of the interior vertices' rows (not normalized).

    Parameters
    ----------
    mesh : hyperbary.mesh.DiskMesh
    weights : scipy sparse matrix or ndarray, shape (n, n)

    Returns
    -------
    i, j : ndarray, shape (k,), int64
    w : ndarray, shape (k,), float64

    Examples
    --------
    >>> from hyperbary.mesh import validated_disk_mesh
    >>> from hyperbary.data import disk_surface
    >>> mesh = validated_disk_mesh(*disk_surface(100))
    >>> i, j, w = matrix_entries(mesh, tutte_weights(mesh.V, mesh.F, "uniform"))
    >>> bool(np.all(np.isin(i, mesh.interior)))
    True
    """
    n = mesh.n
    if not sp.issparse(weights) and not isinstance(weights, np.ndarray):
        raise TypeError("weights must be a kind name or an (n, n) sparse matrix; "
                        f"got {type(weights).__name__}")
    W = sp.coo_matrix(weights, dtype=np.float64)
    if W.shape != (n, n):
        raise ValueError(f"weights must have shape ({n}, {n}); got {W.shape}")
    W.sum_duplicates()
    if not np.all(np.isfinite(W.data)):
        raise ValueError("weights contain NaN or infinite values")
    interior = np.zeros(n, dtype=bool)
    interior[mesh.interior] = True
    keep = interior[W.row] & (W.row != W.col) & (W.data != 0.0)
    i, j, w = W.row[keep].astype(np.int64), W.col[keep].astype(np.int64), W.data[keep]
    # an interior vertex without weights would be put at 0 without a word
    empty = mesh.interior[np.bincount(i, minlength=n)[mesh.interior] == 0]
    if len(empty):
        raise ValueError(f"weights: {len(empty)} interior vertex(es) have no nonzero off-diagonal weight "
                         f"(first: vertex {empty[0]}); each needs weights to its neighbours")
    return i, j, w
