"""``hyperbary deform``: an image deformed by a hyperbolic (or spherical) cage deformation.

With ``--model sphere`` the image is the orthographic view of the sphere from
far along +z: the disk inscribed in the image's square ``[-1, 1]^2`` is the
visible hemisphere, pixel centre ``(x, y)`` is the unit vector
``(x, y, sqrt(1 - x^2 - y^2))``, and the corners outside the disk are off the
sphere (as they are off the Poincare disk in the hyperbolic models).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import click
import numpy as np

from ..deform import (DEFORM_MODELS, OUTSIDE_CHOICES, CageDeformation, InverseReport, InverseStatus,
                      NotInvertibleWarning, disk_from_pixels, interpolated_cages, pixels_from_disk, warp_image,
                      warp_image_to_file)
from ..deform.warp import pixel_centres, render_block
from ..data import checkerboard_image, example_cages
from ..geodesics import geodesic, geodesic_polyline
from ..models import SPHERE_MODEL
from ..io import atomic_output
from ..io.images import read_image, write_png
from ..plot import geodesic_edges, write_animation
from ._common import CliError, check_output_path, kind_option, load_points, progress, refuse_ignored
from .coords import gnomonic_lift


def _read_image(path):
    """The IMAGE argument as an array (the library's one image reader), errors in one line."""
    try:
        return read_image(path, mmap=False, name="IMAGE")
    except ValueError as exc:
        raise CliError(str(exc).splitlines()[0]) from None


def _write_image(path, arr):
    """PNG through the library's writer (8 or 16 bits, 1-4 channels); other formats through Pillow."""
    if Path(path).suffix.lower() == ".png":
        return write_png(path, [arr], arr.shape, arr.dtype)
    from PIL import Image

    if arr.dtype != np.uint8:
        raise CliError(f"output {path}: only PNG holds {arr.dtype} pixels; write a .png")
    fmt = Image.registered_extensions().get(Path(path).suffix.lower())
    im = Image.fromarray(arr[:, :, 0] if arr.ndim == 3 and arr.shape[2] == 1 else arr)
    if fmt == "JPEG" and im.mode in ("LA", "RGBA"):       # JPEG has no alpha: composite on white
        flat = Image.new("RGBA" if im.mode == "RGBA" else "LA", im.size, "white")
        im = Image.alpha_composite(flat.convert("RGBA"), im.convert("RGBA")).convert("RGB")
    with atomic_output(path) as tmp:
        im.save(tmp, format=fmt)
    return path


#: The models of ``hyperbary deform``: the hyperbolic ones and the sphere.
CLI_DEFORM_MODELS = DEFORM_MODELS + (SPHERE_MODEL,)

#: Cells per 180 degrees of the built-in latitude/longitude checkerboard of ``--model sphere``.
SPHERE_CHECKER_CELLS = 12


def _load_cage(path, name, shape, model="poincare"):
    """A cage from .json/.npy/.csv; JSON objects may say ``"units": "pixels"`` (col, row).

    On the sphere a cage is unit vectors (n, 3), or pixels seen in the
    orthographic view (lifted onto the visible hemisphere)."""
    arr, meta = load_points(path, name)
    units = meta.get("units", "sphere" if model == SPHERE_MODEL else "disk")
    allowed = ("sphere", "pixels") if model == SPHERE_MODEL else ("disk", "pixels")
    if units not in allowed:
        raise CliError(f"{name} {path}: 'units' must be {' or '.join(map(repr, allowed))}; got {units!r}")
    if model != SPHERE_MODEL:
        return disk_from_pixels(arr, shape) if units == "pixels" else arr
    if meta.get("model", SPHERE_MODEL) != SPHERE_MODEL:
        raise CliError(f"{name} {path}: the file's points are {meta['model']!r} points; --model sphere needs "
                       "unit vectors of R^3 (or \"units\": \"pixels\")")
    if units == "pixels":
        return lift_view(disk_from_pixels(arr, shape), name)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise CliError(f"{name} {path}: --model sphere needs cage vertices of shape (n, 3) (unit vectors) "
                       f"or \"units\": \"pixels\"; got shape {arr.shape}")
    return arr


def lift_view(u, name="points"):
    """Points ``(..., 2)`` of the orthographic view (the unit disk) as unit vectors ``(..., 3)``
    on the visible hemisphere ``z > 0``."""
    u = np.asarray(u, dtype=float)
    r2 = (u * u).sum(axis=-1)
    if not np.all(r2 < 1.0):
        raise CliError(f"{name}: {int(np.count_nonzero(~(r2 < 1.0)))} point(s) lie outside the image's disk "
                       "(the visible hemisphere of --model sphere)")
    r = np.sqrt(r2)
    return np.concatenate([u, np.sqrt((1.0 - r) * (1.0 + r))[..., None]], axis=-1)   # no cancellation near the rim


def sphere_example_cages():
    """The built-in cages of ``--model sphere``: a regular octagon 38.7 degrees around the pole of
    the view and a target that pulls, pushes and twists its vertices as the disk's built-in pair
    does, less far, so that it stays geodesically convex (every family takes it).

    Returns
    -------
    source, target : ndarray, shape (8, 3)
        Unit vectors on the visible hemisphere.
    """
    t = np.arange(8) * (np.pi / 4) + np.pi / 8
    r = np.array([1.10, 0.90, 1.025, 0.89, 1.075, 0.95, 0.90, 1.01])
    tq = t + 0.5 * np.array([0.20, -0.05, 0.15, 0.0, -0.20, 0.10, 0.0, -0.15])
    return (gnomonic_lift(0.8 * np.c_[np.cos(t), np.sin(t)]),
            gnomonic_lift(0.8 * r[:, None] * np.c_[np.cos(tq), np.sin(tq)]))


def sphere_checkerboard(size):
    """The built-in picture of ``--model sphere``: a latitude/longitude checkerboard (axis along
    the image's y, cells of 180/SPHERE_CHECKER_CELLS degrees) in the orthographic view, the
    corners off the sphere white; RGB uint8 (size, size, 3)."""
    c = pixel_centres(size, size)
    r2 = (c * c).sum(axis=-1)
    z = np.sqrt(np.clip(1.0 - r2, 0.0, None))
    lon = np.arctan2(c[..., 0], z)
    lat = np.arcsin(np.clip(c[..., 1], -1.0, 1.0))
    k = SPHERE_CHECKER_CELLS / np.pi
    odd = (np.floor(lon * k) + np.floor(lat * k)) % 2 == 1
    img = np.where(odd[..., None], np.array([40, 70, 140], np.uint8), np.array([235, 225, 200], np.uint8))
    img[r2 >= 1.0] = 255
    return img


def warp_sphere(img, P, Q, kind, outside):
    """:func:`hyperbary.deform.warp_image` for the sphere seen in the orthographic view: each
    pixel centre inside the disk is lifted to the visible hemisphere, inverted by
    :meth:`CageDeformation.inverse` (Newton in the tangent plane, to 1e-10 rad), and sampled
    bilinearly at the view of its preimage (preimages on the hidden hemisphere count as outside).
    Returns the image and the :class:`InverseReport` over the pixels."""
    f = CageDeformation(P, Q, kind=kind, model=SPHERE_MODEL)
    src = img if img.ndim == 3 else img[:, :, None]
    H, W = src.shape[:2]
    c = pixel_centres(H, W).reshape(-1, 2)
    on = np.flatnonzero((c * c).sum(axis=1) < 1.0)
    x = np.full((H * W, 3), np.nan)
    status = np.full(H * W, InverseStatus.OUTSIDE, dtype=np.int8)
    it = np.zeros(H * W, dtype=np.int64)
    res = np.full(H * W, np.nan)
    if len(on):
        xo, rep = f.inverse_flat(lift_view(c[on]))
        st = rep.status.astype(np.int8)
        hidden = (st == InverseStatus.CONVERGED) & ~(xo[:, 2] > 0.0)
        st[hidden] = InverseStatus.OUTSIDE
        x[on], status[on], it[on], res[on] = xo, st, rep.iterations, rep.residual
    x2 = np.where((status == InverseStatus.CONVERGED)[:, None], x[:, :2], np.nan).reshape(H, W, 2)
    out, _ = render_block(src, H, W, 0, 0, x2, status.reshape(H, W), outside)
    if img.ndim == 2 and out.shape[2] == 1:
        out = out[:, :, 0]
    return out, InverseReport.from_status(status.reshape(H, W), it.reshape(H, W), res.reshape(H, W))


#: Colour of a drawn cage (RGB in [0, 1]); gray images get black.
CAGE_RGB = (0.78, 0.08, 0.24)


def _edge_points(cage, n, model):
    """Points ``(N, 2)`` along the cage's geodesic edges in the image's square (the disk, or the
    sphere's orthographic view, hidden hemisphere left out)."""
    cage = np.asarray(cage, dtype=float)
    if model != SPHERE_MODEL:
        return geodesic_edges(cage, n=n).reshape(-1, 2)
    pts = geodesic(cage[:, None], np.roll(cage, -1, axis=0)[:, None], np.linspace(0.0, 1.0, n)[None, :],
                   model=SPHERE_MODEL).reshape(-1, 3)
    return pts[pts[:, 2] > 0.0, :2]


def draw_cage(arr, cage, model="poincare"):
    """``arr`` (H, W[, C]) with the geodesic edges of the disk polygon ``cage`` drawn on it, in place
    (a spherical polygon ``(n, 3)`` for ``model="sphere"``, in the orthographic view).

    Lines are about H/200 pixels wide (at least 2), in :data:`CAGE_RGB` (black on gray
    images), opaque where the image has alpha; the dtype is kept.
    """
    H, W = arr.shape[:2]
    width = max(2, H // 200)
    n = 2 * max(H, W)                  # no edge is longer than twice the image: no gaps
    pts = _edge_points(cage, n, model)
    px = np.rint(pixels_from_disk(pts, arr.shape)).astype(np.int64)           # (col, row)
    off = np.arange(width) - width // 2
    cols = (px[:, None, None, 0] + off[None, :, None]).ravel()
    rows = (px[:, None, None, 1] + off[None, None, :]).ravel()
    ok = (cols >= 0) & (cols < W) & (rows >= 0) & (rows < H)
    rows, cols = rows[ok], cols[ok]
    top = np.iinfo(arr.dtype).max if np.issubdtype(arr.dtype, np.integer) else 1.0
    C = 1 if arr.ndim == 2 else arr.shape[2]
    colour = {1: (0.0,), 2: (0.0, 1.0), 3: CAGE_RGB, 4: CAGE_RGB + (1.0,)}[C]
    arr[rows, cols] = np.asarray(colour, dtype=np.float64) * top if C > 1 else 0
    return arr


def _gif_frame(arr, cage, model="poincare"):
    """An 8-bit RGB preview of a warped image with its cage drawn."""
    from PIL import Image, ImageDraw

    a = arr if arr.ndim == 3 else arr[:, :, None]
    a = a.astype(np.float64) / (np.iinfo(a.dtype).max if np.issubdtype(a.dtype, np.integer) else 1.0)
    a = np.clip(a, 0.0, 1.0)                        # a preview: float images may hold any value
    if a.shape[2] in (2, 4):                        # composite on white
        alpha = a[:, :, -1:]
        a = a[:, :, :-1] * alpha + (1.0 - alpha)
    if a.shape[2] == 1:
        a = np.repeat(a, 3, axis=2)
    im = Image.fromarray(np.rint(a * 255).astype(np.uint8))
    n = len(cage)
    if model == SPHERE_MODEL:
        pts = geodesic(cage[:, None], np.roll(cage, -1, axis=0)[:, None], np.linspace(0.0, 1.0, 32)[None, :],
                       model=SPHERE_MODEL).reshape(-1, 3)[:, :2]
    else:
        pts = np.concatenate([geodesic_polyline(cage[i], cage[(i + 1) % n], n=32) for i in range(n)])
    px = pixels_from_disk(pts, arr.shape)
    ImageDraw.Draw(im).line([tuple(p) for p in px] + [tuple(px[0])], fill=(200, 20, 60),
                            width=max(1, arr.shape[0] // 256))
    return im


@click.command()
@click.argument("image", required=False, type=click.Path(dir_okay=False))
@click.option("--source", type=click.Path(dir_okay=False),
              help="Source cage P: .json (list of [x, y], or {\"points\": ..., \"units\": \"disk\"|\"pixels\"}), "
                   ".npy or .csv.")
@click.option("--target", type=click.Path(dir_okay=False), help="Target cage Q, same format and length.")
@kind_option()
@click.option("--model", type=click.Choice(CLI_DEFORM_MODELS), default=DEFORM_MODELS[0], show_default=True,
              help="poincare: the paper's f; hyperboloid: the isometry-equivariant map through H^2; sphere: "
                   "the image is the orthographic view of a hemisphere, cages unit vectors (n, 3).")
@click.option("--outside", type=click.Choice(OUTSIDE_CHOICES), default="transparent", show_default=True,
              help="Pixels outside the target cage become transparent, or keep their colour (the paper's f "
                   "does not carry the cage's edges onto each other, so 'keep' shows seams along the cage).")
@click.option("--cages/--no-cages", default=True, show_default=True,
              help="Draw the target cage on the output image (not with --tile).")
@click.option("--size", type=click.IntRange(min=16, max=4096), default=512, show_default=True,
              help="Side of the built-in picture (without IMAGE).")
@click.option("-o", "--output", default=None, type=click.Path(dir_okay=False),
              help="Output image, PNG (default: STEM-deformed.png in the current folder).")
@click.option("--gif", type=click.Path(dir_okay=False), default=None,
              help="Also write an animation of the cage moving from P to Q.")
@click.option("--frames", type=click.IntRange(min=2, max=500), default=16, show_default=True,
              help="Frames of the --gif animation.")
@click.option("--tile", type=click.IntRange(min=16), default=None,
              help="Warp tile by tile (images too large for memory): IMAGE may be a .npy file (memory-mapped), "
                   "-o a .npy or .png file (written tile by tile).")
def deform(image, source, target, kind, model, outside, cages, size, output, gif, frames, tile):
    """Deform IMAGE by the hyperbolic cage deformation taking --source to --target.

    The image is placed on the Poincare disk's bounding square [-1, 1]^2, y up.
    Without IMAGE, a built-in hyperbolic checkerboard with a face on it;
    without cages, the built-in Fig. 7-like octagons.  Cages are in disk
    coordinates unless their JSON file says "units": "pixels" ((col, row) of
    pixel centres, row 0 at the top).  --gif animates the cage along the
    geodesics from each p_i to q_i (an 8-bit preview, cage drawn).  --tile N
    warps N x N blocks at a time, reading only the input windows they need
    (e.g. hyperbary deform BIG.npy --tile 1024 -o OUT.npy).  --model sphere:
    the image is the sphere seen from far along +z (the disk inscribed in
    the image is the visible hemisphere), cages are unit vectors (n, 3) in an
    open hemisphere or "units": "pixels"; without IMAGE a latitude/longitude
    checkerboard, without cages a convex octagon pair on the visible
    hemisphere.
    """
    stem = Path(image).stem if image else "picture"
    out = check_output_path(output if output is not None else f"{stem}-deformed.png", image, source, target)
    gif_out = check_output_path(gif, image, source, target, output) if gif else None
    if gif_out is not None and gif_out.resolve() == out.resolve():
        raise CliError("--gif and -o name the same file")
    if (source is None) != (target is None):
        raise CliError("give both --source and --target, or neither (for the built-in cages)")
    refuse_ignored(tile is not None, "cages", "with --tile (tiles are written as they are warped)")
    if model == SPHERE_MODEL:
        if tile is not None:
            raise CliError("--tile warps the disk models only; leave it out with --model sphere")
        return _deform_sphere(image, source, target, kind, outside, cages, size, out, gif_out, frames)
    if tile is not None:
        return _deform_tiled(image, source, target, kind, model, outside, size, out, gif, tile)
    img = _read_image(image) if image else checkerboard_image(size)
    if source is None:
        P, Q = example_cages()
    else:
        P, Q = _load_cage(source, "--source", img.shape), _load_cage(target, "--target", img.shape)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotInvertibleWarning)   # reported below
        with progress(2, "deform") as bar:
            bar.set_postfix_str("warp")
            warped, rep = warp_image(img, P, Q, kind=kind, model=model, outside=outside, full_output=True)
            bar.update()
            bar.set_postfix_str("write")
            _write_image(out, draw_cage(warped.copy(), Q) if cages else warped)
            bar.update()
        click.echo(f"wrote {out} ({warped.shape[1]} x {warped.shape[0]}, {warped.dtype}): {rep.summary()}")
        if gif_out is not None:
            cages = interpolated_cages(P, Q, np.linspace(0.0, 1.0, frames))
            ims = []
            with progress(frames, "deform --gif") as bar:
                for c in cages:          # a loop over frames, each warp vectorized
                    ims.append(_gif_frame(warp_image(img, P, c, kind=kind, model=model, outside=outside), c))
                    bar.update()
            write_animation(ims, gif_out, fps=1000 / 90, hold_last=4, colors=256)
            click.echo(f"wrote {gif_out} ({frames} frames)")
    if rep.n_failed:
        click.echo(f"warning: {rep.n_failed} pixel(s) inside the target cage could not be inverted "
                   f"and were treated as outside", err=True)


def _deform_tiled(image, source, target, kind, model, outside, size, out, gif, tile):
    """``deform --tile``: warp_image_to_file, input read lazily, output written tile by tile."""
    if gif:
        raise CliError("--gif needs the whole image in memory; leave out --tile")
    if out.suffix.lower() not in (".npy", ".png"):
        raise CliError(f"output {out}: with --tile, write .npy or .png")
    if image is None:
        src = checkerboard_image(size)
        shape = src.shape
    elif Path(image).suffix.lower() == ".npy":
        if not Path(image).is_file():
            raise CliError(f"IMAGE {image}: no such file")
        src = image
        try:
            shape = np.load(image, mmap_mode="r").shape
        except ValueError as e:
            raise CliError(f"IMAGE {image}: not a .npy array ({e})") from None
    else:
        src = _read_image(image)
        shape = src.shape
    if source is None:
        P, Q = example_cages()
    else:
        P, Q = _load_cage(source, "--source", shape), _load_cage(target, "--target", shape)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotInvertibleWarning)   # reported below
        try:
            _, rep = warp_image_to_file(src, out, P, Q, kind=kind, model=model, outside=outside, tile=tile,
                                        full_output=True)
        except ValueError as e:
            raise CliError(str(e)) from None
    click.echo(f"wrote {out} ({shape[1]} x {shape[0]}, tiles of {tile}): {rep['inverted']} pixel(s) inverted, "
               f"{rep['not_invertible']} not invertible, {rep['outside']} outside; largest input window "
               f"{rep['max_window'][0]} x {rep['max_window'][1]}")
    if rep["not_invertible"]:
        click.echo(f"warning: {rep['not_invertible']} pixel(s) inside the target cage could not be inverted "
                   f"and were treated as outside", err=True)


def _deform_sphere(image, source, target, kind, outside, cages, size, out, gif_out, frames):
    """``deform --model sphere``: the orthographic view warped by the spherical cage deformation."""
    img = _read_image(image) if image else sphere_checkerboard(size)
    if source is None:
        P, Q = sphere_example_cages()
    else:
        P = _load_cage(source, "--source", img.shape, SPHERE_MODEL)
        Q = _load_cage(target, "--target", img.shape, SPHERE_MODEL)
    with progress(2, "deform") as bar:
        bar.set_postfix_str("warp")
        warped, rep = warp_sphere(img, P, Q, kind, outside)
        bar.update()
        bar.set_postfix_str("write")
        _write_image(out, draw_cage(warped.copy(), Q, SPHERE_MODEL) if cages else warped)
        bar.update()
    summary = rep.summary().replace("in the disk metric", "in great-circle radians")
    click.echo(f"wrote {out} ({warped.shape[1]} x {warped.shape[0]}, {warped.dtype}, sphere): {summary}")
    if gif_out is not None:
        t = np.linspace(0.0, 1.0, frames)
        cs = geodesic(P[None], Q[None], t[:, None], model=SPHERE_MODEL)
        ims = []
        with progress(frames, "deform --gif") as bar:
            for c in cs:                 # a loop over frames, each warp vectorized
                ims.append(_gif_frame(warp_sphere(img, P, c, kind, outside)[0], c, SPHERE_MODEL))
                bar.update()
        write_animation(ims, gif_out, fps=1000 / 90, hold_last=4, colors=256)
        click.echo(f"wrote {gif_out} ({frames} frames)")
    if rep.n_failed:
        click.echo(f"warning: {rep.n_failed} pixel(s) inside the target cage could not be inverted "
                   f"and were treated as outside", err=True)
