"""Pictures of a uniformization: the universal cover in the disk and the textured surface."""

import numpy as np
from PIL import Image

from hyperbary.plot import save_figure, textured_surface_figure, universal_cover_figure
from hyperbary.surface import genus_surface, uniformize


def _colours(path):
    a = np.asarray(Image.open(path).convert("RGB")).reshape(-1, 3)
    return a, len(np.unique(a // 16, axis=0))


def test_cover_and_texture_are_real_pictures(tmp_path):
    V, F = genus_surface(2, resolution=8)
    U = uniformize(V, F, flips=False)
    cover = save_figure(universal_cover_figure(U, depth=1), tmp_path / "cover.png")
    texture = save_figure(textured_surface_figure(V, U, level=2), tmp_path / "texture.png")
    for path in (cover, texture):
        a, distinct = _colours(path)
        assert a.shape[0] >= 300 * 300
        assert distinct >= 12                     # copies / side pairings / checkerboard in several colours
        assert a.std() > 20                       # not blank
    # the checkerboard is two-coloured on the surface: both colours cover a real share of the picture
    a, _ = _colours(texture)
    warm = (a[:, 0] > a[:, 2] + 40).mean()
    cool = (a[:, 2] > a[:, 0] + 40).mean()
    assert warm > 0.03 and cool > 0.03
