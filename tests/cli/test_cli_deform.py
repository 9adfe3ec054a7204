"""``hyperbary deform``'s defaults: outside pixels transparent, the target cage drawn."""

import numpy as np
from click.testing import CliRunner
from PIL import Image

import hyperbary as hb
from hyperbary.cli import cli
from hyperbary.cli.deform import draw_cage


def test_default_output_is_transparent_outside_with_the_cage_drawn(tmp_path):
    out = tmp_path / "d.png"
    r = CliRunner().invoke(cli, ["deform", "--size", "128", "-o", str(out)])
    assert r.exit_code == 0, r.output
    got = np.array(Image.open(out))
    P, Q = hb.example_cages()
    exact = hb.warp_image(hb.checkerboard_image(128), P, Q, outside="transparent")
    drawn = draw_cage(exact.copy(), Q)
    np.testing.assert_array_equal(got, drawn)
    line = np.any(drawn != exact, axis=-1)
    # the cage is drawn (a closed curve of a few hundred pixels), and nothing else changed
    assert 300 < line.sum() < 4000
    assert np.all(got[~line] == exact[~line])
    # outside the cage and off its line: transparent
    assert got[0, 0, 3] == 0 and got[64, 64, 3] == 255
    r = CliRunner().invoke(cli, ["deform", "--size", "128", "--no-cages", "-o", str(tmp_path / "e.png")])
    assert r.exit_code == 0, r.output
    np.testing.assert_array_equal(np.array(Image.open(tmp_path / "e.png")), exact)


def test_draw_cage_keeps_dtype_and_channels():
    P, Q = hb.example_cages()
    for shape, dtype in [((64, 64), np.uint8), ((64, 64, 3), np.uint16), ((64, 64, 2), np.float32)]:
        a = np.full(shape, 0.5 if dtype == np.float32 else 7, dtype=dtype)
        b = draw_cage(a.copy(), Q)
        assert b.dtype == dtype and b.shape == shape
        assert np.any(b != a)


def test_jpeg_output_is_composited_on_white(tmp_path):
    # JPEG holds no alpha: the transparent default is flattened onto white, not refused
    r = CliRunner().invoke(cli, ["deform", "--size", "64", "-o", str(tmp_path / "d.jpg")])
    assert r.exit_code == 0, r.output
    a = np.asarray(Image.open(tmp_path / "d.jpg").convert("RGB"), dtype=float)
    assert a.shape == (64, 64, 3) and a[0, 0].min() > 240 and a.std() > 20
