"""Point sets, polygons, cages and curves: one reader and one writer for
``.npy``, ``.csv`` (with or without a header line) and ``.json`` files.

A JSON file holds a list of points, or an object ``{"points": [...], ...}``
whose other entries (``"model"``, ``"units"``, ...) come back as metadata.
Every error names the file and what was expected.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .._validate import as_float_array, as_model_points, check_choice
from ..models import convert
from .atomic import atomic_output

__all__ = ["POINT_SUFFIXES", "CURVE_MODELS", "read_points", "write_points", "read_curve", "write_curve"]

#: File types of :func:`read_points` and :func:`write_points`.
POINT_SUFFIXES = (".npy", ".csv", ".json")

#: Models a curve file may be written in.
CURVE_MODELS = ("poincare", "hyperboloid")


def _suffix(path, name):
    suffix = Path(path).suffix.lower()
    if suffix not in POINT_SUFFIXES:
        raise ValueError(f"{name} {path}: unsupported file type {suffix!r}; expected one of "
                         f"{', '.join(POINT_SUFFIXES)}")
    return suffix


def _read_csv(path):
    """Rows of numbers; a first line that is not numbers (``x,y``) is a header."""
    lines = [ln.split("#", 1)[0].strip() for ln in Path(path).read_text().splitlines()]
    lines = [ln for ln in lines if ln]
    if lines:
        try:
            [float(v) for v in lines[0].split(",")]
        except ValueError:
            lines = lines[1:]
    if not lines:
        return np.zeros((0, 0))
    return np.loadtxt(lines, delimiter=",", ndmin=2)


def read_points(path, name="points"):
    """Read an array of points from ``.npy``, ``.csv`` or ``.json``.

    Parameters
    ----------
    path : str or path-like
    name : str
        What the file is, for the messages (e.g. ``"POLYGON"``, ``"--source"``).

    Returns
    -------
    points : ndarray, float64
    meta : dict
        The other entries of a JSON object (``{}`` otherwise).

    Examples
    --------
    >>> import os, tempfile
    >>> f = os.path.join(tempfile.mkdtemp(), "p.csv")
    >>> _ = open(f, "w").write("x,y\\n0.1,0.2\\n0.3,0.4\\n")
    >>> read_points(f)[0].tolist()
    [[0.1, 0.2], [0.3, 0.4]]
    """
    suffix = _suffix(path, name)
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{name} {path}: no such file")
    meta = {}
    try:
        if suffix == ".npy":
            arr = np.load(path, allow_pickle=False)
        elif suffix == ".csv":
            arr = _read_csv(path)
        else:
            data = json.loads(path.read_text(encoding="utf-8"))
            if isinstance(data, dict):
                if "points" not in data:
                    raise ValueError(f"{name} {path}: a JSON object needs a 'points' entry")
                meta = {k: v for k, v in data.items() if k != "points"}
                data = data["points"]
            arr = np.asarray(data, dtype=np.float64)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{name} {path}: cannot read it (not valid JSON: {exc.msg} at line {exc.lineno})") from None
    except UnicodeDecodeError:
        raise ValueError(f"{name} {path}: cannot read it (not a text file; {suffix} files are text)") from None
    except (ValueError, OSError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if msg.startswith(f"{name} {path}"):
            raise
        raise ValueError(f"{name} {path}: cannot read it ({msg})") from None
    if not np.issubdtype(arr.dtype, np.number) or np.iscomplexobj(arr):
        raise ValueError(f"{name} {path}: expected real numbers; got dtype {arr.dtype}")
    return arr.astype(np.float64, copy=False), meta


def write_points(path, arr, key="points", **meta):
    """Write ``arr`` in the format of ``path``'s suffix; JSON keeps ``meta`` and writes NaN as null.

    ``key`` names the array's entry of a JSON object (``"values"`` for coordinates).

    Examples
    --------
    >>> import os, tempfile
    >>> f = write_points(os.path.join(tempfile.mkdtemp(), "c.json"), np.eye(2), model="poincare")
    >>> read_points(f)[1]["model"]
    'poincare'
    """
    suffix = _suffix(path, "output")
    path = Path(path)
    arr = np.asarray(arr)
    if suffix == ".json":
        payload = json.dumps(dict(meta, shape=list(arr.shape), **{key: np.where(np.isnan(arr), None, arr).tolist()}))
    with atomic_output(path) as tmp:        # never a half-written file
        if suffix == ".npy":
            with open(tmp, "wb") as fh:        # np.save(path) would append .npy to other names
                np.save(fh, arr)
        elif suffix == ".csv":
            np.savetxt(tmp, np.atleast_2d(arr).reshape(-1, arr.shape[-1]), delimiter=",", fmt="%.17g")
        else:
            tmp.write_text(payload)
    return path


def read_curve(path, model=None):
    """Read a curve: a file of :func:`read_points` whose points are in ``"poincare"``
    (default) or ``"hyperboloid"`` coordinates (a JSON object may say which in ``"model"``).

    Parameters
    ----------
    path : str or Path
    model : {"poincare", "hyperboloid"}, optional
        Convert to this model (default: the file's).

    Returns
    -------
    points : ndarray, shape (n, d)
    model : str

    Examples
    --------
    >>> import tempfile, os
    >>> from hyperbary.data import star_curve
    >>> f = os.path.join(tempfile.mkdtemp(), "c.json")
    >>> write_curve(f, star_curve(12))
    >>> pts, m = read_curve(f, model="hyperboloid")
    >>> pts.shape, m
    ((12, 3), 'hyperboloid')
    """
    pts, meta = read_points(path, "curve")
    src = meta.get("model")
    if src is None:
        src = "hyperboloid" if pts.ndim == 2 and pts.shape[1] == 3 else "poincare"
    if src not in CURVE_MODELS:
        raise ValueError(f"curve {path}: model must be one of {', '.join(map(repr, CURVE_MODELS))}; got {src!r}")
    d = 2 if src == "poincare" else 3
    pts = as_float_array(pts, f"curve {path}", last_dim=d, ndim=2)
    if len(pts) < 3:
        raise ValueError(f"curve {path} must have at least 3 points; got shape {pts.shape}")
    as_model_points(pts, f"curve {path}", src)
    if model is None:
        return pts, src
    check_choice(model, "model", CURVE_MODELS)
    return convert(pts, src, model), model


def write_curve(path, curve, model="poincare"):
    """Write a curve as JSON ``{"model": ..., "points": [[...], ...]}`` (see :func:`read_curve`).

    Examples
    --------
    >>> import tempfile, os
    >>> from hyperbary.data import star_curve
    >>> write_curve(os.path.join(tempfile.mkdtemp(), "c.json"), star_curve(8))
    """
    check_choice(model, "model", CURVE_MODELS)
    d = 2 if model == "poincare" else 3
    pts = as_float_array(curve, "curve", last_dim=d, ndim=2)
    as_model_points(pts, "curve", model)
    text = json.dumps({"model": model, "points": pts.tolist()})
    with atomic_output(path) as tmp:
        tmp.write_text(text)
