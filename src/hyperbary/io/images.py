"""Images: one reader (:func:`read_image`) and one streaming PNG writer (:func:`write_png`).

Mode rules of :func:`read_image` (Pillow's modes on the left):

====================================  =======================================
``L``, ``LA``, ``RGB``, ``RGBA``      as stored: (H, W), (H, W, 2), (H, W, 3), (H, W, 4), uint8
``I;16``, ``I;16B``, ``I;16L``, ...   16-bit gray: (H, W) uint16
16-bit PNG with colour or alpha       (H, W, C) uint16 (read by pypng: Pillow cuts these to 8 bits)
``I`` (32-bit integer)                (H, W) uint16 when every value is in 0..65535, else ValueError
``F`` (32-bit float)                  (H, W) float32
``P`` (palette)                       RGBA if the palette has transparency, else RGB (uint8)
``PA``, ``La``, ``RGBa``              RGBA (uint8)
``1``, ``CMYK``, ``YCbCr``, ``LAB``,  RGB (uint8)
``HSV``, ``RGBX`` and any other
====================================  =======================================

A ``.npy`` file is memory-mapped (read lazily, never loaded whole) unless
``mmap=False``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._tolerances import PNG_ROWS_PER_PACK
from .atomic import atomic_output

__all__ = ["read_image", "write_png", "PNG_DTYPES"]

#: The pixel dtypes a PNG holds.
PNG_DTYPES = (np.dtype(np.uint8), np.dtype(np.uint16))

_AS_IS = ("L", "LA", "RGB", "RGBA", "F")
_TO_RGBA = ("PA", "La", "RGBa")


def read_image(path, mmap=True, name="image"):
    """An image file as an array, by the mode rules of the module docstring.

    Parameters
    ----------
    path : str or path
        A ``.npy`` array file or an image file that Pillow reads (PNG, TIFF,
        JPEG, ...; decoded whole).
    mmap : bool
        Memory-map a ``.npy`` file (read-only) instead of loading it.
    name : str
        The argument's name in error messages.

    Returns
    -------
    ndarray, shape (H, W) or (H, W, C)
        ``numpy.memmap`` for a memory-mapped ``.npy``.

    Raises
    ------
    ValueError
        No such file, not a ``.npy`` nor an image Pillow reads, or 32-bit
        integer pixels outside 0..65535.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from PIL import Image
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "pal.png"
    >>> Image.new("P", (4, 3)).save(p)
    >>> a = read_image(p)
    >>> a.shape, a.dtype
    ((3, 4, 3), dtype('uint8'))
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{name}: no such file {str(path)!r}")
    if path.suffix.lower() == ".npy":
        try:
            return np.load(path, mmap_mode="r" if mmap else None)
        except ValueError as e:
            raise ValueError(f"{name}: {path} is not a .npy array file ({e})") from None
    if path.suffix.lower() == ".png":
        arr = _read_png_16bit_colour(path)
        if arr is not None:
            return arr
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            im.load()
            return array_from_pillow(im, path, name)
    except UnidentifiedImageError:
        raise ValueError(f"{name}: {path} is not .npy nor an image Pillow can read") from None


def _read_png_16bit_colour(path):
    """A 16-bit PNG with colour or alpha, which Pillow would cut to 8 bits; None for any other file."""
    import png

    try:
        reader = png.Reader(filename=str(path))
        reader.preamble()
        if reader.bitdepth != 16 or (reader.greyscale and not reader.alpha):
            return None
        W, H, rows, info = reader.asDirect()
        a = np.vstack([np.asarray(r, dtype=np.uint16) for r in rows])  # a loop over rows, as pypng yields them
    except png.Error:
        return None                          # not a PNG pypng reads: Pillow decides
    return a.reshape(H, W, info["planes"])


def array_from_pillow(im, path, name):
    mode = im.mode
    if mode in _AS_IS:
        return np.array(im)
    if mode.startswith("I;16"):
        return np.array(im).astype(np.uint16)
    if mode == "I":
        a = np.array(im)
        if a.size and (a.min() < 0 or a.max() > 65535):
            raise ValueError(f"{name}: {path} has 32-bit integer pixels outside 0..65535 (not supported)")
        return a.astype(np.uint16)
    if mode == "P":
        return np.array(im.convert("RGBA" if "transparency" in im.info else "RGB"))
    if mode in _TO_RGBA:
        return np.array(im.convert("RGBA"))
    return np.array(im.convert("RGB"))


def write_png(path, bands, shape, dtype, compression=6):
    """Write a PNG from an iterable of row bands, holding one band at a time.

    Parameters
    ----------
    path : str or path
    bands : iterable of ndarray, each shape (k, W) or (k, W, C)
        Consecutive groups of rows, ``H`` rows in all; consumed lazily.
    shape : tuple
        ``(H, W)`` or ``(H, W, C)``, ``C`` in 1 (gray), 2 (gray + alpha),
        3 (RGB), 4 (RGBA).
    dtype : uint8 or uint16
        The PNG's bit depth (8 or 16).
    compression : int
        zlib level.

    Raises
    ------
    ValueError
        A dtype other than uint8 / uint16 (checked before any band is drawn),
        a shape PNG cannot hold, or bands that do not add up to ``H`` rows.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "g.png"
    >>> img = np.arange(24, dtype=np.uint8).reshape(4, 6)
    >>> write_png(p, (img[:2], img[2:]), img.shape, img.dtype)
    >>> bool((read_image(p) == img).all())
    True
    """
    import png

    dtype = np.dtype(dtype)
    if dtype not in PNG_DTYPES:
        raise ValueError(f"out_path: PNG holds 8- or 16-bit integer pixels; got dtype {dtype} "
                         "(write .npy instead)")
    H, W = int(shape[0]), int(shape[1])
    C = int(shape[2]) if len(shape) > 2 else 1
    if C not in (1, 2, 3, 4) or H < 1 or W < 1:
        raise ValueError(f"shape: a PNG is (H, W) or (H, W, C) with C in 1..4; got {tuple(shape)}")
    packed = ">u2" if dtype.itemsize == 2 else np.uint8
    writer = png.Writer(W, H, greyscale=C < 3, alpha=C in (2, 4), bitdepth=8 * dtype.itemsize,
                        compression=compression)

    def rows():
        n = 0
        for band in bands:
            band = np.asarray(band).reshape(-1, W * C)
            for lo in range(0, len(band), PNG_ROWS_PER_PACK):  # a loop over groups of rows: small copies
                part = band[lo:lo + PNG_ROWS_PER_PACK].astype(packed)
                data = part.tobytes()
                step = W * C * part.itemsize
                for i in range(len(part)):  # pypng takes rows; each is a slice of one packed buffer
                    yield memoryview(data)[i * step:(i + 1) * step]
                n += len(part)
                del part, data
            del band                         # before the next band is made
        if n != H:
            raise ValueError(f"bands: {n} rows for a PNG of {H}")

    with atomic_output(path) as tmp, open(tmp, "wb") as f:       # never a half-written PNG
        writer.write_packed(f, rows())
