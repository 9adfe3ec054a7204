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
# Of a full run's ~16 minutes on this project's 2-core CI machine, ~12 were numba compiling
# (~200 kernels, 830 s of CPU: the small-polygon path's, one per n, family and model, 4-9 s
# each, the windowed path's 10-13 s, the triangles' 3-9 s), on the one core the suite runs
# on; from a warm cache the suite takes 4 minutes.  On a full run a second process compiles
# the kernels into numba's on-disk cache, so that the suite's own first call loads them
# instead (the same code: what any user's second process does), from the last the suite
# meets to the first, while the suite compiles those it reaches before they are cached: the
# two processes compile from either end and meet in the middle, each kernel compiled once
# (in the order the suite meets them, the suite caught up with the second process and waited
# on it, one core compiling).  The order the suite meets them: ``_WARM_BEFORE``, then
# test_small_polygon.py's (from its parameters), then ``_WARM_AFTER``; a kernel missing
# from these lists is compiled by the suite, as it would be without them.  The second
# process stops before the studio's tests (the browser's frame rate wants both cores) and
# with the session.

_WARM_SCRIPT = r"""
import json, sys
import numpy as np, hyperbary as hb
t = np.linspace(0, 2 * np.pi, 64, endpoint=False)
X = 0.05 * np.c_[np.cos(t), np.sin(t)]
def on_sphere(A):
    S = np.c_[A, np.ones(len(A))]
    return S / np.linalg.norm(S, axis=1)[:, None]
def polygon(n, model, extra=()):
    a = 2 * np.pi * np.arange(n) / n
    P, Y = 0.5 * np.c_[np.cos(a), np.sin(a)], np.vstack([X, *extra])
    if model == "sphere":
        return on_sphere(P), on_sphere(Y)
    if model in ("hyperboloid", "klein"):
        return hb.convert(P, "poincare", model), hb.convert(Y, "poincare", model)
    return P, Y
for what, *args in json.loads(sys.argv[1]):
    if what == "polygon":
        n, model, kind = args
        hb.barycentric_coordinates(*polygon(n, model)[::-1], kind, model)
    elif what == "careful":                   # a vertex: a row for the polygon kernel's careful pass
        P, Y = polygon(4, "poincare", extra=[[0.5, 0.0]])
        hb.barycentric_coordinates(Y, P, "mean_value", "poincare")
    elif what == "triangle":
        method, model = args
        P, Y = polygon(3, model)
        hb.triangle_coordinates(Y, P, method, model)
    elif what == "warp":
        P = polygon(5, "poincare")[0]
        hb.warp_image(np.zeros((16, 16, 3), np.uint8), P, 0.9 * P)
"""

_MODELS = ("poincare", "hyperboloid", "klein", "euclidean", "sphere")
_KINDS = ("mean_value", "wachspress", "discrete_harmonic")


def _polygons(n, *pairs):
    return [("polygon", n, model, kind) for model, kind in pairs]


#: Kernels the suite meets before test_small_polygon.py, in that order: test_backends.py's
#: (the hexagon in every family and model, the careful pass), test_kernels.py's pentagons.
_WARM_BEFORE = (_polygons(3, *((model, "mean_value") for model in _MODELS))
                + _polygons(6, *((model, kind) for model in _MODELS for kind in _KINDS)) + [("careful",)]
                + _polygons(5, *(("poincare", kind) for kind in _KINDS)))
#: And after it, in the order met (the CLI, deform, fuzz, studio, surface and root tests').
_WARM_AFTER = (_polygons(5, ("sphere", "mean_value")) + _polygons(8, ("sphere", "discrete_harmonic")) + [("warp",)]
               + _polygons(5, ("hyperboloid", "wachspress"), ("hyperboloid", "discrete_harmonic"),
                           ("euclidean", "mean_value"), ("hyperboloid", "mean_value"), ("euclidean", "wachspress"))
               + _polygons(8, ("klein", "mean_value"), ("euclidean", "wachspress"))
               + _polygons(5, ("euclidean", "discrete_harmonic"))
               + [("triangle", "cramer", "poincare"), ("triangle", "sinh", "poincare")]
               + _polygons(8, ("hyperboloid", "wachspress"), ("hyperboloid", "discrete_harmonic"))
               + [("triangle", "sinh", "hyperboloid"), ("triangle", "cramer", "hyperboloid")]
               + _polygons(5, ("klein", "mean_value"), ("klein", "wachspress"), ("klein", "discrete_harmonic"),
                           ("sphere", "wachspress"), ("sphere", "discrete_harmonic"))
               + [("triangle", "area", "hyperboloid"), ("triangle", "area", "poincare"),
                  ("triangle", "cramer", "klein"), ("triangle", "sinh", "klein"), ("triangle", "area", "klein")])
_warmer = None


def _kernel_plan(items):
    """The compiled kernels of ``_WARM_BEFORE``, those the collected tests of
    test_small_polygon.py name in their ``n, model, kind`` parameters, and ``_WARM_AFTER``,
    each once (a triangle's polygon kernel is one per model, the windowed path's one per
    family and model for every n > 8), from the last the suite meets to the first."""
    from hyperbary._tolerances import SMALL_POLYGON_MAX_VERTICES as K

    named = []
    for item in items:
        p = getattr(getattr(item, "callspec", None), "params", {})
        if item.path.name == "test_small_polygon.py" and {"n", "model", "kind"} <= p.keys():
            named.append(("polygon", p["n"], p["model"], p["kind"]))

    def key(job):
        if job[0] != "polygon":
            return job
        _, n, model, kind = job
        return (model,) if n == 3 else (n, model, kind) if n <= K else ("windowed", model, kind)

    seen, plan = set(), []
    for job in _WARM_BEFORE + named + _WARM_AFTER:
        if key(job) not in seen:
            seen.add(key(job))
            plan.append(job)
    return plan[::-1]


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
