"""Where the boundary loop goes in the Poincare disk: a hyperbolic circle,
a regular geodesic polygon or given positions, placed by arc length."""

from __future__ import annotations

import numpy as np

from .._tolerances import PARAM_MAX_RADIUS
from .._validate import as_float_array, check_choice, check_int, check_real, one_minus_norm2
from ..geodesics import geodesic
from ..mesh import validated_disk_mesh

__all__ = ["BOUNDARY_KINDS", "DEFAULT_RADIUS", "boundary_positions", "loop_positions"]

#: Named target boundaries of :func:`boundary_positions`.
BOUNDARY_KINDS = ("circle", "square", "polygon")
#: Default hyperbolic radius of the target circle / circumradius of the polygon.
DEFAULT_RADIUS = 2.0


def _check_radius(radius):
    return check_real(radius, "radius", lo=0.0, hi=PARAM_MAX_RADIUS, lo_open=True)


def _arc_fractions(V, loop):
    """Fraction of the boundary's length at each loop vertex, starting at 0."""
    P = V[loop]
    size = float(np.abs(P - P[0]).max(initial=0.0))
    if size > 0 and np.isfinite(size):
        P = (P - P[0]) / size                 # fractions are scale-invariant: no overflow at 1e160
    seg = np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)
    total = seg.sum()
    if not total > 0.0:
        raise ValueError("the mesh boundary has zero length; cannot place it on a curve")
    return np.r_[0.0, np.cumsum(seg)[:-1]] / total


def loop_positions(V, loop, boundary, radius=DEFAULT_RADIUS, sides=None):
    """:func:`boundary_positions` of an already known boundary loop.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
    loop : ndarray, shape (L,), int
    boundary, radius, sides
        As in :func:`boundary_positions`.

    Returns
    -------
    ndarray, shape (L, 2)

    Examples
    --------
    >>> V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    >>> P = loop_positions(V, np.arange(4), "square", radius=1.0)
    >>> bool(np.allclose(np.hypot(*P.T), np.tanh(0.5)))
    True
    """
    if not isinstance(boundary, str):
        B = as_float_array(boundary, "boundary", last_dim=2, ndim=2)
        if B.shape[0] != len(loop):
            raise ValueError(f"boundary positions must have shape ({len(loop)}, 2), one point per boundary "
                             f"vertex in the order of boundary_loop(F); got shape {B.shape}")
        if np.any(one_minus_norm2(B) <= 0.0):
            bad = int(np.count_nonzero(one_minus_norm2(B) <= 0.0))
            raise ValueError(f"boundary positions must lie strictly inside the unit disk; {bad} do not")
        return B.copy()
    check_choice(boundary, "boundary", BOUNDARY_KINDS)
    R = _check_radius(radius)
    rho = np.tanh(R / 2.0)
    s = _arc_fractions(V, loop)
    if boundary == "circle":
        if sides is not None:
            raise ValueError("sides is only used with boundary='polygon'")
        ang = 2.0 * np.pi * s
        return rho * np.column_stack([np.cos(ang), np.sin(ang)])
    if boundary == "square":
        if sides not in (None, 4):
            raise ValueError(f"boundary='square' has 4 sides; got sides={sides!r}")
        k = 4
    else:
        if sides is None:
            raise ValueError("boundary='polygon' needs sides=k (an integer >= 3)")
        k = check_int(sides, "sides", minimum=3)
    L = len(loop)
    if L < k:
        raise ValueError(f"the boundary has {L} vertices; a {k}-sided polygon needs at least {k}")
    # corners: the boundary vertices nearest to the fractions 0, 1/k, ..., (k-1)/k
    target = np.arange(k) / k
    ext = np.r_[s, 1.0]
    j = np.clip(np.searchsorted(ext, target), 1, L)
    corner = np.where(np.abs(ext[j] - target) < np.abs(ext[j - 1] - target), j, j - 1)
    corner[0] = 0
    if np.any(np.diff(corner) <= 0) or corner[-1] >= L:
        raise ValueError(f"the boundary's {L} vertices are too few or too unevenly spaced to put "
                         f"{k} polygon corners on distinct vertices")
    ang = 2.0 * np.pi * np.arange(k) / k
    Q = rho * np.column_stack([np.cos(ang), np.sin(ang)])   # regular polygon, circumradius R
    side = np.searchsorted(corner, np.arange(L), side="right") - 1
    s0 = s[corner[side]]
    s1 = np.r_[s[corner[1:]], 1.0][side]
    tau = (s - s0) / (s1 - s0)
    # hyperbolic arc length along each side is proportional to tau
    P = geodesic(Q[side], Q[(side + 1) % k], tau)
    P[corner] = Q
    return P


def boundary_positions(V, F, boundary="circle", radius=DEFAULT_RADIUS, sides=None):
    """Positions in the Poincare disk of the boundary loop's vertices.

    The fraction of the mesh boundary's (Euclidean) length from the loop's
    first vertex becomes the same fraction of hyperbolic length along the
    target curve.

    Parameters
    ----------
    V : array_like, shape (n, 3), float
    F : array_like, shape (m, 3), int
    boundary : {"circle", "square", "polygon"} or array_like, shape (L, 2)
        ``"circle"``: the hyperbolic circle of hyperbolic radius ``radius``
        about 0 (Euclidean radius ``tanh(radius / 2)``).  ``"square"`` and
        ``"polygon"`` (with ``sides=k``): the regular geodesic polygon of
        circumradius ``radius`` with a corner on the positive x-axis; its
        corners sit at the boundary vertices nearest to the fractions
        0, 1/k, ... of the boundary's length, its edges are geodesics.  An
        array gives the positions directly (one per vertex of
        :func:`boundary_loop`, in its order, strictly inside D).
    radius : float
        Hyperbolic radius, in (0, 30].
    sides : int, optional
        Number of sides for ``boundary="polygon"``.

    Returns
    -------
    ndarray, shape (L, 2)

    Examples
    --------
    >>> from hyperbary.data import disk_surface
    >>> V, F = disk_surface(100)
    >>> B = boundary_positions(V, F, "circle", radius=2.0)
    >>> bool(np.allclose(np.hypot(*B.T), np.tanh(1.0)))
    True
    """
    mesh = validated_disk_mesh(V, F)
    return loop_positions(mesh.V, mesh.loop, boundary, radius, sides)
