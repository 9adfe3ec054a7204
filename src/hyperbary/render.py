"""Pictures: coordinate fields, polygons in every model, parameterized meshes,
deformed images, morph strips and tilings (matplotlib, Agg backend)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .geodesics import geodesic_polyline  # noqa: E402

__all__ = ["disk_axes", "draw_geodesic_polygon", "save_figure"]


def disk_axes(ax, title=None, rim=True):
    """Prepare ``ax`` to show the Poincare (or Klein) disk: square, no ticks, rim drawn."""
    ax.set_aspect("equal")
    ax.set_xlim(-1.03, 1.03)
    ax.set_ylim(-1.03, 1.03)
    ax.set_xticks([])
    ax.set_yticks([])
    for side in ax.spines.values():
        side.set_visible(False)
    if rim:
        t = np.linspace(0, 2 * np.pi, 512)
        ax.plot(np.cos(t), np.sin(t), color="0.2", lw=1.0)
    if title:
        ax.set_title(title, fontsize=10)
    return ax


def draw_geodesic_polygon(ax, polygon, model="poincare", closed=True, n=64, **kw):
    """Draw the geodesic edges of ``polygon (m, 2)`` in a 2-D model on ``ax``."""
    P = np.asarray(polygon, dtype=float)
    m = len(P)
    kw.setdefault("color", "k")
    kw.setdefault("lw", 1.5)
    pts = []
    for i in range(m if closed else m - 1):  # a loop over edges, for drawing only
        seg = geodesic_polyline(P[i], P[(i + 1) % m], n=n, model=model)
        pts.append(seg if not pts else seg[1:])
    pts = np.concatenate(pts)
    return ax.plot(pts[:, 0], pts[:, 1], **kw)


def save_figure(fig, path, dpi=120):
    """Save and close ``fig``; return the path."""
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path


#: The built-in geodesic pentagon of the demo: irregular, strictly convex.
_R, _A = np.array([0.80, 0.62, 0.85, 0.58, 0.74]), np.deg2rad([10, 82, 150, 228, 300])
DEMO_PENTAGON = np.c_[_R * np.cos(_A), _R * np.sin(_A)]


def disk_grid(resolution=320):
    """Pixel centres covering [-1, 1]^2 (y up) and the mask of those inside the open disk."""
    t = (np.arange(resolution) + 0.5) / resolution * 2.0 - 1.0
    X, Y = np.meshgrid(t, t[::-1])
    pts = np.stack([X, Y], axis=-1)
    return pts, (X * X + Y * Y) < 1.0


def coordinate_field_figure(polygon, kind="mean_value", resolution=320):
    """One panel per vertex: the Poincare coordinate function phi_i as a colour field.

    Wachspress and discrete harmonic fields are blank (NaN) outside the
    polygon; mean value coordinates extrapolate to the whole disk.
    """
    from matplotlib.colors import TwoSlopeNorm

    from .coordinates import barycentric_coordinates

    P = np.asarray(polygon, dtype=float)
    n = len(P)
    pts, inside = disk_grid(resolution)
    field = np.full(pts.shape[:2] + (n,), np.nan)
    field[inside] = barycentric_coordinates(pts[inside], P, kind=kind)
    lo = min(np.nanmin(field), -1e-3)
    fig, axes = plt.subplots(1, n, figsize=(3.0 * n, 3.25))
    cmap = plt.get_cmap("RdBu_r").with_extremes(bad="0.93")
    norm = TwoSlopeNorm(vmin=lo, vcenter=0.0, vmax=1.0)
    for i, ax in enumerate(axes):
        disk_axes(ax, title=f"$\\varphi_{{{i + 1}}}$")
        im = ax.imshow(field[..., i], extent=(-1, 1, -1, 1), cmap=cmap, norm=norm, interpolation="bilinear")
        ax.contour(pts[..., 0], pts[..., 1], field[..., i], levels=np.linspace(0.1, 0.9, 9),
                   colors="k", linewidths=0.35, alpha=0.5)
        draw_geodesic_polygon(ax, P, lw=1.4)
        ax.plot(*P.T, "o", color="k", ms=3)
        ax.plot(*P[i], "o", color="gold", mec="k", ms=7)
    fig.colorbar(im, ax=axes, shrink=0.8, pad=0.01)
    fig.suptitle(f"hyperbolic {kind.replace('_', ' ')} coordinates in the Poincare disk", y=1.0)
    return fig


#: Vertex colours of the demo figures.
VERTEX_COLOURS = np.array([[0.89, 0.10, 0.11], [1.00, 0.60, 0.00], [0.20, 0.63, 0.17],
                           [0.12, 0.47, 0.71], [0.42, 0.24, 0.60], [0.65, 0.34, 0.16],
                           [0.97, 0.51, 0.75], [0.40, 0.40, 0.40]])


def _blend(P, q):
    """RGB of disk points q inside P: the vertex colours mixed by the Klein coordinates
    (which sum to 1), NaN outside; the same colour for the same point in every model."""
    from .coordinates import mean_value_coordinates

    # Klein coordinates kappa_i ~ phi_i (1 + |u_i|^2), from the Poincare ones: points near the rim
    # have no float64 Klein representation
    phi = mean_value_coordinates(q, P)
    kappa = phi * (1.0 + (P ** 2).sum(axis=1))
    kappa /= kappa.sum(axis=1, keepdims=True)
    rgb = kappa @ VERTEX_COLOURS[np.arange(len(P)) % len(VERTEX_COLOURS)]
    rgb[~np.all(kappa >= 0, axis=1)] = np.nan        # outside the (convex) polygon
    return np.clip(rgb, 0.0, 1.0)                     # rounding only: a convex mix of colours


def models_figure(polygon, resolution=300):
    """The same geodesic polygon in the Poincare, Klein, half-plane and hyperboloid models,
    each point coloured by its mean value coordinates (vertex colours mixed)."""
    from .geodesics import geodesic
    from .models import convert

    P = np.asarray(polygon, dtype=float)
    ts = np.linspace(0.0, 1.0, 96)
    edges = geodesic(P[:, None], np.roll(P, -1, axis=0)[:, None], ts[None, :]).reshape(-1, 2)
    fig = plt.figure(figsize=(16, 4.2))
    for j, model in enumerate(("poincare", "klein", "halfplane")):
        ax = fig.add_subplot(1, 4, j + 1)
        e, v = convert(edges, "poincare", model), convert(P, "poincare", model)
        if model == "halfplane":
            lo, hi = e.min(axis=0), e.max(axis=0)
            pad = 0.08 * (hi - lo).max()
            x0, x1, y1 = lo[0] - pad, hi[0] + pad, hi[1] + pad
            ax.set_aspect("equal")
            ax.axhline(0, color="0.2", lw=1)
            ax.set_xlim(x0, x1)
            ax.set_ylim(-pad, y1)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title("upper half-plane (real axis = ideal boundary)", fontsize=10)
            gx = np.linspace(x0, x1, resolution)
            gy = np.linspace(y1, 1e-9, resolution)
            G = np.stack(np.meshgrid(gx, gy), axis=-1)
            ok = G[..., 1] > 0
            extent = (x0, x1, 0, y1)
        else:
            disk_axes(ax, title="Poincare disk" if model == "poincare" else "Klein disk (geodesics straight)")
            G, ok = disk_grid(resolution)
            extent = (-1, 1, -1, 1)
        img = np.ones(G.shape[:2] + (4,))
        img[..., 3] = 0.0
        q = convert(G[ok], model, "poincare")
        rgb = _blend(P, q)
        inside = ~np.isnan(rgb[:, 0])
        sub = img[ok]
        sub[inside, :3], sub[inside, 3] = rgb[inside], 1.0
        img[ok] = sub
        ax.imshow(img, extent=extent, interpolation="bilinear")
        ax.plot(*e.T, color="k", lw=1.3)
        ax.scatter(*v.T, c=VERTEX_COLOURS[: len(P)], edgecolors="k", s=30, zorder=3)
    ax = fig.add_subplot(1, 4, 4, projection="3d")
    zmax = convert(P, "poincare", "hyperboloid")[:, 2].max() * 1.05
    r = np.linspace(0, np.arccosh(zmax), 120)
    th = np.linspace(0, 2 * np.pi, 240)
    R, TH = np.meshgrid(r, th)
    Xs, Ys, Zs = np.sinh(R) * np.cos(TH), np.sinh(R) * np.sin(TH), np.cosh(R)
    q = convert(np.stack([Xs, Ys, Zs], -1).reshape(-1, 3), "hyperboloid", "poincare")
    rgb = _blend(P, q).reshape(Xs.shape + (3,))
    face = np.where(np.isnan(rgb), 1.0, rgb)
    alpha = np.where(np.isnan(rgb[..., :1]), 0.0, 1.0)
    ax.plot_surface(Xs, Ys, Zs, facecolors=np.concatenate([face, alpha], -1), rstride=1, cstride=1,
                    linewidth=0, antialiased=False, shade=False)
    ax.plot_wireframe(Xs, Ys, Zs, rstride=20, cstride=12, color="0.6", linewidth=0.3)
    e = convert(edges, "poincare", "hyperboloid")
    ax.plot(*e.T, color="k", lw=1.2, zorder=5)
    ax.set_title("hyperboloid, time coordinate last (up)", fontsize=10)
    ax.set_box_aspect((1, 1, 0.8))
    ax.view_init(elev=30, azim=-75)
    fig.suptitle("one geodesic pentagon in four models, points coloured by their mean value coordinates",
                 y=1.0)
    return fig


# [core-render]
from matplotlib.collections import LineCollection as _LineCollection  # noqa: E402

from .geodesics import geodesic as _geodesic  # noqa: E402


def _mesh_edges(F):
    F = np.asarray(F, dtype=np.int64)
    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    return np.unique(np.sort(E, axis=1), axis=0)


def draw_disk_mesh(ax, UV, F, n=8, boundary=None, **kw):
    """Draw a mesh laid out in the Poincare disk, every edge a geodesic arc.

    Parameters
    ----------
    ax : matplotlib Axes (see :func:`disk_axes`)
    UV : array_like, shape (n_vertices, 2)
        Poincare coordinates.
    F : array_like, shape (m, 3), int
    n : int
        Points per edge (2 draws straight chords).
    boundary : array_like of int, optional
        The boundary loop, drawn thicker.

    Returns
    -------
    matplotlib.collections.LineCollection
    """
    UV = np.asarray(UV, dtype=float)
    E = _mesh_edges(F)
    t = np.linspace(0.0, 1.0, max(int(n), 2))[:, None]
    pts = _geodesic(UV[E[:, 0]], UV[E[:, 1]], t)          # (n, edges, 2), vectorized
    kw.setdefault("colors", "0.15")
    kw.setdefault("linewidths", 0.25 if len(E) > 3000 else 0.5)
    lc = _LineCollection(np.swapaxes(pts, 0, 1), **kw)
    ax.add_collection(lc)
    if boundary is not None:
        loop = np.asarray(boundary, dtype=np.int64)
        seg = _geodesic(UV[loop], UV[np.roll(loop, -1)], t)
        ax.add_collection(_LineCollection(np.swapaxes(seg, 0, 1), colors="tab:red", linewidths=1.4))
    return lc


def hyperbolic_checkerboard(UV, cell=0.5):
    """Checkerboard parity (0 or 1) of points of the Poincare disk.

    Cells are hyperbolic polar boxes of hyperbolic width ``cell``: ring k
    (distance to 0 in [k cell, (k+1) cell)) is cut into 4 * 2**j sectors, the
    power of two that makes the cells closest to ``cell`` long, so all cells
    have about the same hyperbolic size (the rings' lengths grow like sinh)
    and sector edges continue from ring to ring until the count doubles.

    Parameters
    ----------
    UV : array_like, shape (..., 2)
    cell : float

    Returns
    -------
    ndarray of int, shape (...)

    Examples
    --------
    >>> hyperbolic_checkerboard([[0.0, 0.0], [0.3, 0.01]], cell=0.5).tolist()   # rings 0 and 1
    [0, 1]
    """
    UV = np.asarray(UV, dtype=float)
    r = 2.0 * np.arctanh(np.minimum(np.hypot(UV[..., 0], UV[..., 1]), 1.0 - 1e-16))
    ring = np.floor(r / cell).astype(np.int64)
    want = np.maximum(1.0, 2.0 * np.pi * np.sinh((ring + 0.5) * cell) / cell / 4.0)
    sectors = 4 * 2 ** np.round(np.log2(want)).astype(np.int64)     # doubling, so most sector edges align
    theta = np.mod(np.arctan2(UV[..., 1], UV[..., 0]), 2.0 * np.pi)
    sector = np.floor(theta / (2.0 * np.pi) * sectors).astype(np.int64)
    return (ring + sector) % 2


def _subdivided(V, F, UV, level):
    """Split every triangle into level**2 sub-triangles; return their 3-D
    corners (k, 3, 3) and Poincare centroids (k, 2) (interpolated in Klein,
    where the geodesic triangle is straight)."""
    s = int(level)
    i, j = np.meshgrid(np.arange(s), np.arange(s), indexing="ij")
    up = (i + j) < s
    dn = (i + j) < s - 1
    iu, ju, idn, jdn = i[up], j[up], i[dn], j[dn]
    bary = np.concatenate([
        np.stack([np.stack([iu, ju], -1), np.stack([iu + 1, ju], -1), np.stack([iu, ju + 1], -1)], 1),
        np.stack([np.stack([idn + 1, jdn], -1), np.stack([idn + 1, jdn + 1], -1), np.stack([idn, jdn + 1], -1)], 1),
    ]) / s                                                  # (s^2, 3, 2): weights of corners 1 and 2
    W = np.concatenate([1.0 - bary.sum(-1, keepdims=True), bary], axis=-1)   # (s^2, 3, 3)
    P = np.asarray(V, dtype=float)[F]                        # (m, 3, 3)
    U = np.asarray(UV, dtype=float)[F]
    q = np.sum(U * U, axis=-1, keepdims=True)
    K = 2.0 * U / (1.0 + q)                                  # Klein
    sub = np.einsum("skc,fcd->fskd", W, P).reshape(-1, 3, 3)
    Kc = np.einsum("sc,fcd->fsd", W.mean(axis=1), K).reshape(-1, 2)
    Uc = Kc / (1.0 + np.sqrt(np.maximum(1.0 - np.sum(Kc * Kc, axis=-1, keepdims=True), 0.0)))
    return sub, Uc


def draw_checkered_surface(ax, V, F, UV, cell=0.35, max_polygons=160000, colors=None, light=(0.3, -0.5, 0.8)):
    """Draw the 3-D surface textured, through the map ``UV``, by the
    hyperbolic checkerboard of :func:`hyperbolic_checkerboard`, Lambert-shaded.

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d Axes3D
    V : array_like, shape (n, 3)
    F : array_like, shape (m, 3), int
    UV : array_like, shape (n, 2), Poincare coordinates
    cell : float
        Hyperbolic size of the checkerboard cells.
    max_polygons : int
        Triangles are subdivided (up to 6 x 6) while this allows.

    Returns
    -------
    mpl_toolkits.mplot3d.art3d.Poly3DCollection
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    F = np.asarray(F, dtype=np.int64)
    level = int(np.clip(np.floor(np.sqrt(max_polygons / max(len(F), 1))), 1, 6))
    sub, Uc = _subdivided(V, F, UV, level)
    parity = hyperbolic_checkerboard(Uc, cell)
    c0, c1 = colors if colors is not None else ((0.96, 0.78, 0.25), (0.12, 0.28, 0.58))
    base = np.where(parity[:, None] == 0, np.asarray(c0), np.asarray(c1))
    nrm = np.cross(sub[:, 1] - sub[:, 0], sub[:, 2] - sub[:, 0])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    lv = np.asarray(light, dtype=float)
    lv /= np.linalg.norm(lv)
    shade = 0.35 + 0.65 * np.abs(nrm @ lv)
    pc = Poly3DCollection(sub, facecolors=np.clip(base * shade[:, None], 0, 1), edgecolors="none",
                          linewidths=0)
    ax.add_collection3d(pc)
    P = np.asarray(V, dtype=float)
    lo, hi = P.min(axis=0), P.max(axis=0)
    mid, half = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_axis_off()
    return pc


def parameterization_figures(V, F, UV, disk_path, surface_path, boundary=None, title=None,
                             cell=0.35, view=(35, -60)):
    """Write two PNGs: the mesh in the Poincare disk (geodesic edges) and the
    3-D surface textured by the hyperbolic checkerboard through the map.

    Returns
    -------
    list of pathlib.Path
    """
    from pathlib import Path

    fig, ax = plt.subplots(figsize=(6, 6))
    disk_axes(ax, title=title)
    draw_disk_mesh(ax, UV, F, boundary=boundary)
    out = [save_figure(fig, Path(disk_path), dpi=150)]
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")
    draw_checkered_surface(ax, V, F, UV, cell=cell)
    ax.view_init(*view)
    if title:
        ax.set_title(title, fontsize=10)
    out.append(save_figure(fig, Path(surface_path), dpi=150))
    return out


# [param-render]
# [deform-render]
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
    fig, axes = plt.subplots(1, k, figsize=(4.2 * k, 4.4))
    for j, (ax, img) in enumerate(zip(np.atleast_1d(axes), [image] + warped)):
        show_disk_image(ax, img, title=titles[j])
        cage = np.asarray(source if j == 0 else target, dtype=float)
        draw_geodesic_polygon(ax, cage, color="crimson" if j == 0 else "navy", lw=1.6)
        ax.plot(cage[:, 0], cage[:, 1], "o", color="crimson" if j == 0 else "navy", ms=4)
    fig.tight_layout()
    return fig


# [morph-render]
def geodesic_edges(polygons, n=24, closed=True):
    """Points along every geodesic edge of Poincare polygons ``(..., m, 2)``: ``(..., E, n, 2)``.

    Vectorized (one call to :func:`hyperbary.geodesics.geodesic`), for line collections.
    """
    from .geodesics import geodesic

    P = np.asarray(polygons, dtype=float)
    Q = np.roll(P, -1, axis=-2)
    if not closed:
        P, Q = P[..., :-1, :], Q[..., :-1, :]
    ts = np.linspace(0.0, 1.0, int(n))
    return geodesic(P[..., None, :], Q[..., None, :], ts, model="poincare")


def _closed(curve):
    return np.concatenate([curve, curve[:1]], axis=0)


def _as_disk(points, model):
    from .models import convert

    P = np.asarray(points, dtype=float)
    return P if model == "poincare" else convert(P, model, "poincare")


_CURVE_OK, _CURVE_BAD, _CAGE = "#1f3a93", "#d62728", "0.55"


def morph_strip_figure(strips, cage, times, model="poincare", title=None):
    """A strip of disks per method, one per frame (Figs. 5 and 6 of the paper).

    Parameters
    ----------
    strips : dict
        ``label -> (frames (k, n, d), flags (k,) bool)``; flagged
        (self-intersecting) frames are drawn in red.
    cage : array_like, shape (m, d)
    times : array_like, shape (k,)
    model : {"poincare", "hyperboloid"}
        Model of ``frames`` and ``cage``; drawn in the Poincare disk.
    """
    C = _as_disk(cage, model)
    k = len(times)
    fig, axes = plt.subplots(len(strips), k, figsize=(1.9 * k, 2.1 * len(strips)), squeeze=False)
    for r, (label, (frames, flags)) in enumerate(strips.items()):
        F = _as_disk(frames, model)
        for c in range(k):
            ax = disk_axes(axes[r, c], title=f"t = {times[c]:.2f}" if r == 0 else None)
            draw_geodesic_polygon(ax, C, color=_CAGE, lw=0.8)
            bad = bool(flags[c])
            ax.plot(*_closed(F[c]).T, color=_CURVE_BAD if bad else _CURVE_OK, lw=1.0)
            if bad:
                ax.text(0.0, -0.93, "crosses itself", color=_CURVE_BAD, ha="center", fontsize=7)
        axes[r, 0].text(-1.25, 0.0, label, rotation=90, va="center", ha="center", fontsize=10)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return fig


def _figure_frames(fig, update, count):
    """RGB images of ``fig`` after ``update(i)`` for i in range(count)."""
    from PIL import Image

    canvas = fig.canvas
    images = []
    for i in range(count):      # a loop over frames: each redraws one figure
        update(i)
        canvas.draw()
        images.append(Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy()))
    plt.close(fig)
    return images


def check_animation_path(path):
    """The writer for ``path``: ``"gif"`` or ``"mp4"`` (MP4 needs imageio-ffmpeg)."""
    from pathlib import Path

    ext = Path(path).suffix.lower()
    if ext == ".gif":
        return "gif"
    if ext == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise ValueError("MP4 output needs the imageio-ffmpeg package (pip install imageio-ffmpeg); "
                             "write a .gif instead") from None
        return "mp4"
    raise ValueError(f"animation output must end in .gif or .mp4; got {str(path)!r}")


def write_animation(images, path, fps=20):
    """Write PIL images as a looping GIF (Pillow) or an MP4 (imageio-ffmpeg); return ``path``."""
    kind = check_animation_path(path)
    if kind == "gif":
        from PIL import Image

        pal = [im.convert("P", palette=Image.Palette.ADAPTIVE, colors=64) for im in images]
        pal[0].save(path, save_all=True, append_images=pal[1:], duration=int(round(1000 / fps)),
                    loop=0, optimize=False, disposal=2)
        return path
    import imageio_ffmpeg

    w, h = images[0].size
    w2, h2 = w - w % 2, h - h % 2
    writer = imageio_ffmpeg.write_frames(str(path), (w2, h2), fps=fps, macro_block_size=1)
    writer.send(None)
    for im in images:
        writer.send(np.ascontiguousarray(np.asarray(im)[:h2, :w2]))
    writer.close()
    return path


def morph_animation(frames, cage, path, model="poincare", flags=None, fps=20, title=None, size=4.0):
    """An animation of morph frames in the Poincare disk, with the cage drawn.

    Self-intersecting frames (``flags``) are drawn in red and labelled.
    Writes GIF (Pillow) or MP4 (imageio-ffmpeg, when installed); returns ``path``.
    """
    check_animation_path(path)
    F = _as_disk(frames, model)
    C = _as_disk(cage, model)
    flags = np.zeros(len(F), bool) if flags is None else np.asarray(flags, bool)
    fig, ax = plt.subplots(figsize=(size, size))
    disk_axes(ax, title=title)
    draw_geodesic_polygon(ax, C, color=_CAGE, lw=1.0)
    ax.plot(*C.T, "o", color=_CAGE, ms=3)
    (line,) = ax.plot([], [], lw=1.6)
    label = ax.text(0.0, -0.95, "", color=_CURVE_BAD, ha="center", fontsize=9)
    count = ax.text(0.98, 0.98, "", transform=ax.transAxes, ha="right", va="top", fontsize=8, color="0.3")

    def update(i):
        line.set_data(*_closed(F[i]).T)
        line.set_color(_CURVE_BAD if flags[i] else _CURVE_OK)
        label.set_text("self-intersecting" if flags[i] else "")
        count.set_text(f"{i + 1}/{len(F)}")

    return write_animation(_figure_frames(fig, update, len(F)), path, fps=fps)


__all__ += ["geodesic_edges", "morph_strip_figure", "morph_animation", "write_animation",
            "check_animation_path"]
# [tiling-render]
def _tiling_axes(tiling, size, title):
    from matplotlib.collections import LineCollection

    fig, ax = plt.subplots(figsize=(size, size))
    disk_axes(ax, title=title)
    tiles = tiling.tiles("poincare")
    edges = geodesic_edges(tiles, n=16).reshape(-1, 16, 2)
    ax.add_collection(LineCollection(edges, colors="0.35", linewidths=0.5))
    return fig, ax


def tiling_figure(tiling, motif=None, title=None, size=5.0):
    """The tiles of a :class:`hyperbary.tiling.RegularTiling`, with the motif copies ``(T, n, 2)``."""
    from matplotlib.collections import LineCollection

    fig, ax = _tiling_axes(tiling, size, title)
    if motif is not None:
        M = np.asarray(motif, dtype=float)
        ax.add_collection(LineCollection([_closed(m) for m in M], colors=_CURVE_OK, linewidths=0.8))
    return fig


def tiling_animation(tiling, frames, path, fps=20, title=None, size=5.0):
    """Animate motif copies ``frames (k, T, n, 2)`` over the tiling; GIF or MP4, returns ``path``."""
    from matplotlib.collections import LineCollection

    check_animation_path(path)
    F = np.asarray(frames, dtype=float)
    fig, ax = _tiling_axes(tiling, size, title)
    coll = LineCollection([], colors=_CURVE_OK, linewidths=0.8)
    ax.add_collection(coll)

    def update(i):
        coll.set_segments(np.concatenate([F[i], F[i][:, :1]], axis=1))

    return write_animation(_figure_frames(fig, update, len(F)), path, fps=fps)


__all__ += ["tiling_figure", "tiling_animation"]
