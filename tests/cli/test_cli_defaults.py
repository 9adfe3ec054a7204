"""Every command runs on its defaults, writes its default output in the current
folder, and refuses options that would have no effect."""

import numpy as np
import pytest
from click.testing import CliRunner

import hyperbary as hb
from hyperbary.cli import cli
from hyperbary.data import DEMO_PENTAGON


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def test_coords_on_builtins_to_a_default_file_and_to_the_terminal(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = run("coords")
    assert r.exit_code == 0, r.output
    C = np.load(tmp_path / "builtin-coordinates.npy")
    g = np.linspace(-0.5, 0.5, 5)
    X = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    np.testing.assert_array_equal(C, hb.mean_value_coordinates(X, DEMO_PENTAGON))
    r = run("coords", "--kind", "wachspress", "-o", "-")
    assert r.exit_code == 0, r.output
    printed = np.loadtxt(r.output.splitlines(), delimiter=",")
    np.testing.assert_array_equal(printed, hb.wachspress_coordinates(X, DEMO_PENTAGON))


def test_coords_reads_a_csv_with_a_header(tmp_path):
    (tmp_path / "p.csv").write_text("x,y\n0.1,0.05\n0.0,0.0\n")
    (tmp_path / "poly.csv").write_text("# the demo pentagon\n" + "\n".join(f"{a!r},{b!r}" for a, b in DEMO_PENTAGON.tolist()))
    r = run("coords", tmp_path / "p.csv", tmp_path / "poly.csv", "-o", tmp_path / "c.npy")
    assert r.exit_code == 0, r.output
    np.testing.assert_allclose(np.load(tmp_path / "c.npy"),
                               hb.mean_value_coordinates([[0.1, 0.05], [0.0, 0.0]], DEMO_PENTAGON), rtol=1e-15)
    r = run("coords", tmp_path / "p.csv", "-o", tmp_path / "c.npy")
    assert r.exit_code == 2 and "both POINTS and POLYGON" in r.output


def test_default_output_names(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert run("deform", "--size", "32").exit_code == 0
    assert (tmp_path / "picture-deformed.png").is_file()
    assert run("tiling", "--depth", "1", "--frames", "2").exit_code == 0
    assert (tmp_path / "tiling-7-3.gif").is_file()
    assert run("morph", "--frames", "2", "--vertices", "30").exit_code == 0
    assert (tmp_path / "morph.gif").is_file()


@pytest.mark.parametrize("args, match", [
    (["param", "-t", "0.01"], "-t has no effect without --weights paper"),
    (["param", "--sides", "5"], "--sides has no effect without --boundary polygon"),
    (["param", "MESH", "--vertices", "10"], "--vertices has no effect with a MESH file"),
    (["param-batch", ".", "-o", "out", "-t", "0.01"], "-t has no effect"),
])
def test_options_without_effect_are_refused(tmp_path, monkeypatch, args, match):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "MESH").write_text("")
    r = run(*args)
    assert r.exit_code == 2 and match in r.output, r.output
    assert len(r.output.strip().splitlines()) == 1


def test_every_option_of_every_command_has_help_text():
    missing = [f"{name} {p.opts[0]}" for name, cmd in cli.commands.items() for p in cmd.params
               if getattr(p, "param_type_name", "") == "option" and not p.help]
    assert not missing, missing


def test_the_readme_lists_every_option_of_every_command():
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    block = readme.split("## Command line", 1)[1].split("\n## ", 1)[0]
    for name, cmd in cli.commands.items():
        assert f"hyperbary {name}" in block, name
        for p in cmd.params:
            if getattr(p, "param_type_name", "") == "option":
                assert any(o in block for o in p.opts), f"{name} {p.opts[0]} is not in the README"


def test_a_missing_extra_is_one_line_naming_it(tmp_path, monkeypatch, data_dir):
    import importlib

    import hyperbary._optional as opt

    real = importlib.import_module

    def no_dask(name, *a, **k):
        if name.split(".")[0] in ("distributed", "dask"):
            raise ImportError(f"No module named {name!r}")
        return real(name, *a, **k)

    monkeypatch.setattr(opt.importlib, "import_module", no_dask)
    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "cup.obj").symlink_to(data_dir / "lilium.obj")
    r = run("param-batch", tmp_path / "in", "-o", tmp_path / "out")
    assert r.exit_code == 2, r.output
    assert r.output.strip().splitlines() == ["Error: the batch on a Dask cluster needs distributed: "
                                             "pip install 'hyperbary[dask]'"]
