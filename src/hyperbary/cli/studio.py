"""``hyperbary studio``: serve the studio (the hyperbolic plane live in the browser) on this machine."""

from __future__ import annotations

import socket

import click

from ._common import CliError


@click.command()
@click.argument("image", required=False, type=click.Path(dir_okay=False))
@click.option("--port", type=click.IntRange(0, 65535), default=8765, show_default=True,
              help="Port to listen on (0: any free port).")
@click.option("--host", default="127.0.0.1", show_default=True,
              help="Address to bind; anything but localhost makes the studio reachable from other machines.")
@click.option("--no-browser", is_flag=True, help="Do not open a browser; only print the URL.")
def studio(image, port, host, no_browser):
    """Serve the studio: drag a cage and watch the image deform, pan a {p,q} tiling, read coordinates.

    IMAGE (optional) is the picture of the #deform view (PNG, JPEG, TIFF or
    .npy; at most 4096 pixels a side); the built-in checkerboard otherwise.
    Stops on Ctrl-C.  Needs the [studio] extra.
    """
    from .._optional import MissingDependency, require
    from ..io.images import read_image

    try:
        require("starlette", "studio", "hyperbary studio")
        uvicorn = require("uvicorn", "studio", "hyperbary studio")
        from ..studio import create_app, protocol, uvicorn_config
    except MissingDependency as e:
        raise CliError(str(e)) from None
    arr = None
    if image is not None:
        arr = read_image(image, mmap=False)
        if max(arr.shape[:2]) > protocol.MAX_IMAGE_SIDE:
            raise CliError(f"IMAGE: {arr.shape[1]} x {arr.shape[0]} pixels; the studio takes at most "
                           f"{protocol.MAX_IMAGE_SIDE} pixels a side")
    if host not in ("127.0.0.1", "localhost", "::1"):
        click.echo(f"warning: binding {host}: anyone who can reach this machine can use the studio "
                   "(it has no login)", err=True)
    sock = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as e:
        raise CliError(f"--port: cannot listen on {host}:{port} ({e.strerror})") from None
    port = sock.getsockname()[1]
    try:
        app = create_app(arr)
    except ValueError as e:
        raise CliError(f"IMAGE: {e}") from None
    shown = "127.0.0.1" if host in ("0.0.0.0", "::") else host
    url = f"http://{'[' + shown + ']' if ':' in shown else shown}:{port}/#deform"
    click.echo(f"hyperbary studio at {url} (Ctrl-C stops it)")
    server = uvicorn.Server(uvicorn_config(app))
    if not no_browser:
        import threading
        import webbrowser
        threading.Timer(0.5, webbrowser.open, args=(url,)).start()
    try:
        server.run(sockets=[sock])
    except KeyboardInterrupt:
        pass
    finally:
        sock.close()
    click.echo("studio stopped")
