"""Shared test fixtures.  The small meshes the suite needs are in tests/data;
the larger ones are read from ../shared/data (beside the project's root), and
the tests that need them skip when it is absent."""

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"
MESHES = SHARED_DATA / "meshes"
TEST_DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture
def rng():
    return np.random.default_rng(20221)


@pytest.fixture(scope="session")
def data_dir():
    """The small meshes in tests/data (part of the project)."""
    return TEST_DATA


@pytest.fixture(scope="session")
def meshes_dir():
    if not MESHES.is_dir():
        pytest.skip(f"needs the project's shared meshes in {MESHES} (not part of a clone)")
    return MESHES


@pytest.fixture(params=["numpy", "numba"])
def backend(request):
    """Run a deformation test on the NumPy path and on the compiled one."""
    import hyperbary as hb
    from hyperbary._backends import deform_kernels

    if request.param == "numba":
        pytest.importorskip("numba")
        if deform_kernels.compiled() is None:
            pytest.skip("numba disabled (HYPERBARY_BACKEND=numpy)")
    with hb.use_backend(request.param):
        yield request.param


# ---------------------------------------------------------------- compiling ahead, on the idle core
#
# The suite meets ~90 compiled kernels of the small-polygon and windowed paths (one per n,
# family and model; 4-12 s each to compile on this project's 2-core CI machine) while it runs
# on one core most of the time.  On a full run a second process compiles them into numba's
# on-disk cache, so that the suite's own first call loads them instead (the same code: what
# any user's second process does): the triangles' first (the suite meets them first), then
# test_small_polygon.py's from the last the suite meets to the first, since the suite
# compiles those it reaches before they are cached: the two processes compile from either
# end and meet in the middle, each kernel compiled once (in the order the suite meets them,
# the suite caught up with the second process and waited on it, one core compiling), then
# the rest.  It stops before the studio's browser tests (their frame rate wants both cores)
# and with the session.

_WARM_SCRIPT = r"""
import json, sys
import numpy as np, hyperbary as hb
t = np.linspace(0, 2 * np.pi, 64, endpoint=False)
X = 0.05 * np.c_[np.cos(t), np.sin(t)]
def on_sphere(A):
    S = np.c_[A, np.ones(len(A))]
    return S / np.linalg.norm(S, axis=1)[:, None]
for n, model, kind in json.loads(sys.argv[1]):
    a = 2 * np.pi * np.arange(n) / n
    P, Y = 0.5 * np.c_[np.cos(a), np.sin(a)], X
    if model == "sphere":
        P, Y = on_sphere(P), on_sphere(Y)
    elif model in ("hyperboloid", "klein"):
        P, Y = hb.convert(P, "poincare", model), hb.convert(Y, "poincare", model)
    hb.barycentric_coordinates(Y, P, kind, model)
"""

#: Kernels the suite meets beyond those test_small_polygon.py names: the triangles' (one per
#: model) and the heptagons of test_coordinates and the fuzz tests (every family and model).
_MODELS = ("poincare", "hyperboloid", "klein", "euclidean", "sphere")
_WARM_EXTRA = ([(3, model, "mean_value") for model in _MODELS]
               + [(7, model, kind) for model in _MODELS for kind in ("mean_value", "wachspress", "discrete_harmonic")])
_warmer = None


def _kernel_plan(items):
    """The compiled kernels the collected tests of test_small_polygon.py name in their ``n,
    model, kind`` parameters and ``_WARM_EXTRA``, each once, as ``(n, model, kind)`` (a
    triangle's kernel is one per model, the windowed path's one per family and model for
    every n > 8): the triangles', then test_small_polygon.py's from the last the suite
    meets to the first, then the others."""
    from hyperbary._tolerances import SMALL_POLYGON_MAX_VERTICES as K

    named, seen = [], set()
    for item in items:
        p = getattr(getattr(item, "callspec", None), "params", {})
        if item.path.name == "test_small_polygon.py" and {"n", "model", "kind"} <= p.keys():
            named.append((p["n"], p["model"], p["kind"]))

    def once(kernels):
        out = []
        for n, model, kind in kernels:
            key = (model,) if n == 3 else (n, model, kind) if n <= K else ("windowed", model, kind)
            if key not in seen:
                seen.add(key)
                out.append((n, model, kind))
        return out

    triangles = once(k for k in named + _WARM_EXTRA if k[0] == 3)
    return triangles + once(named)[::-1] + once(_WARM_EXTRA)


def pytest_collection_finish(session):
    """Start the compiling process on a full run (not for a few chosen tests)."""
    global _warmer
    import importlib.util
    import json
    import os
    import subprocess
    import sys

    if (len(session.items) < 1000 or os.environ.get("HYPERBARY_BACKEND") == "numpy"
            or importlib.util.find_spec("numba") is None):
        return
    plan = json.dumps(_kernel_plan(session.items))
    _warmer = subprocess.Popen([sys.executable, "-c", _WARM_SCRIPT, plan], stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL, env=dict(os.environ, PYTHONPATH=os.pathsep.join(
                                   [str(ROOT / "src")] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep)
                                                          if p])))


def _stop_warmer():
    global _warmer
    if _warmer is not None:
        _warmer.kill()
        _warmer.wait()
        _warmer = None


def pytest_runtest_setup(item):
    if _warmer is not None and "studio" in item.path.parts:
        _stop_warmer()


def pytest_sessionfinish(session, exitstatus):
    _stop_warmer()
