"""Isometries: the Lorentz group O+(2,1) acting linearly on the hyperboloid,
the Moebius group SU(1,1) acting on the Poincare disk, and the exact
correspondence between them.

Lorentz maps are plain ``(..., 3, 3)`` arrays acting on column vectors
(time coordinate last); :func:`apply_lorentz` applies them to ``(..., 3)``
arrays of points.  Moebius maps are :class:`Mobius` objects
``z -> (a z + b) / (conj(b) z + conj(a))`` with ``|a|^2 - |b|^2 = 1``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._tolerances import BOOST_MAX_RAPIDITY, GROUP_TOL
from ._validate import as_float_array, as_model_points, check_in_model, check_representable

__all__ = [
    "J",
    "rotation",
    "boost",
    "boost_to_apex",
    "reflection",
    "apply_lorentz",
    "is_lorentz",
    "Mobius",
    "mobius_translation",
    "mobius_to_lorentz",
    "lorentz_to_mobius",
    "disk_translate",
]

#: The Lorentz form diag(1, 1, -1).
J = np.diag([1.0, 1.0, -1.0])


def _finite_parameter(x, name):
    """A float array of finite real numbers, or TypeError/ValueError naming ``x``."""
    a = as_float_array(x, name, min_ndim=0)
    return a


def rotation(angle):
    """Lorentz rotation about the apex (0, 0, 1) by ``angle`` (radians).

    Parameters
    ----------
    angle : float or array_like, shape (...)

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> apply_lorentz(rotation(np.pi / 2), [1.0, 0.0, np.sqrt(2.0)]).round(12)
    array([0.        , 1.        , 1.41421356])
    """
    t = _finite_parameter(angle, "angle")
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(t), np.zeros_like(t)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def boost(rapidity, direction=0.0):
    """Lorentz boost of hyperbolic length ``rapidity`` towards the angle ``direction``.

    It takes the apex (0, 0, 1) to ``(sinh r cos t, sinh r sin t, cosh r)``.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> apply_lorentz(boost(1.0), [0.0, 0.0, 1.0]).round(6)
    array([1.175201, 0.      , 1.543081])
    """
    r = _finite_parameter(rapidity, "rapidity")
    t = _finite_parameter(direction, "direction")
    if np.any(np.abs(r) > BOOST_MAX_RAPIDITY):
        raise ValueError(f"rapidity must be at most {BOOST_MAX_RAPIDITY:g} in absolute value (cosh overflows "
                         f"float64 beyond ~710, and the matrix loses every digit of L^T J L = J well before); "
                         f"got {np.abs(r).max():g}")
    v = np.stack(np.broadcast_arrays(np.sinh(r) * np.cos(t), np.sinh(r) * np.sin(t), np.cosh(r)), -1)
    return _boost_from_apex(v)


def _boost_from_apex(v):
    p = v[..., :2]
    z = v[..., 2]
    top = np.eye(2) + p[..., :, None] * p[..., None, :] / (1.0 + z)[..., None, None]
    upper = np.concatenate([top, p[..., :, None]], axis=-1)
    lower = np.concatenate([p, z[..., None]], axis=-1)[..., None, :]
    return np.concatenate([upper, lower], axis=-2)


def boost_to_apex(v):
    """The boost taking the hyperboloid point ``v`` to the apex (0, 0, 1).

    It is the pure boost (no rotation): it fixes the direction of ``v``.

    Parameters
    ----------
    v : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> v = [3.0, 4.0, np.sqrt(26.0)]
    >>> apply_lorentz(boost_to_apex(v), v).round(12) + 0.0
    array([0., 0., 1.])
    """
    v = as_model_points(v, "v", "hyperboloid")
    B = _boost_from_apex(v)
    B[..., :2, 2] *= -1.0
    B[..., 2, :2] *= -1.0
    return B


def reflection(normal):
    """Lorentz reflection in the geodesic ``{X : <X, n> = 0}``, ``n`` space-like.

    ``X -> X - 2 <X, n> / <n, n> n``.  Orientation-reversing, so it has no
    Moebius counterpart (its disk action is an inversion in a circle).

    Examples
    --------
    >>> R = reflection([1.0, 0.0, 0.0])          # the geodesic x = 0
    >>> apply_lorentz(R, [0.75, 0.0, 1.25])
    array([-0.75,  0.  ,  1.25])
    """
    n = as_float_array(normal, "normal", last_dim=3)
    nn = n[..., 0] ** 2 + n[..., 1] ** 2 - n[..., 2] ** 2
    if np.any(nn <= 0):
        raise ValueError("normal must be space-like (<n, n> > 0) to define a geodesic")
    Jn = n * np.array([1.0, 1.0, -1.0])
    return np.eye(3) - 2.0 * n[..., :, None] * Jn[..., None, :] / nn[..., None, None]


def apply_lorentz(L, points):
    """Apply Lorentz matrices ``L (..., 3, 3)`` to points ``(..., 3)``.

    Broadcasting follows NumPy: one matrix for many points, or one per point.

    Examples
    --------
    >>> apply_lorentz(np.eye(3), [[0.0, 0.0, 1.0]])
    array([[0., 0., 1.]])
    """
    L = as_float_array(L, "L", min_ndim=2)
    if L.shape[-2:] != (3, 3):
        raise ValueError(f"L must have shape (..., 3, 3); got {L.shape}")
    X = as_float_array(points, "points", last_dim=3)
    return np.einsum("...ij,...j->...i", L, X)


def is_lorentz(L, tol=GROUP_TOL):
    """Whether ``L`` lies in O+(2,1): ``L^T J L = J`` and ``L`` keeps the upper sheet.

    Examples
    --------
    >>> is_lorentz(boost(2.0) @ rotation(1.0)), is_lorentz(np.diag([1.0, 1.0, -1.0]))
    (True, False)
    """
    L = np.asarray(L, dtype=np.float64)
    if L.shape[-2:] != (3, 3):
        return False
    err = np.abs(np.swapaxes(L, -1, -2) @ J @ L - J)
    scale = 1.0 + np.abs(L).max(axis=(-2, -1)) ** 2
    return bool(np.all(err.max(axis=(-2, -1)) <= tol * scale) and np.all(L[..., 2, 2] > 0))


def _check_lorentz(L, name="L"):
    L = as_float_array(L, name, min_ndim=2)
    if L.shape[-2:] != (3, 3):
        raise ValueError(f"{name} must have shape (..., 3, 3); got {L.shape}")
    if not is_lorentz(L):
        raise ValueError(f"{name} must be a Lorentz matrix of O+(2,1) (L^T J L = J, L[2, 2] > 0)")
    return L


@dataclass(frozen=True)
class Mobius:
    """An orientation-preserving isometry of the disk, ``z -> (a z + b) / (b* z + a*)``.

    Parameters
    ----------
    a, b : complex
        With ``|a|^2 - |b|^2 = 1`` (checked to relative tolerance 1e-9).

    Examples
    --------
    >>> m = mobius_translation(0.5 + 0.0j)       # takes 0.5 to 0
    >>> m([[0.5, 0.0], [0.0, 0.0]]).round(12) + 0.0
    array([[ 0. ,  0. ],
           [-0.5,  0. ]])
    >>> (m.inverse() @ m)([[0.3, 0.2]]).round(12)
    array([[0.3, 0.2]])
    """

    a: complex
    b: complex

    def __post_init__(self):
        a, b = complex(self.a), complex(self.b)
        if not (np.isfinite(a) and np.isfinite(b)):
            raise ValueError("Mobius coefficients a and b must be finite")
        if max(abs(a), abs(b)) > 1e150:       # |a|^2 would overflow: no such map in float64
            raise ValueError(f"Mobius coefficients are too large for float64 (|a| = {abs(a):.3g}); "
                             f"|a|^2 - |b|^2 = 1 cannot be checked or used")
        det = (abs(a) - abs(b)) * (abs(a) + abs(b))
        if not abs(det - 1.0) <= GROUP_TOL * (abs(a) ** 2 + abs(b) ** 2):
            raise ValueError(f"Mobius coefficients must satisfy |a|^2 - |b|^2 = 1; got {det!r}")
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)

    def __call__(self, points):
        """Apply to disk points of shape (..., 2)."""
        u = as_model_points(points, "points", "poincare")
        z = u[..., 0] + 1j * u[..., 1]
        w = (self.a * z + self.b) / (np.conj(self.b) * z + np.conj(self.a))
        return check_representable(np.stack([w.real, w.imag], axis=-1), "Mobius image", "poincare")

    def __matmul__(self, other):
        """Composition ``(self @ other)(z) = self(other(z))``."""
        if not isinstance(other, Mobius):
            return NotImplemented
        a = self.a * other.a + self.b * np.conj(other.b)
        b = self.a * other.b + self.b * np.conj(other.a)
        return Mobius(a, b)

    def inverse(self):
        return Mobius(np.conj(self.a), -self.b)

    def to_lorentz(self):
        return mobius_to_lorentz(self)

    @classmethod
    def rotation(cls, angle):
        """``z -> e^{i angle} z``."""
        return cls(np.exp(0.5j * angle), 0.0)


def mobius_translation(w):
    """The Moebius map ``z -> (z - w) / (1 - conj(w) z)`` taking ``w`` to 0.

    ``w`` is a complex number or a length-2 sequence with ``|w| < 1``.

    Examples
    --------
    >>> mobius_translation([0.0, 0.5])([[0.0, 0.5], [0.0, 0.0]]).round(12) + 0.0
    array([[ 0. ,  0. ],
           [ 0. , -0.5]])
    """
    w = _as_complex_point(w, "w")
    c = 1.0 / np.sqrt((1.0 - abs(w)) * (1.0 + abs(w)))
    return Mobius(c, -w * c)


def _as_complex_point(w, name):
    if isinstance(w, (complex, float, int, np.number)) and not isinstance(w, bool):
        w = complex(w)
        arr = np.array([w.real, w.imag])
    else:
        arr = as_float_array(w, name, last_dim=2, ndim=1)
        w = complex(arr[0], arr[1])
    check_in_model(arr, name, "poincare")
    return w


def mobius_to_lorentz(m):
    """The Lorentz matrix ``L`` with ``Pi(L X) = m(Pi(X))`` for every ``X`` on H^2.

    Exact closed form: writing ``w = x + i y`` and ``t = z``, ``L`` maps
    ``w -> a^2 w + b^2 conj(w) + 2 a b t`` and
    ``t -> 2 Re(a conj(b) w) + (|a|^2 + |b|^2) t``.

    Examples
    --------
    >>> L = mobius_to_lorentz(Mobius.rotation(np.pi))
    >>> L.round(12) + 0.0
    array([[-1.,  0.,  0.],
           [ 0., -1.,  0.],
           [ 0.,  0.,  1.]])
    """
    if not isinstance(m, Mobius):
        raise TypeError(f"m must be a Mobius map; got {type(m).__name__}")
    a, b = m.a, m.b
    ap, am, ab, abc = a * a + b * b, a * a - b * b, a * b, a * np.conj(b)
    return np.array([
        [ap.real, -am.imag, 2.0 * ab.real],
        [ap.imag, am.real, 2.0 * ab.imag],
        [2.0 * abc.real, -2.0 * abc.imag, abs(a) ** 2 + abs(b) ** 2],
    ])


def lorentz_to_mobius(L):
    """The Moebius map of an orientation-preserving Lorentz matrix (up to the sign of (a, b)).

    Raises
    ------
    ValueError
        If ``L`` is not in O+(2,1), or reverses orientation (a reflection has
        no Moebius counterpart in SU(1,1)).

    Examples
    --------
    >>> m = lorentz_to_mobius(boost(1.0))              # the translation of length 1 along x
    >>> m([[0.0, 0.0]]).round(12)
    array([[0.46211716, 0.        ]])
    """
    L = _check_lorentz(L)
    if L.ndim != 2:
        raise ValueError(f"L must be a single (3, 3) matrix; got shape {L.shape}")
    if np.linalg.det(L) < 0:
        raise ValueError("L reverses orientation (det L = -1): it is a reflection, not in SU(1,1)")
    a2 = 0.5 * complex(L[0, 0] + L[1, 1], L[1, 0] - L[0, 1])
    a = np.sqrt(a2)
    # |a|^2 = (L22 + 1) / 2 exactly; renormalise against rounding in a2.
    a *= np.sqrt(0.5 * (L[2, 2] + 1.0)) / abs(a)
    b = complex(L[0, 2], L[1, 2]) / (2.0 * a)
    scale = np.sqrt(abs(a) ** 2 - abs(b) ** 2)
    return Mobius(a / scale, b / scale)


def disk_translate(u, s, c, sc):
    """Apply the Moebius translation taking ``c`` to 0 to the disk points ``u``.

    A kernel for the accurate evaluation near the rim: points come with
    ``s = 1 - |u|^2`` and ``sc = 1 - |c|^2`` (accurate, see
    :func:`hyperbary.models.convert`), and the result with ``1 - |w|^2`` from
    the Moebius identity ``1 - |w|^2 = s sc / |1 - conj(c) u|^2``, where
    ``|1 - conj(c) u|^2 = |u - c|^2 + s sc`` is a sum of positive terms.  No
    validation; everything broadcasts.

    Returns
    -------
    w : ndarray, shape (..., 2)
    sw : ndarray, shape (...)

    Examples
    --------
    >>> w, sw = disk_translate(np.array([0.5, 0.0]), 0.75, np.array([0.5, 0.0]), 0.75)
    >>> w, float(sw)
    (array([0., 0.]), 1.0)
    """
    dx = u[..., 0] - c[..., 0]
    dy = u[..., 1] - c[..., 1]
    cx, cy = c[..., 0], c[..., 1]
    dd = dx * dx + dy * dy
    ssc = s * sc
    m = dd + ssc
    # 1 - conj(c) u = sc - conj(c) (u - c): no cancellation near the rim
    re = sc - (cx * dx + cy * dy)
    im = cy * dx - cx * dy
    w = np.stack([(dx * re + dy * im) / m, (dy * re - dx * im) / m], axis=-1)
    return w, ssc / m
