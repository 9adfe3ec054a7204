"""The studio in a real browser (headless Chromium driven by Playwright): drag, frame rate, export, errors.

Screenshots of each view go to ``$HYPERBARY_SCREENSHOTS`` (default
``/tmp/studio-shots``) for a person to look at.
"""

import base64
import io
import time

import numpy as np
import pytest

import hyperbary as hb

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def png_array(data_url):
    from PIL import Image

    head, b64 = data_url.split(",", 1)
    assert head == "data:image/png;base64", head
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(b64))))


def test_views_draw_and_screenshots(studio_page):
    for view in ("deform", "tiling", "coords"):
        s = studio_page.open(view)
        assert s.eval("studio.state().view") == view
        s.shot(view)
