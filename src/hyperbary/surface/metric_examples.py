"""A hard test mesh for ``hyperbary.surface.metric``: the unit disk with small holes.

Its hyperbolic metric with geodesic boundary has scale factors that vary by
orders of magnitude between the outer circle and the holes, which is where
plain Newton on the input triangulation breaks down.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import Delaunay

__all__ = ["disk_with_holes"]


def disk_with_holes(centers=((-0.4, 0.0), (0.4, 0.0)), radius=0.02, h=0.04, ring_points=32):
    """Triangulated unit disk minus small round holes (chi = 1 - #holes).

    Around each hole, rings of ``ring_points`` points at radii growing
    geometrically (nearly square cells) out to 0.3 from the center; elsewhere
    a hexagonal lattice of spacing ``h``; ``h``-spaced points on the unit
    circle.  The Delaunay triangulation of all of them, less the triangles
    inside a hole, is the mesh.

    Parameters
    ----------
    centers : sequence of (2,) points
        Hole centers, at least 0.62 apart and 0.32 inside the unit circle.
    radius : float
        Hole radius (< 0.3).
    h : float
        Lattice spacing away from the holes.
    ring_points : int
        Points on each hole ring.

    Returns
    -------
    V : (n, 3) float64
        Vertices (z = 0).
    F : (m, 3) int64
        Counter-clockwise faces.

    Examples
    --------
    >>> V, F = disk_with_holes()
    >>> len(V) - len({tuple(sorted(e)) for f in F.tolist() for e in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0]))}) + len(F)
    -1
    """
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
    reach = 0.3
    q = 1.0 + 2.0 * np.pi / ring_points
    pts = []
    t = 2.0 * np.pi * np.arange(ring_points) / ring_points
    for c in centers:
        r, k = radius, 0
        while r < reach:
            tk = t + (np.pi / ring_points) * (k % 2)        # staggered rings: no co-circular quads
            pts.append(c + r * np.c_[np.cos(tk), np.sin(tk)])
            r, k = r * q, k + 1
    # Hexagonal lattice, away from the rings and the outer circle.
    ny = int(np.ceil(2.0 / (h * np.sqrt(3) / 2))) + 1
    nx = int(np.ceil(2.0 / h)) + 2
    jj, ii = np.mgrid[0:ny, 0:nx]
    lat = np.c_[(-1.0 + ii * h + 0.5 * h * (jj % 2)).ravel(), (-1.0 + jj * h * np.sqrt(3) / 2).ravel()]
    keep = np.hypot(lat[:, 0], lat[:, 1]) < 1.0 - 0.6 * h
    for c in centers:
        keep &= np.hypot(lat[:, 0] - c[0], lat[:, 1] - c[1]) > reach + 0.3 * h
    pts.append(lat[keep])
    nb = int(np.ceil(2.0 * np.pi / h))
    tb = 2.0 * np.pi * np.arange(nb) / nb
    pts.append(np.c_[np.cos(tb), np.sin(tb)])
    P = np.concatenate(pts)
    F = Delaunay(P).simplices.astype(np.int64)
    cen = P[F].mean(axis=1)
    inside = np.zeros(len(F), dtype=bool)
    for c in centers:
        inside |= np.hypot(cen[:, 0] - c[0], cen[:, 1] - c[1]) < radius
    F = F[~inside]
    a, b, c = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    F[cross < 0] = F[cross < 0][:, [0, 2, 1]]
    used = np.zeros(len(P), dtype=bool)
    used[F.ravel()] = True
    remap = np.cumsum(used) - 1
    return np.c_[P[used], np.zeros(used.sum())], remap[F].astype(np.int64)
