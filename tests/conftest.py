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
