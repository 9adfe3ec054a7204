"""Batch parameterization on a Dask cluster (issue 6): one OBJ per good mesh,
the summary rows and files, failures reported without stopping the batch,
and the ``hyperbary param-batch`` command."""

import csv
import json

import numpy as np
import pytest

from hyperbary.io.meshes import read_mesh
from hyperbary.batch import SUMMARY_FIELDS, mesh_paths, output_names, parameterize_batch, summary_table
from hyperbary.param import parameterization_quality, parameterize

GOOD = ["bump-domain.obj", "lilium.obj"]
# a sphere (bunny.off) is uniformized now: the failing mesh is a Moebius strip
BAD = {"strip.obj": "not consistently oriented"}


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=":0") as c:
        yield c


@pytest.fixture
def client(cluster):
    from distributed import Client

    with Client(cluster) as c:
        yield c


@pytest.fixture
def folder(meshes_dir, tmp_path):
    """Links to two good shared meshes and one bad one (a Moebius strip: non-orientable)."""
    from hyperbary.io.meshes import write_obj
    from hyperbary.surface.examples import mobius_strip

    d = tmp_path / "meshes"
    d.mkdir()
    for name in GOOD:
        (d / name).symlink_to(meshes_dir / name)
    write_obj(d / "strip.obj", *mobius_strip())
    (d / "notes.txt").write_text("not a mesh\n")
    return d


def vt_lines(path):
    return np.array([line.split()[1:3] for line in path.read_text().splitlines() if line.startswith("vt ")],
                    dtype=float)


def test_batch_on_a_local_cluster(folder, tmp_path, client):
    out = tmp_path / "out"
    rows = parameterize_batch(folder, out, client=client, boundary="square")
    assert [r["mesh"] for r in rows] == ["bump-domain.obj", "lilium.obj", "strip.obj"]
    assert all(set(r) == set(SUMMARY_FIELDS) for r in rows)
    by = {r["mesh"]: r for r in rows}
    for name in GOOD:
        r = by[name]
        V, F = read_mesh(folder / name)
        assert r["status"] == "ok" and r["error"] == ""
        assert (r["vertices"], r["faces"], r["flipped"], r["degenerate"]) == (len(V), len(F), 0, 0)
        obj = out / f"{name[:-4]}-hyperbolic.obj"
        assert r["output"] == str(obj.absolute())
        UV = vt_lines(obj)
        assert UV.shape == (len(V), 2)                      # one vt per vertex
        ref = parameterize(V, F, boundary="square")
        assert np.abs(UV - ref).max() < 1e-12
        q = parameterization_quality(V, F, ref)
        assert r["conformal_distortion_median"] == pytest.approx(q.conformal_distortion[1], rel=1e-9)
        assert r["area_distortion_median"] == pytest.approx(q.area_distortion[1], rel=1e-9)
        assert r["seconds"] > 0
    bad = by["strip.obj"]
    assert bad["status"] == "error" and BAD["strip.obj"] in bad["error"] and bad["error"].startswith("ValueError")
    assert bad["flipped"] is None and bad["output"] == ""
    assert sorted(p.name for p in out.iterdir()) == ["bump-domain-hyperbolic.obj", "lilium-hyperbolic.obj",
                                                    "summary.csv", "summary.json"]
    with open(out / "summary.csv") as f:
        table = list(csv.DictReader(f))
    assert [t["mesh"] for t in table] == [r["mesh"] for r in rows]
    assert [t["status"] for t in table] == ["ok", "ok", "error"]
    assert json.loads((out / "summary.json").read_text())[2]["error"] == bad["error"]
    text = summary_table(rows)
    assert text.splitlines()[0].split()[:5] == ["mesh", "kind", "vertices", "faces", "flipped"]
    assert "error: ValueError: the faces are not consistently oriented" in text


def test_batch_pictures_and_explicit_paths(meshes_dir, folder, tmp_path, client):
    paths = [meshes_dir / "bump-domain.obj", folder / "strip.obj"]
    rows = parameterize_batch(paths, tmp_path, client=client, png=True, solver="superlu")
    assert [r["status"] for r in rows] == ["ok", "error"] and BAD["strip.obj"] in rows[1]["error"]
    assert rows[0]["solver"] == "superlu"
    for name in ("bump-domain-hyperbolic.png", "bump-domain-hyperbolic-surface.png"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_batch_refusals(folder, tmp_path, client):
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="no mesh files"):
        parameterize_batch(tmp_path / "empty", tmp_path / "o", client=client)
    with pytest.raises(ValueError, match="not both"):
        parameterize_batch(folder, tmp_path / "o", client=client, scheduler="tcp://127.0.0.1:1")
    with pytest.raises(ValueError, match="method"):
        parameterize_batch(folder, tmp_path / "o", client=client, method="euclid")
    with pytest.raises(ValueError, match="sides"):
        parameterize_batch(folder, tmp_path / "o", client=client, boundary="polygon")
    with pytest.raises(ValueError, match="radius"):
        parameterize_batch(folder, tmp_path / "o", client=client, radius=-1.0)
    # an output that would overwrite an input is refused before anything runs
    (folder / "lilium-hyperbolic.obj").write_text("v 0 0 0\n")
    with pytest.raises(ValueError, match="overwrite an input"):
        parameterize_batch(folder, folder, client=client)
    assert output_names([folder / "a.obj", folder / "a.off", folder / "b.ply"]) == ["a_obj", "a_off", "b"]
    assert [p.name for p in mesh_paths(folder)] == ["bump-domain.obj", "lilium-hyperbolic.obj", "lilium.obj",
                                                    "strip.obj"]


def test_batch_starts_its_own_local_cluster(data_dir, tmp_path):
    rows = parameterize_batch([data_dir / "lilium.obj"], tmp_path, n_workers=1)
    assert rows[0]["status"] == "ok" and rows[0]["flipped"] == 0
    assert vt_lines(tmp_path / "lilium-hyperbolic.obj").shape == (rows[0]["vertices"], 2)


def test_cli_param_batch(folder, tmp_path, cluster):
    from click.testing import CliRunner

    from hyperbary.cli import cli

    runner = CliRunner()
    out = tmp_path / "out"
    res = runner.invoke(cli, ["param-batch", str(folder), "-o", str(out), "--scheduler", cluster.scheduler_address])
    assert res.exit_code == 1, res.output                    # one mesh failed: non-zero, summary written
    assert "2 of 3 mesh(es) parameterized, 1 failed" in res.output and "Traceback" not in res.output
    assert "strip.obj" in res.output and "oriented" in res.output
    assert (out / "summary.csv").exists() and (out / "lilium-hyperbolic.obj").exists()
    (folder / "strip.obj").unlink()
    res = runner.invoke(cli, ["param-batch", str(folder), "-o", str(out), "--scheduler", cluster.scheduler_address,
                              "--boundary", "polygon", "--sides", "5"])
    assert res.exit_code == 0, res.output
    assert "2 of 2 mesh(es) parameterized" in res.output
    res = runner.invoke(cli, ["param-batch", str(tmp_path / "nowhere"), "-o", str(out)])
    assert res.exit_code == 2
    help_text = runner.invoke(cli, ["param-batch", "--help"]).output
    assert "--scheduler" in help_text and "Exit status" in help_text


def test_mixed_folder_routed_by_topology(data_dir, tmp_path, client):
    """A disk goes to parameterize; a pair of pants, a torus and a sphere to uniformize (hyperbolic,
    flat, spherical); one row each."""
    from hyperbary.io.meshes import write_obj
    from hyperbary.surface.examples import sphere, torus

    d = tmp_path / "mixed"
    d.mkdir()
    (d / "pants.off").symlink_to(data_dir / "halftunnel.off")
    (d / "cup.obj").symlink_to(data_dir / "lilium.obj")
    write_obj(d / "donut.obj", *torus())
    write_obj(d / "ball.obj", *sphere(200))
    rows = parameterize_batch(d, tmp_path / "out", client=client)
    by = {r["mesh"]: r for r in rows}
    assert by["cup.obj"]["status"] == "ok" and by["cup.obj"]["kind"].startswith("disk")
    pants = by["pants.off"]
    assert pants["status"] == "ok", pants["error"]
    assert pants["kind"].startswith("genus 0, 3 boundary loops")
    assert pants["flipped"] == 0 and pants["conformal_distortion_median"] < 1.2
    group = json.loads((tmp_path / "out" / "pants-hyperbolic.json").read_text())
    assert group["euler_characteristic"] == -1 and abs(group["quality"]["area"] - 2 * np.pi) < 1e-8
    # every generator is a Lorentz matrix, time coordinate last
    J = np.diag([1.0, 1.0, -1.0])
    for G in np.array(group["generators"]):
        np.testing.assert_allclose(G.T @ J @ G, J, atol=1e-8 * np.abs(G).max() ** 2)
    # the OBJ has one vt per corner of the fundamental domain (seams: more vt than v)
    obj = (tmp_path / "out" / "pants-hyperbolic.obj").read_text()
    assert obj.count("\nvt ") > obj.count("\nv ")
    donut = by["donut.obj"]
    assert donut["status"] == "ok", donut["error"]
    assert donut["kind"].startswith("genus 1, 0 boundary loops") and "euclidean" in donut["kind"]
    flat = json.loads((tmp_path / "out" / "donut-hyperbolic.json").read_text())
    assert flat["geometry"] == "euclidean" and flat["euler_characteristic"] == 0
    lat = np.array(flat["lattice"])
    assert abs(abs(np.linalg.det(lat)) - 1) < 1e-9 and abs(lat[0, 1]) < 1e-12 and lat[0, 0] > 0
    tau = complex(*flat["modulus"])
    assert tau.imag > 0 and abs(tau) >= 1 - 1e-12 and abs(tau.real) <= 0.5 + 1e-12
    for G in np.array(flat["generators"]):      # translations: identity linear part
        np.testing.assert_allclose(G[:2, :2], np.eye(2), atol=1e-12)
    obj = (tmp_path / "out" / "donut-hyperbolic.obj").read_text()
    assert obj.count("\nvt ") > obj.count("\nv ")      # seams: more vt than v
    ball = by["ball.obj"]
    assert ball["status"] == "ok", ball["error"]
    assert ball["flipped"] == 0
    assert "spherical" in ball["kind"]
    sph = json.loads((tmp_path / "out" / "ball-hyperbolic.json").read_text())
    P = np.array(sph["positions"])
    assert sph["geometry"] == "spherical" and P.shape == (200, 3)
    assert np.abs(np.linalg.norm(P, axis=1) - 1).max() < 1e-12
    assert np.linalg.norm(P.mean(axis=0)) < 1e-6
    uv = vt_lines(tmp_path / "out" / "ball-hyperbolic.obj")
    assert uv.shape == (200, 2) and uv.min() >= 0 and uv.max() <= 1
