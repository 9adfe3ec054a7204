"""A built-in disk-like surface (moves to ``hyperbary.data`` later)."""

from __future__ import annotations

import numpy as np

from .._validate import check_int

__all__ = ["disk_surface"]


def disk_surface(n_vertices=3000):
    """A curved disk-like surface: a cup with a five-lobed wavy rim.

    A hexagonal triangle lattice is mapped radially onto the unit disk (its
    hexagonal rings become circles) and lifted to
    ``z = 0.8 r^2 + 0.25 r^3 cos(5 phi) - 0.35 exp(-r^2 / 0.08)``: a
    non-developable surface with a dimple, so the distortion of a map can be
    seen.  Built vectorized; about ``n_vertices`` vertices (``3 N (N + 1) + 1``
    exactly).

    Parameters
    ----------
    n_vertices : int
        Approximate number of vertices (>= 7).

    Returns
    -------
    V : ndarray, shape (n, 3)
    F : ndarray, shape (m, 3), int64, counterclockwise seen from above

    Examples
    --------
    >>> V, F = disk_surface(100)
    >>> V.shape, F.shape
    ((91, 3), (150, 3))
    """
    n_vertices = check_int(n_vertices, "n_vertices", minimum=7)
    N = max(1, int(round((-3.0 + np.sqrt(9.0 + 12.0 * (n_vertices - 1))) / 6.0)))
    r = np.arange(-N, N + 1)
    I, J = np.meshgrid(r, r, indexing="ij")
    valid = np.abs(I + J) <= N
    index = np.full(I.shape, -1, dtype=np.int64)
    index[valid] = np.arange(int(valid.sum()))
    i, j = I[valid], J[valid]
    x = i + 0.5 * j
    y = (np.sqrt(3.0) / 2.0) * j
    hexnorm = np.maximum(np.maximum(np.abs(i), np.abs(j)), np.abs(i + j)) / N
    rr = np.hypot(x, y)
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(rr > 0, hexnorm / rr, 0.0)
    x, y = x * f, y * f
    rad = np.hypot(x, y)
    phi = np.arctan2(y, x)
    z = 0.8 * rad ** 2 + 0.25 * rad ** 3 * np.cos(5.0 * phi) - 0.35 * np.exp(-rad ** 2 / 0.08)
    V = np.column_stack([x, y, z])
    a = index[:-1, :-1]
    b = index[1:, :-1]
    c = index[:-1, 1:]
    d = index[1:, 1:]
    up = np.stack([a, b, c], axis=-1).reshape(-1, 3)
    down = np.stack([b, d, c], axis=-1).reshape(-1, 3)
    F = np.concatenate([up, down])
    F = F[np.all(F >= 0, axis=1)]
    return V, F
