"""Lay a hyperbolic metric out, face by face across the dual tree.

Each new vertex is placed in closed form from the frame of the edge it shares
with its parent face: the point ``a``, the unit tangent ``t`` towards ``b``
and the normal ``n``, ``c = cosh(l) a + sinh(l) (cos(A) t + sin(A) n)`` with
``l`` the length of ``ac`` and ``A`` the corner angle at ``a``.  Nothing is
accumulated but the positions themselves (no products of rotations), and the
faces of one breadth-first layer of the dual tree are placed together (one
NumPy pass per layer).

The frame is evaluated in the Poincare disk, where it is the Moebius
translation ``T_a`` taking ``a`` to 0 and the direction of ``T_a(b)``:
``c = T_a^-1(tanh(l/2) e^{iA} T_a(b) / |T_a(b)|)``, every ``1 - |u|^2``
carried along without cancellation (``1 - conj(a) b = (1 - |a|^2) + conj(a)
(a - b)``).  It is the same closed form as on the hyperboloid
(:func:`_third`), but there the normal ``J (a x t)`` is the cross product of
two nearly parallel vectors of size ``z`` and loses ``z^2 eps``: on beetle
(``z`` up to 2300) the hyperboloid version left seams mismatched by 2e-7 and
vertex angle sums off by 4e-7, the disk version by 1e-10 and 1e-9.
``Layout.X`` holds the hyperboloid positions computed from ``(u, 1 - |u|^2)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from ..isometries import boost_to_apex
from ..models import disk_distance, to_disk
from .metric import _angles_from_x

__all__ = ["Layout", "layout_metric", "corner_angles", "lorentz_frames", "disk_from_hyperboloid"]

_JV = np.array([1.0, 1.0, -1.0])


def corner_angles(lengths):
    """Corner angles of hyperbolic triangles from their side lengths.

    The formula of :func:`hyperbary.surface.metric.hyperbolic_triangle_angles`
    (half-angle tangents, accurate for small and thin triangles alike), for
    arrays already checked.

    Parameters
    ----------
    lengths : ndarray (..., 3)
        Length of the side opposite corner k.

    Returns
    -------
    ndarray (..., 3)

    Examples
    --------
    >>> l = np.arccosh(np.cosh(1.0) ** 2) * np.ones(3)    # not needed: equilateral
    >>> A = corner_angles(np.array([[1.0, 1.0, 1.0]]))
    >>> bool(np.allclose(A, A[0, 0])) and bool(A.sum() < np.pi)
    True
    """
    # one formula for the whole package: the metric's (half-angle tangents from
    # x = sinh(l / 2), no cancellation; degenerate triangles get (pi, 0, 0))
    L = np.asarray(lengths, dtype=np.float64)
    return _angles_from_x(np.sinh(0.5 * L))[0]


def _linner(x, y):
    return x[..., 0] * y[..., 0] + x[..., 1] * y[..., 1] - x[..., 2] * y[..., 2]


def _dist(a, b):
    """Hyperbolic distance of hyperboloid points, through the disk (no cancellation)."""
    return disk_distance(*to_disk(a, "hyperboloid"), *to_disk(b, "hyperboloid"))


def _frame_vectors(a, b):
    """Unit tangent at ``a`` towards ``b`` and the left normal (Lorentz-orthonormal)."""
    d = _dist(a, b)[..., None]
    t = (b - np.cosh(d) * a) / np.sinh(d)
    n = np.cross(a, t) * _JV
    return t, n


def lorentz_frames(a, b):
    """Lorentz matrices ``E`` with ``E e3 = a`` and ``E e1`` the unit tangent towards ``b``.

    Parameters
    ----------
    a, b : ndarray (..., 3)
        Distinct hyperboloid points.

    Returns
    -------
    ndarray (..., 3, 3)
        Columns (tangent, normal, a); in SO+(2, 1).

    Examples
    --------
    >>> E = lorentz_frames(np.array([0.0, 0.0, 1.0]), np.array([np.sinh(1.0), 0.0, np.cosh(1.0)]))
    >>> bool(np.allclose(E, np.eye(3)))
    True
    """
    t, n = _frame_vectors(np.asarray(a, float), np.asarray(b, float))
    return np.stack([t, n, np.broadcast_to(a, t.shape)], axis=-1)


def _translate_to_zero(ua, sa, ub):
    """``(ub - ua) / (1 - conj(ua) ub)`` with the denominator written without cancellation.

    ``1 - conj(ua) ub = sa + conj(ua) (ua - ub)``, ``sa = 1 - |ua|^2`` known
    accurately: both terms are small near the rim, neither is a difference of
    nearly equal numbers.
    """
    return (ub - ua) / (sa + np.conj(ua) * (ua - ub))


def _place(ua, sa, w, l, A):
    """The point at distance ``l`` from ``a`` at angle ``A`` (counter-clockwise) from the direction of ``w``.

    ``w`` is the partner point translated so that ``a`` is at 0.  Returns the
    disk point and its ``1 - |u|^2`` (Moebius identity, no cancellation).
    """
    c0 = np.tanh(0.5 * l) * (w / np.abs(w)) * np.exp(1j * A)
    den = 1.0 + np.conj(ua) * c0
    c = (c0 + ua) / den
    sc = sa * (1.0 - np.abs(c0) ** 2) / np.abs(den) ** 2
    return c, sc


def _third_disk(ua, sa, ub, l_ac, A):
    return _place(ua, sa, _translate_to_zero(ua, sa, ub), l_ac, A)


def _hyperboloid(u, s):
    return np.stack([2.0 * u.real / s, 2.0 * u.imag / s, (2.0 - s) / s], axis=-1)


def _third(a, b, l_ac, A):
    """Third vertex on the hyperboloid (see :func:`_third_disk`)."""
    ua = (a[..., 0] + 1j * a[..., 1]) / (1.0 + a[..., 2])
    ub = (b[..., 0] + 1j * b[..., 1]) / (1.0 + b[..., 2])
    c, sc = _third_disk(ua, 2.0 / (1.0 + a[..., 2]), ub, l_ac, A)
    return _hyperboloid(c, sc)


def disk_from_hyperboloid(X):
    """Poincare disk points ``(x, y) / (1 + z)`` of hyperboloid points (no checks)."""
    return to_disk(np.asarray(X, dtype=np.float64), "hyperboloid")[0]


@dataclass(frozen=True)
class Layout:
    """A layout of a cut surface on the hyperboloid.

    Attributes
    ----------
    corners : ndarray (m, 3, 3)
        Each face's corner positions on the hyperboloid, as laid out.
    wedge : ndarray (m, 3)
        Index of each corner's copy of its vertex (the OBJ ``vt`` index):
        corners joined across uncut edges share a copy.
    X : ndarray (k, 3)
        Hyperboloid position of each copy.
    uv : ndarray (k, 2)
        Poincare disk position of each copy.
    wedge_vertex : ndarray (k,)
        The mesh vertex of each copy.
    layers : int
        Breadth-first layers of the dual tree (NumPy passes).
    centring : ndarray (3, 3)
        The Lorentz boost applied at the end to centre the domain (a
        rotation may differ: it is the pure boost of the same translation).
    s : ndarray (k,)
        ``1 - |uv|^2`` of each copy, computed without cancellation.
    """

    corners: np.ndarray
    wedge: np.ndarray
    X: np.ndarray
    uv: np.ndarray
    wedge_vertex: np.ndarray
    layers: int
    centring: np.ndarray
    s: np.ndarray = None


def layout_metric(cut, lengths, angles=None, centre=True):
    """Lay out the faces of ``cut.faces`` with hyperbolic ``lengths`` across the dual tree.

    Parameters
    ----------
    cut : CutGraph
        From :func:`hyperbary.surface.topology.cut_graph` (the dual tree and
        the seams).
    lengths : ndarray (m, 3)
        Hyperbolic length of the edge opposite corner k of each face.
    angles : ndarray (m, 3), optional
        Corner angles (default: from the lengths).
    centre : bool
        Move the domain's centre of mass (normalised sum of the copies) to
        the apex by a boost.

    Returns
    -------
    Layout

    Examples
    --------
    >>> from hyperbary.surface.examples import octagon_surface
    >>> from hyperbary.surface.topology import cut_graph
    >>> from hyperbary.surface.layout import _dist
    >>> F, X, _ = octagon_surface(3)
    >>> lengths = _dist(X[:, [1, 2, 0]], X[:, [2, 0, 1]])
    >>> lay = layout_metric(cut_graph(F, F.max() + 1, lengths), lengths)
    >>> lay.uv.shape[1], bool(np.abs(lay.uv).max() < 1)
    (2, True)
    """
    F = cut.faces
    m = len(F)
    L = np.asarray(lengths, dtype=np.float64)
    A = corner_angles(L) if angles is None else np.asarray(angles, dtype=np.float64)
    # positions in the disk, each with 1 - |u|^2 carried along accurately (the layout can reach
    # 1 - |u| ~ 1e-10, where hyperboloid coordinates ~ 1e10 lose the angles to cancellation)
    Pu = np.empty((m, 3), dtype=complex)
    Ps = np.empty((m, 3))
    r = cut.root
    l2 = L[r, 2]
    Pu[r, 0], Ps[r, 0] = 0.0, 1.0
    Pu[r, 1], Ps[r, 1] = np.tanh(0.5 * l2), 1.0 - np.tanh(0.5 * l2) ** 2
    c, sc = _third_disk(Pu[r, 0:1], Ps[r, 0:1], Pu[r, 1:2], L[r, 1:2], A[r, 0:1])
    Pu[r, 2], Ps[r, 2] = c[0], sc[0]
    depth = cut.depth
    order = np.argsort(depth, kind="stable")
    bounds = np.searchsorted(depth[order], np.arange(depth.max() + 2))
    ph = cut.parent_half_edge
    for k in range(1, depth.max() + 1):          # a loop over layers, each vectorized
        f = order[bounds[k]:bounds[k + 1]]
        h = ph[f]
        c = h % 3
        tw = cut.twin[h]
        p, cp = tw // 3, tw % 3
        c1 = (c + 1) % 3
        c2 = (c + 2) % 3
        # the shared edge: F[f, c] -> F[f, c1] is F[p, cp + 1] -> F[p, cp]
        ia, ib = (cp + 1) % 3, cp
        ua, sa, ub = Pu[p, ia], Ps[p, ia], Pu[p, ib]
        Pu[f, c], Ps[f, c] = ua, sa
        Pu[f, c1], Ps[f, c1] = ub, Ps[p, ib]
        Pu[f, c2], Ps[f, c2] = _third_disk(ua, sa, ub, L[f, c1], A[f, c])
    # copies of vertices (wedges): corners joined across uncut interior edges
    hin = np.flatnonzero((cut.twin >= 0) & ~cut.is_cut[cut.edge_of])
    tw = cut.twin[hin]
    nxt = lambda h: 3 * (h // 3) + (h % 3 + 1) % 3   # noqa: E731
    # origin of hin is the destination of tw, and vice versa
    rows = np.r_[hin, nxt(hin)]
    cols = np.r_[nxt(tw), tw]
    G = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(3 * m, 3 * m))
    _, wedge = csgraph.connected_components(G, directed=False)
    k = wedge.max() + 1
    # each copy takes the position of its corner in the shallowest face
    pri = np.repeat(depth, 3) * 3 + np.tile(np.arange(3), m)
    ordc = np.lexsort((pri, wedge))
    firsts = ordc[np.r_[0, np.flatnonzero(np.diff(wedge[ordc])) + 1]]
    Wu, Ws = Pu.ravel()[firsts], Ps.ravel()[firsts]
    wv = F.ravel()[firsts]
    cen = 0.0
    if centre:
        X0 = _hyperboloid(Wu, Ws)
        cm = X0.sum(0)
        cm = cm / np.sqrt(cm[2] ** 2 - cm[0] ** 2 - cm[1] ** 2)
        cen = (cm[0] + 1j * cm[1]) / (1.0 + cm[2])
        sc = 2.0 / (1.0 + cm[2])
        # Moebius translation taking the centre of mass to 0 (|cen| is moderate: no cancellation)
        def move(u, s):
            den = 1.0 - np.conj(cen) * u
            return (u - cen) / den, s * sc / np.abs(den) ** 2
        Wu, Ws = move(Wu, Ws)
        Pu, Ps = move(Pu, Ps)
    X = _hyperboloid(Wu, Ws)
    P = _hyperboloid(Pu, Ps)
    Bm = boost_to_apex(_hyperboloid(np.asarray(cen), np.asarray(1.0 - abs(cen) ** 2)))
    return Layout(corners=P, wedge=wedge.reshape(m, 3).astype(np.int64), X=X, uv=np.stack([Wu.real, Wu.imag], -1),
                  wedge_vertex=wv.astype(np.int64), layers=int(depth.max()) + 1, centring=Bm, s=Ws)
