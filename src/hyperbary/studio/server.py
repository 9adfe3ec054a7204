"""The studio's web server: a Starlette app (routes and the WebSocket of live updates) served by uvicorn.

Routes
------
``GET /``                  the page (``static/index.html``); ``/static/*`` its script and style
``GET /api/info``          the image's size, the built-in cages, the choices of the controls
``GET /api/image.png``     the current image as an 8-bit RGBA PNG (the page's texture)
``POST /api/image``        replace the image: the body is an image file (at most 8 MB, 4096 pixels a side)
``POST /api/warp``         ``{"source", "target", "kind", "model"}`` -> the exact warp as PNG (header
                           ``X-Hyperbary-Warning``: pixels that could not be inverted, if any)
``WS /ws``                 JSON requests ``{"op": "deform" | "coords" | "probe" | "tiling", "id", ...}``;
                           answers are binary frames (:mod:`.protocol`) or JSON ``{"op": "error", "id",
                           "message"}``

Errors of a request are JSON ``{"error": message}`` with a 4xx status; the
server writes no file.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import threading
from pathlib import Path

import numpy as np

from .._optional import require
from ..data import checkerboard_image, example_cages
from . import protocol
from .protocol import StudioError

__all__ = ["create_app", "StudioState", "STATIC_DIR", "warm_up"]

STATIC_DIR = Path(__file__).with_name("static")


class StudioState:
    """What the server holds: the current image (one per server: the studio is a single-user local app)."""

    def __init__(self, image=None):
        self.lock = threading.Lock()
        self.set_image(checkerboard_image(512) if image is None else image)

    def set_image(self, image):
        png = protocol.display_png(image)
        with self.lock:
            self.image, self.png = image, png
            self.version = getattr(self, "version", 0) + 1


def warm_up():
    """Compile the numba kernels of the forward map and the warp once (a background thread), so the first
    drag and the first export do not wait for the compiler."""
    P, Q = example_cages()
    for kind in protocol.KINDS:
        for model in protocol.MODELS:
            f = protocol.deformation({"source": P.tolist(), "target": Q.tolist(), "kind": kind, "model": model})
            f(np.zeros((4, 2)))
    protocol.warp_png(checkerboard_image(16), {"source": P.tolist(), "target": Q.tolist()})


def create_app(image=None, warm=True):
    """The studio's ASGI app showing ``image`` (an array; the built-in picture by default).

    Needs the ``[studio]`` extra (starlette; uvicorn to serve it).
    """
    need = "hyperbary studio"
    starlette_apps = require("starlette.applications", "studio", need)
    responses = require("starlette.responses", "studio", need)
    routing = require("starlette.routing", "studio", need)
    staticfiles = require("starlette.staticfiles", "studio", need)
    websockets = require("starlette.websockets", "studio", need)
    concurrency = require("starlette.concurrency", "studio", need)
    JSONResponse, Response = responses.JSONResponse, responses.Response
    run = concurrency.run_in_threadpool

    if image is not None:
        protocol.check_image_layout(np.asarray(image))
    state = StudioState(image)

    def error(message, status=400):
        return JSONResponse({"error": message}, status_code=status)

    async def index(request):
        return responses.FileResponse(STATIC_DIR / "index.html", headers={"Cache-Control": "no-cache"})

    async def info(request):
        P, Q = example_cages()
        H, W = state.image.shape[:2]
        from ..morph import MORPH_METHODS
        return JSONResponse({"image": {"width": W, "height": H, "version": state.version},
                             "source": P.tolist(), "target": Q.tolist(), "kinds": list(protocol.KINDS),
                             "models": list(protocol.MODELS), "methods": list(MORPH_METHODS),
                             "limits": {"upload_bytes": protocol.MAX_UPLOAD_BYTES,
                                        "image_side": protocol.MAX_IMAGE_SIDE,
                                        "cage_vertices": protocol.MAX_CAGE_VERTICES}})

    async def image_png(request):
        return Response(state.png, media_type="image/png", headers={"Cache-Control": "no-store"})

    async def upload(request):
        size = request.headers.get("content-length")
        if size is not None and (not size.isdigit() or int(size) > protocol.MAX_UPLOAD_BYTES):
            return error(f"image: the file is larger than {protocol.MAX_UPLOAD_BYTES} bytes", 413)
        body = bytearray()
        async for chunk in request.stream():          # counted as it comes, whatever the header said
            body += chunk
            if len(body) > protocol.MAX_UPLOAD_BYTES:
                return error(f"image: the file is larger than {protocol.MAX_UPLOAD_BYTES} bytes", 413)
        try:
            arr = await run(protocol.decode_image, bytes(body))
            await run(state.set_image, arr)
        except StudioError as e:
            return error(str(e))
        H, W = arr.shape[:2]
        return JSONResponse({"width": W, "height": H, "version": state.version})

    async def read_json(request):
        try:
            msg = json.loads(await request.body())
        except ValueError:
            raise StudioError("the request body must be JSON") from None
        if not isinstance(msg, dict):
            raise StudioError("the request body must be a JSON object")
        return msg

    async def warp(request):
        try:
            msg = await read_json(request)
            png, warning = await run(protocol.warp_png, state.image, msg)
        except StudioError as e:
            return error(str(e))
        headers = {"Content-Disposition": 'attachment; filename="warp.png"'}
        if warning:
            headers["X-Hyperbary-Warning"] = warning
        return Response(png, media_type="image/png", headers=headers)

    handlers = {"coords": protocol.coordinate_field, "probe": protocol.probe, "tiling": protocol.tiling_frames}

    async def ws(socket):
        await socket.accept()
        session = protocol.DeformSession()
        try:
            while True:
                text = await socket.receive_text()
                try:
                    msg = json.loads(text)
                    if not isinstance(msg, dict):
                        raise ValueError
                except ValueError:
                    await socket.send_text(json.dumps({"op": "error", "id": None, "message": "requests are JSON objects"}))
                    continue
                op = msg.get("op")
                try:
                    if op == "deform":
                        out = await run(session.frame, msg)
                    elif op in handlers:
                        out = await run(handlers[op], msg)
                    else:
                        raise StudioError(f"op: expected one of deform, {', '.join(handlers)}; got {op!r}")
                except StudioError as e:
                    await socket.send_text(json.dumps({"op": "error", "request": op, "id": msg.get("id"),
                                                       "message": str(e)}))
                    continue
                if isinstance(out, bytes):
                    await socket.send_bytes(out)
                else:
                    await socket.send_text(json.dumps(out))
        except websockets.WebSocketDisconnect:
            pass

    routes = [routing.Route("/", index), routing.Route("/api/info", info),
              routing.Route("/api/image.png", image_png), routing.Route("/api/image", upload, methods=["POST"]),
              routing.Route("/api/warp", warp, methods=["POST"]), routing.WebSocketRoute("/ws", ws),
              routing.Mount("/static", staticfiles.StaticFiles(directory=STATIC_DIR), name="static")]

    @contextlib.asynccontextmanager
    async def lifespan(app):
        if warm:
            asyncio.get_running_loop().run_in_executor(None, warm_up)
        yield

    app = starlette_apps.Starlette(routes=routes, lifespan=lifespan)
    app.state.studio = state
    return app
