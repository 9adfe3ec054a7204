"""The studio's server over HTTP and WebSocket (Starlette's test client; a real uvicorn for uploads)."""

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import hyperbary as hb

pytest.importorskip("starlette", reason="the studio needs the [studio] extra (starlette)")
pytest.importorskip("httpx", reason="Starlette's test client needs httpx")

from starlette.testclient import TestClient  # noqa: E402

from hyperbary.studio import create_app  # noqa: E402
from hyperbary.studio import protocol as pr  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(warm=False)) as c:
        yield c


def png(arr):
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(arr).save(buf, format="PNG")
    return buf.getvalue()


def test_page_and_assets_are_served_from_the_package(client):
    r = client.get("/")
    assert r.status_code == 200 and "studio.js" in r.text
    for name in ("studio.js", "studio.css"):
        r = client.get(f"/static/{name}")
        assert r.status_code == 200 and r.content == (pr.__file__ and (Path(pr.__file__).parent / "static" / name).read_bytes())
    # offline: nothing is fetched from elsewhere
    for name in ("index.html", "studio.js", "studio.css"):
        text = (Path(pr.__file__).parent / "static" / name).read_text()
        assert "http://" not in text and "https://" not in text, name


def test_info_and_image(client):
    j = client.get("/api/info").json()
    P, Q = hb.data.example_cages()
    assert np.allclose(j["source"], P) and np.allclose(j["target"], Q)
    assert j["kinds"] == list(pr.KINDS) and j["image"]["width"] == 512
    r = client.get("/api/image.png")
    from PIL import Image
    img = np.asarray(Image.open(io.BytesIO(r.content)))
    assert img.shape == (512, 512, 4) and np.array_equal(img[..., :3], hb.data.checkerboard_image(512))


def test_garbage_upload_is_a_4xx_json_error_and_the_server_keeps_serving():
    with TestClient(create_app(warm=False)) as c:
        before = c.get("/api/image.png").content
        for body, status, match in [(b"garbage", 400, "not an image"), (b"", 400, "empty"),
                                    (png(np.zeros((3, 4097), np.uint8)), 400, "4096"),
                                    (b"\0" * (pr.MAX_UPLOAD_BYTES + 1), 413, "larger than")]:
            r = c.post("/api/image", content=body)
            assert r.status_code == status and match in r.json()["error"]
            assert c.get("/api/info").status_code == 200
            assert c.get("/api/image.png").content == before
        img = np.random.default_rng(3).integers(0, 256, (40, 60, 3), dtype=np.uint8)
        r = c.post("/api/image", content=png(img))
        assert r.status_code == 200 and (r.json()["width"], r.json()["height"]) == (60, 40)
        P, Q = hb.data.example_cages()
        r = c.post("/api/warp", json={"source": P.tolist(), "target": Q.tolist()})
        from PIL import Image
        assert np.array_equal(np.asarray(Image.open(io.BytesIO(r.content))), hb.warp_image(img, P, Q))


@pytest.mark.parametrize("body, match", [("not json", "JSON"), ("[1, 2]", "JSON object"),
                                         (json.dumps({"source": [[0, 0]] * 3}), "target")])
def test_warp_refuses_bad_requests(client, body, match):
    r = client.post("/api/warp", content=body)
    assert r.status_code == 400 and match in r.json()["error"]


def test_websocket_protocol(client):
    P, Q = hb.data.example_cages()
    with client.websocket_connect("/ws") as ws:
        ws.send_text(json.dumps({"op": "deform", "id": 7, "source": P.tolist(), "target": Q.tolist()}))
        h, a = pr.decode_frame(ws.receive_bytes())
        assert h["id"] == 7 and set(a) == {"uv", "index", "pos"}
        bad = Q[[0, 2, 1, 3, 4, 5, 6, 7]]
        ws.send_text(json.dumps({"op": "deform", "id": 8, "source": P.tolist(), "target": bad.tolist()}))
        e = ws.receive_json()
        assert e["op"] == "error" and e["id"] == 8 and "self-intersecting" in e["message"]
        ws.send_text("{not json")
        assert ws.receive_json()["op"] == "error"
        ws.send_text(json.dumps({"op": "nope", "id": 9}))
        assert "op" in ws.receive_json()["message"]
        ws.send_text(json.dumps({"op": "probe", "id": 10, "polygon": P.tolist(), "point": [0, 0]}))
        out = ws.receive_json()
        assert np.allclose(out["values"]["mean_value"], hb.barycentric_coordinates(np.zeros((1, 2)), P)[0])
        ws.send_text(json.dumps({"op": "deform", "id": 11, "source": P.tolist(), "target": Q.tolist()}))
        h, a = pr.decode_frame(ws.receive_bytes())                # the session still works
        assert set(a) == {"pos"}


def _cli(*args, env_extra=None):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), PYTHONUNBUFFERED="1", **(env_extra or {}))
    return subprocess.Popen([sys.executable, "-m", "hyperbary", "studio", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


def _url(proc, timeout=60):
    deadline = time.monotonic() + timeout
    line = proc.stdout.readline()
    assert time.monotonic() < deadline and line.startswith("hyperbary studio at http://"), line
    return line.split(" at ", 1)[1].split()[0]


@pytest.mark.parametrize("host", ["127.0.0.1", "0.0.0.0"])
def test_command_serves_and_stops_on_ctrl_c(tmp_path, host):
    import httpx

    img = tmp_path / "pic.png"
    img.write_bytes(png(np.full((30, 20, 3), 90, np.uint8)))
    proc = _cli(str(img), "--no-browser", "--port", "0", "--host", host)
    try:
        url = _url(proc)
        assert url.startswith("http://127.0.0.1:") and url.endswith("/#deform")
        base = url.rsplit("/", 1)[0]
        for _ in range(100):
            try:
                r = httpx.get(base + "/api/info", timeout=5)
                break
            except httpx.ConnectError:
                time.sleep(0.1)
        assert r.json()["image"]["width"] == 20
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "studio stopped" in out
    assert ("warning: binding 0.0.0.0" in err) == (host == "0.0.0.0")
    assert not list(tmp_path.iterdir())[1:]                   # nothing written beside the input


def test_command_refuses_bad_input(tmp_path):
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"garbage")
    proc = _cli(str(bad), "--no-browser", "--port", "0")
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and "Traceback" not in err and "bad.png" in err
    assert len(err.strip().splitlines()) == 1
