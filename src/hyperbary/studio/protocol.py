"""The studio's protocol: requests checked like every library input, answers as JSON or binary frames.

Nothing here imports the web stack, so the protocol is tested on its own.

A binary frame is ``uint32 n`` (little-endian), ``n`` bytes of a JSON header
(UTF-8, padded with spaces to a multiple of 4), then the arrays the header's
``"arrays"`` list names (``{"name", "dtype", "shape"}``, dtype ``float32``,
``float64`` or ``uint32``), each little-endian and C-ordered, one after the
other (every length is a multiple of 4, so each array is aligned for a JS
typed-array view).
"""

from __future__ import annotations

import io
import json
import struct

import numpy as np

from .._validate import check_choice
from ..coordinates import barycentric_coordinates
from ..deform import CageDeformation, warp_image
from ..deform.warp import check_image_layout
from ..io.images import array_from_pillow
from ..models import convert
from ..tiling import regular_tiling

__all__ = ["KINDS", "MODELS", "MAX_UPLOAD_BYTES", "MAX_IMAGE_SIDE", "MAX_CAGE_VERTICES", "StudioError",
           "encode_frame", "decode_frame", "parse_cage", "deformation", "source_mesh", "DeformSession",
           "decode_image", "png_bytes", "display_png", "warp_png", "tiling_frames", "coordinate_field",
           "probe", "GRID_SIDE", "FIELD_SIDE"]

KINDS = ("mean_value", "wachspress", "discrete_harmonic")
MODELS = ("poincare", "hyperboloid")
#: Upload limits: bytes of an uploaded file, pixels of each side of an image.
MAX_UPLOAD_BYTES = 8 * 1024 * 1024
MAX_IMAGE_SIDE = 4096
#: Most vertices of a cage or polygon the studio takes (the kernels take any; the page stays usable).
MAX_CAGE_VERTICES = 64
#: Points per side of the grid of the source cage's mesh (about 4200 vertices inside the example cage).
GRID_SIDE = 112
#: Samples per side of the coordinate field of ``#coords``.
FIELD_SIDE = 128
FIELD_RIM = 0.998
#: Largest tiling the studio draws (tiles), and the largest depth asked for.
MAX_TILES = 5000
MAX_DEPTH = 6
#: Points of each motif curve and frames of the tiling animation (0 -> 1; the page plays them back and forth).
MOTIF_POINTS, MOTIF_FRAMES = 90, 13


class StudioError(ValueError):
    """A request the studio refuses; the message is shown in the page."""


def encode_frame(header, arrays=()):
    """A binary frame: the JSON ``header`` and ``arrays`` (name, ndarray) pairs.

    Examples
    --------
    >>> b = encode_frame({"op": "x"}, [("a", np.arange(3, dtype=np.float32))])
    >>> h, a = decode_frame(b)
    >>> h["op"], a["a"].tolist()
    ('x', [0.0, 1.0, 2.0])
    """
    header = dict(header)
    blobs, specs = [], []
    for name, a in arrays:
        a = np.ascontiguousarray(a)
        if a.dtype not in (np.float32, np.float64, np.uint32):
            raise TypeError(f"{name}: frames carry float32, float64 or uint32 arrays; got {a.dtype}")
        specs.append({"name": name, "dtype": a.dtype.name, "shape": list(a.shape)})
        blobs.append(a.astype(a.dtype.newbyteorder("<"), copy=False).tobytes())
    header["arrays"] = specs
    h = json.dumps(header, separators=(",", ":")).encode()
    h += b" " * (-len(h) % 4)
    return struct.pack("<I", len(h)) + h + b"".join(blobs)


def decode_frame(data):
    """The header and the arrays (a dict) of a binary frame (the reverse of :func:`encode_frame`)."""
    (n,) = struct.unpack_from("<I", data, 0)
    header = json.loads(data[4:4 + n].decode())
    out, at = {}, 4 + n
    for spec in header["arrays"]:
        dt = np.dtype(spec["dtype"]).newbyteorder("<")
        count = int(np.prod(spec["shape"], dtype=np.int64))
        out[spec["name"]] = np.frombuffer(data, dtype=dt, count=count, offset=at).reshape(spec["shape"])
        at += count * dt.itemsize
    return header, out


def parse_cage(value, name):
    """A cage or polygon of a request: ``n`` finite disk points ``[x, y]``, ``3 <= n <= MAX_CAGE_VERTICES``.

    Only the form is checked here; the geometry (inside the disk, simple,
    convex) is the library's, by :class:`CageDeformation` or
    :func:`barycentric_coordinates`.

    Examples
    --------
    >>> parse_cage([[0, 0], [0.5, 0], [0, 0.5]], "source").shape
    (3, 2)
    >>> parse_cage([[0, 0]], "source")
    Traceback (most recent call last):
    ...
    hyperbary.studio.protocol.StudioError: source: expected a list of 3 to 64 points [x, y]; got 1 point(s)
    """
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise StudioError(f"{name}: expected a list of points [x, y] (numbers)") from None
    if a.ndim != 2 or a.shape[1] != 2:
        raise StudioError(f"{name}: expected a list of points [x, y]; got an array of shape {a.shape}")
    if not 3 <= len(a) <= MAX_CAGE_VERTICES:
        raise StudioError(f"{name}: expected a list of 3 to {MAX_CAGE_VERTICES} points [x, y]; got {len(a)} point(s)")
    if not np.all(np.isfinite(a)):
        raise StudioError(f"{name}: the points must be finite numbers")
    return a


def deformation(msg):
    """The :class:`CageDeformation` of a request ``{"source", "target", "kind", "model"}``.

    Raises
    ------
    StudioError
        With the library's message for invalid cages (self-intersecting, not
        convex for Wachspress / discrete harmonic, outside the disk, ...).
    """
    P = parse_cage(msg.get("source"), "source")
    Q = parse_cage(msg.get("target"), "target")
    if len(P) != len(Q):
        raise StudioError(f"target: the cages need the same number of vertices; got {len(P)} and {len(Q)}")
    try:
        kind = check_choice(msg.get("kind", "mean_value"), "kind", KINDS)
        model = check_choice(msg.get("model", "poincare"), "model", MODELS)
        return CageDeformation(P, Q, kind=kind, model=model)
    except ValueError as e:
        raise StudioError(str(e)) from None


def _klein(u):
    s = 1.0 - np.einsum("...i,...i->...", u, u)
    return 2.0 * u / (2.0 - s)[..., None]


def _poincare_from_klein(k):
    return k / (1.0 + np.sqrt(np.maximum(1.0 - np.einsum("...i,...i->...", k, k), 0.0)))[..., None]


def source_mesh(P, side=GRID_SIDE):
    """A triangle mesh of the inside of the geodesic polygon ``P``: vertices (m, 2) and triangles (t, 3).

    A square grid of ``side`` points per side of ``[-1, 1]^2`` inside ``P``
    plus points along every edge (each geodesic edge is a chord of the Klein
    model, sampled there at about the grid's spacing), joined by a Delaunay
    triangulation of which the triangles with their centre inside ``P`` are
    kept: the mesh's boundary runs along the geodesic edges, so the drawn
    picture ends exactly at the cage.
    """
    from matplotlib.path import Path
    from scipy.spatial import Delaunay, cKDTree

    h = 2.0 / side
    K = _klein(P)
    poly = Path(K)
    x = (np.arange(side) + 0.5) * h - 1.0
    g = np.stack(np.meshgrid(x, x), axis=-1).reshape(-1, 2)
    g = g[np.einsum("ij,ij->i", g, g) < 1.0]
    # a grid point too near an edge would make slivers there: keep those at least h/2 inside
    g = g[poly.contains_points(_klein(g), radius=0.0)]
    edges = []
    for a, b, pa, pb in zip(K, np.roll(K, -1, axis=0), P, np.roll(P, -1, axis=0)):
        m = max(2, int(np.ceil(np.linalg.norm(pb - pa) / h * 1.5)))
        t = np.arange(m)[:, None] / m
        edges.append(_poincare_from_klein((1 - t) * a + t * b))
    e = np.concatenate(edges)
    g = g[cKDTree(e).query(g)[0] > 0.5 * h]
    V = np.concatenate([e, g])
    tri = Delaunay(V).simplices
    c = V[tri].mean(axis=1)
    tri = tri[poly.contains_points(_klein(c))]
    return V, tri.astype(np.uint32)


#: Stands for an undefined image (NaN) in the positions sent: the page discards triangles touching one.
UNDEFINED = 4.0


class DeformSession:
    """The live deformation of one page: the source cage's mesh (kept while the source stays) and its images."""

    def __init__(self, side=GRID_SIDE):
        self.side = side
        self._source = None
        self.mesh = None

    def frame(self, msg):
        """The binary answer to a ``deform`` request: positions ``pos`` (m, 2) float32 of the mesh's vertices.

        When the source cage changed, the mesh itself comes too: ``uv`` (m, 2)
        float32 (its vertices, the source points) and ``index`` (t, 3) uint32.
        """
        f = deformation(msg)
        arrays = []
        key = f.source.tobytes()
        if key != self._source:
            self.mesh = source_mesh(f.source, self.side)
            self._source = key
            arrays += [("uv", self.mesh[0].astype(np.float32)), ("index", self.mesh[1])]
        pos = f(self.mesh[0])
        pos[~np.isfinite(pos).all(axis=1)] = UNDEFINED
        arrays.append(("pos", pos.astype(np.float32)))
        return encode_frame({"op": "deform", "id": msg.get("id"), "vertices": len(pos),
                             "triangles": len(self.mesh[1])}, arrays)


def decode_image(data, name="image"):
    """An uploaded image file's bytes as an array, with :func:`hyperbary.io.read_image`'s mode rules.

    Raises
    ------
    StudioError
        Larger than ``MAX_UPLOAD_BYTES`` or ``MAX_IMAGE_SIDE`` pixels a side,
        not an image Pillow reads, or a shape / dtype the warp does not take.
    """
    from PIL import Image, UnidentifiedImageError

    if len(data) > MAX_UPLOAD_BYTES:
        raise StudioError(f"{name}: the file is {len(data)} bytes; the studio takes at most {MAX_UPLOAD_BYTES}")
    if not data:
        raise StudioError(f"{name}: the file is empty")
    try:
        with Image.open(io.BytesIO(data)) as im:
            W, H = im.size                     # read from the header, before decoding (a bomb stops here)
            if max(W, H) > MAX_IMAGE_SIDE:
                raise StudioError(f"{name}: {W} x {H} pixels; the studio takes at most "
                                  f"{MAX_IMAGE_SIDE} pixels a side")
            im.load()
            arr = array_from_pillow(im, "the upload", name)
    except StudioError:
        raise
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as e:
        raise StudioError(f"{name}: not an image Pillow can read ({type(e).__name__})") from None
    try:
        check_image_layout(arr)
    except ValueError as e:
        raise StudioError(str(e)) from None
    return arr


def png_bytes(image):
    """PNG file bytes of an image: uint8 as 8 bits, uint16 as 16 bits, float clipped to [0, 1] as 16 bits."""
    import png

    a = np.asarray(image)
    if a.dtype.kind == "f":
        a = np.round(np.clip(a, 0.0, 1.0) * 65535.0).astype(np.uint16)
    if a.ndim == 2:
        a = a[:, :, None]
    H, W, C = a.shape
    depth = 16 if a.dtype == np.uint16 else 8
    w = png.Writer(W, H, greyscale=C in (1, 2), alpha=C in (2, 4), bitdepth=depth, compression=6)
    buf = io.BytesIO()
    w.write_array(buf, a.reshape(-1).astype(">u2" if depth == 16 else np.uint8))
    return buf.getvalue()


def display_png(image):
    """The image as an 8-bit RGBA PNG, the page's texture."""
    a = np.asarray(image)
    if a.ndim == 2:
        a = a[:, :, None]
    if a.dtype == np.uint16:
        a = (a.astype(np.uint32) * 255 + 32767) // 65535
    elif a.dtype.kind == "f":
        a = np.round(np.clip(a, 0.0, 1.0) * 255.0)
    a = a.astype(np.uint8)
    C = a.shape[2]
    rgb = a[:, :, :1].repeat(3, axis=2) if C in (1, 2) else a[:, :, :3]
    alpha = a[:, :, C - 1:C] if C in (2, 4) else np.full(a.shape[:2] + (1,), 255, np.uint8)
    return png_bytes(np.concatenate([rgb, alpha], axis=2))


def warp_png(image, msg):
    """The exact warp (:func:`hyperbary.warp_image`) of ``image`` by the request's cages, as PNG bytes.

    Returns
    -------
    png : bytes
    warning : str or None
        The :class:`~hyperbary.deform.NotInvertibleWarning` of the warp (pixels
        inside the target cage that kept their colour), for the page to show.
    """
    import warnings

    from ..deform import NotInvertibleWarning

    f = deformation(msg)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NotInvertibleWarning)
        out = warp_image(np.asarray(image), f)
    notes = [str(w.message) for w in caught if issubclass(w.category, NotInvertibleWarning)]
    return png_bytes(out), (notes[0] if notes else None)


def tiling_frames(msg):
    """The tiling of a request ``{"p", "q", "depth", "method"}`` and its animated motif, as a binary frame.

    Arrays: ``tiles`` (T, p, 2) float64, the Poincare vertices, ``layers`` (T,)
    uint32, and ``motif`` (k, T, n, 2) float32, the motif's frames in every
    tile (:func:`hyperbary.animated_tiling` of the built-in motifs of
    ``hyperbary tiling``).
    """
    from ..data import tiling_motifs
    from ..morph import MORPH_METHODS
    from ..tiling import animated_tiling

    try:
        p, q, depth = (int(msg.get(k)) for k in ("p", "q", "depth"))
    except (TypeError, ValueError):
        raise StudioError("p, q and depth must be integers") from None
    if not 0 <= depth <= MAX_DEPTH:
        raise StudioError(f"depth: expected 0 to {MAX_DEPTH}; got {depth}")
    try:
        method = check_choice(msg.get("method", "paper"), "method", MORPH_METHODS)
        T = regular_tiling(p, q, depth)
    except ValueError as e:
        raise StudioError(str(e)) from None
    if len(T) > MAX_TILES:
        raise StudioError(f"the {{{p},{q}}} tiling of depth {depth} has {len(T)} tiles; the studio draws at most "
                          f"{MAX_TILES}: lower the depth")
    t = np.linspace(0.0, 1.0, MOTIF_FRAMES)
    try:
        a, b = tiling_motifs(T, method, t, n=MOTIF_POINTS)
        F = animated_tiling(a, b, T, t, method=method)
    except ValueError as e:
        raise StudioError(str(e)) from None
    return encode_frame({"op": "tiling", "id": msg.get("id"), "p": p, "q": q, "depth": depth, "method": method,
                         "count": len(T), "side_length": float(T.side_length())},
                        [("tiles", T.tiles("poincare").astype(np.float64)),
                         ("layers", T.layers.astype(np.uint32)), ("motif", F.astype(np.float32))])


def _coords(points, polygon, kind, model):
    if model == "poincare":
        return barycentric_coordinates(points, polygon, kind=kind, model="poincare")
    return barycentric_coordinates(convert(points, "poincare", model), convert(polygon, "poincare", model),
                                   kind=kind, model=model)


def coordinate_field(msg, side=FIELD_SIDE):
    """The three families' coordinates on a grid of the disk, as a binary frame.

    ``field`` (3, side, side, n) float32: family ``KINDS[k]`` at the pixel
    centres of a ``side x side`` image of ``[-1, 1]^2`` (row 0 at the top;
    centres beyond radius ``FIELD_RIM`` moved radially onto it), NaN where
    the family is undefined; the header's
    ``errors`` gives, per family, why it is undefined everywhere (a
    non-convex polygon for Wachspress, ...), or null.
    """
    from ..deform.warp import pixel_centres

    P = parse_cage(msg.get("polygon"), "polygon")
    model = check_choice(msg.get("model", "poincare"), "model", MODELS)
    u = pixel_centres(side, side).reshape(-1, 2)
    # the pixels the rim crosses show the value just inside it (no fringe where the page clips the disk)
    r = np.hypot(u[:, 0], u[:, 1])
    u = u * np.minimum(1.0, FIELD_RIM / r)[:, None]
    field = np.full((3, side * side, len(P)), np.nan, dtype=np.float32)
    errors = {}
    for k, kind in enumerate(KINDS):
        try:
            field[k] = _coords(u, P, kind, model)
            errors[kind] = None
        except ValueError as e:
            errors[kind] = str(e)
    if errors["mean_value"] is not None:
        raise StudioError(errors["mean_value"])
    return encode_frame({"op": "coords", "id": msg.get("id"), "side": side, "kinds": list(KINDS),
                         "errors": errors}, [("field", field.reshape(3, side, side, len(P)))])


def probe(msg):
    """The three families' coordinates at one point ``{"polygon", "point", "model"}``: a JSON-ready dict."""
    P = parse_cage(msg.get("polygon"), "polygon")
    model = check_choice(msg.get("model", "poincare"), "model", MODELS)
    try:
        x = np.asarray(msg.get("point"), dtype=np.float64).reshape(1, 2)
    except (TypeError, ValueError):
        raise StudioError("point: expected a point [x, y]") from None
    if not (np.all(np.isfinite(x)) and float(x[0] @ x[0]) < 1.0):
        raise StudioError("point: expected a point inside the unit disk")
    values = {}
    for kind in KINDS:
        try:
            c = _coords(x, P, kind, model)[0]
            values[kind] = [None if not np.isfinite(v) else float(v) for v in c]
        except ValueError as e:
            values[kind] = str(e)
    return {"op": "probe", "id": msg.get("id"), "point": x[0].tolist(), "values": values}
