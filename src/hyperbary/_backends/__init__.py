"""Backends: where the arithmetic runs.

One switch chooses the CPU backend of every compiled path (coordinates,
deformation, warp): :func:`set_backend` / :func:`use_backend`, or the
``HYPERBARY_BACKEND`` environment variable read at import (``auto``, ``numpy``,
``numba``; ``auto`` takes numba when it imports; the older
``HYPERBARY_DISABLE_NUMBA=1`` means ``numpy``).  numba is imported on the
first compiled call, never by ``import hyperbary``.  Arrays of other array-API
libraries (PyTorch, CuPy, JAX, ...) and dask arrays are dispatched by their
type, whatever the switch says.

* :mod:`.formulas`: the formulas, once, for any array namespace (NumPy included);
* :mod:`.kernels`: their scalar statement, compiled by numba;
* :mod:`.xp`: dispatch of arrays of other libraries (and dask) onto the formulas.

The integer codes of the coordinate families and models, shared by every
compiled kernel, are defined here once.
"""

from __future__ import annotations

import os
from contextlib import contextmanager

__all__ = ["BACKENDS", "KIND_CODE", "MODEL_CODE", "get_backend", "set_backend", "use_backend",
           "numba_module"]

#: The values of :func:`set_backend` and ``HYPERBARY_BACKEND``.
BACKENDS = ("auto", "numpy", "numba")

#: Integer codes of the coordinate families and models in the compiled kernels.
KIND_CODE = {"mean_value": 0, "wachspress": 1, "discrete_harmonic": 2}
MODEL_CODE = {"euclidean": 0, "hyperboloid": 1, "poincare": 2, "klein": 3}
MODEL_CODE["sphere"] = 4            # curvature +1: unit vectors of R^3


def _initial_choice():
    if os.environ.get("HYPERBARY_DISABLE_NUMBA", "") not in ("", "0"):   # the older switch, kept working
        return "numpy"
    name = os.environ.get("HYPERBARY_BACKEND", "auto").strip().lower() or "auto"
    if name not in BACKENDS:
        raise ValueError(f"HYPERBARY_BACKEND must be one of {', '.join(BACKENDS)}; got {name!r}")
    return name


_choice = _initial_choice()
_numba = None          # the numba module once imported, False when it cannot be


def _choice_allows_numba():
    """Whether numba may be imported at all (not when NumPy was chosen from the environment)."""
    return _choice != "numpy"


def numba_module():
    """The numba module, or None when it is not installed (imported on first use)."""
    global _numba
    if _numba is None:
        try:
            import numba
        except ImportError:  # the [fast] extra is optional
            numba = False
        _numba = numba
    return _numba or None


def set_backend(name):
    """Choose the CPU backend of the compiled paths: ``"auto"``, ``"numpy"`` or ``"numba"``.

    ``"numba"`` raises ``ImportError`` naming the ``[fast]`` extra when numba is
    not installed; ``"auto"`` uses numba when it imports, NumPy otherwise.

    Examples
    --------
    >>> import hyperbary as hb
    >>> hb.set_backend("numpy"); hb.get_backend()
    'numpy'
    >>> hb.set_backend("auto")
    """
    global _choice
    if not isinstance(name, str) or name.lower() not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(map(repr, BACKENDS))}; got {name!r}")
    name = name.lower()
    if name == "numba" and numba_module() is None:
        raise ImportError("the numba backend needs numba: pip install 'hyperbary[fast]'")
    _choice = name


def get_backend():
    """The backend in use now: ``"numba"`` or ``"numpy"``."""
    if _choice == "numpy":
        return "numpy"
    if numba_module() is None:
        if _choice == "numba":
            raise ImportError("the numba backend needs numba: pip install 'hyperbary[fast]'")
        return "numpy"
    return "numba"


@contextmanager
def use_backend(name):
    """Context manager: run a block with another backend, then restore the previous choice."""
    global _choice
    before = _choice
    set_backend(name)
    try:
        yield
    finally:
        _choice = before
