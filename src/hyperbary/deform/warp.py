"""Image warps by a cage deformation, and the pixel convention.

An image of ``H`` rows and ``W`` columns covers the disk's bounding square
``[-1, 1]^2`` with **y up**: row 0 is the top edge ``y = 1``, column 0 the
left edge ``x = -1``; the centre of pixel ``(row, col)`` is
``x = -1 + (2 col + 1) / W``, ``y = 1 - (2 row + 1) / H`` (a non-square image
is stretched onto the square).  Pixel coordinates, where used (cages drawn
on a picture), are ``(col, row)`` of those centres, as in image editors:
:func:`disk_from_pixels` and :func:`pixels_from_disk` convert.

With numba the pixels are inverted by one compiled kernel that walks down
strips of ``DEFORM_LANES`` columns, the columns as vector lanes, predicting
each pixel's preimage from the rows above (cubic extrapolation, error ~h^4 in
the pixel size h) and stepping with the inverse Jacobian of their differences,
so that at most one Newton step, checked by the full convergence test, usually
suffices; without numba
the pixels go through :meth:`CageDeformation.inverse_flat`.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from .._backends import deform_kernels
from .._tolerances import DEFORM_LANES, DEFORM_ROW_BLOCK
from .._validate import as_float_array, check_choice, check_int, one_minus_norm2
from ..io.atomic import atomic_output, same_file
from ..io.images import PNG_DTYPES, read_image, write_png
from .cage import CageDeformation
from .inverse import InverseReport, InverseStatus, NotInvertibleWarning, newton_options, residual_from_z2

__all__ = ["warp_image", "warp_image_to_file", "disk_from_pixels", "pixels_from_disk", "pixel_centres",
           "image_size", "invert_block", "render_block", "preimage_window", "opaque_value",
           "OUTSIDE_CHOICES", "IMAGE_DTYPES"]

#: The values of ``outside`` of :func:`warp_image`.
OUTSIDE_CHOICES = ("keep", "transparent")
#: The pixel dtypes :func:`warp_image` takes.
IMAGE_DTYPES = (np.uint8, np.uint16, np.float16, np.float32, np.float64)

#: Strides (primes) that interleave the image kernel's tasks: one that does not divide the count is taken.
_TASK_STRIDES = (7919, 7907, 7901)


def disk_from_pixels(points, shape):
    """Disk coordinates of pixel coordinates ``(col, row)`` of an image of ``shape``.

    ``(col, row) = (0, 0)`` is the centre of the top-left pixel; see the
    module docstring for the convention.

    Parameters
    ----------
    points : array_like, shape (..., 2)
        ``(col, row)`` pairs (fractional values allowed).
    shape : tuple
        The image's shape ``(H, W, ...)``.

    Returns
    -------
    ndarray, shape (..., 2)

    Examples
    --------
    >>> disk_from_pixels([[0, 0], [99.5, 99.5]], (200, 200))
    array([[-0.995,  0.995],
           [ 0.   ,  0.   ]])
    """
    H, W = image_size(shape)
    p = as_float_array(points, "points", last_dim=2)
    return np.stack([(2.0 * p[..., 0] + 1.0) / W - 1.0, 1.0 - (2.0 * p[..., 1] + 1.0) / H], axis=-1)


def pixels_from_disk(points, shape):
    """Pixel coordinates ``(col, row)`` of disk points; inverse of :func:`disk_from_pixels`.

    Examples
    --------
    >>> pixels_from_disk([[0.0, 0.0], [-0.995, 0.995]], (200, 200)).round(12) + 0.0
    array([[99.5, 99.5],
           [ 0. ,  0. ]])
    """
    H, W = image_size(shape)
    u = as_float_array(points, "points", last_dim=2)
    return np.stack([((u[..., 0] + 1.0) * W - 1.0) * 0.5, ((1.0 - u[..., 1]) * H - 1.0) * 0.5], axis=-1)


def image_size(shape):
    try:
        H, W = (int(v) for v in tuple(shape)[:2])
    except (TypeError, ValueError):
        raise ValueError(f"shape must be an image shape (H, W, ...); got {shape!r}") from None
    if H < 1 or W < 1:
        raise ValueError(f"shape must have H, W >= 1; got {shape!r}")
    return H, W


def pixel_centres(H, W):
    """Disk coordinates of the pixel centres of an H x W image, shape (H, W, 2).

    Examples
    --------
    >>> pixel_centres(2, 2)[0]
    array([[-0.5,  0.5],
           [ 0.5,  0.5]])
    """
    x = (2.0 * np.arange(W) + 1.0) / W - 1.0
    y = 1.0 - (2.0 * np.arange(H) + 1.0) / H
    return np.stack(np.broadcast_arrays(x[None, :], y[:, None]), axis=-1)



def check_image_layout(image):
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] not in (1, 2, 3, 4)):
        raise ValueError(f"image must have shape (H, W) (gray) or (H, W, C) with C in 1 (gray), "
                         f"2 (gray + alpha), 3 (RGB), 4 (RGBA); got shape {image.shape}")
    if image.shape[0] < 2 or image.shape[1] < 2:
        raise ValueError(f"image must be at least 2 x 2 pixels; got shape {image.shape}")
    if image.dtype.type not in IMAGE_DTYPES:
        raise ValueError(f"image must have dtype uint8, uint16, float16, float32 or float64; got {image.dtype}")


def _check_image(image):
    if not isinstance(image, np.ndarray):
        raise ValueError(f"image must be a NumPy array of shape (H, W) or (H, W, C); got {type(image).__name__}")
    check_image_layout(image)
    if image.dtype.kind == "f" and not np.all(np.isfinite(image)):
        raise ValueError("image contains NaN or infinite values")
    return image if image.ndim == 3 else image[:, :, None]


def opaque_value(dtype):
    """The full-opacity alpha value of ``dtype`` (its integer maximum, or 1.0)."""
    return np.iinfo(dtype).max if np.issubdtype(dtype, np.integer) else 1.0


def _deformation(source, target, kind, model):
    """The CageDeformation of warp_image's arguments: a cage pair, or a deformation itself."""
    if isinstance(source, CageDeformation):
        if target is not None:
            raise TypeError("target: give a CageDeformation alone, or a source and a target cage")
        for name, value, have in (("kind", kind, source.kind), ("model", model, source.model)):
            if value is not None and value != have:
                raise ValueError(f"{name}: the CageDeformation given has {name}={have!r}; got {value!r}")
        return source
    if target is None:
        raise TypeError("target: a target cage is needed with a source cage (or pass a CageDeformation)")
    return CageDeformation(source, target, kind=kind or "mean_value", model=model or "poincare")


def warp_image(image, source, target=None, kind=None, model=None, outside="keep", full_output=False):
    """The image deformed by a cage deformation: ``source`` to ``target``, or a :class:`CageDeformation`.

    The image is placed on the disk's bounding square ``[-1, 1]^2`` with y up
    (module docstring).  Each output pixel whose centre ``y`` lies inside the
    target cage takes the colour of the input at ``f^-1(y)``
    (:meth:`CageDeformation.inverse`, converged to 1e-10 in the disk metric),
    sampled bilinearly: the result is the image of the exact map ``f``.

    Parameters
    ----------
    image : ndarray, shape (H, W) or (H, W, C), C in {1, 2, 3, 4}
        Gray, gray + alpha, RGB or RGBA; dtype uint8, uint16 or float.
    source : array_like, shape (n, 2), or CageDeformation
        The source cage in disk coordinates (for pixel coordinates use
        :func:`disk_from_pixels`), or the deformation itself (then without
        ``target``, ``kind``, ``model``).
    target : array_like, shape (n, 2)
        The target cage, with a source cage.
    kind, model
        As in :class:`CageDeformation` (defaults ``"mean_value"``, ``"poincare"``).
    outside : {"keep", "transparent"}
        Pixels outside the target cage (and those inside it that cannot be
        inverted) keep their input colour, or become transparent: an alpha
        channel is then added if the image has none (gray -> gray + alpha,
        RGB -> RGBA), and inverted pixels are opaque unless the input's alpha
        says otherwise.
    full_output : bool
        Also return an :class:`InverseReport` over the pixels, shape (H, W).

    Returns
    -------
    ndarray
        Same dtype as ``image``; same shape, except for the alpha channel
        added by ``outside="transparent"``.  A :class:`NotInvertibleWarning`
        is issued if pixels inside the target cage could not be inverted.

    Examples
    --------
    >>> img = np.zeros((32, 32), dtype=np.uint8); img[:, 16:] = 200
    >>> P = 0.6 * np.array([[1, 0], [0, 1], [-1, 0], [0, -1]])
    >>> out = warp_image(img, P, P + [0.15, 0.0])
    >>> out.shape, out.dtype
    ((32, 32), dtype('uint8'))
    >>> img[16, 14:20]
    array([  0,   0, 200, 200, 200, 200], dtype=uint8)
    >>> out[16, 14:20]                          # the edge moved right by ~1.3 pixels
    array([  0,   0,   0,  47, 200, 200], dtype=uint8)
    >>> f = CageDeformation(P, P + [0.15, 0.0])
    >>> bool((warp_image(img, f) == out).all())
    True
    """
    img = _check_image(image)
    outside = check_choice(outside, "outside", OUTSIDE_CHOICES)
    f = _deformation(source, target, kind, model)
    H, W = img.shape[:2]
    x, status, it, z2 = invert_block(f, H, W, 0, H, 0, W)
    out, _ = render_block(img, H, W, 0, 0, x, status, outside)
    if image.ndim == 2 and out.shape[2] == 1:
        out = out[:, :, 0]
    failed = (status != InverseStatus.CONVERGED) & (status != InverseStatus.OUTSIDE)
    n_failed = int(np.count_nonzero(failed))
    if n_failed:
        warnings.warn(NotInvertibleWarning(
            f"{n_failed} pixel(s) inside the target cage could not be inverted and were treated as outside"),
            stacklevel=2)
    if not full_output:
        return out
    with np.errstate(invalid="ignore"):
        res = np.where(status == InverseStatus.OUTSIDE, np.nan, residual_from_z2(z2))
    return out, InverseReport.from_status(status, it, res)


def _block_centres(H, W, r0, r1, c0, c1):
    """Pixel centres of rows r0:r1, columns c0:c1 (the values of pixel_centres there)."""
    x = (2.0 * np.arange(c0, c1) + 1.0) / W - 1.0
    y = 1.0 - (2.0 * np.arange(r0, r1) + 1.0) / H
    return np.stack(np.broadcast_arrays(x[None, :], y[:, None]), axis=-1)


def invert_block(f, H, W, r0, r1, c0, c1):
    """f^-1 at the pixel centres of rows r0:r1, columns c0:c1 of an H x W image.

    Returns ``x (nr, nc, 2)`` (NaN where not inverted), ``status (nr, nc)``
    (:class:`InverseStatus`: OUTSIDE outside the disk or Q), iterations and
    ``sinh^2(residual / 2)``.  Each pixel's result depends on its position
    only, not on the block (numba: strips and row blocks start at absolute
    multiples of ``DEFORM_LANES`` columns and ``DEFORM_ROW_BLOCK`` rows).
    """
    nr, nc = r1 - r0, c1 - c0
    kernels = deform_kernels.active()
    if kernels is not None:
        x = np.empty((nr, nc, 2))
        z2 = np.empty((nr, nc))
        it = np.empty((nr, nc), dtype=np.int8)
        status = np.empty((nr, nc), dtype=np.int8)
        if nr and nc:
            rbs, css = (r0 // DEFORM_ROW_BLOCK) * DEFORM_ROW_BLOCK, (c0 // DEFORM_LANES) * DEFORM_LANES
            ntask = -(-(r1 - rbs) // DEFORM_ROW_BLOCK) * -(-(c1 - css) // DEFORM_LANES)
            stride = next(p for p in _TASK_STRIDES if ntask % p)
            pc = f.prepared
            kernels.warp_grid(H, W, r0, r1, c0, c1, stride, pc.target_box, pc.klein_target,
                              pc.forward, pc.backward, newton_options(), x, z2, it, status)
        return x, status, it, z2
    y = _block_centres(H, W, r0, r1, c0, c1).reshape(-1, 2)
    idx = np.flatnonzero(one_minus_norm2(y) > 0.0)
    x = np.full((nr * nc, 2), np.nan)
    status = np.full(nr * nc, InverseStatus.OUTSIDE, dtype=np.int8)
    it = np.zeros(nr * nc, dtype=np.int64)
    res = np.full(nr * nc, np.nan)
    xd, rep = f.inverse_flat(y[idx])
    x[idx] = xd
    status[idx] = rep.status
    it[idx] = rep.iterations
    res[idx] = np.sinh(0.5 * rep.residual) ** 2
    return x.reshape(nr, nc, 2), status.reshape(nr, nc), it.reshape(nr, nc), res.reshape(nr, nc)


def preimage_window(x, H, W):
    """Rows r0:r1, columns c0:c1 of the input that bilinear sampling at the disk points
    ``x (..., 2)`` (NaN: none) reads; empty when there are none.

    From the extreme coordinates only (the pixel coordinates are monotone in
    them, and so is their rounding), without temporaries of the size of x.
    """
    kernels = deform_kernels.active()
    if kernels is not None and x.ndim == 3 and x.dtype == np.float64 and x.size:
        ext = np.empty((x.shape[0], 4))
        kernels.extent(x, ext)                                # one parallel pass, not four
        lo0, hi0, lo1, hi1 = ext[:, 0].min(), ext[:, 1].max(), ext[:, 2].min(), ext[:, 3].max()
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)       # all-NaN
            lo0, hi0 = np.nanmin(x[..., 0], initial=np.inf), np.nanmax(x[..., 0], initial=-np.inf)
            lo1, hi1 = np.nanmin(x[..., 1], initial=np.inf), np.nanmax(x[..., 1], initial=-np.inf)
    if not lo0 <= hi0:
        return 0, 0, 0, 0
    rmin, rmax = ((1.0 - hi1) * H - 1.0) * 0.5, ((1.0 - lo1) * H - 1.0) * 0.5
    cmin, cmax = ((lo0 + 1.0) * W - 1.0) * 0.5, ((hi0 + 1.0) * W - 1.0) * 0.5
    r0 = int(min(max(np.floor(rmin), 0), H - 1))
    c0 = int(min(max(np.floor(cmin), 0), W - 1))
    r1 = int(min(max(np.floor(rmax) + 2, r0 + 1), H))
    c1 = int(min(max(np.floor(cmax) + 2, c0 + 1), W))
    return r0, r1, c0, c1

def render_block(src, H, W, r0, c0, x, status, outside):
    """Output pixels of a block (rows r0:, columns c0:, shape of ``status``) of the warp of
    ``src (H, W, C)`` (array or memory map: only the block and the preimage window are read),
    and the window ``(r0, r1, c0, c1)`` read."""
    from scipy.ndimage import map_coordinates

    nr, nc = status.shape
    C = src.shape[2]
    dtype = src.dtype
    alpha_in = C in (2, 4)
    add_alpha = outside == "transparent" and not alpha_in
    Cout = C + 1 if add_alpha else C
    if outside == "keep":
        out = np.array(src[r0:r0 + nr, c0:c0 + nc])
    else:
        out = np.zeros((nr, nc, Cout), dtype=dtype)
    flat = out.reshape(-1, Cout)
    window = wr0, wr1, wc0, wc1 = preimage_window(x, H, W)
    if wr1 > wr0:
        win = np.asarray(src[wr0:wr1, wc0:wc1])
        if win.dtype.kind == "f" and not np.all(np.isfinite(win)):
            raise ValueError("image contains NaN or infinite values")
        if win.dtype == np.float16:                        # neither numba nor map_coordinates take float16
            win = win.astype(np.float32)
        kernels = deform_kernels.active()
        if kernels is not None and dtype != np.float16:
            kernels.sample(win, wr0, wc0, H, W, x, status, out, C, np.issubdtype(dtype, np.integer),
                       float(opaque_value(dtype)), add_alpha)
            return out, window
        ok = np.flatnonzero(status.reshape(-1) == 0)
        xo = x.reshape(-1, 2)[ok]
        # exact: the shift by an integer below the coordinate loses no bits
        coords = np.stack([((1.0 - xo[:, 1]) * H - 1.0) * 0.5 - wr0, ((xo[:, 0] + 1.0) * W - 1.0) * 0.5 - wc0])
        integer = np.issubdtype(dtype, np.integer)
        hi = opaque_value(dtype)
        for c in range(C):  # a loop over the channels
            v = map_coordinates(win[:, :, c], coords, order=1, mode="nearest", output=np.float64)
            if integer:
                v = np.clip(np.rint(v), 0, hi)   # bilinear stays in range; this only guards rounding
            flat[ok, c] = v.astype(dtype)
        if add_alpha:
            flat[ok, C] = hi
    return out, window

def warp_image_to_file(image, out_path, source, target=None, kind=None, model=None,
                       outside="keep", tile=1024, full_output=False):
    """Warp an image too large for memory, tile by tile, into a file; pixels as :func:`warp_image`.

    The input is read lazily: for each ``tile x tile`` block of the output,
    the block itself (for ``outside="keep"``) and the *preimage window*
    (the bounding box, plus one pixel, of the preimages ``f^-1(y)`` of the
    block's pixels in the target cage).  The window is at most the whole
    image; it is ``<= L * tile * sqrt(2) + 2`` pixels on a side where ``L``
    is the Euclidean Lipschitz constant of ``f^-1`` on the block (for the
    built-in cages ``L < 2``), so the memory used is bounded in ``tile``
    whatever the image's size.  The work arrays depend on the backend
    (:func:`hyperbary.get_backend`):

    * ``"numba"`` (the ``[fast]`` extra): about ``30 tile^2`` bytes, plus
      the window and the output block (for PNG output, the band of ``tile``
      rows).  Measured (tracemalloc, 2048 x 2048 RGB ``.npy`` input): 31
      bytes per tile pixel at tile 512 (9 MiB to ``.npy``, 13 MiB to PNG);
      16.5 MiB for a 4096 x 4096 RGB image to PNG with tiles of 512.
    * ``"numpy"`` (no numba, or ``HYPERBARY_BACKEND=numpy``): the Newton
      inversion of a block works on whole-block temporaries, about
      ``480 tile^2`` bytes plus about 26 MiB of coordinate blocks (with the
      mean value coordinates' error bound); measured on a 768 x 768 RGB input:
      33 MiB at tile 128, 55 MiB at 256.  Without numba, pass a smaller
      ``tile`` (256 keeps the peak near 55 MiB).

    The output pixels are those of :func:`warp_image` on the same input,
    exactly.

    Parameters
    ----------
    image : str, path or ndarray
        A ``.npy`` file (memory-mapped, never loaded whole), an array (a
        ``numpy.memmap`` is read window by window), or an image file that
        Pillow reads (PNG, TIFF, ...: Pillow decodes such files whole, so
        for inputs larger than memory use ``.npy``), read by
        :func:`hyperbary.io.images.read_image` (its mode rules).  Shape
        ``(H, W)`` or ``(H, W, C)`` as for :func:`warp_image`.
    out_path : str or path
        ``.npy`` (written through a memory map) or ``.png`` (8- or 16-bit,
        streamed by :func:`hyperbary.io.images.write_png`: one band of
        ``tile`` rows in memory at a time).
    source, target, kind, model, outside
        As in :func:`warp_image` (a cage pair or a :class:`CageDeformation`).
    tile : int
        Side of the blocks (>= 16); the peak memory grows as ``tile^2``
        (see above: about 30 bytes per tile pixel with numba, about 480 plus 26 MiB without).
    full_output : bool
        Also return a summary dict: pixels inverted, not invertible,
        outside, and the largest preimage window read ``(rows, cols)``.

    Returns
    -------
    pathlib.Path
        ``out_path``; with ``full_output`` also the summary.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> from hyperbary import checkerboard_image, example_cages
    >>> img = checkerboard_image(64)
    >>> P, Q = example_cages()
    >>> out = warp_image_to_file(img, d / "warped.npy", P, Q, tile=32)
    >>> bool((np.load(out) == warp_image(img, P, Q)).all())
    True
    """
    tile = check_int(tile, "tile", minimum=16)
    outside = check_choice(outside, "outside", OUTSIDE_CHOICES)
    backing = image if isinstance(image, (str, Path)) else getattr(image, "filename", None)   # a np.memmap's file
    if backing is not None and (same_file(backing, out_path) or Path(backing).resolve() == Path(out_path).resolve()):
        raise ValueError(f"out_path {str(out_path)!r} is the input image; refusing to overwrite it "
                         f"(the input is read while the output is written)")
    src = _open_input(image)
    f = _deformation(source, target, kind, model)
    H, W = src.shape[:2]
    src3 = src if src.ndim == 3 else src.reshape(H, W, 1)
    C = src3.shape[2]
    Cout = C + 1 if (outside == "transparent" and C in (1, 3)) else C
    out_shape = (H, W) if (src.ndim == 2 and Cout == 1) else (H, W, Cout)
    out_path = Path(out_path)
    suffix = out_path.suffix.lower()
    if suffix not in (".npy", ".png"):
        raise ValueError(f"out_path must end in .npy or .png; got {str(out_path)!r}")
    if suffix == ".png" and np.dtype(src.dtype) not in PNG_DTYPES:
        raise ValueError(f"out_path: PNG holds 8- or 16-bit integer pixels; got dtype {src.dtype} "
                         "(write .npy instead)")
    counts = {"inverted": 0, "not_invertible": 0, "outside": 0, "max_window": (0, 0)}

    def tiles():
        """The output tile by tile, in row-major order of tiles: (r0, c0, block)."""
        for r0 in range(0, H, tile):  # a loop over bands of tiles
            r1 = min(H, r0 + tile)
            for c0 in range(0, W, tile):  # a loop over the tiles of a band
                c1 = min(W, c0 + tile)
                x, status, _it, _z2 = invert_block(f, H, W, r0, r1, c0, c1)
                blk, (wr0, wr1, wc0, wc1) = render_block(src3, H, W, r0, c0, x, status, outside)
                ok = status == InverseStatus.CONVERGED
                out = status == InverseStatus.OUTSIDE
                counts["inverted"] += int(ok.sum())
                counts["outside"] += int(out.sum())
                counts["not_invertible"] += int((~ok & ~out).sum())
                mw = counts["max_window"]
                counts["max_window"] = (max(mw[0], wr1 - wr0), max(mw[1], wc1 - wc0))
                del x, status, _it, _z2, ok, out        # before the next tile's arrays are made
                yield r0, c0, blk.reshape((r1 - r0, c1 - c0) + out_shape[2:])
                del blk

    def bands():
        """The output, one band of tile rows at a time (for the PNG stream)."""
        band = None
        for r0, c0, blk in tiles():
            if c0 == 0:
                band = np.empty((blk.shape[0], W) + out_shape[2:], dtype=src.dtype)
            band[:, c0:c0 + blk.shape[1]] = blk
            del blk
            if min(W, c0 + tile) == W:
                yield band
                band = None                  # one band alive at a time, not two

    if suffix == ".png":
        write_png(out_path, bands(), out_shape, src.dtype)         # atomic: renamed when complete
    else:
        with atomic_output(out_path) as tmp:                       # renamed into place when complete
            mm = np.lib.format.open_memmap(tmp, mode="w+", dtype=src.dtype, shape=out_shape)
            try:
                for r0, c0, blk in tiles():
                    mm[r0:r0 + blk.shape[0], c0:c0 + blk.shape[1]] = blk
                mm.flush()
            finally:
                del mm
    if counts["not_invertible"]:
        warnings.warn(NotInvertibleWarning(
            f"{counts['not_invertible']} pixel(s) inside the target cage could not be inverted and were "
            f"treated as outside"), stacklevel=2)
    return (out_path, counts) if full_output else out_path


def _open_input(image):
    """The input of warp_image_to_file as an array (memory-mapped for .npy), checked without reading it all."""
    if isinstance(image, (str, Path)):
        arr = read_image(image, mmap=True, name="image")
    elif isinstance(image, np.ndarray):
        arr = image
    else:
        raise TypeError(f"image must be a path or a NumPy array; got {type(image).__name__}")
    check_image_layout(arr)
    return arr
