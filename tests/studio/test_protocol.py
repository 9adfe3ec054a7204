"""The studio's protocol without a browser: frames, the source cage's mesh, uploads, PNGs, requests."""

import io

import numpy as np
import pytest

import hyperbary as hb
from hyperbary.studio import protocol as pr
from hyperbary.studio.protocol import StudioError


def example_msg(**kw):
    P, Q = hb.data.example_cages()
    return dict({"source": P.tolist(), "target": Q.tolist(), "kind": "mean_value", "model": "poincare"}, **kw)


def test_frames_round_trip(rng):
    arrays = [("a", rng.normal(size=(5, 3)).astype(np.float32)), ("b", np.arange(7, dtype=np.uint32)),
              ("c", rng.normal(size=(2, 2)))]
    data = encode = pr.encode_frame({"op": "x", "id": 3}, arrays)
    assert isinstance(encode, bytes)
    head, out = pr.decode_frame(data)
    assert head["op"] == "x" and head["id"] == 3
    for name, a in arrays:
        assert out[name].dtype == a.dtype and np.array_equal(out[name], a)
    with pytest.raises(TypeError, match="int64"):
        pr.encode_frame({}, [("x", np.arange(3))])


@pytest.mark.parametrize("value, match", [("abc", "points"), ([[0, 0]] * 2, "3 to 64"),
                                          ([[0, 0, 0]] * 3, "shape"), ([[0, np.nan]] * 3, "finite"),
                                          ([[0, 0]] * 65, "3 to 64")])
def test_parse_cage_refuses(value, match):
    with pytest.raises(StudioError, match=match):
        pr.parse_cage(value, "source")


@pytest.mark.parametrize("msg, match", [
    (example_msg(kind="bogus"), "kind"), (example_msg(model="klein"), "model"),
    (example_msg(target=hb.data.example_cages()[1][:5].tolist()), "same number"),
    (example_msg(target=(hb.data.example_cages()[1][[0, 2, 1, 3, 4, 5, 6, 7]]).tolist()), "self-intersecting"),
    (example_msg(target=(hb.data.example_cages()[1] * 1.2).tolist()), "disk")])
def test_deformation_refuses_with_the_library_message(msg, match):
    with pytest.raises(StudioError, match=match):
        pr.deformation(msg)


def _arc_polygon_area(P, m=4000):
    """Area (Euclidean, in the disk) bounded by the geodesic arcs of P, from finely sampled arcs (shoelace)."""
    pts = []
    for a, b in zip(P, np.roll(P, -1, 0)):
        ka, kb = (2 * x / (1 + x @ x) for x in (a, b))
        t = np.arange(m)[:, None] / m
        k = (1 - t) * ka + t * kb
        pts.append(k / (1 + np.sqrt(1 - (k ** 2).sum(1)))[:, None])
    x, y = np.concatenate(pts).T
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


@pytest.mark.parametrize("which", ["example", "dented"])
def test_source_mesh_fills_the_geodesic_polygon(which):
    P = hb.data.example_cages()[0].copy()
    if which == "dented":
        P[3] *= 0.4                                   # non-convex (mean value cages may be)
    V, T = pr.source_mesh(P)
    assert T.dtype == np.uint32 and T.max() < len(V)
    a, b, c = (V[T[:, j]] for j in range(3))
    area = 0.5 * np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    assert area.min() > 0
    assert area.sum() == pytest.approx(_arc_polygon_area(P), rel=2e-3)
    # every vertex is in the closed polygon: the mapped mesh stays in the target cage
    f = hb.CageDeformation(P, P)
    assert np.all(f.contains_target(V[np.linalg.norm(V - np.roll(V, 1, 0), axis=1) > 0] * (1 - 1e-9)))
    assert 3000 < len(V) < 20000


def test_session_sends_the_mesh_once_and_the_forward_map():
    s = pr.DeformSession()
    h, a = pr.decode_frame(s.frame(example_msg(id=1)))
    assert h["id"] == 1 and set(a) == {"uv", "index", "pos"}
    P, Q = hb.data.example_cages()
    V = s.mesh[0]                                     # float64; uv is its float32 copy
    assert np.array_equal(a["uv"], V.astype(np.float32))
    want = hb.CageDeformation(P, Q)(V)
    assert np.allclose(a["pos"], want, atol=1e-6)
    Q2 = Q.copy(); Q2[0] *= 1.05
    h, b = pr.decode_frame(s.frame(example_msg(target=Q2.tolist(), kind="wachspress", model="hyperboloid")))
    assert set(b) == {"pos"}
    want = hb.CageDeformation(P, Q2, "wachspress", "hyperboloid")(V)
    assert np.allclose(b["pos"], want, atol=1e-6)
    h, c = pr.decode_frame(s.frame(example_msg(source=(P * 0.9).tolist())))
    assert set(c) == {"uv", "index", "pos"}


def test_session_marks_undefined_images():
    P = hb.data.example_cages()[0]
    s = pr.DeformSession()
    s.frame(example_msg())
    # images leaving the disk are NaN in the library: sent as the marker the page discards
    s.mesh = (np.array([[0.0, 0.0], [0.99, 0.0]]), s.mesh[1][:0])
    Q = P.copy(); Q[0] = [0.97, 0.0]; Q[7] = [0.9, -0.4]
    f = hb.CageDeformation(P, Q)
    x = np.array([[0.0, 0.0], [0.99, 0.0]])
    h, a = pr.decode_frame(s.frame(example_msg(target=Q.tolist())))
    expect = f(x)
    bad = ~np.isfinite(expect).all(1)
    assert np.array_equal(a["pos"][bad], np.full((bad.sum(), 2), pr.UNDEFINED, np.float32))
    assert np.allclose(a["pos"][~bad], expect[~bad], atol=1e-6)


def _png(arr, mode=None):
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(arr, mode).save(buf, format="PNG")
    return buf.getvalue()


def test_decode_image_like_read_image(tmp_path, rng):
    img = rng.integers(0, 256, size=(20, 30, 3), dtype=np.uint8)
    data = _png(img)
    assert np.array_equal(pr.decode_image(data), img)
    (tmp_path / "a.png").write_bytes(data)
    assert np.array_equal(pr.decode_image(data), hb.io.read_image(tmp_path / "a.png"))
    from PIL import Image
    buf = io.BytesIO(); Image.new("P", (4, 3)).save(buf, format="PNG")
    assert pr.decode_image(buf.getvalue()).shape == (3, 4, 3)       # palette -> RGB, as read_image


@pytest.mark.parametrize("data, match", [
    (b"", "empty"), (b"not an image at all", "not an image"), (b"\x89PNG\r\n\x1a\n" + b"\0" * 40, "not an image"),
    (b"x" * (pr.MAX_UPLOAD_BYTES + 1), "at most"),
    (_png(np.zeros((1, 4097), np.uint8)), "4096 pixels a side"),
    (_png(np.zeros((1, 5), np.uint8)), "at least 2 x 2")])
def test_decode_image_refuses(data, match):
    with pytest.raises(StudioError, match=match):
        pr.decode_image(data)


@pytest.mark.parametrize("dtype, channels", [(np.uint8, 3), (np.uint8, 1), (np.uint16, 4), (np.uint16, 1)])
def test_png_bytes_round_trip(tmp_path, rng, dtype, channels):
    a = rng.integers(0, np.iinfo(dtype).max + 1, size=(9, 7, channels)).astype(dtype)
    (tmp_path / "x.png").write_bytes(pr.png_bytes(a))
    back = hb.io.read_image(tmp_path / "x.png")
    assert back.dtype == dtype and np.array_equal(back.reshape(a.shape), a)


def test_warp_png_is_warp_image(tmp_path):
    img = hb.data.checkerboard_image(64)
    P, Q = hb.data.example_cages()
    data, note = pr.warp_png(img, example_msg())
    (tmp_path / "w.png").write_bytes(data)
    assert np.array_equal(hb.io.read_image(tmp_path / "w.png"), hb.warp_image(img, P, Q)) and note is None
    # pixels that cannot be inverted (a discrete harmonic map that folds) are reported, not hidden
    Q2 = Q.copy(); Q2[1] *= 1.12
    with pytest.warns(hb.deform.NotInvertibleWarning) as w:
        hb.warp_image(img, P, Q2, kind="discrete_harmonic")
    data, note = pr.warp_png(img, example_msg(target=Q2.tolist(), kind="discrete_harmonic"))
    assert note == str(w[0].message)


def test_tiling_frames():
    h, a = pr.decode_frame(pr.tiling_frames({"p": 5, "q": 4, "depth": 3, "method": "paper"}))
    T = hb.regular_tiling(5, 4, 3)
    assert h["count"] == len(T) and np.array_equal(a["tiles"], T.tiles("poincare"))
    assert np.array_equal(a["layers"], T.layers)
    assert a["motif"].shape == (pr.MOTIF_FRAMES, len(T), pr.MOTIF_POINTS, 2)
    with pytest.raises(StudioError, match="p, q"):
        pr.tiling_frames({"p": 4, "q": 4, "depth": 2})
    with pytest.raises(StudioError, match="depth"):
        pr.tiling_frames({"p": 5, "q": 4, "depth": 60})
    with pytest.raises(StudioError, match="integers"):
        pr.tiling_frames({"p": "x", "q": 4, "depth": 2})


def test_coordinate_field_and_probe():
    P = hb.data.example_cages()[0]
    h, a = pr.decode_frame(pr.coordinate_field({"polygon": P.tolist()}))
    F = a["field"]
    n = pr.FIELD_SIDE
    assert F.shape == (3, n, n, len(P)) and all(v is None for v in h["errors"].values())
    u = hb.pixel_centres(n, n) if hasattr(hb, "pixel_centres") else None
    from hyperbary.deform.warp import pixel_centres
    u = pixel_centres(n, n)
    r, c = 40, 50
    for k, kind in enumerate(pr.KINDS):
        assert np.allclose(F[k, r, c], hb.barycentric_coordinates(u[r, c][None], P, kind=kind)[0], atol=1e-6)
    dent = P.copy(); dent[3] *= 0.4
    h, a = pr.decode_frame(pr.coordinate_field({"polygon": dent.tolist()}))
    assert "convex" in h["errors"]["wachspress"] and np.isnan(a["field"][1]).all()
    assert np.isfinite(a["field"][0][np.hypot(*u.transpose(2, 0, 1)) < 0.9]).all()
    out = pr.probe({"polygon": P.tolist(), "point": [0.2, 0.1], "model": "hyperboloid"})
    for kind in pr.KINDS:
        x = hb.convert(np.array([[0.2, 0.1]]), "poincare", "hyperboloid")
        want = hb.barycentric_coordinates(x, hb.convert(P, "poincare", "hyperboloid"), kind=kind, model="hyperboloid")
        assert np.allclose(out["values"][kind], want[0], rtol=1e-12)
    with pytest.raises(StudioError, match="inside the unit disk"):
        pr.probe({"polygon": P.tolist(), "point": [1.2, 0]})
