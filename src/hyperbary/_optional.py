"""Optional dependencies: imported where used, with one line naming the extra when missing."""

from __future__ import annotations

import importlib

__all__ = ["require", "MissingDependency"]

#: Distribution names where they differ from the module's, for the message.
_PACKAGE = {"imageio_ffmpeg": "imageio-ffmpeg", "array_api_compat": "array-api-compat", "sklearn": "scikit-learn"}


class MissingDependency(ImportError):
    """An optional dependency is not installed; the message says which extra brings it."""


def require(module, extra, purpose=None):
    """Import ``module`` or raise :class:`MissingDependency` naming ``pip install 'hyperbary[extra]'``.

    Parameters
    ----------
    module : str
        Module to import, e.g. ``"dask.distributed"``.
    extra : str
        The extra of ``pyproject.toml`` that installs it.
    purpose : str, optional
        What needs it, for the message.

    Examples
    --------
    >>> require("numpy", "core").__name__
    'numpy'
    >>> require("no_such_module_xyz", "fast", purpose="compiled kernels")
    Traceback (most recent call last):
    ...
    hyperbary._optional.MissingDependency: compiled kernels needs no_such_module_xyz: pip install 'hyperbary[fast]'
    """
    try:
        return importlib.import_module(module)
    except ImportError:
        top = module.split(".")[0]
        what = purpose or module
        raise MissingDependency(f"{what} needs {_PACKAGE.get(top, top)}: pip install 'hyperbary[{extra}]'") from None
