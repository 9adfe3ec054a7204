"""`hyperbary demo` on its built-in defaults: every part writes real pictures."""

import numpy as np
from click.testing import CliRunner
from PIL import Image

from hyperbary.cli import DEMO_PARTS, cli


def test_demo_writes_every_figure(tmp_path):
    res = CliRunner().invoke(cli, ["demo", "-o", str(tmp_path / "demo")])
    assert res.exit_code == 0, res.output
    names = {name for name, _ in DEMO_PARTS}
    assert {"coordinates", "parameterization", "deformation", "morphing", "tiling", "surfaces"} <= names
    written = [line for line in res.output.splitlines() if line.endswith(".png")]
    assert len(written) >= 5
    for path in written:
        img = np.asarray(Image.open(path).convert("L"), dtype=float)
        assert min(img.shape) >= 200                 # a real figure, not a thumbnail
        assert img.std() > 10                        # not blank
    for kind in ("mean-value", "wachspress", "discrete-harmonic"):
        assert (tmp_path / "demo" / f"coordinates-{kind}.png").is_file()
    assert (tmp_path / "demo" / "models.png").is_file()
    assert (tmp_path / "demo" / "surface-cover.png").is_file() and (tmp_path / "demo" / "surface-texture.png").is_file()
    # the animations: Fig. 4's tiling and a morph, each with frames that differ
    gifs = [line for line in res.output.splitlines() if line.endswith(".gif")]
    assert sorted(p.rsplit("/", 1)[-1] for p in gifs) == ["morphing.gif", "tiling.gif"]
    for path in gifs:
        with Image.open(path) as g:
            assert g.n_frames >= 20
            g.seek(0)
            first = np.asarray(g.convert("L"), dtype=float)
            g.seek(g.n_frames // 2)
            middle = np.asarray(g.convert("L"), dtype=float)
        assert first.std() > 10 and np.abs(first - middle).mean() > 0.1
