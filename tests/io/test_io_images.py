"""io.images: the one image reader (its mode rules) and the streaming PNG writer."""

import numpy as np
import pytest
from PIL import Image

from hyperbary.io.images import read_image, write_png


def _save(tmp_path, im, name="im.png"):
    p = tmp_path / name
    im.save(p)
    return p


@pytest.mark.parametrize("mode, shape, dtype", [
    ("L", (5, 7), np.uint8), ("LA", (5, 7, 2), np.uint8), ("RGB", (5, 7, 3), np.uint8),
    ("RGBA", (5, 7, 4), np.uint8), ("I;16", (5, 7), np.uint16), ("1", (5, 7, 3), np.uint8),
    ("CMYK", (5, 7, 3), np.uint8),
])
def test_read_image_mode_rules(tmp_path, mode, shape, dtype):
    ext = ".tif" if mode == "CMYK" else ".png"
    p = _save(tmp_path, Image.new(mode, (7, 5)), "im" + ext)
    a = read_image(p)
    assert a.shape == shape and a.dtype == dtype


def test_read_image_palette_and_wide_integers(tmp_path):
    im = Image.new("P", (4, 3))
    im.putpalette([0, 0, 0, 255, 0, 0] + [0] * 762)
    im.putpixel((1, 1), 1)
    a = read_image(_save(tmp_path, im))
    assert a.shape == (3, 4, 3) and tuple(a[1, 1]) == (255, 0, 0)
    im.info["transparency"] = 0
    assert read_image(_save(tmp_path, im, "t.png")).shape == (3, 4, 4)
    wide = np.array([[0, 70000]], dtype=np.int32)
    Image.fromarray(wide, mode="I").save(tmp_path / "w.tif")
    with pytest.raises(ValueError, match="image: .*outside 0..65535"):
        read_image(tmp_path / "w.tif")
    Image.fromarray(np.array([[0, 65535]], dtype=np.int32), mode="I").save(tmp_path / "n.tif")
    b = read_image(tmp_path / "n.tif")
    assert b.dtype == np.uint16 and b.tolist() == [[0, 65535]]
    f = Image.fromarray(np.array([[0.5, 2.0]], dtype=np.float32), mode="F")
    f.save(tmp_path / "f.tif")
    assert read_image(tmp_path / "f.tif").dtype == np.float32


def test_read_image_npy_is_memory_mapped_and_errors_name_the_argument(tmp_path):
    np.save(tmp_path / "a.npy", np.arange(12, dtype=np.uint8).reshape(3, 4))
    a = read_image(tmp_path / "a.npy")
    assert isinstance(a, np.memmap) and a.tolist() == np.arange(12).reshape(3, 4).tolist()
    assert not isinstance(read_image(tmp_path / "a.npy", mmap=False), np.memmap)
    with pytest.raises(ValueError, match="image: no such file"):
        read_image(tmp_path / "missing.png")
    (tmp_path / "bad.png").write_bytes(b"not an image")
    with pytest.raises(ValueError, match="src: .* not .npy nor an image"):
        read_image(tmp_path / "bad.png", name="src")


@pytest.mark.parametrize("shape", [(33, 20), (33, 20, 2), (33, 20, 3), (33, 20, 4)])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_write_png_streams_bands_exactly(tmp_path, rng, shape, dtype):
    img = rng.integers(0, np.iinfo(dtype).max, shape, endpoint=True).astype(dtype)
    bands = (img[lo:lo + 7] for lo in range(0, shape[0], 7))
    write_png(tmp_path / "o.png", bands, shape, dtype)
    back = read_image(tmp_path / "o.png")
    np.testing.assert_array_equal(back, img)


def test_write_png_checks_before_drawing_bands(tmp_path):
    drawn = []

    def bands():
        drawn.append(1)
        yield np.zeros((2, 2, 3))

    with pytest.raises(ValueError, match="out_path: PNG holds 8- or 16-bit"):
        write_png(tmp_path / "o.png", bands(), (2, 2, 3), np.float64)
    assert not drawn
    with pytest.raises(ValueError, match="bands: 1 rows for a PNG of 2"):
        write_png(tmp_path / "o.png", iter([np.zeros((1, 2), np.uint8)]), (2, 2), np.uint8)
