"""Built-in demo data of the deformation: the example cages and the checkerboard picture.

(Moves to ``hyperbary.data`` with the other built-in data.)
"""

from __future__ import annotations

import numpy as np

from .._validate import check_int, one_minus_norm2
from .warp import pixel_centres

__all__ = ["example_cages", "checkerboard_image"]


def example_cages():
    """The built-in source and target cages of ``hyperbary deform``: a Fig. 7-like octagon pair.

    The source is a regular geodesic octagon; the target pulls two vertices
    outwards, pushes two in and twists the rest, so the deformation is easy
    to see on :func:`checkerboard_image`.

    Returns
    -------
    source, target : ndarray, shape (8, 2)

    Examples
    --------
    >>> P, Q = example_cages()
    >>> P.shape, Q.shape
    ((8, 2), (8, 2))
    """
    t = np.arange(8) * (np.pi / 4) + np.pi / 8
    P = 0.72 * np.c_[np.cos(t), np.sin(t)]
    r = np.array([0.90, 0.62, 0.80, 0.55, 0.88, 0.70, 0.60, 0.78])
    tq = t + np.array([0.20, -0.05, 0.15, 0.0, -0.20, 0.10, 0.0, -0.15])
    Q = r[:, None] * np.c_[np.cos(tq), np.sin(tq)]
    return P, Q


def checkerboard_image(size=512):
    """The built-in picture: a hyperbolic checkerboard with a face drawn on it.

    The squares are cells of Fermi coordinates about the horizontal diameter
    (arc length along it, and signed distance from it, in steps of 0.5), so
    they shrink towards the rim as hyperbolic squares do; the face is a
    disk of Euclidean radius 0.42 around the centre.  Outside the unit disk
    the picture is white.

    Parameters
    ----------
    size : int
        Width and height in pixels (>= 8).

    Returns
    -------
    ndarray, shape (size, size, 3), dtype uint8

    Examples
    --------
    >>> img = checkerboard_image(64)
    >>> img.shape, img.dtype
    ((64, 64, 3), dtype('uint8'))
    """
    size = check_int(size, "size", minimum=8)
    ss = 2                                           # 2 x 2 supersampling
    u = pixel_centres(size * ss, size * ss)
    s = one_minus_norm2(u)
    rgb = np.ones(u.shape[:2] + (3,))
    inside = s > 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        X, Y, Z = 2 * u[..., 0] / s, 2 * u[..., 1] / s, (2 - s) / s
        a = np.arctanh(X / Z)                         # along the diameter
        b = np.arcsinh(Y)                             # distance from it
    step = 0.5
    parity = ((np.floor(a / step) + np.floor(b / step)) % 2 == 0)[..., None]
    light, dark = np.array([0.93, 0.90, 0.82]), np.array([0.35, 0.47, 0.62])
    # near the rim the squares get smaller than a pixel: fade them to their mean
    cell_px = step * 0.5 * np.where(inside, s, 0.0) * 0.5 * size    # ds_euclid = ds_hyp (1 - |u|^2) / 2
    fade = np.clip((cell_px - 1.0) / 2.0, 0.0, 1.0)[..., None]
    board = np.where(parity, light, dark) * fade + 0.5 * (light + dark) * (1.0 - fade)
    rgb[inside] = board[inside]
    # the face
    c = u - np.array([0.0, 0.02])
    rc = np.hypot(c[..., 0], c[..., 1])
    ang = np.arctan2(c[..., 1], c[..., 0])
    rgb[rc < 0.42] = (0.98, 0.80, 0.20)
    rgb[(rc >= 0.40) & (rc < 0.44)] = (0.25, 0.12, 0.05)
    for ex in (-0.15, 0.15):  # two eyes
        rgb[np.hypot(u[..., 0] - ex, u[..., 1] - 0.17) < 0.065] = (0.10, 0.10, 0.12)
        rgb[np.hypot(u[..., 0] - ex + 0.02, u[..., 1] - 0.19) < 0.02] = (1.0, 1.0, 1.0)
    smile = (rc > 0.20) & (rc < 0.27) & (ang < -0.35) & (ang > -np.pi + 0.35)
    rgb[smile] = (0.75, 0.10, 0.15)
    rgb[np.hypot(u[..., 0], u[..., 1] + 0.01) < 0.04] = (0.90, 0.45, 0.15)   # nose
    rgb[~inside] = 1.0
    rgb = rgb.reshape(size, ss, size, ss, 3).mean(axis=(1, 3))
    return np.rint(rgb * 255).astype(np.uint8)
