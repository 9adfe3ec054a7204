"""Curve morphing in the Poincare disk and on the hyperboloid (Section 7.3).

Two methods, one entry point, :func:`morph_curves`:

``method="paper"`` -- the paper's method, exactly.  The barycentric
coordinates ``lambda_ij(0)``, ``lambda_ij(1)`` of both curves with respect to a
convex cage ``P = [p_1..p_m]`` are interpolated, linearly in the disk and with
the sinh weights on H^2,

    lambda_ij(t) = sinh((1-t) theta_i)/sinh(theta_i) lambda_ij(0)
                 + sinh(t theta_i)/sinh(theta_i) lambda_ij(1),
    theta_i = d(v_i^0, v_i^1),

and each frame is reconstructed as ``eps_i(t) = sum_j lambda_ij(t) p_j``.
**Observation** (formulas.md, tested): since ``sum_j lambda_ij p_j`` reproduces
the point linearly, the result is the pointwise *Euclidean* interpolation
``(1-t) u_i^0 + t u_i^1`` of the disk coordinates on D, and the pointwise
*geodesic* interpolation of ``v_i^0, v_i^1`` on H^2 -- whatever the cage and
whatever the coordinate family.  The cage changes nothing but the cost; the
frames can cross themselves (the paper says so).

``method="intrinsic"`` -- beyond the paper: a hyperbolic version of the
intrinsic shape blending of Sederberg et al. (1993).  Each curve is described
by its geodesic edge lengths ``l_i`` and turning angles ``kappa_i``; these are
interpolated linearly, and each frame is rebuilt by walking geodesics from an
anchor (vertex 0 at the disk's centre, first edge along +x).  The walk is a
product of Moebius maps ``X(l_0) R(kappa_1) X(l_1) R(kappa_2) ...`` in SU(1,1),
evaluated for all vertices and all frames at once by a parallel prefix scan
(``ceil(log2 n)`` vectorized doubling steps).  Closure is nonlinear on H^2: a
few damped Gauss-Newton steps change the edge lengths as little as possible
(least-norm steps: smallest ``sum_i dl_i^2``) until the walk returns to its
start.  (Sederberg's weights ``|l_i^1 - l_i^0| + floor`` were tried and closed
worse on the benchmark's curves.)  The rebuilt shape is then placed where the paper's frame
is: its hyperbolic centroid on the paper frame's centroid, rotated to fit the
paper frame best (closed-form complex Procrustes).  Both ends reproduce the
input curves.  Interpolating the intrinsic description keeps the frames
locally like the inputs, which removes most self-intersections (see
``benchmarks/bench_morph.py``); it does not guarantee none.

On the sphere (``model="sphere"``, unit vectors of R^3, curves in an open
hemisphere) the paper's method is the pointwise slerp, and the intrinsic one
interpolates great-circle edge lengths and turning angles (about the outward
normal); the walk is a product of rotations ``Z(l_0) X(k_1) Z(l_1) ...`` (unit
quaternions, the same doubling scan), closed by least-norm Gauss-Newton steps
on the edge lengths in the tangent plane at the walk's end
(``d p_end / d l_j = w_j x p_end``, ``w_j`` the left axis at edge ``j``), and
placed by the rotation that fits it best onto the slerp frame (Kabsch).  Small
curves agree with the planar intrinsic morph to O(size^2).

Helpers: :func:`resample_curve` (equal hyperbolic arc length),
:func:`align_curves` (orientation and cyclic shift minimising the summed
hyperbolic distance), :func:`self_intersections` and
:func:`self_intersecting_frames` (crossings of geodesic edges, as straight
segments in the Klein model), :func:`enclosing_cage`, built-in shapes
(:func:`hyperbary.data.star_curve`, ``blob_curve``, ``glyph_curve``) and curve files
(:func:`hyperbary.io.read_curve`, ``write_curve``).

Models: ``"poincare"`` (points ``(n, 2)``), ``"hyperboloid"`` (points
``(n, 3)``, time coordinate last) and ``"sphere"`` (unit vectors ``(n, 3)``).
"""

from __future__ import annotations

import numpy as np

from ._backends.formulas import sphere_frame
from ._tolerances import MORPH_CLOSURE_TOL, MORPH_MAX_HALVINGS, MORPH_MAX_NEWTON_STEPS, MORPH_SMALL_DISTANCE
from ._tolerances import SPHERE_HEMISPHERE_TOL
from ._validate import as_float_array, as_model_points, check_choice, check_int, check_real
from ._validate import SPHERE_MODEL
from .coordinates import KINDS, barycentric_coordinates, centred_klein, check_polygon, reconstruct
from .geodesics import geodesic
from .isometries import disk_translate
from .models import convert, disk_distance, distance, from_disk, to_disk
from .models import sphere_distance
from .planar import polygon_self_intersections, polygon_signed_area

__all__ = [
    "MORPH_MODELS",
    "MORPH_METHODS",
    "morph_curves",
    "resample_curve",
    "align_curves",
    "self_intersections",
    "self_intersecting_frames",
    "intrinsic_description",
    "enclosing_cage",
]

#: Models in which curves can be morphed.
MORPH_MODELS = ("poincare", "hyperboloid")
#: Morphing methods: the paper's coordinate interpolation, and the intrinsic one.
MORPH_METHODS = ("paper", "intrinsic")

_DIM = {"poincare": 2, "hyperboloid": 3}
_DIM[SPHERE_MODEL] = 3           # morph_curves(model="sphere"): the paper's method with sin weights


# --------------------------------------------------------------------------
# validation

def _check_morph_model(model, sphere=False):
    return check_choice(model, "model", MORPH_MODELS + ((SPHERE_MODEL,) if sphere else ()))


def _curve(curve, name, model, min_points=3):
    """Validated curve (n, d) of ``model``, with its disk image ``(z complex, s)``."""
    a = as_float_array(curve, name, last_dim=_DIM[model], ndim=2)
    if a.shape[0] < min_points:
        raise ValueError(f"{name} must have at least {min_points} points; got shape {a.shape}")
    as_model_points(a, name, model)             # inside the model's domain, named
    if model == SPHERE_MODEL:
        return a, None, None
    u, s = to_disk(a, model)
    return a, u[:, 0] + 1j * u[:, 1], s


def _times(times):
    t = as_float_array(times, "times", ndim=1)
    if len(t) == 0:
        raise ValueError("times must hold at least one time")
    if np.any(t < 0.0) or np.any(t > 1.0):
        raise ValueError(f"times must lie in [0, 1]; got values from {t.min():g} to {t.max():g}")
    return t


def _disk_points(z):
    return np.stack([z.real, z.imag], axis=-1)


# --------------------------------------------------------------------------
# SU(1,1) pairs (a, b): z -> (a z + b) / (conj(b) z + conj(a)), |a|^2 - |b|^2 = 1

def _compose(a1, b1, a2, b2):
    """``(a1, b1) o (a2, b2)`` (apply the second first)."""
    return a1 * a2 + b1 * np.conj(b2), a1 * b2 + b1 * np.conj(a2)


def _prefix_products(a, b):
    """Inclusive prefix compositions along the last axis, by doubling steps.

    ``out[..., k] = M_0 o M_1 o ... o M_k``; ``ceil(log2 n)`` vectorized steps
    (Hillis-Steele scan), no loop over the vertices.
    """
    a = a.copy()
    b = b.copy()
    n = a.shape[-1]
    step = 1
    while step < n:
        na, nb = _compose(a[..., :-step], b[..., :-step], a[..., step:], b[..., step:])
        a[..., step:] = na
        b[..., step:] = nb
        step *= 2
    return a, b


def _apply_pair(a, b, z):
    return (a * z + b) / (np.conj(b) * z + np.conj(a))


def _translation_pair(c):
    """The pair taking 0 to the disk point ``c`` (complex, |c| < 1)."""
    r = np.abs(c)
    k = 1.0 / np.sqrt((1.0 - r) * (1.0 + r))
    return k + 0j, c * k


def _pair_points(a, b, model):
    """The images of 0 under the pairs, in ``model`` (1 - |z|^2 = 1/|a|^2 exactly)."""
    z = b / np.conj(a)
    u = _disk_points(z)
    if model == "poincare":
        return u
    return from_disk(u, 1.0 / (a.real ** 2 + a.imag ** 2), model)


def _hyperboloid_centroid(z, s):
    """Hyperbolic centroid (normalised Lorentz sum) of disk points, as a disk point."""
    X = from_disk(_disk_points(z), s, "hyperboloid")
    S = X.mean(axis=-2)
    norm = np.sqrt(S[..., 2] ** 2 - S[..., 0] ** 2 - S[..., 1] ** 2)
    C = S / norm[..., None]
    return (C[..., 0] + 1j * C[..., 1]) / (1.0 + C[..., 2])


# --------------------------------------------------------------------------
# intrinsic description

def _intrinsic(z, s):
    """Edge lengths (n,) and turning angles (n,) of a closed disk polygon (complex z)."""
    u = _disk_points(z)
    un, sn = np.roll(u, -1, axis=-2), np.roll(s, -1, axis=-1)
    up, sp = np.roll(u, 1, axis=-2), np.roll(s, 1, axis=-1)
    lengths = disk_distance(u, s, un, sn)
    wn, _ = disk_translate(un, sn, u, s)        # next vertex seen from v_i at 0
    wp, _ = disk_translate(up, sp, u, s)        # previous vertex
    out = wn[..., 0] + 1j * wn[..., 1]
    inc = -(wp[..., 0] + 1j * wp[..., 1])       # direction of arrival
    turning = np.angle(out * np.conj(inc))
    return lengths, turning


def intrinsic_description(curve, model="poincare"):
    """Geodesic edge lengths and turning angles of a closed curve.

    Edge ``i`` joins vertices ``i`` and ``i + 1`` (cyclically); the turning
    angle at vertex ``i`` is the signed angle from the direction of arrival
    (along edge ``i - 1``) to the direction of edge ``i``, in ``(-pi, pi]``
    (positive to the left).  Both are invariant under orientation-preserving
    isometries.  For a simple counter-clockwise polygon the turning angles
    sum to ``2 pi + area`` (Gauss-Bonnet).

    Parameters
    ----------
    curve : array_like, shape (n, d)
    model : {"poincare", "hyperboloid", "sphere"}
        On the sphere the angles are measured about the outward normal
        (positive to the left seen from outside), and a simple
        counter-clockwise polygon's turning angles sum to ``2 pi - area``.

    Returns
    -------
    lengths : ndarray, shape (n,)
    turning : ndarray, shape (n,)

    Examples
    --------
    >>> sq = 0.5 * np.array([[1, 0], [0, 1], [-1, 0], [0, -1]])
    >>> lengths, turning = intrinsic_description(sq)
    >>> bool(np.allclose(lengths, lengths[0])), bool(np.allclose(turning, turning[0]))
    (True, True)
    >>> area = 2 * np.pi - 4 * (np.pi - turning[0])        # Gauss-Bonnet
    >>> bool(np.isclose(turning.sum(), 2 * np.pi + area))
    True
    """
    _check_morph_model(model, sphere=True)
    X, z, s = _curve(curve, "curve", model)
    if model == SPHERE_MODEL:
        return _sphere_intrinsic(X)
    return _intrinsic(z, s)


def _walk(lengths, turning):
    """Prefix pairs of the walk ``X(l_0) R(k_1) X(l_1) R(k_2) ... X(l_{n-1}) R(k_0)``.

    ``lengths``, ``turning``: (T, n).  Returns pairs (T, n): entry ``k`` is the
    frame at vertex ``k + 1`` (so entry ``n - 1`` should be a rotation about 0).
    """
    half = 0.5 * np.roll(turning, -1, axis=-1)
    e = np.exp(1j * half)
    a = np.cosh(0.5 * lengths) * e
    b = np.sinh(0.5 * lengths) * np.conj(e)
    return _prefix_products(a, b)


def _gap(p):
    """Hyperbolic distance from 0 to the disk points ``p`` (complex); inf if not finite."""
    r = np.abs(p)
    with np.errstate(invalid="ignore", divide="ignore"):
        g = 2.0 * np.arctanh(r)
    return np.where(np.isfinite(g) & (r < 1.0), g, np.inf)


def _damped_update(L, step, gap, state, walk_gap):
    """One damped Gauss-Newton update of the closing walks: each frame whose gap would not shrink
    has its step halved (up to MORPH_MAX_HALVINGS times); the others take it.  ``walk_gap(Lr,
    rows)`` walks the lengths ``Lr`` of the frames ``rows`` (a mask) and returns the walk's arrays
    and the gaps.  Updates ``L``, ``gap`` and the arrays ``state`` in place; returns whether some
    frame found no shrinking step."""
    frac = np.ones(len(L))
    todo = gap > MORPH_CLOSURE_TOL
    for _ in range(MORPH_MAX_HALVINGS):
        Lc = L + frac[:, None] * step
        new, gc = walk_gap(Lc[todo], todo)
        ok = gc < gap[todo]
        idx = np.flatnonzero(todo)[ok]
        L[idx] = Lc[idx]
        gap[idx] = gc[ok]
        for arr, value in zip(state, new):
            arr[idx] = value[ok]
        todo[idx] = False
        if not todo.any():
            break
        frac[todo] *= 0.5
    return bool(todo.any())


def _close_walk(lengths, turning, weights):
    """Gauss-Newton on the edge lengths until the walk returns to 0.

    Each step is the least-norm solution (in ``sum_j dl_j^2 / w_j``) of the
    linearised closure, halved until the gap shrinks.  Vectorized over the
    frames (T, n).
    """
    L = lengths.copy()
    a, b = _walk(L, turning)
    p = b[:, -1] / np.conj(a[:, -1])                      # end of the walk (should be 0)
    gap = _gap(p)
    for _ in range(MORPH_MAX_NEWTON_STEPS):
        if np.all(gap <= MORPH_CLOSURE_TOL):
            return L, a, b
        # frames at the start of each edge: F_0 = I, F_j = prefix_{j-1}
        fa = np.concatenate([np.ones((len(L), 1), complex), a[:, :-1]], axis=1)
        fb = np.concatenate([np.zeros((len(L), 1), complex), b[:, :-1]], axis=1)
        beta = 0.5 * (fa * fa - fb * fb)                 # Ad_F(K), K = d/dl X(l) at 0
        alpha = (fb * np.conj(fa)).imag
        P = p[:, None]
        v = beta + 2j * alpha * P - np.conj(beta) * P * P  # d p / d l_j
        vr, vi = v.real, v.imag
        g11 = (weights * vr * vr).sum(axis=1)
        g12 = (weights * vr * vi).sum(axis=1)
        g22 = (weights * vi * vi).sum(axis=1)
        det = g11 * g22 - g12 * g12
        if np.any(~(det > 0.0)):
            raise RuntimeError("intrinsic morph: the closing step is singular (a frame degenerates "
                               "to a geodesic segment); try method='paper' or other curves")
        rx, ry = -p.real, -p.imag
        y1 = (g22 * rx - g12 * ry) / det
        y2 = (g11 * ry - g12 * rx) / det
        step = weights * (vr * y1[:, None] + vi * y2[:, None])
        def walk_gap(Lr, rows):
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                ac, bc = _walk(Lr, turning[rows])
                return (ac, bc), _gap(bc[:, -1] / np.conj(ac[:, -1]))

        if _damped_update(L, step, gap, (a, b), walk_gap):
            break
        p = b[:, -1] / np.conj(a[:, -1])
    if np.all(gap <= MORPH_CLOSURE_TOL):
        return L, a, b
    raise RuntimeError(f"intrinsic morph: the walk did not close in {MORPH_MAX_NEWTON_STEPS} Gauss-Newton "
                       "steps (the two curves are too different for intrinsic interpolation)")


def _intrinsic_frames(z0, s0, z1, s1, paper_frames, t, model):
    l0, k0 = _intrinsic(z0, s0)
    l1, k1 = _intrinsic(z1, s1)
    _check_same_orientation(k0.sum(), k1.sum())
    T = t[:, None]
    lengths = (1.0 - T) * l0 + T * l1
    turning = (1.0 - T) * k0 + T * k1
    weights = np.ones_like(lengths)
    _, a, b = _close_walk(lengths, turning, weights)
    # vertex k is the image of 0 under prefix_{k-1}; vertex 0 under the identity
    a = np.concatenate([np.ones((len(t), 1), complex), a[:, :-1]], axis=1)
    b = np.concatenate([np.zeros((len(t), 1), complex), b[:, :-1]], axis=1)
    zc = b / np.conj(a)
    sc = 1.0 / (a.real ** 2 + a.imag ** 2)
    # placement: centroid onto the paper frame's centroid, rotation by Procrustes
    c = _hyperboloid_centroid(zc, sc)                       # (T,)
    pu, ps = to_disk(paper_frames, model)
    pz = pu[..., 0] + 1j * pu[..., 1]
    q = _hyperboloid_centroid(pz, ps)
    ca, cb = _translation_pair(c)
    ia, ib = np.conj(ca), -cb                              # inverse: c -> 0
    d_shape = _apply_pair(ia[:, None], ib[:, None], zc)
    qa, qb = _translation_pair(q)
    d_target = _apply_pair(np.conj(qa)[:, None], -qb[:, None], pz)
    rot = (np.conj(d_shape) * d_target).sum(axis=1)
    phi = np.angle(rot)
    ra, rb = np.exp(0.5j * phi), np.zeros_like(phi, dtype=complex)
    ga, gb = _compose(*_compose(qa, qb, ra, rb), ia, ib)   # T_q o R(phi) o T_c^{-1}
    fa, fb = _compose(ga[:, None], gb[:, None], a, b)
    return _pair_points(fa, fb, model)


# --------------------------------------------------------------------------
# the sphere (curvature +1): charts, the intrinsic description, the walk by rotations

def _sphere_chart(X, name, centre=None):
    """Gnomonic chart ``(n, 2)`` of points ``X (n, 3)`` seen from ``centre`` (default: their
    mean direction), great circles being its lines, and the centre; a ValueError naming
    ``name`` when a point is not strictly within 90 degrees of the centre."""
    m = X.sum(axis=0) if centre is None else np.asarray(centre, dtype=np.float64)
    nm = np.linalg.norm(m)
    a = X @ m / nm if nm > 0.0 else np.zeros(len(X))
    if not a.min() > SPHERE_HEMISPHERE_TOL:
        raise ValueError(f"{name} must lie inside an open hemisphere around "
                         f"{'its mean direction' if centre is None else 'the centre given'} "
                         "(every point less than 90 degrees from it); it does not")
    m = m / nm
    e1, e2 = sphere_frame(m)
    return np.stack([X @ e1, X @ e2], axis=-1) / a[:, None], m


def _sphere_intrinsic(X):
    """Geodesic edge lengths and turning angles (..., n) of closed spherical polygons (..., n, 3).

    Tangent directions from the exact differences (``w - <v, w> v = (w - v) - <v, w - v> v``
    for unit ``v``), so that small curves keep their digits."""
    Xn, Xp = np.roll(X, -1, axis=-2), np.roll(X, 1, axis=-2)
    lengths = sphere_distance(X, Xn)
    dn, dp = Xn - X, Xp - X
    out = dn - (dn * X).sum(axis=-1, keepdims=True) * X
    inc = -(dp - (dp * X).sum(axis=-1, keepdims=True) * X)
    turning = np.arctan2((X * np.cross(inc, out)).sum(axis=-1), (inc * out).sum(axis=-1))
    return lengths, turning


def _quat_mul(p, q):
    """Hamilton products of quaternions ``(..., 4)``, scalar first (componentwise: no temporaries
    of np.cross)."""
    a0, a1, a2, a3 = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    b0, b1, b2, b3 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
                     a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
                     a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
                     a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0], axis=-1)


def _quat_rotate(q, v):
    """The rotations of unit quaternions ``q (..., 4)`` applied to ``v (..., 3)``."""
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def _sphere_walk(lengths, turning):
    """Prefix rotations (T, n, 4) of the walk ``Z(l_0) X(k_1) Z(l_1) X(k_2) ... Z(l_{n-1}) X(k_0)``.

    The moving frame's columns are (position, heading, left): ``Z(l)`` walks
    ``l`` along the great circle (a rotation about the left axis), ``X(k)``
    turns the heading by ``k`` to the left (about the position).  The walk
    starts at ``e_x`` heading along ``e_y``; entry ``k`` is the frame at vertex
    ``k + 1`` (so entry ``n - 1`` should fix ``e_x``).  ``ceil(log2 n)``
    vectorized doubling steps, as on H^2.
    """
    cz, sz = np.cos(0.5 * lengths), np.sin(0.5 * lengths)
    k = 0.5 * np.roll(turning, -1, axis=-1)
    cx, sx = np.cos(k), np.sin(k)
    q = np.stack([cz * cx, cz * sx, sz * sx, sz * cx], axis=-1)     # Z(l) X(k), closed form
    n = q.shape[-2]
    step = 1
    while step < n:
        q[..., step:, :] = _quat_mul(q[..., :-step, :], q[..., step:, :])
        step *= 2
    return q


_EX, _EZ = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])


def _sphere_close_walk(lengths, turning, weights):
    """Gauss-Newton on the edge lengths until the walk returns to ``e_x``.

    ``d p_end / d l_j = w_j x p_end``, ``w_j`` the left axis at the start of
    edge ``j``; each step is the least-norm solution (in ``sum_j dl_j^2 / w_j``)
    of the closure linearised in the tangent plane at ``p_end`` (target: the
    logarithm of ``e_x`` there), halved until the gap shrinks.  Vectorized
    over the frames (T, n).
    """
    L = lengths.copy()
    q = _sphere_walk(L, turning)
    p = _quat_rotate(q[:, -1], _EX)
    gap = sphere_distance(p, _EX)
    for _ in range(MORPH_MAX_NEWTON_STEPS):
        if np.all(gap <= MORPH_CLOSURE_TOL):
            return L, q
        F = np.concatenate([np.broadcast_to([1.0, 0.0, 0.0, 0.0], (len(L), 1, 4)), q[:, :-1]], axis=1)
        w = _quat_rotate(F, np.broadcast_to(_EZ, F.shape[:-1] + (3,)))            # (T, n, 3)
        J = np.cross(w, p[:, None, :])
        e1, e2 = sphere_frame(p)
        j1, j2 = (J * e1[:, None]).sum(axis=-1), (J * e2[:, None]).sum(axis=-1)     # (T, n)
        g11 = (weights * j1 * j1).sum(axis=1)
        g12 = (weights * j1 * j2).sum(axis=1)
        g22 = (weights * j2 * j2).sum(axis=1)
        det = g11 * g22 - g12 * g12
        if np.any(~(det > 1e-300)):
            raise RuntimeError("intrinsic morph: the closing step is singular (a frame degenerates "
                               "to a great circle's arc); try method='paper' or other curves")
        # the logarithm of e_x at p: the tangent direction towards e_x, of length the gap
        d = _EX - p
        tang = d - (d * p).sum(axis=-1, keepdims=True) * p
        nt = np.linalg.norm(tang, axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            r = np.where(nt[:, None] > 0.0, tang * (gap / nt)[:, None], 0.0)
        rx, ry = (r * e1).sum(axis=-1), (r * e2).sum(axis=-1)
        y1 = (g22 * rx - g12 * ry) / det
        y2 = (g11 * ry - g12 * rx) / det
        step = weights * (j1 * y1[:, None] + j2 * y2[:, None])
        def walk_gap(Lr, rows):
            qc = _sphere_walk(Lr, turning[rows])
            return (qc,), sphere_distance(_quat_rotate(qc[:, -1], _EX), _EX)

        if _damped_update(L, step, gap, (q,), walk_gap):
            break
        p = _quat_rotate(q[:, -1], _EX)
    if np.all(gap <= MORPH_CLOSURE_TOL):
        return L, q
    raise RuntimeError(f"intrinsic morph: the walk did not close in {MORPH_MAX_NEWTON_STEPS} Gauss-Newton "
                       "steps (the two curves are too different for intrinsic interpolation)")


def _sphere_intrinsic_frames(X0, X1, paper_frames, t):
    l0, k0 = _sphere_intrinsic(X0)
    l1, k1 = _sphere_intrinsic(X1)
    _check_same_orientation(k0.sum(), k1.sum())
    T = t[:, None]
    lengths = (1.0 - T) * l0 + T * l1
    turning = (1.0 - T) * k0 + T * k1
    _, q = _sphere_close_walk(lengths, turning, np.ones_like(lengths))
    W = np.concatenate([np.broadcast_to(_EX, (len(t), 1, 3)),
                        _quat_rotate(q[:, :-1], np.broadcast_to(_EX, q[:, :-1].shape[:-1] + (3,)))], axis=1)
    # placement: the rotation fitting the walk best onto the paper's frame (Kabsch)
    H = np.einsum("tni,tnj->tij", W, paper_frames)
    U, _, Vt = np.linalg.svd(H)
    det = np.sign(np.linalg.det(np.einsum("tij,tjk->tik", U, Vt)))
    D = np.ones((len(t), 3))
    D[:, 2] = np.where(det < 0, -1.0, 1.0)
    R = np.einsum("tji,tj,tkj->tik", Vt, D, U)               # V diag(D) U^T
    out = np.einsum("tij,tnj->tni", R, W)
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def _check_same_orientation(w0, w1):
    if np.sign(w0) != np.sign(w1):
        raise ValueError(
            "curve0 and curve1 have opposite orientations (total turning "
            f"{w0:.3g} and {w1:.3g}); reverse one of them, e.g. with align_curves(curve0, curve1, "
            "orientation='same'), before an intrinsic morph")


# --------------------------------------------------------------------------
# the paper's method

def _paper_frames(X0, X1, cage, t, model, kind):
    lam0 = barycentric_coordinates(X0, cage, kind=kind, model=model)
    lam1 = barycentric_coordinates(X1, cage, kind=kind, model=model)
    for lam, name in ((lam0, "curve0"), (lam1, "curve1")):
        bad = ~np.isfinite(lam).all(axis=1)
        if bad.any():
            raise ValueError(
                f"{name} has {int(bad.sum())} point(s) outside the cage (first: index "
                f"{int(np.argmax(bad))}); {kind} coordinates exist only inside it -- enlarge the cage "
                "or use kind='mean_value'")
    T = t[:, None, None]
    if model == "poincare":
        lam = (1.0 - T) * lam0 + T * lam1
    elif model == SPHERE_MODEL:
        # the sin weights of the great circle (slerp), the analogue of the sinh weights on H^2
        theta = sphere_distance(X0, X1)[:, None]
        if np.any(theta >= np.pi - MORPH_SMALL_DISTANCE):
            i = int(np.argmax(theta[:, 0]))
            raise ValueError(f"curve0 and curve1 have antipodal points (index {i}): the great circle "
                             "between them is not unique")
        small = theta <= MORPH_SMALL_DISTANCE
        with np.errstate(invalid="ignore", divide="ignore"):
            st = np.sin(theta)
            w0 = np.where(small, 1.0 - T, np.sin((1.0 - T) * theta) / st)
            w1 = np.where(small, T, np.sin(T * theta) / st)
        lam = w0 * lam0 + w1 * lam1
    else:
        theta = distance(X0, X1, model="hyperboloid")[:, None]     # (n, 1)
        small = theta <= MORPH_SMALL_DISTANCE
        with np.errstate(invalid="ignore", divide="ignore"):
            st = np.sinh(theta)
            w0 = np.where(small, 1.0 - T, np.sinh((1.0 - T) * theta) / st)
            w1 = np.where(small, T, np.sinh(T * theta) / st)
        lam = w0 * lam0 + w1 * lam1
    return reconstruct(lam, cage, model=model)


def morph_curves(curve0, curve1, cage, times, model="poincare", kind="mean_value", method="paper"):
    """Frames of a morph between two closed curves (Section 7.3 of the paper).

    Parameters
    ----------
    curve0, curve1 : array_like, shape (n, d)
        Source and target curves, with the same number ``n >= 3`` of points
        in correspondence (use :func:`resample_curve` and
        :func:`align_curves` for curves of different vertex counts).
    cage : array_like, shape (m, d)
        A strictly (geodesically) convex polygon; for ``kind="wachspress"``
        or ``"discrete_harmonic"`` both curves must lie inside it.
        :func:`enclosing_cage` makes one.
    times : array_like, shape (k,)
        Times in [0, 1].
    model : {"poincare", "hyperboloid", "sphere"}
        Model of the curves, the cage and the result (hyperboloid: time
        coordinate last; sphere: unit vectors of R^3, curvature +1, the
        paper's method with the sin weights
        ``sin((1-t) theta_i) / sin(theta_i)``, ``sin(t theta_i) / sin(theta_i)``:
        pointwise slerp; the intrinsic one walks great circles, see the
        module docstring).
    kind : {"mean_value", "wachspress", "discrete_harmonic"}
        The coordinate family of the paper's method.
    method : {"paper", "intrinsic"}
        ``"paper"``: interpolate the curves' coordinates with respect to the
        cage (linearly on D, with the sinh weights on H^2) and reconstruct.
        This equals pointwise Euclidean interpolation of the disk points on
        D and pointwise geodesic interpolation on H^2, whatever the cage.
        ``"intrinsic"``: interpolate edge lengths and turning angles, rebuild
        by walking geodesics, close by Gauss-Newton on the edge lengths, and
        place the shape on the paper's frame (see the module docstring).
        Needs both curves with the same orientation.

    Returns
    -------
    ndarray, shape (k, n, d)
        Frame ``j`` is the curve at ``times[j]``; ``times = 0`` and ``1``
        reproduce ``curve0`` and ``curve1``.

    Raises
    ------
    ValueError
        Curves of different shapes or outside the model, a cage that is not
        strictly convex, curve points outside the cage (Wachspress, discrete
        harmonic), times outside [0, 1], an unknown model, kind or method,
        opposite orientations for ``method="intrinsic"``.
    RuntimeError
        If an intrinsic frame cannot be closed (degenerate frame).

    Examples
    --------
    >>> from hyperbary.data import blob_curve, star_curve
    >>> cage = enclosing_cage([star_curve(40)])
    >>> c0, c1 = star_curve(40), blob_curve(40, seed=1)
    >>> frames = morph_curves(c0, c1, cage, np.linspace(0, 1, 5))
    >>> frames.shape
    (5, 40, 2)
    >>> bool(np.allclose(frames[2], 0.5 * (c0 + c1)))        # Euclidean interpolation on D
    True
    >>> intr = morph_curves(c0, c1, cage, [0.0, 0.5, 1.0], method="intrinsic")
    >>> bool(np.allclose(intr[0], c0) and np.allclose(intr[-1], c1))
    True
    """
    _check_morph_model(model, sphere=True)
    check_choice(kind, "kind", KINDS)
    check_choice(method, "method", MORPH_METHODS)
    X0, z0, s0 = _curve(curve0, "curve0", model)
    X1, z1, s1 = _curve(curve1, "curve1", model)
    if X0.shape != X1.shape:
        raise ValueError(
            f"curve0 and curve1 must have the same number of points; got {len(X0)} and {len(X1)} "
            "(resample both with resample_curve and align them with align_curves)")
    check_polygon(cage, model=model, convex=True, name="cage")
    cage = np.asarray(cage, dtype=np.float64)
    t = _times(times)
    frames = _paper_frames(X0, X1, cage, t, model, kind)
    if method == "paper":
        return frames
    if model == SPHERE_MODEL:
        return _sphere_intrinsic_frames(X0, X1, frames, t)
    return _intrinsic_frames(z0, s0, z1, s1, frames, t, model)


# --------------------------------------------------------------------------
# resampling, alignment, self-intersections

def resample_curve(curve, n, model="poincare"):
    """``n`` points equally spaced by hyperbolic arc length along a closed curve.

    The curve is the closed polygon of geodesic edges through the given
    points; the first output point is the first input point.

    Parameters
    ----------
    curve : array_like, shape (m, d)
    n : int, >= 3
    model : {"poincare", "hyperboloid", "sphere"}
        On the sphere: by great-circle arc length (no edge may join
        antipodal points).

    Returns
    -------
    ndarray, shape (n, d)

    Examples
    --------
    >>> sq = 0.5 * np.array([[1, 0], [0, 1], [-1, 0], [0, -1]])
    >>> r = resample_curve(sq, 8)
    >>> d = distance(r, np.roll(r, -1, axis=0))
    >>> bool(np.allclose(d, d[0]))                   # the corners are samples: equal steps
    True
    """
    _check_morph_model(model, sphere=True)
    n = check_int(n, "n", minimum=3)
    X, z, s = _curve(curve, "curve", model, min_points=2)
    Xn = np.roll(X, -1, axis=0)
    lengths = sphere_distance(X, Xn) if model == SPHERE_MODEL else distance(X, Xn, model=model)
    total = lengths.sum()
    if not total > 0.0:
        raise ValueError("curve has zero length (all its points coincide)")
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    target = np.arange(n) * (total / n)
    idx = np.clip(np.searchsorted(cum, target, side="right") - 1, 0, len(X) - 1)
    frac = (target - cum[idx]) / lengths[idx]
    return geodesic(X[idx], Xn[idx], frac, model=model)


def align_curves(curve0, curve1, model="poincare", orientation="any"):
    """Re-index ``curve1`` to match ``curve0`` point by point.

    Chooses the cyclic shift, and the orientation (when ``orientation="any"``),
    of ``curve1`` that minimise ``sum_i d(curve0_i, curve1'_i)`` (hyperbolic
    distance), by evaluating every shift at once (O(n^2) memory and time).

    Parameters
    ----------
    curve0, curve1 : array_like, shape (n, d)
        Same number of points (resample first with :func:`resample_curve`).
    model : {"poincare", "hyperboloid", "sphere"}
        On the sphere the distance is the great-circle one and the
        orientation is read in the gnomonic chart of the curves' mean
        direction (both curves must lie within 90 degrees of it).
    orientation : {"any", "same"}
        ``"same"`` keeps ``curve1``'s orientation the same as ``curve0``'s
        (reversing ``curve1`` first if needed), as the intrinsic morph needs.

    Returns
    -------
    curve0 : ndarray, shape (n, d)
        Unchanged (a copy).
    curve1 : ndarray, shape (n, d)
        ``curve1`` re-indexed.

    Examples
    --------
    >>> from hyperbary.data import star_curve
    >>> c = star_curve(30)
    >>> _, back = align_curves(c, np.roll(c[::-1], 7, axis=0))
    >>> bool(np.array_equal(back, c))
    True
    """
    _check_morph_model(model, sphere=True)
    check_choice(orientation, "orientation", ("any", "same"))
    X0, z0, s0 = _curve(curve0, "curve0", model)
    X1, z1, s1 = _curve(curve1, "curve1", model)
    if X0.shape != X1.shape:
        raise ValueError(f"curve0 and curve1 must have the same number of points; got {len(X0)} and "
                         f"{len(X1)} (resample both with resample_curve first)")
    n = len(X0)
    if model == SPHERE_MODEL:
        D = sphere_distance(X0[:, None], X1[None])
    else:
        u0, u1 = _disk_points(z0), _disk_points(z1)
        D = disk_distance(u0[:, None], s0[:, None], u1[None], s1[None])    # (n, n)
    i = np.arange(n)[:, None]
    sh = np.arange(n)[None]
    fwd_idx = (i + sh) % n                       # curve1'[i] = curve1[(i + s) % n]
    rev_idx = (sh - i) % n                       # curve1'[i] = curve1[(s - i) % n]
    fwd = D[i, fwd_idx].sum(axis=0)
    rev = D[i, rev_idx].sum(axis=0)
    if orientation == "same":
        if model == SPHERE_MODEL:
            _, m = _sphere_chart(np.concatenate([X0, X1]), "curve0 and curve1")
            a0 = polygon_signed_area(_sphere_chart(X0, "curve0", m)[0])
            a1 = polygon_signed_area(_sphere_chart(X1, "curve1", m)[0])
        else:
            a0 = polygon_signed_area(centred_klein(u0, s0))
            a1 = polygon_signed_area(centred_klein(u1, s1))
        if np.sign(a0) == np.sign(a1):
            rev = np.full(n, np.inf)
        else:
            fwd = np.full(n, np.inf)
    if fwd.min() <= rev.min():
        order = fwd_idx[:, int(np.argmin(fwd))]
    else:
        order = rev_idx[:, int(np.argmin(rev))]
    return X0.copy(), X1[order]


def self_intersections(curve, model="poincare"):
    """Pairs ``(i, j)``, ``i < j``, of geodesic edges of a closed curve that cross.

    Edge ``i`` joins points ``i`` and ``i + 1`` (cyclically).  Tested on the
    straight edges of the Klein model (exact for geodesics), in a frame
    centred on the curve so that curves near the rim keep their digits.
    Touching edges and adjacent edges folding back count as crossings.
    On the sphere: the straight edges of the gnomonic chart of the curve's
    mean direction (exact for great circles; the curve must lie within 90
    degrees of it).

    Parameters
    ----------
    curve : array_like, shape (n, d)
    model : {"poincare", "hyperboloid", "sphere"}

    Returns
    -------
    ndarray of int, shape (k, 2)

    Examples
    --------
    >>> bowtie = 0.5 * np.array([[0, 0], [1, 1], [1, 0], [0, 1]])
    >>> self_intersections(bowtie)
    array([[0, 2]])
    """
    _check_morph_model(model, sphere=True)
    X, z, s = _curve(curve, "curve", model)
    if model == SPHERE_MODEL:
        return polygon_self_intersections(_sphere_chart(X, "curve")[0])
    return polygon_self_intersections(centred_klein(_disk_points(z), s))


def self_intersecting_frames(frames, model="poincare"):
    """Which frames of a morph cross themselves.

    Parameters
    ----------
    frames : array_like, shape (k, n, d)
    model : {"poincare", "hyperboloid", "sphere"}

    Returns
    -------
    ndarray of bool, shape (k,)

    Examples
    --------
    >>> from hyperbary import Mobius
    >>> from hyperbary.data import glyph_curve
    >>> c0 = glyph_curve("F", 40, radius=0.4)
    >>> c0, c1 = align_curves(c0, Mobius.rotation(2.0)(c0))     # the F, turned
    >>> cage = enclosing_cage([c0, c1])
    >>> t = np.linspace(0, 1, 5)
    >>> self_intersecting_frames(morph_curves(c0, c1, cage, t)).tolist()
    [False, False, True, False, False]
    >>> self_intersecting_frames(morph_curves(c0, c1, cage, t, method="intrinsic")).tolist()
    [False, False, False, False, False]
    """
    _check_morph_model(model, sphere=True)
    F = as_float_array(frames, "frames", last_dim=_DIM[model], ndim=3)
    out = np.zeros(len(F), dtype=bool)
    for k in range(len(F)):          # a loop over frames; each test is vectorized
        out[k] = len(self_intersections(F[k], model=model)) > 0
    return out


# --------------------------------------------------------------------------
# cages and built-in shapes

#: Sides tried, in order, by ``enclosing_cage(..., sides="auto")``.
AUTO_CAGE_SIDES = (8, 10, 12, 16, 24, 32, 48, 64, 96, 128, 192, 256)


def enclosing_cage(curves, sides=8, model="poincare", margin=0.1):
    """A regular geodesic polygon centred at the origin that contains the curves.

    Parameters
    ----------
    curves : sequence of array_like, each shape (n_k, d)
    sides : int >= 3, or "auto"
        ``"auto"``: the fewest sides of :data:`AUTO_CAGE_SIDES` that fit in the
        disk (curves near the rim need many sides).
    model : {"poincare", "hyperboloid", "sphere"}
        On the sphere the polygon is regular around the curves' mean
        direction (they must lie within 90 degrees of it), in its gnomonic
        chart, and ``margin`` is the fraction of the remaining angle to the
        hemisphere's rim.
    margin : float in [0, 1)
        Fraction of the remaining Klein distance to the rim left between the
        farthest point and the cage.

    Returns
    -------
    ndarray, shape (sides, d)
        Counter-clockwise, strictly convex.

    Raises
    ------
    ValueError
        If no regular polygon of the allowed sides around the origin
        contains the points inside the disk.

    Examples
    --------
    >>> from hyperbary.data import star_curve
    >>> cage = enclosing_cage([star_curve(40)], sides=5)
    >>> cage.shape
    (5, 2)
    >>> bool(np.isfinite(barycentric_coordinates(star_curve(40), cage, "wachspress")).all())
    True
    >>> rim = 0.85 * np.c_[np.cos(np.arange(40) / 6.4), np.sin(np.arange(40) / 6.4)]
    >>> len(enclosing_cage([rim], sides="auto"))   # a circle of radius 0.85
    24
    """
    _check_morph_model(model, sphere=True)
    tries = AUTO_CAGE_SIDES if isinstance(sides, str) and sides == "auto" else (check_int(sides, "sides", minimum=3),)
    margin = check_real(margin, "margin", lo=0.0, hi=1.0, hi_open=True)
    if isinstance(curves, np.ndarray) and curves.ndim == 2:
        curves = [curves]
    if model == SPHERE_MODEL:
        return _sphere_cage(curves, tries[0] if len(tries) == 1 else AUTO_CAGE_SIDES[0], margin)
    pts = [convert(as_float_array(c, "curves", last_dim=_DIM[model], ndim=2), model, "klein") for c in curves]
    if not pts:
        raise ValueError("curves must hold at least one curve")
    k = np.concatenate(pts)
    for sides in tries:                 # a few candidate polygons, each test vectorized
        ang = 2.0 * np.pi * (np.arange(sides) + 0.5) / sides          # edge normals
        normals = np.c_[np.cos(ang), np.sin(ang)]
        reach = max(float((k @ normals.T).max()), 0.0)
        inr = reach + margin * (1.0 - reach)
        circ = inr / np.cos(np.pi / sides)
        if circ < 1.0:
            break
    else:
        raise ValueError(
            f"no regular {sides}-gon around the origin contains the curves inside the disk "
            f"(its Klein circumradius would be {circ:.3g} >= 1); "
            + ("use more sides or a smaller margin" if len(tries) == 1 else
               "the curves come too close to the rim: give a cage of your own"))
    va = 2.0 * np.pi * np.arange(sides) / sides
    return convert(circ * np.c_[np.cos(va), np.sin(va)], "klein", model)


def _sphere_cage(curves, sides, margin):
    """:func:`enclosing_cage` on the sphere: regular in the gnomonic chart of the mean direction."""
    pts = [as_model_points(as_float_array(c, "curves", last_dim=3, ndim=2), "curves", SPHERE_MODEL)
           for c in curves]
    if not pts:
        raise ValueError("curves must hold at least one curve")
    k, m = _sphere_chart(np.concatenate(pts), "curves")
    ang = 2.0 * np.pi * (np.arange(sides) + 0.5) / sides          # edge normals
    reach = max(float((k @ np.c_[np.cos(ang), np.sin(ang)].T).max()), 0.0)
    alpha = np.arctan(reach)
    inr = np.tan(alpha + margin * (0.5 * np.pi - alpha))
    circ = inr / np.cos(np.pi / sides)
    va = 2.0 * np.pi * np.arange(sides) / sides
    e1, e2 = sphere_frame(m)
    v = m + circ * (np.cos(va)[:, None] * e1 + np.sin(va)[:, None] * e2)
    return v / np.linalg.norm(v, axis=1, keepdims=True)
