"""Pictures of parameterizations: flipped triangles shown, big wireframes readable, a view
that faces the surface."""

import warnings

import numpy as np
from PIL import Image

import hyperbary as hb
from hyperbary.plot import parameterization_figures
from hyperbary.plot.param import flipped_triangles, readable_view


def _rgb(path):
    return np.asarray(Image.open(path).convert("RGB"), dtype=float) / 255.0


def test_flipped_triangles_are_found_and_drawn(tmp_path):
    V, F = hb.disk_surface(300)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)          # the flips' own warning
        UV = hb.parameterize(V, F, boundary="square", radius=8.0, method="poincare")
    bad = flipped_triangles(UV, F)
    assert len(bad) == hb.parameterization_quality(V, F, UV).flipped > 0     # two countings agree
    disk, _ = parameterization_figures(V, F, UV, tmp_path / "d.png", tmp_path / "s.png")
    a = _rgb(disk)
    orange = (a[..., 0] > 0.9) & (np.abs(a[..., 1] - 0.5) < 0.12) & (a[..., 2] < 0.2)
    assert orange.sum() > 200
    good, _ = parameterization_figures(V, F, hb.parameterize(V, F), tmp_path / "g.png", tmp_path / "gs.png")
    b = _rgb(good)
    assert ((b[..., 0] > 0.9) & (np.abs(b[..., 1] - 0.5) < 0.12) & (b[..., 2] < 0.2)).sum() == 0
    assert len(flipped_triangles(hb.parameterize(V, F), F)) == 0


def test_a_big_wireframe_is_grey_not_black(tmp_path):
    V, F = hb.disk_surface(60000)
    UV = hb.parameterize(V, F)
    disk, _ = parameterization_figures(V, F, UV, tmp_path / "d.png", tmp_path / "s.png")
    a = _rgb(disk).mean(axis=-1)
    h, w = a.shape
    centre = a[int(0.35 * h):int(0.65 * h), int(0.35 * w):int(0.65 * w)]
    assert 0.25 < centre.mean() < 0.97           # a fabric of lines: neither a black disc nor nothing


def test_readable_view_faces_the_best_fitting_plane():
    rng = np.random.default_rng(3)
    P = rng.normal(size=(500, 3)) * [3.0, 2.0, 0.05]               # a slab in the x-y plane
    assert abs(readable_view(P, tilt=0.0)[0] - 90.0) < 2.0
    Q = P[:, [2, 1, 0]]                                             # the same slab in the y-z plane
    elev, azim = readable_view(Q, tilt=0.0)
    assert abs(elev) < 2.0 and min(abs(azim), abs(abs(azim) - 180.0)) < 2.0
