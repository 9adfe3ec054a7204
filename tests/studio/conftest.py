"""Fixtures of the studio's tests: a live server on a free port, and headless Chromium through Playwright.

The browser tests skip, with the reason, where starlette/uvicorn, Playwright
or a Chromium binary is missing, except under CI (``CI=true``), where a
missing browser is a failure.
"""

import os
import shutil
import socket
import threading
import time
from pathlib import Path

import pytest

CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")
SHOTS = Path(os.environ.get("HYPERBARY_SCREENSHOTS", "/tmp/studio-shots"))
#: WebGL on SwiftShader (no GPU here); the page composited in software, cheaper than through SwiftShader.
CHROMIUM_ARGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
                 "--disable-gpu-compositing", "--disable-accelerated-2d-canvas"]
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def _missing(reason):
    if CI:
        pytest.fail(f"CI=true and {reason}", pytrace=False)
    pytest.skip(reason)


def chromium_path():
    env = os.environ.get("HYPERBARY_CHROMIUM")
    if env:
        return env if Path(env).is_file() else None
    for name in CHROMIUM_NAMES:
        found = shutil.which(name)
        if found:
            return found
    return None


@pytest.fixture(scope="session")
def studio_server():
    """``(base_url, app)`` of a studio served by uvicorn in a thread; stopped after the session."""
    pytest.importorskip("starlette", reason="the studio needs the [studio] extra (starlette)")
    uvicorn = pytest.importorskip("uvicorn", reason="the studio needs the [studio] extra (uvicorn)")
    from hyperbary.studio import create_app, uvicorn_config
    from hyperbary.studio.server import warm_up

    warm_up()                                   # numba compiled before any timing
    app = create_app(warm=False)
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn_config(app))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            raise RuntimeError("the studio server did not start")
        time.sleep(0.05)
    yield f"http://127.0.0.1:{port}", app
    server.should_exit = True
    thread.join(timeout=10)
    sock.close()


@pytest.fixture(scope="session")
def browser():
    exe = chromium_path()
    if exe is None:
        _missing("no Chromium found (apt-get install chromium, or set HYPERBARY_CHROMIUM)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("Playwright is not installed (pip install playwright)")
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=exe, headless=True,
                               args=CHROMIUM_ARGS)
        yield b
        b.close()


class Page:
    """A page of the studio with its console errors collected."""

    def __init__(self, page, base):
        self.page, self.base, self.errors = page, base, []
        page.on("console", lambda m: self.errors.append(f"console.{m.type}: {m.text}") if m.type == "error" else None)
        page.on("pageerror", lambda e: self.errors.append(f"pageerror: {e}"))

    def open(self, view):
        self.page.goto(f"{self.base}/#{view}")
        self.page.wait_for_function("window.studio && window.studio.ready && window.studio.view === %r" % view,
                                    timeout=30000)
        return self

    def eval(self, js, arg=None):
        return self.page.evaluate(js, arg)

    def shot(self, name):
        SHOTS.mkdir(parents=True, exist_ok=True)
        self.page.screenshot(path=str(SHOTS / f"{name}.png"))


@pytest.fixture
def viewport():
    return {"width": 1280, "height": 800}


@pytest.fixture
def open_page(browser, studio_server):
    """A function ``(view) -> Page`` in a context of its own (closed after the test); errors not asserted."""
    contexts = []

    def make(view):
        ctx = browser.new_context(viewport={"width": 1280, "height": 800})
        contexts.append(ctx)
        return Page(ctx.new_page(), studio_server[0]).open(view)

    yield make
    for ctx in contexts:
        ctx.close()


@pytest.fixture
def studio_page(browser, studio_server, viewport):
    ctx = browser.new_context(viewport=viewport)
    page = Page(ctx.new_page(), studio_server[0])
    yield page
    ctx.close()
    assert not page.errors, page.errors
