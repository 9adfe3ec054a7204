"""Hyperbolic barycentric coordinates: mean value, Wachspress, discrete harmonic.

The construction of Section 5.2: the polygon is seen from the query point v
through the hyperbolic gnomonic projection (5), planar coordinates are taken
there and lifted by ``lambda_i = lambda_hat_i / cosh(theta_i)`` (eq. 9), so that
``sum lambda_i v_i = v``.  :func:`lift_planar` does this for *any* planar
coordinate function; the three named families are instances of it.

The projection is evaluated in the disk: a Moebius translation takes the query
to 0, where the gnomonic image of the polygon is its Klein image, and every
quantity of the form ``1 - |w|^2`` comes from the Moebius identity rather than
from a subtraction.  This keeps ~1e-14 relative accuracy for configurations
carried to within 1e-9 of the rim, where the textbook route through the
hyperboloid has lost every digit.

Coordinates in each model (all reproduce the point linearly):

=============  ====================================================  ==============
model          coordinates                                           sum
=============  ====================================================  ==============
hyperboloid    lambda_i (eq. 9), ``sum lambda_i v_i = v``            <= 1 (*)
poincare       phi_i = (1-|u|^2)/(1-|u_i|^2) lambda_i (eq. 15)       <= 1 (*)
klein          kappa_i = lambda_i z_i / z                            = 1
euclidean      the planar coordinates (Section 5.1)                  = 1
sphere         lambda_i = lambda_hat_i / cos(theta_i), curvature +1  >= 1
=============  ====================================================  ==============

(*) Only where every coordinate is >= 0: ``sum lambda_i = sum lambda_hat_i /
cosh(theta_i)`` is at most 1 when the planar coordinates ``lambda_hat_i`` are
non-negative (and ``sum phi_i = (sum lambda_i + z) / (1 + z)``).  Mean value
and Wachspress coordinates are positive inside a convex polygon, so their sum
is <= 1 there (= 1 only at the vertices); discrete harmonic coordinates can be
negative inside a convex polygon, and there the sum can exceed 1 (1.028 on
the hyperboloid, 1.013 in the disk, for a convex pentagon in the tests).

On the sphere (``model="sphere"``, unit vectors of R^3; Langer, Belyaev &
Seidel, *Spherical barycentric coordinates*, SGP 2006) the same construction
runs with cos for cosh: seen from v, the vertex v_i projects to
``v_i / <v, v_i>`` on the tangent plane at v, the planar coordinates of v there
are lifted by ``lambda_i = lambda_hat_i / <v, v_i>``, and ``sum lambda_i v_i = v``
in R^3 (the sum is >= 1 where the planar coordinates are >= 0).  It is evaluated
in the frame where v is the pole, from the exact differences ``v_i - v``
(:func:`hyperbary._backends.formulas.sphere_gnomonic`), which keeps ~1e-15
relative accuracy from polygons of 1e-6 radians to nearly a hemisphere.  The
polygon must lie in an open hemisphere.  The gnomonic image needs every
vertex less than 90 degrees from the query, which fails far outside the
polygon and near the boundary of polygons wider than 90 degrees.  There:

* mean value coordinates depend on the image only through the directions of
  the geodesics from the query and ``sin(theta_i)``, and are computed in that
  form (:func:`hyperbary._backends.formulas.sphere_mean_value`, Langer et
  al.'s formula): equal to the construction where it is defined, continued to
  the whole sphere (NaN only where their normalisation cancels);
* Wachspress coordinates are projectively invariant, and are computed in the
  polygon's own gnomonic chart
  (:func:`hyperbary._backends.formulas.sphere_chart_offsets`): equal to the
  construction where it is defined, and defined in the whole polygon;
* discrete harmonic coordinates are not projectively invariant (another chart
  would change them); they are computed as the rational function of the
  undivided tangent data that the construction is
  (:func:`hyperbary._backends.formulas.sphere_discrete_harmonic`): equal to it
  where it is defined, continued to the whole polygon, with its limit where a
  vertex is exactly 90 degrees away.  The continuation has poles inside
  polygons wider than 90 degrees (curves where its normalisation vanishes):
  large coordinates near them, NaN where the normalisation cancels;
* lifts of user functions are NaN.

On an edge the 1-D coordinates are the sin weights ``sin(d(v, v_2)) / sin(c)``,
``sin(d(v, v_1)) / sin(c)``.

Outside the polygon, mean value coordinates extrapolate (they are defined for
every point off the boundary, and may be negative); Wachspress and discrete
harmonic coordinates are NaN there.  Far outside the mean value weights
cancel; every query's coordinates come with a first-order bound on their
rounding error, and where it exceeds ``MVC_ERROR_TOL`` (1e-8) of the
coordinates' size they are NaN rather than digits of noise: a number returned
is right to about that, at every scale and in every model (NaN happens near
the rim far from the polygon, or for tiny polygons seen from far away).

Points on an edge or at a vertex within the rounding of the inputs (``eps |u|``
in the disk) get the boundary values (1-D coordinates, Lagrange vector) in
every family; Wachspress and discrete harmonic decide inside/outside from the
signs of the cross products beyond their rounding, without a cancelling sum.
"""

from __future__ import annotations

from functools import lru_cache, partial

import numpy as np

from ._backends import kernels as _kernels, triangle_kernels as _tk, xp as _array_api
from ._backends.formulas import gnomonic, offset_rounding, planar_weights, scale_from_hat
from ._backends.formulas import (sphere_chart_offsets, sphere_discrete_harmonic, sphere_gnomonic, sphere_mean_value,
                                 sphere_tangent)
from ._tolerances import (BLOCK_ELEMS, POLYGON_CACHE_MAX_BYTES, POLYGON_CACHE_SIZE, REPEATED_VERTEX_TOL,
                          SMALL_POLYGON_MAX_VERTICES, SPHERE_HEMISPHERE_TOL)
from ._validate import (
    DIM,
    as_float_array,
    as_model_points,
    blocks,
    check_choice,
    check_in_model,
    check_model,
)
from .isometries import disk_translate
from ._validate import SPHERE_MODEL
from .models import disk_distance, lorentz_inner, to_disk
from .models import sphere_distance
from .planar import (
    KINDS,
    close_pairs,
    check_planar_polygon,
    check_polygon_shape,
    check_simple_and_convex,
    planar_coordinates,
)

__all__ = [
    "KINDS",
    "barycentric_coordinates",
    "mean_value_coordinates",
    "wachspress_coordinates",
    "discrete_harmonic_coordinates",
    "lift_planar",
    "reconstruct",
    "gnomonic_projection",
    "closed_form_coordinates",
    "check_polygon",
    "check_sphere_polygon",
]

_COORD_MODELS = ("hyperboloid", "poincare", "klein", "euclidean")


def _check_coord_model(model):
    if model == "halfplane":
        raise ValueError(
            "model='halfplane' has no barycentric coordinates: its points are not a linear image of "
            "the hyperboloid, so no linear reproduction holds there; convert to 'poincare' first")
    return check_model(model, "model", _COORD_MODELS + (SPHERE_MODEL,))


def check_polygon(polygon, model="poincare", convex=False, name="polygon"):
    """Validate a geodesic polygon and return it as disk points with ``1 - |u|^2``.

    Checks: shape ``(n, d)`` with ``n >= 3``, finite, inside the model's domain,
    no repeated vertices, simple (no two geodesic edges cross), and strictly
    geodesically convex when ``convex``.  Simplicity and convexity are tested
    on straight edges in the Klein model, in a frame centred on the polygon
    (so a valid polygon moved arbitrarily close to the rim is still accepted).
    Either orientation is accepted.

    Returns
    -------
    Z : ndarray, shape (n, 2)
        The vertices in the Poincare disk.
    S : ndarray, shape (n,)
        ``1 - |Z|^2``, accurate.

    Raises
    ------
    ValueError
        Naming ``name`` and what was wrong.

    Examples
    --------
    >>> Z, S = check_polygon([[0.5, 0.0], [0.0, 0.5], [-0.5, 0.0]])
    >>> S
    array([0.75, 0.75, 0.75])
    >>> check_polygon([[0.5, 0.0], [0.0, 0.5], [0.5, 0.0]])
    Traceback (most recent call last):
    ...
    ValueError: polygon has repeated vertices (0 and 2)
    """
    if model == SPHERE_MODEL:
        return _check_sphere(polygon, convex, name)
    check_model(model, "model", ("hyperboloid", "poincare", "klein"))
    d = DIM[model]
    P = as_float_array(polygon, name, last_dim=d, ndim=2, shape_desc=f"(n, {d})")
    check_polygon_shape(P, name)
    P = as_model_points(P, name, model)
    Z, S = to_disk(P, model)
    # hyperbolic distance <= tol needs |Z_i - Z_j| <= sinh(tol / 2) sqrt(S_i S_j) <= sinh(tol / 2) max S:
    # a k-d tree finds those candidate pairs in O(n log n), the exact distance decides
    i, j = close_pairs(Z, 2.0 * np.sinh(REPEATED_VERTEX_TOL / 2.0) * float(S.max()))
    if len(i):
        dist = disk_distance(Z[i], S[i], Z[j], S[j])
        hit = dist <= REPEATED_VERTEX_TOL
        if hit.any():
            k = np.flatnonzero(hit)[np.argmin(dist[hit])]
            raise ValueError(f"{name} has repeated vertices ({min(i[k], j[k])} and {max(i[k], j[k])})")
    check_simple_and_convex(centred_klein(Z, S), name, convex)
    return Z, S


def centred_klein(Z, S):
    """Klein image of the disk polygon ``Z`` in a frame centred on it."""
    w, sw = disk_translate(Z, S, Z[0], S[0])
    k = 2.0 * w / (2.0 - sw)[:, None]
    # second step: the Klein centroid of the first frame
    ck = k.mean(axis=0)
    q = np.sqrt((1.0 - np.hypot(*ck)) * (1.0 + np.hypot(*ck)))
    c, sc = ck / (1.0 + q), 2.0 * q / (1.0 + q)
    w2, sw2 = disk_translate(w, sw, c, sc)
    return 2.0 * w2 / (2.0 - sw2)[:, None]


def _validated_polygon(polygon, model, convex):
    """The polygon of :func:`barycentric_coordinates`, checked: ``(Z, S, P, known)``, where
    ``Z, S`` are what :func:`check_polygon` returns (``"euclidean"``: the planar vertices and
    their first column; ``"sphere"``: the vertices and the hemisphere centre of
    :func:`check_sphere_polygon`), ``P`` is the polygon as a NumPy array of the values given,
    and ``known`` is a dict that keeps what the compiled path derives from it, or None.

    A polygon met before takes no second check.  Its exact bytes, dtype and shape, the
    model and ``convex`` are the key of the last POLYGON_CACHE_SIZE polygons that passed
    (POLYGON_CACHE_MAX_BYTES at most each), for a cage or tile reused over batches of
    points; their arrays are read-only.  The checks cost a call with few points about
    0.1 ms (some 60 NumPy calls at n = 4), most of its time.  A polygon that fails raises
    again at every call, with the same message.

    Examples
    --------
    >>> Z, S, P, known = _validated_polygon([[0.5, 0.0], [0.0, 0.5], [-0.5, 0.0]], "poincare", False)
    >>> S
    array([0.75, 0.75, 0.75])
    >>> _validated_polygon([[0.5, 0.0], [0.0, 0.5], [-0.5, 0.0]], "poincare", False)[0] is Z
    True
    """
    a = polygon
    if not isinstance(a, np.ndarray):
        try:
            a = np.asarray(polygon)
        except (TypeError, ValueError):                 # ragged: the checks say so
            a = None
    if a is None or a.dtype.kind not in "biuf" or a.nbytes > POLYGON_CACHE_MAX_BYTES:
        return (*_checked_polygon(polygon, model, convex), polygon, None)
    return _validated_bytes(model, bool(convex), a.dtype.str, a.shape, a.tobytes())


@lru_cache(maxsize=POLYGON_CACHE_SIZE)
def _validated_bytes(model, convex, dtype, shape, data):
    P = np.frombuffer(data, dtype=dtype).reshape(shape)     # read-only: the bytes of the key
    Z, S = _checked_polygon(P, model, convex)
    Z.flags.writeable = S.flags.writeable = False
    return Z, S, P, {}


def _checked_polygon(polygon, model, convex):
    """``(Z, S)`` of :func:`_validated_polygon`, from the checks themselves."""
    if model == SPHERE_MODEL:
        return _check_sphere(polygon, convex, "polygon")
    if model == "euclidean":
        Z = check_planar_polygon(polygon, "polygon", convex)
        return Z, Z[:, 0]
    return check_polygon(polygon, model, convex)


def _raise_bad_points(bad, flat, model):
    """The error of :func:`hyperbary._validate.check_in_model` for the points the kernel
    flagged (``bad``: counts of flags 1 non-finite, 2 outside the domain, 3 below
    the upper sheet), by running that check: one message on every path."""
    if bad[1]:
        raise ValueError("points contains NaN or infinite values")
    check_in_model(flat.astype(np.float64, copy=False), "points", model)
    raise RuntimeError("the compiled kernel and check_in_model disagree on the domain")  # pragma: no cover


def _check_out(out, shape, X, polygon=()):
    """``out`` as given, checked to be a float64, C-contiguous, writable NumPy array of
    ``shape`` that shares no memory with the points ``X`` nor the arrays of the validated
    ``polygon`` (TypeError / ValueError naming ``out``)."""
    if not isinstance(out, np.ndarray):
        raise TypeError(f"out must be a NumPy ndarray (float64, shape {shape}); got {type(out).__name__}")
    if out.dtype != np.float64:
        raise TypeError(f"out must have dtype float64; got {out.dtype}")
    if out.shape != shape:
        raise ValueError(f"out must have shape {shape} (points.shape[:-1] + (n,)); got {out.shape}")
    if not out.flags.c_contiguous:
        raise ValueError("out must be C-contiguous")
    if not out.flags.writeable:
        raise ValueError("out must be writable")
    if np.may_share_memory(out, X) and np.shares_memory(out, X):
        raise ValueError("out must not overlap points (the points are read while out is written)")
    for a in polygon:
        if isinstance(a, np.ndarray) and np.may_share_memory(out, a) and np.shares_memory(out, a):
            raise ValueError("out must not overlap polygon (its vertices are read while out is written)")
    return out


def _refuse_out(out, where):
    """TypeError for ``out=`` with inputs whose result is not a NumPy array written in place."""
    if out is not None:
        raise TypeError(f"out= takes NumPy inputs only: {where}")


def _compiled_rows(flat, Z, S, kind, model, out, vertices=None, known=None):
    """``out`` filled by the compiled kernel, in one call over every row (float64 C-contiguous
    points; others are converted block by block); it checks and computes in one pass and
    flags bad points, which raise here with the NumPy path's message.  A triangle takes the
    triangle kernel first (every family is then the barycentric coordinates), a polygon of
    4 to SMALL_POLYGON_MAX_VERTICES vertices the small-polygon kernel (each family without
    the gnomonic division, in straight-line code), a larger one the same statements over
    windows (SMALL_POLYGON_WINDOW): only the rows they leave (boundary,
    outside, bad input) run through the polygon kernel (``vertices``: the polygon as given,
    which the Klein model's triangle formula takes; ``known``: where :func:`_validated_polygon`
    keeps the polygon's constants, None to make them for this call only)."""
    small = None if known is None else known.get("small")
    if small is None:
        if len(Z) == 3:
            small = _tk.polygon3_kernel, _tk.polygon3_constants(Z, S, model, vertices)
        elif len(Z) <= SMALL_POLYGON_MAX_VERTICES:
            small = _tk.small_polygon_kernel, _tk.small_polygon_constants(Z, S, model)
        else:
            small = _tk.chunked_polygon_kernel, _tk.chunked_polygon_constants(Z, S, model)
        if known is not None:
            known["small"] = small
    bad = np.zeros(4, dtype=np.int64)
    if flat.dtype == np.float64 and flat.flags.c_contiguous:
        bad += _kernel_rows(flat, Z, S, kind, model, out, small)
    else:       # converted block by block: the copies stay O(BLOCK_ROWS)
        for lo, hi in blocks(len(flat)):
            bad += _kernel_rows(np.ascontiguousarray(flat[lo:hi], dtype=np.float64), Z, S, kind, model,
                                out[lo:hi], small)
    if bad[1:].any():
        _raise_bad_points(bad, flat, model)
    return out


def _kernel_rows(pts, Z, S, kind, model, out, small):
    """The counts of :func:`hyperbary._backends.kernels.coordinates_kernel` for the rows
    ``pts`` (float64, C-contiguous), written into ``out`` (``small``: the triangle,
    small-polygon or windowed kernel and its constants, which run first and leave the
    polygon kernel the rows they do not settle)."""
    kernel, C = small
    return kernel(pts, C, Z, S, kind, model, out)[1]


def lift_planar(planar_fn, convex=False, *, _kind=None):
    """Lift a planar coordinate function to the hyperbolic plane (eq. 9).

    Parameters
    ----------
    planar_fn : callable
        ``planar_fn(x, polygons) -> coords`` with ``x (m, 2)``, ``polygons
        (m, n, 2)`` (one polygon per query) and ``coords (m, n)`` summing to
        1 with ``sum coords_i p_i = x``.  The lift calls it with ``x = 0``
        and the gnomonic images of the polygon.
    convex : bool
        Whether ``planar_fn`` needs a strictly convex polygon; the lifted
        function then checks geodesic convexity.

    Returns
    -------
    callable
        ``coords(points, polygon, model="poincare", *, out=None)`` with the
        conventions of :func:`barycentric_coordinates` (``model="euclidean"``
        applies ``planar_fn`` itself; ``out`` as there).

    Examples
    --------
    A lift of planar Wachspress coordinates written from scratch, checked
    against the built-in family:

    >>> def cross(a, b):
    ...     return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    >>> def wachspress(x, P):
    ...     d = P - x[:, None, :]
    ...     A = cross(d, np.roll(d, -1, axis=1))
    ...     e = np.roll(P, -1, axis=1) - P
    ...     C = cross(np.roll(e, 1, axis=1), e)
    ...     w = C / (np.roll(A, 1, axis=1) * A)
    ...     return w / w.sum(axis=1, keepdims=True)
    >>> lifted = lift_planar(wachspress, convex=True)
    >>> pent = 0.6 * np.c_[np.cos(np.arange(5) * 1.2566), np.sin(np.arange(5) * 1.2566)]
    >>> u = np.array([[0.1, -0.2]])
    >>> bool(np.allclose(lifted(u, pent), wachspress_coordinates(u, pent)))
    True
    """
    if not callable(planar_fn):
        raise TypeError(f"planar_fn must be callable; got {type(planar_fn).__name__}")

    def coords(points, polygon, model="poincare", *, out=None):
        model = _check_coord_model(model)
        if _array_api.is_dask(points):
            _refuse_out(out, "a dask result is lazy, computed chunk by chunk (write it with "
                             "dask.array.store, or compute first)")
            # validate the polygon now, each chunk of points when it is computed
            n = len(coords(np.zeros((0, DIM[model])), polygon, model).T)
            return _array_api.dask_map_points(lambda b: coords(b, polygon, model), points, n)
        if not _array_api.is_numpy(points, polygon):
            _refuse_out(out, "the result of other array libraries comes back in that library, on its "
                             "device (pass NumPy arrays to fill a NumPy buffer)")
            if _kind is None:
                raise TypeError("lift_planar() of a user function takes NumPy arrays; the built-in families "
                                "take arrays of any array-API library")
            return _array_api.coordinates(points, polygon, _kind, model, convex, check_polygon, check_planar_polygon)
        compiled = _kind is not None and _kernels.available()     # hyperbary.set_backend() decides
        if model == SPHERE_MODEL:
            return _sphere_coordinates(planar_fn, points, polygon, convex, _kind, compiled, out)
        Z, S, P, known = _validated_polygon(polygon, model, convex)      # S: unused by the planar path
        X = as_float_array(points, "points", last_dim=DIM[model], convert=False, finite=not compiled)
        lead = X.shape[:-1]
        flat = X.reshape(-1, X.shape[-1])
        m, n = len(flat), len(Z)
        res = np.empty(lead + (n,)) if out is None else _check_out(out, lead + (n,), X, (Z, S, polygon))
        out = res.reshape(m, n)                 # a view: res is C-contiguous
        if compiled:
            _compiled_rows(flat, Z, S, _kind, model, out, P, known)
            return res
        check_in_model(X, "points", model)
        # blocks of points, each fully vectorized: the memory above the output stays
        # O(rows * n) however many points are asked for
        for lo, hi in blocks(m, max(1, BLOCK_ELEMS // n)):
            xb = flat[lo:hi].astype(np.float64, copy=False)
            if model == "euclidean":
                out[lo:hi] = planar_fn(xb, np.broadcast_to(Z, (hi - lo,) + Z.shape))
                continue
            u, s = to_disk(xb, model)
            k, c = gnomonic(Z[None], S[None], u[:, None], s[:, None])
            if _kind is None:
                lam_hat = planar_fn(np.zeros((hi - lo, 2)), k)
            else:       # the built-in families also know the rounding of the inputs in the frame
                lam_hat = planar_weights(k, _kind, delta=offset_rounding(Z[None], u[:, None], s[:, None], c))
            out[lo:hi] = scale_from_hat(lam_hat, c, s, S, model)
        return res

    coords.__wrapped__ = planar_fn
    return coords


def _sphere_coordinates(planar_fn, points, polygon, convex, kind, compiled, out=None):
    """:func:`lift_planar`'s coordinates on the sphere (NumPy arrays); ``kind``: the named family
    (None for a user's function), run by the compiled kernel when ``compiled``.  Mean value
    coordinates take the form of :func:`hyperbary._backends.formulas.sphere_mean_value`, defined
    beyond 90 degrees too; Wachspress coordinates are taken in the polygon's own gnomonic chart
    (:func:`hyperbary._backends.formulas.sphere_chart_offsets`: projective invariance), defined
    in the whole polygon; discrete harmonic coordinates take the rational continuation of
    :func:`hyperbary._backends.formulas.sphere_discrete_harmonic`, defined beyond 90 degrees too
    (NaN on its poles); a user's function needs every vertex within 90 degrees (NaN elsewhere)."""
    V, centre, _, known = _validated_polygon(polygon, SPHERE_MODEL, convex)
    X = as_float_array(points, "points", last_dim=3, convert=False, finite=not compiled)
    lead = X.shape[:-1]
    flat = X.reshape(-1, 3)
    m, n = len(flat), len(V)
    res = np.empty(lead + (n,)) if out is None else _check_out(out, lead + (n,), X, (V, polygon))
    out = res.reshape(m, n)
    if compiled:
        _compiled_rows(flat, V, centre, kind, SPHERE_MODEL, out, known=known)
        return res
    check_in_model(X, "points", SPHERE_MODEL)
    for lo, hi in blocks(m, max(1, BLOCK_ELEMS // n)):
        xb = flat[lo:hi].astype(np.float64, copy=False)
        if kind == "mean_value":
            out[lo:hi] = sphere_mean_value(*sphere_tangent(V[None], xb[:, None, :]))
            continue
        if kind == "discrete_harmonic":
            out[lo:hi] = sphere_discrete_harmonic(*sphere_tangent(V[None], xb[:, None, :]))
            continue
        if kind == "wachspress":
            d, scale, seen = sphere_chart_offsets(V[None], xb[:, None, :], centre)
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                lam = planar_fn(np.zeros((hi - lo, 2)), d) * scale
            lam[~seen[:, 0]] = np.nan
            out[lo:hi] = lam
            continue
        d, q, visible = sphere_gnomonic(V[None], xb[:, None, :])
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            lam = planar_fn(np.zeros((hi - lo, 2)), d) * q
        lam[~visible.all(axis=1)] = np.nan
        out[lo:hi] = lam
    return res


def check_sphere_polygon(polygon, convex=False, name="polygon", return_centre=False):
    """Validate a geodesic polygon of the unit sphere; return it as a float array ``(n, 3)``.

    Checks: shape ``(n, 3)`` with ``n >= 3``, finite, on the unit sphere
    (``| |x|^2 - 1 | <= 1e-9``), no repeated vertices, no antipodal pair,
    inside an open hemisphere (some direction ``m`` with ``<m, v_i> > 0``
    for every vertex), simple, and strictly geodesically convex when
    ``convex``.  Simplicity and convexity are tested on the gnomonic image
    seen from the hemisphere's centre (great circles project to straight
    lines), in the frame where that centre is the pole.  Either orientation
    is accepted; the polygon is the region bounded inside the hemisphere.

    Returns
    -------
    P : ndarray, shape (n, 3)
    centre : ndarray, shape (3,)
        Only with ``return_centre``: a unit vector within 90 degrees of every
        vertex (the mean direction when it is one), the centre of the
        hemisphere found.

    Raises
    ------
    ValueError
        Naming ``name`` and what was wrong.

    Examples
    --------
    >>> octant = np.eye(3)
    >>> check_sphere_polygon(octant).shape
    (3, 3)
    >>> check_sphere_polygon([[1.0, 0, 0], [0, 1.0, 0], [-1.0, 0, 0]])
    Traceback (most recent call last):
    ...
    ValueError: polygon has antipodal vertices (0 and 2); a spherical polygon must lie in an open hemisphere
    """
    P, centre = _check_sphere(polygon, convex, name)
    return (P, centre) if return_centre else P


def _check_sphere(polygon, convex, name):
    """:func:`check_sphere_polygon`, also returning the hemisphere centre it found (unit, (3,))."""
    P = as_float_array(polygon, name, last_dim=3, ndim=2, shape_desc="(n, 3)")
    check_polygon_shape(P, name)
    P = as_model_points(P, name, SPHERE_MODEL)
    U = P / np.linalg.norm(P, axis=1)[:, None]
    n = len(U)
    # angle <= tol needs the chord of the unit directions <= tol: the candidate pairs of a
    # sorted sweep (twice the radius, for rounding), the exact distance decides; antipodal
    # pairs are the close pairs of U and -U
    i, j = close_pairs(U, 2.0 * REPEATED_VERTEX_TOL)
    if len(i):
        dist = sphere_distance(P[i], P[j])
        if dist.min() <= REPEATED_VERTEX_TOL:
            k = int(np.argmin(dist))
            raise ValueError(f"{name} has repeated vertices ({i[k]} and {j[k]})")
    # an antipodal pair (|u_i + u_j| <= tol) has <m, u_i> + <m, u_j> <= tol for every unit m:
    # none when the mean direction sees every vertex well above that (the usual case)
    m = U.sum(axis=0)
    nm = float(np.linalg.norm(m))
    if not (nm > 0.0 and float((U @ (m / nm)).min()) > 1e3 * REPEATED_VERTEX_TOL):
        a, b = close_pairs(np.concatenate([U, -U]), 2.0 * REPEATED_VERTEX_TOL)
        cross = (a < n) & (b >= n)
        i, j = a[cross], b[cross] - n
        i, j = np.minimum(i, j), np.maximum(i, j)
        if len(i):
            srt = np.lexsort((j, i))
            i, j = i[srt], j[srt]
            dist = sphere_distance(P[i], P[j])
            if dist.max() >= np.pi - REPEATED_VERTEX_TOL:
                k = int(np.argmax(dist))
                raise ValueError(f"{name} has antipodal vertices ({i[k]} and {j[k]}); "
                                 "a spherical polygon must lie in an open hemisphere")
    centre = _hemisphere_centre(U, name)
    d, _, _ = sphere_gnomonic(P, centre[None])
    check_simple_and_convex(d, name, convex)
    return P, centre


def _hemisphere_centre(U, name):
    """A unit vector ``m`` with ``min <m, u_i> > SPHERE_HEMISPHERE_TOL`` (the mean direction, or
    the best one of a small linear program), else the ValueError."""
    m = U.sum(axis=0)
    if np.linalg.norm(m) > 0.0:
        m = m / np.linalg.norm(m)
        if (U @ m).min() > SPHERE_HEMISPHERE_TOL:
            return m
    from scipy.optimize import linprog
    # maximize t subject to <m, u_i> >= t, |m_k| <= 1
    res = linprog(np.r_[0.0, 0.0, 0.0, -1.0], A_ub=np.c_[-U, np.ones(len(U))], b_ub=np.zeros(len(U)),
                  bounds=[(-1, 1)] * 3 + [(None, 1)], method="highs")
    if res.status == 0 and np.linalg.norm(res.x[:3]) > 0.0:
        m = res.x[:3] / np.linalg.norm(res.x[:3])
        if (U @ m).min() > SPHERE_HEMISPHERE_TOL:
            return m
    raise ValueError(f"{name} must lie inside an open hemisphere (all its vertices less than 90 degrees "
                     "from one direction); its vertices do not")


# The named families are lifts of the planar ones; ``_kind`` lets them run the
# fused compiled kernel (same arithmetic) when the backend is numba, and the
# array-API path on arrays of other libraries.
_LIFTED = {kind: lift_planar(partial(planar_coordinates, kind=kind), convex=kind != "mean_value", _kind=kind)
           for kind in KINDS}


def barycentric_coordinates(points, polygon, kind="mean_value", model="poincare", *, out=None):
    """Barycentric coordinates of points with respect to a geodesic polygon.

    Parameters
    ----------
    points : array_like, shape (..., d)
        Query points (``d = 3`` on the hyperboloid, time coordinate last):
        a NumPy array, an array of any array-API library (PyTorch, CuPy, JAX,
        ...: the result comes back in that library, on that device, and is
        differentiable there), or a dask array (the result is a lazy dask
        array computed chunk by chunk).
    polygon : array_like, shape (n, d)
        The polygon's vertices, ``n >= 3``, either orientation.  Simple for
        mean value; strictly (geodesically) convex for Wachspress and discrete
        harmonic.
    kind : {"mean_value", "wachspress", "discrete_harmonic"}
    model : {"poincare", "hyperboloid", "klein", "euclidean", "sphere"}
        The model of ``points`` and ``polygon``; the coordinates returned are
        that model's (see the module docstring).  ``"euclidean"`` gives the
        planar families of Section 5.1, ``"sphere"`` the spherical ones
        (points and vertices unit vectors of R^3, ``d = 3``; the polygon in an
        open hemisphere).
    out : ndarray, optional
        A buffer for the result (keyword only): float64, C-contiguous,
        writable, of shape ``points.shape[:-1] + (n,)``, sharing no memory
        with ``points`` (nor ``polygon``).  It is filled and returned, so that
        repeated calls need no new allocation.  NumPy inputs only (arrays of
        other libraries come back in their library, dask results are lazy:
        TypeError).  If the call raises, its content is unspecified.

    Returns
    -------
    ndarray, shape (..., n)
        ``reconstruct(coords, polygon, model) == points``.  At a vertex the
        unit vector; on an edge the 1-D coordinates (sinh weights on H^2).
        Mean value coordinates extrapolate outside the polygon (NaN only where
        float64 cannot resolve them, far outside near the rim); Wachspress and
        discrete harmonic coordinates are NaN outside it.
        ``out`` itself when given.

    Raises
    ------
    TypeError
        ``out`` not a float64 NumPy array, or given with non-NumPy inputs.
    ValueError
        ``out`` of the wrong shape, not C-contiguous, read-only, or
        overlapping ``points``; bad shapes, NaN/inf, points outside the model's domain (``|u| >= 1``;
        off the hyperboloid's upper sheet beyond relative tolerance 1e-9;
        off the unit sphere, ``| |x|^2 - 1 | > 1e-9``), a spherical polygon in
        no open hemisphere or with antipodal vertices,
        ``n < 3``, repeated vertices, a self-intersecting polygon, a
        non-convex polygon for Wachspress or discrete harmonic, or
        ``model="halfplane"``.

    Examples
    --------
    >>> square = 0.5 * np.array([[1, 0], [0, 1], [-1, 0], [0, -1]])
    >>> barycentric_coordinates([0.0, 0.0], square)          # by symmetry; sum < 1 off the vertices
    array([0.2, 0.2, 0.2, 0.2])
    >>> phi = barycentric_coordinates([[0.1, 0.2]], square, kind="wachspress")
    >>> reconstruct(phi, square).round(12)
    array([[0.1, 0.2]])

    On the sphere, the octant triangle seen from its centre:

    >>> lam = barycentric_coordinates(np.ones(3) / np.sqrt(3), np.eye(3), model="sphere")
    >>> lam.round(8)                                         # 1 / sqrt(3) each; sum >= 1
    array([0.57735027, 0.57735027, 0.57735027])
    >>> bool(np.allclose(reconstruct(lam, np.eye(3), model="sphere"), np.ones(3) / np.sqrt(3)))
    True

    Into a buffer, reused from call to call:

    >>> buf = np.empty((1, 4))
    >>> barycentric_coordinates([[0.1, 0.2]], square, out=buf) is buf
    True
    """
    check_choice(kind, "kind", KINDS)
    return _LIFTED[kind](points, polygon, model=model, out=out)


def mean_value_coordinates(points, polygon, model="poincare", *, out=None):
    """Hyperbolic mean value coordinates (eq. 10); planar ones for ``model="euclidean"``.

    Defined for any simple polygon and any point off its boundary (they
    extrapolate outside, and may be negative outside the kernel).  See
    :func:`barycentric_coordinates` for the parameters (``out`` included).

    Examples
    --------
    >>> tri = [[0.5, 0.0], [-0.25, 0.4], [-0.25, -0.4]]
    >>> mean_value_coordinates([0.5, 0.0], tri)              # at a vertex
    array([1., 0., 0.])
    """
    return _LIFTED["mean_value"](points, polygon, model=model, out=out)


def wachspress_coordinates(points, polygon, model="poincare", *, out=None):
    """Hyperbolic Wachspress coordinates (eq. 12); NaN outside the polygon.

    Needs a strictly geodesically convex polygon.  In the Klein model they are
    the Euclidean Wachspress coordinates of the Klein point w.r.t. the Klein
    polygon (projective invariance).  See :func:`barycentric_coordinates`.

    Examples
    --------
    >>> sq = 0.5 * np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]])
    >>> wachspress_coordinates([0.0, 0.0], sq, model="klein")
    array([0.25, 0.25, 0.25, 0.25])
    """
    return _LIFTED["wachspress"](points, polygon, model=model, out=out)


def discrete_harmonic_coordinates(points, polygon, model="poincare", *, out=None):
    """Hyperbolic discrete harmonic coordinates (eq. 14); NaN outside the polygon.

    Needs a strictly geodesically convex polygon.  They can be negative even
    inside it, and where one is negative the hyperbolic and Poincare
    coordinates can sum to more than 1 (the paper's "sum <= 1" holds where
    all of them are >= 0; see the module docstring).  See
    :func:`barycentric_coordinates`.

    Examples
    --------
    >>> sq = 0.5 * np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]])
    >>> float(discrete_harmonic_coordinates([0.0, 0.0], sq).sum().round(6))
    0.666667
    """
    return _LIFTED["discrete_harmonic"](points, polygon, model=model, out=out)


def reconstruct(coords, polygon, model="poincare"):
    """The point that coordinates describe: ``sum_i coords_i polygon_i``.

    On the hyperboloid this is the linear combination of eq. (9) (it lies on
    H^2 exactly when ``coords`` are barycentric coordinates of a point); in
    the Poincare, Klein and Euclidean models the linear reproduction of their
    coordinates.

    Parameters
    ----------
    coords : array_like, shape (..., n)
    polygon : array_like, shape (n, d) or (..., n, d)

    Returns
    -------
    ndarray, shape (..., d)

    Examples
    --------
    >>> reconstruct([0.5, 0.5, 0.0], [[0, 0], [1, 0], [0, 1]], model="euclidean")
    array([0.5, 0. ])
    """
    _check_coord_model(model)
    if not _array_api.is_numpy(coords, polygon):
        return _array_api.reconstruct(coords, polygon)
    c = as_float_array(coords, "coords")
    P = as_float_array(polygon, "polygon", last_dim=DIM[model], min_ndim=2)
    if c.shape[-1] != P.shape[-2]:
        raise ValueError(f"coords has {c.shape[-1]} entries per point but polygon has {P.shape[-2]} vertices")
    return np.matmul(c[..., None, :], P)[..., 0, :]


def gnomonic_projection(points, center):
    """Hyperbolic gnomonic projection (eq. 5) of hyperboloid points, seen from ``center``.

    ``v_hat = v / (-<center, v>)``: the point where the line through the
    origin and ``v`` meets the tangent plane ``{X : <X, center> = -1}``.  Its
    Lorentz distance to ``center`` is ``tanh(d(center, v))`` and angles at
    ``center`` are kept.  From the apex it is the Klein map.

    Parameters
    ----------
    points : array_like, shape (..., 3)
    center : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3)

    Examples
    --------
    >>> gnomonic_projection([np.sinh(1.0), 0.0, np.cosh(1.0)], [0.0, 0.0, 1.0]).round(6)
    array([0.761594, 0.      , 1.      ])
    """
    X = as_model_points(points, "points", "hyperboloid")
    c = as_model_points(center, "center", "hyperboloid")
    return X / (-lorentz_inner(c, X))[..., None]


def _det3(a, b, c):
    return (a[..., 0] * (b[..., 1] * c[..., 2] - b[..., 2] * c[..., 1])
            - a[..., 1] * (b[..., 0] * c[..., 2] - b[..., 2] * c[..., 0])
            + a[..., 2] * (b[..., 0] * c[..., 1] - b[..., 1] * c[..., 0]))


def _angle_at(p, a, b, signed=False):
    """Hyperbolic angle at ``p`` between the geodesics to ``a`` and ``b`` (on H^2)."""
    ta = a + lorentz_inner(p, a)[..., None] * p        # tangent directions at p
    tb = b + lorentz_inner(p, b)[..., None] * p
    sin = _det3(p, ta, tb)
    cos = lorentz_inner(ta, tb)
    return np.arctan2(sin if signed else np.abs(sin), cos)


def closed_form_coordinates(points, polygon, kind="mean_value"):
    """The paper's closed forms (10), (12), (14), on the hyperboloid.

    A direct transcription with hyperbolic distances ``theta_i`` and angles
    (``lambda_i = omega_i / sum_j cosh(theta_j) omega_j``), as an independent
    reference for :func:`barycentric_coordinates` away from the boundary.
    Points strictly inside the polygon (Wachspress and discrete harmonic: a
    convex polygon); NaN where :func:`barycentric_coordinates` gives NaN
    (outside, for those two).

    It is not accurate near the polygon's vertices and edges, nor near the
    rim, where :func:`barycentric_coordinates` is: the angles and
    ``1/sinh(theta)`` of a nearly degenerate triangle cancel.  Measured
    against :func:`barycentric_coordinates` (a regular pentagon of Poincare
    radius 0.5, a point at hyperbolic distance ``delta`` from a vertex or an
    edge), the largest error is:

    ==========================  =======  =======  =======  =======
    kind, near                  1e-6     1e-8     1e-10    1e-12
    ==========================  =======  =======  =======  =======
    mean value, vertex          1e-9     3e-8     4e-8     4e-8
    mean value, edge            1e-15    1e-15    1e-15    1e-15
    Wachspress, vertex          2e-9     1e-7     1e-5     1e-3
    Wachspress, edge            2e-11    3e-9     2e-7     4e-5
    discrete harmonic, vertex   1e-15    1e-15    1e-15    1e-15
    discrete harmonic, edge     2e-11    3e-9     2e-7     4e-5
    ==========================  =======  =======  =======  =======

    Examples
    --------
    >>> from hyperbary import convert
    >>> sq = convert(0.5 * np.array([[1, 0], [0, 1], [-1, 0], [0, -1]]), "poincare", "hyperboloid")
    >>> v = convert([0.1, 0.05], "poincare", "hyperboloid")
    >>> bool(np.allclose(closed_form_coordinates(v, sq, "wachspress"),
    ...                  wachspress_coordinates(v, sq, model="hyperboloid")))
    True
    """
    check_choice(kind, "kind", KINDS)
    check_polygon(polygon, "hyperboloid", convex=kind != "mean_value")
    V = np.asarray(polygon, dtype=np.float64)
    v = as_model_points(points, "points", "hyperboloid")[..., None, :]       # (..., 1, 3)
    Vn = np.roll(V, -1, axis=0)
    cosh_t = np.maximum(-lorentz_inner(v, V), 1.0)                             # clamp for arccosh
    theta = np.arccosh(cosh_t)
    with np.errstate(divide="ignore", invalid="ignore"):
        if kind == "mean_value":
            alpha = _angle_at(v, V, Vn, signed=True)
            t = np.tan(alpha / 2.0)
            omega = (np.roll(t, 1, axis=-1) + t) / np.sinh(theta)
        else:
            vb = np.broadcast_to(v, np.broadcast_shapes(v.shape, V.shape))
            delta = _angle_at(V, vb, Vn)        # at v_i in (v, v_i, v_{i+1})
            gamma = _angle_at(Vn, vb, V)        # at v_{i+1} in (v, v_i, v_{i+1})
            cot_d, cot_g = 1.0 / np.tan(delta), 1.0 / np.tan(gamma)
            if kind == "wachspress":
                omega = (np.roll(cot_g, 1, axis=-1) + cot_d) / np.sinh(theta) ** 2
            else:
                omega = (np.roll(cot_d / cosh_t, 1, axis=-1) + cot_g / np.roll(cosh_t, -1, axis=-1)) / cosh_t
        lam = omega / (cosh_t * omega).sum(axis=-1, keepdims=True)
    # NaN exactly where the main API is (outside for Wachspress / discrete harmonic, and
    # where mean value extrapolation has no digits): a reference, not a second opinion
    lam[np.isnan(barycentric_coordinates(v[..., 0, :], V, kind, "hyperboloid")).any(axis=-1)] = np.nan
    return lam

