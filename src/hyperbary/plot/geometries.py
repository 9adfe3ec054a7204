"""Pictures of the spherical and the flat uniformization (matplotlib Figures, no pyplot state).

* :func:`sphere_checkerboard_figure`: a latitude/longitude checkerboard on
  S^2 pulled back to the 3-D mesh through ``uniformize_sphere``, beside its
  image on the sphere;
* :func:`torus_lattice_figure`: the flat torus's fundamental domain (the
  layout with the mesh's edges), its translates by the lattice tiling the
  plane, and the lattice's fundamental parallelogram;
* :func:`torus_checkerboard_figure`: the 3-D torus painted with a
  checkerboard of the flat torus (periodic in the lattice, so it closes up
  across the seams);
* :func:`cylinder_strip_figure` and :func:`cylinder_checkerboard_figure`: an
  annulus's flat cylinder (the fundamental rectangle and its translates
  tiling the strip ``0 <= y <= L``), and the 3-D annulus painted with its
  square checkerboard.

Meshes are drawn orthographically with the painter's algorithm, back faces
culled and Lambert shading; each triangle is split into ``level**2``
sub-triangles coloured by the checker cell of the image of their centre.
"""

from __future__ import annotations

import numpy as np
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.colors import to_rgb

from .base import new_figure

__all__ = ["sphere_checkerboard_figure", "torus_lattice_figure", "torus_checkerboard_figure",
           "cylinder_strip_figure", "cylinder_checkerboard_figure", "latlong_checker", "lattice_checker"]

COLOURS = ("#f3c24f", "#2c4f85")


def latlong_checker(P, n_lat=12, n_lon=24):
    """Checker parity (0/1) of unit vectors P (..., 3) in an n_lat x n_lon latitude/longitude grid.

    Examples
    --------
    >>> latlong_checker(np.array([[1.0, 0.0, 0.01], [1.0, 0.0, -0.01]])).tolist()   # across the equator
    [0, 1]
    """
    P = np.asarray(P, dtype=float)
    lat = np.arcsin(np.clip(P[..., 2] / np.linalg.norm(P, axis=-1), -1, 1))
    lon = np.arctan2(P[..., 1], P[..., 0])
    i = np.floor((lat + np.pi / 2) / (np.pi / n_lat)).astype(int)
    j = np.floor((lon + np.pi) / (2 * np.pi / n_lon)).astype(int)
    return (i + j) % 2


def lattice_checker(UV, lattice, cells=8):
    """Checker parity (0/1) of plane points UV (..., 2) in lattice coordinates (cells per period).

    Examples
    --------
    >>> lattice_checker(np.array([[0.01, 0.01], [0.2, 0.01]]), np.eye(2), cells=8).tolist()
    [0, 1]
    """
    UV = np.asarray(UV, dtype=float)
    c = np.linalg.solve(np.asarray(lattice, float).T, UV.reshape(-1, 2).T).T.reshape(UV.shape)
    k = np.floor(c * cells).astype(int)
    return (k[..., 0] + k[..., 1]) % 2


def _subdivision(level):
    """Barycentric corners (t, 3, 3) of the level-``level`` subdivision of a triangle."""
    N = int(level)
    tris = []
    for i in range(N):                  # tiny fixed pattern (level**2 triangles)
        for j in range(N - i):
            tris.append([(i, j), (i + 1, j), (i, j + 1)])
            if j < N - i - 1:
                tris.append([(i + 1, j), (i + 1, j + 1), (i, j + 1)])
    return np.array([[[N - i - j, i, j] for i, j in t] for t in tris], dtype=float) / N


def _view(elev, azim):
    e, a = np.radians(elev), np.radians(azim)
    Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, np.cos(e), -np.sin(e)], [0, np.sin(e), np.cos(e)]])
    return Rx @ Rz


def _draw_mesh(ax, P, parity, elev, azim, colours=COLOURS, two_sided=False):
    """Sub-triangles P (k, 3, 3) with parities (k,), shaded, back faces culled (``two_sided``:
    both sides drawn and lit alike, for surfaces with boundary)."""
    R = _view(elev, azim)
    Q = P @ R.T
    nrm = np.cross(Q[:, 1] - Q[:, 0], Q[:, 2] - Q[:, 0])
    nn = nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    if two_sided:
        nn = nn * np.where(nn[:, 2:] < 0, -1.0, 1.0)
    front = nn[:, 2] > 0
    light = np.array([0.3, 0.5, 0.81])
    shade = 0.35 + 0.65 * np.clip(nn @ light, 0, 1)
    rgb = np.clip(np.array([to_rgb(colours[0]), to_rgb(colours[1])])[parity] * shade[:, None], 0, 1)
    Qf, rgbf = Q[front], rgb[front]
    o = np.argsort(Qf[..., 2].mean(axis=1))        # far first
    ax.add_collection(PolyCollection(Qf[o][..., :2], facecolors=rgbf[o], edgecolors=rgbf[o], linewidths=0.2))
    xy = Q[..., :2].reshape(-1, 2)
    pad = 0.03 * np.ptp(xy, axis=0).max()
    ax.set_xlim(xy[:, 0].min() - pad, xy[:, 0].max() + pad)
    ax.set_ylim(xy[:, 1].min() - pad, xy[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_axis_off()


def sphere_checkerboard_figure(V, S, n_lat=12, n_lon=24, level=3, elev=-70.0, azim=20.0, size=(12, 6),
                               title=None, up=2):
    """The 3-D mesh with a latitude/longitude checkerboard of S^2 pulled back, and its image on S^2.

    Parameters
    ----------
    V : (n, 3) array_like
        The mesh's vertices (``S.faces`` are its faces).
    S : SphericalUniformization
    n_lat, n_lon : int
        Checker cells in latitude and longitude.
    level : int
        Each triangle is split into ``level**2`` sub-triangles.
    elev, azim : float
        View (degrees) of both panels.
    up : int
        The mesh's up axis (0, 1, 2): scanned meshes often have y up.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from hyperbary.surface.examples import sphere
    >>> from hyperbary.surface.spherical import uniformize_sphere
    >>> V, F = sphere(80)
    >>> len(sphere_checkerboard_figure(V, uniformize_sphere(V, F), level=1).axes)
    2
    """
    V = np.asarray(V, dtype=float)
    F = S.faces
    B = _subdivision(level)                                            # (t, 3, 3)
    img = np.einsum("tkc,fcd->ftkd", B, S.positions[F])                # sub-triangle corners on the chords
    centre = img.mean(axis=2)
    parity = latlong_checker(centre, n_lat, n_lon).ravel()
    Vr = V[:, [(up + 1) % 3, (up + 2) % 3, up]]                      # cyclic: keeps orientation
    mesh = np.einsum("tkc,fcd->ftkd", B, Vr[F]).reshape(-1, 3, 3)
    sph = img / np.linalg.norm(img, axis=-1, keepdims=True)
    fig = new_figure(size)
    ax1 = fig.add_axes([0.0, 0.0, 0.5, 0.9])
    ax2 = fig.add_axes([0.5, 0.0, 0.5, 0.9])
    _draw_mesh(ax1, mesh, parity, elev, azim)
    _draw_mesh(ax2, sph.reshape(-1, 3, 3), parity, elev, azim)
    q = S.quality
    fig.suptitle(title or (f"genus 0 onto S²: latitude/longitude checkerboard pulled back "
                           f"(conformal distortion median {q.get('distortion_median', np.nan):.3f}, "
                           f"{q.get('flipped', 0)} flipped)"), fontsize=10)
    return fig


def _layout_boundary(faces_uv):
    """The edges (k, 2) of rows of uv with no partner in the opposite direction: the domain's boundary."""
    e = np.concatenate([faces_uv[:, [0, 1]], faces_uv[:, [1, 2]], faces_uv[:, [2, 0]]])
    n = int(faces_uv.max()) + 1
    key, rev = e[:, 0] * n + e[:, 1], e[:, 1] * n + e[:, 0]
    return e[~np.isin(key, rev)]


def _square_cells(lattice, cells):
    """Cells per period along omega_1 and omega_2 making (nearly) square cells."""
    L = np.asarray(lattice, float)
    r = np.linalg.norm(L[1]) / np.linalg.norm(L[0])
    return np.array([cells, max(1, int(round(cells * r)))])


def torus_lattice_figure(T, copies=2, cells=4, size=(9, 9), title=None, max_faces=20000):
    """The flat torus: the laid-out fundamental domain, its lattice translates, the period parallelogram.

    The domain (bright, its boundary, the seams, in black) and its
    translates ``a omega_1 + b omega_2``, ``|a|``, ``|b|`` <= copies (pale), tile the
    plane; every copy carries the mesh's edges and the same checkerboard of
    the flat torus (``cells`` cells along omega_1, square cells), which
    continues across the seams.  The period parallelogram is drawn in red.

    Parameters
    ----------
    T : FlatUniformization

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from hyperbary.surface.flat import torus_of_revolution, uniformize_torus
    >>> V, F = torus_of_revolution(16, 8)
    >>> len(torus_lattice_figure(uniformize_torus(V, F)).axes)
    1
    """
    P = T.uv[T.faces_uv]                                   # (m, 3, 2)
    L = np.asarray(T.lattice)
    fig = new_figure(size)
    ax = fig.add_axes([0.02, 0.02, 0.96, 0.9])
    ax.set_aspect("equal")
    ax.set_axis_off()
    nc = _square_cells(L, cells)
    c = np.linalg.solve(L.T, P.mean(axis=1).T).T
    k = np.floor(c * nc).astype(int)
    parity = (k[:, 0] + k[:, 1]) % 2
    base = np.array([to_rgb(COLOURS[0]), to_rgb(COLOURS[1])])[parity]
    sel = slice(None) if len(P) <= max_faces else slice(None, None, int(np.ceil(len(P) / max_faces)))
    edges = np.concatenate([P[sel][:, [0, 1]], P[sel][:, [1, 2]], P[sel][:, [2, 0]]])
    bnd = T.uv[_layout_boundary(T.faces_uv)]
    r = range(-copies, copies + 1)
    for a in r:                                            # (2 copies + 1)^2 translates
        for b in r:
            t = a * L[0] + b * L[1]
            home = a == 0 and b == 0
            col = base if home else 0.5 * base + 0.5
            ax.add_collection(PolyCollection(P + t, facecolors=col, edgecolors="none", zorder=1))
            ax.add_collection(LineCollection(edges + t, colors=[(1, 1, 1, 0.55 if home else 0.4)],
                                             linewidths=0.35 if home else 0.25, zorder=2))
            ax.add_collection(LineCollection(bnd + t, colors="k" if home else "0.35",
                                             linewidths=1.6 if home else 0.6, zorder=3))
    o = P.reshape(-1, 2).min(axis=0)
    cell = np.array([[0, 0], L[0], L[0] + L[1], L[1], [0, 0]]) + o
    ax.plot(cell[:, 0], cell[:, 1], color="#d62728", lw=2.0, zorder=4)
    mid = 0.5 * (P.reshape(-1, 2).min(axis=0) + P.reshape(-1, 2).max(axis=0))
    half = 0.5 * (copies + 0.5) * np.abs(L).sum(axis=0).max()
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    tau = T.modulus
    fig.suptitle(title or (f"flat torus: fundamental domain (bright, seams in black) tiling the plane by its lattice\n"
                           f"period parallelogram in red (area 1); modulus τ = {tau.real:.4f} + {tau.imag:.4f} i"),
                 fontsize=10)
    return fig


def torus_checkerboard_figure(V, F, T, cells=6, level=6, elev=-55.0, azim=25.0, size=(8, 6), title=None):
    """The 3-D torus painted with a checkerboard of its flat torus (periodic: no seams).

    ``cells`` cells per period along omega_1 (the shorter period), square
    cells: a conformal map keeps them square on the surface.

    Examples
    --------
    >>> from hyperbary.surface.flat import torus_of_revolution, uniformize_torus
    >>> V, F = torus_of_revolution(16, 8)
    >>> len(torus_checkerboard_figure(V, F, uniformize_torus(V, F), level=1).axes)
    1
    """
    V = np.asarray(V, dtype=float)
    B = _subdivision(level)
    uv = np.einsum("tkc,fcd->ftkd", B, T.uv[T.faces_uv]).mean(axis=2)
    c = np.linalg.solve(np.asarray(T.lattice).T, uv.reshape(-1, 2).T).T
    k = np.floor(c * _square_cells(T.lattice, cells)).astype(int)
    parity = (k[:, 0] + k[:, 1]) % 2
    nc = _square_cells(T.lattice, cells)
    mesh = np.einsum("tkc,fcd->ftkd", B, V[np.asarray(F)]).reshape(-1, 3, 3)
    fig = new_figure(size)
    ax = fig.add_axes([0.01, 0.01, 0.98, 0.9])
    _draw_mesh(ax, mesh, parity, elev, azim)
    fig.suptitle(title or f"checkerboard of the flat torus pulled back ({nc[0]} x {nc[1]} square cells)",
                 fontsize=10)
    return fig


def _cylinder_cells(C, cells):
    """Cells per circumference: ``cells``, or (None) enough for 4 rows of square cells (8 to 64)."""
    return int(cells) if cells is not None else int(min(64, max(8, np.ceil(4.0 / C.modulus))))


def _cylinder_parity(UV, C, cells):
    """Checker parity of layout points UV (..., 2): ``cells`` square cells per circumference."""
    rows = max(1, int(round(cells * C.modulus)))
    k0 = np.floor(UV[..., 0] * cells).astype(int)
    k1 = np.floor(np.clip(UV[..., 1] / C.modulus, 0.0, 1.0 - 1e-12) * rows).astype(int)
    return (k0 + k1) % 2, rows


def cylinder_strip_figure(C, copies=1, cells=None, size=None, title=None, max_faces=20000):
    """The flat cylinder of an annulus: the laid-out fundamental domain and its translates by
    the circumference ``(1, 0)`` tiling the strip ``0 <= y <= modulus``.

    The domain (bright; its boundary, the cut's two copies and the two
    boundary loops, in black) and its translates ``k (1, 0)``, ``|k|`` <= copies
    (pale) carry the mesh's edges and one checkerboard of square cells
    (``cells`` per circumference; default: enough for 4 rows), continuing
    across the seam; the period rectangle ``[0, 1] x [0, modulus]`` is drawn
    in red.  ``size`` defaults to the strip's aspect.

    Parameters
    ----------
    C : CylinderUniformization

    Examples
    --------
    >>> from hyperbary.surface.cylinder import round_annulus, uniformize_annulus
    >>> len(cylinder_strip_figure(uniformize_annulus(*round_annulus(5, 24))).axes)
    1
    """
    P = C.uv[C.faces_uv]
    L = float(C.modulus)
    cells = _cylinder_cells(C, cells)
    if size is None:
        size = (11.0, float(np.clip(11.0 * 1.25 * L / (2 * copies + 1.1), 1.2, 9.0)) + 1.0)
    fig = new_figure(size)
    ax = fig.add_axes([0.02, 0.02, 0.96, 1.0 - 0.9 / size[1]])
    ax.set_aspect("equal")
    ax.set_axis_off()
    sel = slice(None) if len(P) <= max_faces else slice(None, None, int(np.ceil(len(P) / max_faces)))
    level = int(np.clip(np.sqrt(4 * max_faces / len(P)), 1, 6))       # sub-triangles: cell edges sharp
    S = np.einsum("tkc,fcd->ftkd", _subdivision(level), P).reshape(-1, 3, 2)
    parity, rows = _cylinder_parity(S.mean(axis=1), C, cells)
    base = np.array([to_rgb(COLOURS[0]), to_rgb(COLOURS[1])])[parity]
    edges = np.concatenate([P[sel][:, [0, 1]], P[sel][:, [1, 2]], P[sel][:, [2, 0]]])
    bnd = C.uv[_layout_boundary(C.faces_uv)]
    for k in range(-copies, copies + 1):                 # the translates along the strip
        t = np.array([float(k), 0.0])
        home = k == 0
        col = base if home else 0.5 * base + 0.5
        ax.add_collection(PolyCollection(S + t, facecolors=col, edgecolors=col, linewidths=0.1, zorder=1))
        ax.add_collection(LineCollection(edges + t, colors=[(1, 1, 1, 0.55 if home else 0.4)],
                                         linewidths=0.35 if home else 0.25, zorder=2))
        ax.add_collection(LineCollection(bnd + t, colors="k" if home else "0.35",
                                         linewidths=1.6 if home else 0.6, zorder=3))
    ax.plot([0, 1, 1, 0, 0], [0, 0, L, L, 0], color="#d62728", lw=2.0, zorder=4)
    xy = P.reshape(-1, 2)
    ax.set_xlim(xy[:, 0].min() - copies - 0.05, xy[:, 0].max() + copies + 0.05)
    ax.set_ylim(-0.08 * max(L, 0.2), L + 0.08 * max(L, 0.2))
    fig.suptitle(title or (f"flat cylinder: fundamental domain (bright, seams and boundary in black) and its "
                           f"translates by the circumference\nperiod rectangle 1 x {L:.5f} in red; modulus "
                           f"(height / circumference) {L:.6f}; {cells} x {rows} square cells"), fontsize=10)
    return fig


def cylinder_checkerboard_figure(V, F, C, cells=None, level=6, elev=-55.0, azim=25.0, size=(8, 6), title=None):
    """The 3-D annulus painted with the square checkerboard of its flat cylinder (both sides drawn;
    ``cells`` per circumference, default as :func:`cylinder_strip_figure`).

    Examples
    --------
    >>> from hyperbary.surface.cylinder import round_annulus, uniformize_annulus
    >>> V, F = round_annulus(5, 24)
    >>> len(cylinder_checkerboard_figure(V, F, uniformize_annulus(V, F), level=1).axes)
    1
    """
    V = np.asarray(V, dtype=float)
    cells = _cylinder_cells(C, cells)
    B = _subdivision(level)
    uv = np.einsum("tkc,fcd->ftkd", B, C.uv[C.faces_uv]).mean(axis=2)
    parity, rows = _cylinder_parity(uv.reshape(-1, 2), C, cells)
    mesh = np.einsum("tkc,fcd->ftkd", B, V[np.asarray(F)]).reshape(-1, 3, 3)
    fig = new_figure(size)
    ax = fig.add_axes([0.01, 0.01, 0.98, 0.9])
    _draw_mesh(ax, mesh, parity, elev, azim, two_sided=True)
    fig.suptitle(title or f"checkerboard of the flat cylinder pulled back ({cells} x {rows} square cells)",
                 fontsize=10)
    return fig
