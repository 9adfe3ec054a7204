"""Regular {p, q} tilings by reflections, motifs carried into every tile, CLI."""

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.spatial import cKDTree

from hyperbary import apply_lorentz, convert, distance, is_lorentz
from hyperbary.cli import cli
from hyperbary.coordinates import barycentric_coordinates
from hyperbary.isometries import disk_translate
from hyperbary.models import to_disk
from hyperbary.data import blob_curve, glyph_curve, star_curve
from hyperbary.morph import morph_curves
from hyperbary.tiling import RegularTiling, animated_tiling, regular_polygon, regular_tiling, tiled_motif

CASES = [(7, 3, 4), (5, 4, 3), (4, 5, 3), (3, 7, 4), (6, 4, 2)]


def hypertiling_layers(p, q, depth):
    ht = pytest.importorskip("hypertiling")
    T = ht.HyperbolicTiling(p, q, depth + 1, kernel="SRG")
    layers = np.array([T.get_layer(i) for i in range(len(T))])
    centres = np.array([T.get_center(i) for i in range(len(T))])
    return layers, centres


@pytest.mark.parametrize("p,q,depth", CASES)
def test_tile_counts_and_centres_per_layer_match_hypertiling(p, q, depth):
    t = regular_tiling(p, q, depth)
    layers, centres = hypertiling_layers(p, q, depth)
    np.testing.assert_array_equal(t.counts_per_layer(), np.bincount(layers))
    mine = convert(t.transforms[:, :, 2], "hyperboloid", "poincare")
    for k in range(depth + 1):   # the same tiles up to a rotation: compare centre radii layer by layer
        a = np.sort(np.hypot(*mine[t.layers == k].T))
        b = np.sort(np.abs(centres[layers == k]))
        np.testing.assert_allclose(a, b, atol=1e-7)


@pytest.mark.parametrize("p,q,depth", CASES)
def test_tiles_are_congruent_distinct_and_lorentz(p, q, depth):
    t = regular_tiling(p, q, depth)
    assert is_lorentz(t.transforms)
    H = t.tiles("hyperboloid")
    np.testing.assert_allclose(H[..., 0] ** 2 + H[..., 1] ** 2 - H[..., 2] ** 2, -1.0, atol=1e-9)
    sides = distance(H, np.roll(H, -1, axis=1), model="hyperboloid")
    np.testing.assert_allclose(sides, t.side_length(), atol=1e-9)
    # interior angle 2 pi / q at every vertex of every tile
    u, s = to_disk(H, "hyperboloid")
    wn, _ = disk_translate(np.roll(u, -1, axis=1), np.roll(s, -1, axis=1), u, s)
    wp, _ = disk_translate(np.roll(u, 1, axis=1), np.roll(s, 1, axis=1), u, s)
    ang = np.abs(np.angle((wn[..., 0] + 1j * wn[..., 1]) * np.conj(wp[..., 0] + 1j * wp[..., 1])))
    np.testing.assert_allclose(ang, 2 * np.pi / q, atol=1e-9)
    # no duplicates: centres at least two inradii apart
    C = t.transforms[:, :, 2]
    d = distance(C[:, None], C[None], model="hyperboloid")
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 2 * t.inradius() - 1e-9


@pytest.mark.parametrize("p,q,depth", CASES)
def test_adjacent_tiles_share_whole_edges(p, q, depth):
    t = regular_tiling(p, q, depth)
    H = t.tiles("hyperboloid")
    a, b = H, np.roll(H, -1, axis=1)
    mid = (a + b).reshape(-1, 3)                 # edge midpoints (unnormalised), one per tile edge
    tree = cKDTree(mid)
    inner = np.repeat(t.layers < depth, p)       # all neighbours of these tiles are present
    cnt = np.array([len(x) for x in tree.query_ball_point(mid[inner], 1e-7 * (1 + np.abs(mid[inner]).max()))])
    np.testing.assert_array_equal(cnt, 2)        # each edge belongs to exactly two tiles
    # and the two copies have the same endpoints
    _, j = tree.query(mid[inner], k=2)
    ea = np.stack([a.reshape(-1, 3), b.reshape(-1, 3)], 1)
    e1, e2 = ea[np.flatnonzero(inner)], ea[j[:, 1]]
    same = np.minimum(np.abs(e1 - e2).max(axis=(1, 2)), np.abs(e1 - e2[:, ::-1]).max(axis=(1, 2)))
    assert same.max() < 1e-8 * (1 + np.abs(ea).max())
    # q tiles at every vertex of the central tile
    V = H.reshape(-1, 3)
    around = cKDTree(V).query_ball_point(H[0], 1e-8)
    assert [len(x) for x in around] == [q] * p


def test_invalid_tilings():
    for p, q in [(4, 4), (3, 6), (6, 3), (3, 3), (5, 3)]:
        with pytest.raises(ValueError, match=r"\(p - 2\)\(q - 2\) > 4"):
            regular_tiling(p, q, 2)
    with pytest.raises(ValueError, match="p must be >= 3"):
        regular_tiling(2, 9, 1)
    with pytest.raises(ValueError, match="depth must be >= 0"):
        regular_tiling(7, 3, -1)
    with pytest.raises(TypeError, match="p must be an integer"):
        regular_tiling(7.5, 3, 1)
    assert len(regular_tiling(7, 3, 0)) == 1


def test_central_tile_geometry():
    V = regular_polygon(7, 3, model="hyperboloid")
    t = regular_tiling(7, 3, 0)
    np.testing.assert_allclose(t.tiles("hyperboloid")[0], V)
    # circumradius cosh R = cot(pi/p) cot(pi/q)
    np.testing.assert_allclose(V[:, 2], 1 / (np.tan(np.pi / 7) * np.tan(np.pi / 3)))


def test_motif_is_carried_exactly_into_every_tile():
    t = regular_tiling(5, 4, 2)
    r = np.tanh(0.5 * t.inradius())
    motif = glyph_curve("R", 80, radius=0.8 * r, center=(0.05, 0.02))
    Mk = tiled_motif(motif, t, model="hyperboloid" if False else "poincare")
    assert Mk.shape == (len(t), 80, 2)
    X = convert(motif, "poincare", "hyperboloid")
    direct = apply_lorentz(t.transforms[:, None], X[None])
    np.testing.assert_allclose(convert(Mk, "poincare", "hyperboloid"), direct, atol=1e-9)
    # the coordinates with respect to each tile are the stored ones (Lorentz invariance)
    lam = barycentric_coordinates(X, t.central, model="hyperboloid")
    tiles = t.tiles("hyperboloid")
    for k in (1, 7, len(t) - 1):
        np.testing.assert_allclose(barycentric_coordinates(direct[k], tiles[k], model="hyperboloid"), lam,
                                   atol=1e-9)
    with pytest.raises(ValueError, match="inside the central tile"):
        tiled_motif(star_curve(30, inner=0.2, outer=0.5), t)
    with pytest.raises(TypeError, match="RegularTiling"):
        tiled_motif(motif, "tiling")


def test_animated_tiling_animates_every_tile():
    t = regular_tiling(7, 3, 2)
    r = np.tanh(0.5 * t.inradius())
    a = star_curve(60, arms=7, inner=0.3 * r, outer=0.8 * r)
    b = blob_curve(60, seed=5, radius=0.5 * r)
    times = [0.0, 0.3, 1.0]
    F = animated_tiling(a, b, t, times, method="intrinsic")
    assert F.shape == (3, len(t), 60, 2)
    np.testing.assert_allclose(F[0], tiled_motif(a, t), atol=1e-10)
    np.testing.assert_allclose(F[2], tiled_motif(b, t), atol=1e-10)
    A, B = (convert(c, "poincare", "hyperboloid") for c in (a, b))
    mid = morph_curves(A, B, t.central, [0.3], model="hyperboloid", method="intrinsic")[0]
    np.testing.assert_allclose(convert(F[1], "poincare", "hyperboloid"),
                               apply_lorentz(t.transforms[:, None], mid[None]), atol=1e-9)
    assert isinstance(t, RegularTiling)


def test_cli_tiling(tmp_path):
    from PIL import Image

    r = CliRunner().invoke(cli, ["tiling", "--p", "5", "--q", "4", "--depth", "2", "--frames", "4",
                                 "-o", str(tmp_path / "t.gif")])
    assert r.exit_code == 0, r.output
    assert Image.open(tmp_path / "t.gif").n_frames == 4
    r = CliRunner().invoke(cli, ["tiling", "--depth", "1", "-o", str(tmp_path / "t.png")])
    assert r.exit_code == 0 and (tmp_path / "t.png").exists()
    r = CliRunner().invoke(cli, ["tiling", "--p", "4", "--q", "4", "-o", str(tmp_path / "u.gif")])
    assert r.exit_code == 2 and "(p - 2)(q - 2) > 4" in r.output and "Traceback" not in r.output


def test_demo_tiling_frame(tmp_path):
    from hyperbary.cli.demo import demo_tiling as _demo_tiling

    (path,) = _demo_tiling(tmp_path)
    assert path.exists() and path.stat().st_size > 10_000


@pytest.mark.parametrize("p,q", [(7, 3), (8, 3), (5, 4)])
def test_cli_intrinsic_tiling_on_its_defaults(tmp_path, p, q):
    # the built-in motifs shrink until every intrinsic frame fits the tile (they did not before)
    r = CliRunner().invoke(cli, ["tiling", "--p", str(p), "--q", str(q), "--depth", "1", "--method", "intrinsic",
                                 "--frames", "5", "-o", str(tmp_path / "t.gif")])
    assert r.exit_code == 0, r.output
    assert "5 frames" in r.output
