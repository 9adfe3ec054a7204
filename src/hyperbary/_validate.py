"""Shared argument checks.  Every check raises ValueError or TypeError naming
the argument and saying what was expected; none of them clips or repairs."""

from __future__ import annotations

import numbers

import numpy as np

from ._backends.formulas import one_minus_norm2
from ._tolerances import BLOCK_ROWS, HYPERBOLOID_TOL, SPHERE_TOL

__all__ = [
    "as_float_array",
    "check_model",
    "check_choice",
    "one_minus_norm2",
    "check_representable",
]

#: All model names, in the order of ``hyperbary.MODELS``.
ALL_MODELS = ("hyperboloid", "poincare", "klein", "halfplane", "euclidean")
HYPERBOLIC_MODELS = ALL_MODELS[:4]
DIM = {"hyperboloid": 3, "poincare": 2, "klein": 2, "halfplane": 2, "euclidean": 2}
#: The sphere (curvature +1): unit vectors of R^3.  Not in ALL_MODELS, whose
#: models are hyperbolic or planar (it has no conversion to them).
SPHERE_MODEL = "sphere"
DIM[SPHERE_MODEL] = 3


def check_choice(value, name, choices):
    """Return ``value`` if it is one of ``choices``, else raise ValueError."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}; got {value!r}")
    return value


def check_model(model, name="model", allowed=ALL_MODELS):
    return check_choice(model, name, allowed)


def as_float_array(x, name, last_dim=None, min_ndim=1, ndim=None, shape_desc=None, convert=True, finite=True):
    """Convert to a float64 array, checking dtype, shape and finiteness.

    With ``convert=False`` the array keeps its (real, numeric) dtype, for
    callers that convert block by block.
    """
    if isinstance(x, (str, bytes)) or x is None:
        raise TypeError(f"{name} must be an array of numbers; got {type(x).__name__}")
    try:
        a = np.asarray(x)
    except Exception as exc:  # ragged lists and the like
        raise ValueError(f"{name} must be a rectangular array of numbers ({exc})") from None
    if a.dtype == object or not (np.issubdtype(a.dtype, np.number) or a.dtype == bool):
        raise TypeError(f"{name} must be an array of real numbers; got dtype {a.dtype}")
    if np.iscomplexobj(a):
        raise TypeError(f"{name} must be real; got complex dtype {a.dtype}")
    if convert:
        a = a.astype(np.float64, copy=False)
    want = shape_desc or (f"(..., {last_dim})" if last_dim is not None else None)
    if ndim is not None and a.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimensions{' ' + want if want else ''}; got shape {a.shape}")
    if a.ndim < min_ndim:
        raise ValueError(f"{name} must have at least {min_ndim} dimension(s); got shape {a.shape}")
    if last_dim is not None and a.shape[-1] != last_dim:
        raise ValueError(f"{name} must have shape {want}; got shape {a.shape}")
    if finite:
        check_finite(a, name)
    return a


def check_finite(a, name, xp=np):
    """Raise if ``a`` has NaN or inf (blockwise for NumPy: no full-size temporary).

    ``xp``: the array namespace of ``a`` (NumPy by default)."""
    if xp is not np:
        if not bool(xp.all(xp.isfinite(a))):
            raise ValueError(f"{name} contains NaN or infinite values")
        return
    flat = a.reshape(-1, a.shape[-1]) if a.ndim else a.reshape(1, 1)
    for lo, hi in blocks(len(flat)):
        if not np.isfinite(flat[lo:hi]).all():
            raise ValueError(f"{name} contains NaN or infinite values")


def check_int(value, name, minimum=None):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer; got {type(value).__name__}")
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be >= {minimum}; got {value}")
    return int(value)


def check_real(value, name, lo=None, hi=None, lo_open=False, hi_open=False):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not np.isfinite(value):
        raise TypeError(f"{name} must be a finite real number; got {value!r}")
    if lo is not None and (value < lo or (lo_open and value == lo)):
        raise ValueError(f"{name} must be {'>' if lo_open else '>='} {lo}; got {value}")
    if hi is not None and (value > hi or (hi_open and value == hi)):
        raise ValueError(f"{name} must be {'<' if hi_open else '<='} {hi}; got {value}")
    return float(value)


def blocks(m, rows=BLOCK_ROWS):
    """``(lo, hi)`` bounds of consecutive row blocks of an array of ``m`` rows."""
    return [(lo, min(m, lo + rows)) for lo in range(0, m, rows)] or [(0, 0)]


def _domain_bad(a, model, xp=np):
    """Boolean mask (leading shape) of points outside ``model``'s domain, and the defects
    ``|<X, X> + 1|`` on the hyperboloid (None for the other models)."""
    # every test is written as "not (good)", so that NaN (from an overflow of a huge
    # coordinate, or given) counts as outside: NaN <= 0 is False
    if model in ("poincare", "klein"):
        return ~(one_minus_norm2(a, xp) > 0.0), None
    if model == "hyperboloid":
        x, y, z = a[..., 0], a[..., 1], a[..., 2]
        defect = xp.abs(x * x + y * y - z * z + 1.0)
        off = ~(defect <= HYPERBOLOID_TOL * (1.0 + z * z)) | ~(z > 0.0)
        return off, defect
    if model == "halfplane":
        return ~(a[..., 1] > 0.0), None
    if model == SPHERE_MODEL:
        x, y, z = a[..., 0], a[..., 1], a[..., 2]
        defect = xp.abs(x * x + y * y + z * z - 1.0)
        return ~(defect <= SPHERE_TOL), defect
    return xp.zeros(a.shape[:-1], dtype=xp.bool), None


def _count(mask, xp):
    return int(xp.sum(xp.astype(mask, xp.int64)))


def check_in_model(a, name, model, xp=np):
    """Check that the points ``a`` (..., d) lie in the domain of ``model``.

    NumPy arrays are checked in row blocks, so the temporaries stay bounded for
    any number of points; ``xp``, the namespace of ``a``, checks arrays of other
    array-API libraries on their device.  Either way the error is
    :func:`raise_outside_domain`'s.
    """
    if xp is not np:
        b, dft = _domain_bad(a, model, xp)
        bad = _count(b, xp)
        if bad:
            lower = _count(~(a[..., 2] > 0.0), xp) if model == "hyperboloid" else 0
            raise_outside_domain(name, model, bad, lower, None if dft is None else float(xp.max(dft)))
        return a
    flat = a.reshape(-1, a.shape[-1])
    bad, lower, defect = 0, 0, 0.0
    for lo, hi in blocks(len(flat)):
        with np.errstate(over="ignore", invalid="ignore"):       # huge inputs: inf/NaN, refused
            b, dft = _domain_bad(flat[lo:hi], model)
        bad += int(np.count_nonzero(b))
        if model == "hyperboloid":
            lower += int(np.count_nonzero(~(flat[lo:hi, 2] > 0.0)))
            defect = max(defect, float(np.nanmax(dft, initial=0.0)) if np.isfinite(dft).all() else np.inf)
        elif model == SPHERE_MODEL:
            defect = max(defect, float(np.nanmax(dft, initial=0.0)) if np.isfinite(dft).all() else np.inf)
    if bad:
        raise_outside_domain(name, model, bad, lower, defect)
    return a


def raise_outside_domain(name, model, bad, lower=0, defect=None):
    """The ValueError for ``bad`` points of ``name`` outside ``model``'s domain
    (``lower`` of them below the hyperboloid's upper sheet)."""
    if model in ("poincare", "klein"):
        raise ValueError(
            f"{name} must lie strictly inside the unit disk (|u| < 1) for model={model!r}; "
            f"{bad} point(s) are on or outside the unit circle")
    if model == SPHERE_MODEL:
        largest = f" (largest | |x|^2 - 1 | {defect:.3g})" if defect is not None else ""
        raise ValueError(
            f"{name} must lie on the unit sphere |x| = 1 of R^3 for model='sphere' to tolerance "
            f"| |x|^2 - 1 | <= {SPHERE_TOL:g}; {bad} point(s) are off it{largest}")
    if model == "hyperboloid":
        if lower:
            raise ValueError(
                f"{name} must lie on the upper sheet of the hyperboloid x^2 + y^2 - z^2 = -1, z > 0 "
                f"(time coordinate last); {lower} point(s) have z <= 0")
        largest = f" (largest defect {defect:.3g})" if defect is not None else ""
        raise ValueError(
            f"{name} must lie on the hyperboloid x^2 + y^2 - z^2 = -1 (z > 0, time coordinate "
            f"last) to relative tolerance {HYPERBOLOID_TOL:g}; {bad} point(s) are off it{largest}")
    raise ValueError(
        f"{name} must lie in the upper half-plane (y > 0) for model='halfplane'; {bad} point(s) have y <= 0")


def as_model_points(x, name, model):
    """Float array of points of ``model`` with shape (..., d), checked."""
    a = as_float_array(x, name, last_dim=DIM[model])
    return check_in_model(a, name, model)


def check_representable(points, name, model):
    """Raise if results of ``model`` cannot be held in float64: disk points rounded onto
    (or past) the unit circle, half-plane points onto the real axis, hyperboloid
    points that overflowed.  Never a point silently on the rim.

    Examples
    --------
    >>> check_representable(np.array([[1.0, 0.0]]), "result", "poincare")
    Traceback (most recent call last):
    ...
    ValueError: result: 1 point(s) are too close to the rim for the 'poincare' model in float64 (|u| rounds to 1 or more); the hyperboloid model holds them (model='hyperboloid')
    """
    a = np.asarray(points)
    if model in ("poincare", "klein"):
        bad = ~(one_minus_norm2(a) > 0.0)
        what = "|u| rounds to 1 or more"
    elif model == "halfplane":
        bad = ~(a[..., 1] > 0.0) | ~np.isfinite(a).all(axis=-1)
        what = "y rounds to 0 or the point overflows"
    elif model == "hyperboloid":
        bad = ~np.isfinite(a).all(axis=-1)
        what = "the coordinates overflow"
    else:
        bad = ~np.isfinite(a).all(axis=-1)
        what = "the coordinates overflow"
    nbad = int(np.count_nonzero(bad))
    if nbad:
        hint = ("the hyperboloid model holds them (model='hyperboloid')" if model in ("poincare", "klein", "halfplane")
                else "they are beyond float64 in every model")
        raise ValueError(f"{name}: {nbad} point(s) are too close to the rim for the {model!r} model in float64 "
                         f"({what}); {hint}")
    return points
