"""``hyperbary studio``: the hyperbolic plane live in the browser (needs the ``[studio]`` extra).

:func:`create_app` builds the ASGI app; :func:`serve` runs it with uvicorn.
The page (``static/``, no build step, nothing fetched from elsewhere) has
three views chosen by the URL hash: ``#deform`` (drag a cage, the image
follows), ``#tiling`` (a {p,q} tiling with its motif, panned by Möbius
translations) and ``#coords`` (the coordinate fields of a polygon).  The
protocol between the page and the server is :mod:`hyperbary.studio.protocol`.
"""

from __future__ import annotations

from .protocol import StudioError
from .server import STATIC_DIR, create_app

__all__ = ["create_app", "serve", "uvicorn_config", "StudioError", "STATIC_DIR"]


def uvicorn_config(app, **kw):
    """uvicorn's Config for the studio: WebSockets through the ``websockets`` library (sans-I/O where this
    uvicorn has it: the older implementation is deprecated)."""
    import importlib.util

    from .._optional import require

    uvicorn = require("uvicorn", "studio", "hyperbary studio")
    sansio = importlib.util.find_spec("uvicorn.protocols.websockets.websockets_sansio_impl") is not None
    kw.setdefault("log_level", "warning")
    return uvicorn.Config(app, ws="websockets-sansio" if sansio else "websockets", **kw)


def serve(app, host="127.0.0.1", port=8765, log_level="warning"):
    """Serve ``app`` with uvicorn until Ctrl-C (or the server's ``should_exit``); returns the Server."""
    from .._optional import require

    uvicorn = require("uvicorn", "studio", "hyperbary studio")
    server = uvicorn.Server(uvicorn_config(app, host=host, port=port, log_level=log_level))
    server.run()
    return server
