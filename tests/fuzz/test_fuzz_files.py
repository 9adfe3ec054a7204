"""Fuzzing the writers and the CLI's outputs (issue 14, items 8-12): a writer either
refuses its input (ValueError/TypeError) or writes a file that reads back exactly; a
failing writer or command leaves every existing file byte for byte as it was and no
temporary file behind; no output ever replaces an input (equal path, hard link)."""

import pytest

pytest.importorskip("hypothesis", reason="hypothesis is part of the [test] extra")

import os

import numpy as np
from click.testing import CliRunner
from hypothesis import given, strategies as st

import hyperbary as hb
from hyperbary.batch import output_names
from hyperbary.cli import cli
from hyperbary.io import atomic_output, output_transaction, write_png, write_points
from hyperbary.io.meshes import read_mesh, write_obj
from _strategies import fuzz


def _snapshot(folder):
    return {p: open(os.path.join(folder, p), "rb").read() for p in sorted(os.listdir(folder))
            if os.path.isfile(os.path.join(folder, p))}


@fuzz(80)
@given(st.integers(3, 8), st.lists(st.integers(-3, 10), min_size=3, max_size=9),
       st.sampled_from(["int", "float", "fraction", "nan_v", "inf_v", "ok"]))
def test_write_obj_refuses_or_round_trips(tmp_path_factory, n, idx, flavour):
    d = tmp_path_factory.mktemp("obj")
    rng = np.random.default_rng(len(idx) * 31 + n)
    V = rng.normal(size=(n, 3))
    F = np.array(idx[: len(idx) // 3 * 3]).reshape(-1, 3)
    if flavour == "nan_v":
        V[rng.integers(n)] = np.nan
    if flavour == "inf_v":
        V[rng.integers(n), 1] = np.inf
    if flavour == "float":
        F = F.astype(float)
    if flavour == "fraction":
        F = F.astype(float) + 0.5
    if flavour == "ok":
        F = np.abs(F) % n
    p = d / "m.obj"
    p.write_text("KEEP")
    try:
        write_obj(p, V, F)
    except (ValueError, TypeError):
        assert p.read_text() == "KEEP" and os.listdir(d) == ["m.obj"]     # untouched, nothing left over
        return
    assert np.isfinite(V).all() and F.min() >= 0 and F.max() < n and (F == np.round(F)).all()
    if len(F):
        V2, F2 = read_mesh(p)
        np.testing.assert_array_equal(V2, V)
        np.testing.assert_array_equal(F2, F.astype(int))


@fuzz(40)
@given(st.integers(1, 6), st.integers(0, 5), st.sampled_from(["png", "npy", "csv", "json"]))
def test_a_writer_failing_midway_leaves_the_old_file(tmp_path_factory, nbands, fail_at, fmt):
    d = tmp_path_factory.mktemp("w")
    p = d / f"out.{fmt}"
    p.write_bytes(b"OLD")

    def bands():
        for i in range(nbands):
            if i == fail_at:
                raise RuntimeError("the source failed")
            yield np.zeros((2, 5), np.uint8)
    try:
        if fmt == "png":
            write_png(p, bands(), (2 * nbands, 5), np.uint8)
        else:
            with output_transaction():
                write_points(p, np.zeros((3, 2)))
                list(bands())
    except (RuntimeError, ValueError):
        assert p.read_bytes() == b"OLD" and os.listdir(d) == [p.name]
        return
    assert fail_at >= nbands and p.read_bytes() != b"OLD" and os.listdir(d) == [p.name]


@fuzz(60)
@given(st.lists(st.tuples(st.sampled_from(["a", "a_obj", "A", "b", "a_off", "b_ply"]),
                          st.sampled_from([".obj", ".off", ".OBJ", ".ply", ".stl"])), min_size=1, max_size=8, unique=True))
def test_batch_output_names_are_distinct(names):
    from pathlib import Path
    paths = [Path(s + e) for s, e in names]
    if len({str(p).casefold() for p in paths}) < len(paths):
        return                                     # the same file on a case-insensitive system
    out = output_names(paths)
    assert len({o.casefold() for o in out}) == len(out)


def test_atomic_output_unit_cases(tmp_path):
    p = tmp_path / "x.txt"
    with atomic_output(p) as tmp:
        tmp.write_text("new")
    assert p.read_text() == "new" and os.listdir(tmp_path) == ["x.txt"]
    assert oct(p.stat().st_mode & 0o777) != oct(0o600) or os.umask(0o22) == 0o077
    with pytest.raises(IsADirectoryError):
        with atomic_output(tmp_path):
            pass


def test_warp_image_to_file_refuses_its_input(tmp_path):
    P, Q = hb.example_cages()
    a = tmp_path / "a.npy"
    np.save(a, np.arange(48 * 48, dtype=np.uint8).reshape(48, 48))
    before = a.read_bytes()
    for out in (a, tmp_path / "." / "a.npy"):
        with pytest.raises(ValueError, match="input"):
            hb.warp_image_to_file(str(a), out, P, Q)
    os.link(a, tmp_path / "hard.npy")
    with pytest.raises(ValueError, match="input"):
        hb.warp_image_to_file(a, tmp_path / "hard.npy", P, Q)
    with pytest.raises(ValueError, match="input"):
        hb.warp_image_to_file(np.load(a, mmap_mode="r"), a, P, Q)
    assert a.read_bytes() == before


@pytest.fixture
def folder(tmp_path):
    from PIL import Image
    from hyperbary.data import disk_surface
    np.save(tmp_path / "nan.npy", np.full((40, 40), np.nan))
    write_obj(tmp_path / "good.obj", *disk_surface(100))
    Image.fromarray(np.zeros((32, 32, 3), np.uint8)).save(tmp_path / "in.png")
    for name in ("keep.npy", "keep.obj", "keep.png", "keep.gif", "keep.json"):
        (tmp_path / name).write_bytes(b"KEEP")
    os.link(tmp_path / "in.png", tmp_path / "hard.png")
    return tmp_path


FAILING = [["deform", "nan.npy", "--tile", "16", "-o", "keep.npy"],
           ["param", "good.obj", "-o", "keep.obj", "--png", "good.obj/x.png"],
           ["deform", "in.png", "-o", "keep.png", "--gif", "in.png/x.gif"],
           ["deform", "in.png", "-o", "in.png"],
           ["deform", "in.png", "-o", "hard.png"],
           ["deform", "in.png", "-o", "keep.png", "--gif", "keep.png"],
           ["param", "good.obj", "-o", "good.obj"],
           ["coords", "nan.npy", "-o", "keep.json"],
           ["tiling", "--p", "8", "--q", "8", "--depth", "6", "-o", "keep.gif"]]


@pytest.mark.parametrize("args", FAILING, ids=lambda a: "-".join(a[:2]))
def test_failing_commands_lose_nothing(folder, monkeypatch, args):
    monkeypatch.chdir(folder)
    before = _snapshot(folder)
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 2, res.output
    assert len(res.output.strip().splitlines()) == 1 and "Traceback" not in res.output
    assert _snapshot(folder) == before                       # every file as it was, nothing added


@fuzz(30)
@given(st.sampled_from(["deform", "param", "coords", "tiling", "morph", "param-batch"]),
       st.sampled_from([["--bogus"], ["--kind", "foo"], ["--frames", "1"], ["-o"], ["--p", "x"],
                        ["a", "b", "c", "d"], ["--depth", "-"]]),
       st.lists(st.sampled_from(["--kind", "foo", "--tile", "x", "--bogus", "--depth"]), max_size=3))
def test_usage_errors_are_one_line(cmd, bad, extra):
    """Always a usage error (an unknown option, a bad value or choice, a missing value, too
    many arguments): one line, naming the command's --help, exit status 2."""
    res = CliRunner().invoke(cli, [cmd] + bad + extra)
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output
    assert len(res.output.strip().splitlines()) == 1, res.output
    assert res.output.startswith("Error: ")


def test_unknown_command_is_one_line():
    res = CliRunner().invoke(cli, ["nope"])
    assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1 and "--help" in res.output
