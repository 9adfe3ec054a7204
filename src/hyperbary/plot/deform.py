"""Pictures of cage deformations: images on the disk, before and after."""

from __future__ import annotations

import numpy as np

from .base import disk_axes, draw_geodesic_polygon, new_figure

__all__ = ["show_disk_image", "deformation_figure"]


def show_disk_image(ax, image, title=None):
    """Show ``image`` on the disk's bounding square [-1, 1]^2, y up (row 0 at the top)."""
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim == 3 and img.shape[2] == 2:                 # gray + alpha: show as RGBA
        img = np.concatenate([np.repeat(img[:, :, :1], 3, axis=2), img[:, :, 1:]], axis=2)
    if np.issubdtype(img.dtype, np.integer) and img.dtype != np.uint8:
        img = img / float(np.iinfo(img.dtype).max)
    kw = {"cmap": "gray", "vmin": 0, "vmax": 255 if img.dtype == np.uint8 else 1} if img.ndim == 2 else {}
    ax.imshow(img, extent=(-1, 1, -1, 1), origin="upper", interpolation="antialiased", **kw)
    disk_axes(ax, title=title)
    return ax


def deformation_figure(image, warped, source, target, titles=None):
    """Before / after a cage deformation, cages drawn.

    Parameters
    ----------
    image : ndarray
        The input picture (drawn with the source cage).
    warped : ndarray or sequence of ndarray
        One or more deformed pictures (each drawn with the target cage).
    source, target : array_like, shape (n, 2)
        Disk coordinates of the cages.
    titles : sequence of str, optional
        One per panel.

    Returns
    -------
    matplotlib.figure.Figure
    """
    warped = [warped] if isinstance(warped, np.ndarray) else list(warped)
    k = 1 + len(warped)
    titles = list(titles) if titles is not None else ["source cage P"] + ["deformed, target cage Q"] * len(warped)
    fig = new_figure((4.2 * k, 4.4))
    axes = fig.subplots(1, k)
    for j, (ax, img) in enumerate(zip(np.atleast_1d(axes), [image] + warped)):
        show_disk_image(ax, img, title=titles[j])
        cage = np.asarray(source if j == 0 else target, dtype=float)
        draw_geodesic_polygon(ax, cage, color="crimson" if j == 0 else "navy", lw=1.6)
        ax.plot(cage[:, 0], cage[:, 1], "o", color="crimson" if j == 0 else "navy", ms=4)
    fig.tight_layout()
    return fig
