"""Animations: frames of a figure, written as GIF (Pillow) or MP4 (imageio-ffmpeg).

The one writer of the package: the morph, the tiling and the deformation
previews all go through :func:`write_animation`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._optional import require
from ..io.atomic import atomic_output

__all__ = ["figure_frames", "check_animation_path", "write_animation"]


def figure_frames(fig, update, count):
    """RGB PIL images of ``fig`` after ``update(i)`` for i in range(count)."""
    from PIL import Image

    canvas = fig.canvas
    images = []
    for i in range(count):      # a loop over frames: each redraws one figure
        update(i)
        canvas.draw()
        images.append(Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy()))
    return images


def check_animation_path(path):
    """The writer for ``path``: ``"gif"`` or ``"mp4"`` (MP4 needs imageio-ffmpeg).

    Examples
    --------
    >>> check_animation_path("a.gif")
    'gif'
    """
    ext = Path(path).suffix.lower()
    if ext == ".gif":
        return "gif"
    if ext == ".mp4":
        require("imageio_ffmpeg", "video", purpose="MP4 output (or write a .gif)")
        return "mp4"
    raise ValueError(f"animation output must end in .gif or .mp4; got {str(path)!r}")


def write_animation(images, path, fps=20, hold_last=0, colors=64):
    """Write PIL images as a looping GIF (Pillow) or an MP4 (imageio-ffmpeg); return ``path``.

    ``hold_last`` repeats the last frame that many more times (a pause before
    the loop restarts); ``colors`` is the size of each GIF frame's palette.
    """
    from PIL import Image

    kind = check_animation_path(path)
    images = list(images) + [images[-1]] * int(hold_last)
    if kind == "gif":
        pal = [im.convert("RGB").convert("P", palette=Image.Palette.ADAPTIVE, colors=colors) for im in images]
        with atomic_output(path) as tmp:            # never a half-written animation
            pal[0].save(tmp, format="GIF", save_all=True, append_images=pal[1:], duration=int(round(1000 / fps)),
                        loop=0, optimize=False, disposal=2)
        return path
    imageio_ffmpeg = require("imageio_ffmpeg", "video", purpose="MP4 output (or write a .gif)")
    w, h = images[0].size
    w2, h2 = w - w % 2, h - h % 2
    with atomic_output(path) as tmp:
        writer = imageio_ffmpeg.write_frames(str(tmp), (w2, h2), fps=fps, macro_block_size=1)
        writer.send(None)
        try:
            for im in images:
                writer.send(np.ascontiguousarray(np.asarray(im.convert("RGB"))[:h2, :w2]))
        finally:
            writer.close()
    return path
