"""Hyperbolic cage deformation of points, meshes and images (Section 7.2, Fig. 7).

Two geodesic polygons of the Poincare disk with the same number of vertices,
a *source* cage ``P = [p_1 ... p_n]`` and a *target* cage ``Q = [q_1 ... q_n]``,
define a map of the disk that carries ``P`` onto (roughly) ``Q``:

``model="poincare"`` (the paper's map)
    ``f(u) = sum_i phi_i(u; P) q_i``, ``phi`` the Poincare disk coordinates
    (eq. 15).  They use Euclidean norms, so this map does **not** commute
    with the isometries of the disk, and it does not map the geodesic edges
    of ``P`` onto those of ``Q``.
``model="hyperboloid"``
    ``f(v) = normalize(sum_i lambda_i(v; P) Q~_i)``, ``lambda`` the hyperboloid
    coordinates (eq. 9), ``Q~`` the target cage lifted to H^2 and
    ``normalize(X) = X / sqrt(-<X, X>)``.  It commutes with every isometry
    (moving ``u``, ``P`` and ``Q`` by one Moebius map moves ``f(u)`` by it) and
    maps each geodesic edge of ``P`` onto the matching edge of ``Q``.

Both take and return disk points; both satisfy ``f(p_i) = q_i`` and are the
identity when ``P = Q``.  Mean value coordinates (the default) extrapolate,
so ``f`` is defined on the whole disk; Wachspress and discrete harmonic
coordinates need convex cages and define ``f`` inside ``P`` only.

:class:`CageDeformation` is the map (call it on points or mesh vertices) and
its exact inverse on ``Q`` (Newton's method on ``f``); :func:`warp_image`
deforms a picture with it, and :func:`warp_image_to_file` one too large for
memory, tile by tile.  The map takes arrays of any array-API library
(PyTorch, ...: differentiable with respect to the points and both cages,
so cages can be fitted by optimisation) and dask arrays (lazily).

Layout
------
``cage`` (:class:`CageDeformation`: validation and the forward map),
``forward`` (the map on prepared cages, NumPy or compiled), ``inverse``
(Newton's method, :class:`InverseStatus`, :class:`InverseReport`), ``warp``
(image warps and the pixel convention, see there); the compiled kernels live
in :mod:`hyperbary._backends.deform_kernels`.

Speed
-----
The inverse needs ``f`` and its Jacobian at every pixel.  With numba
installed (the ``[fast]`` extra) and chosen (:func:`hyperbary.set_backend`)
a compiled, multi-threaded kernel evaluates
them, the Jacobian analytically (forward-mode derivatives through the
per-query kernel); for an image it walks down strips of ``DEFORM_LANES``
columns as vector lanes, predicting each pixel's preimage from the rows above
(error ~h^4 in the pixel size h), so that at most one Newton step, checked by
the full convergence test, usually suffices.  Without numba a
NumPy version of the same formulas (Jacobian by differences) does it
(slower, same results to the inverse's tolerance).  Both follow the core's rim-accurate evaluation
(Moebius translation of the cage to the query, planar coordinates of the
Klein image there), so ``f`` here is the ``f`` of
:func:`hyperbary.barycentric_coordinates` to ~1e-15.
"""

from .cage import DEFORM_MODELS, CageDeformation, interpolated_cages
from .inverse import InverseReport, InverseStatus, NotInvertibleWarning
from .warp import OUTSIDE_CHOICES, disk_from_pixels, pixels_from_disk, warp_image, warp_image_to_file

__all__ = [
    "CageDeformation",
    "InverseReport",
    "InverseStatus",
    "NotInvertibleWarning",
    "warp_image",
    "warp_image_to_file",
    "disk_from_pixels",
    "pixels_from_disk",
    "interpolated_cages",
    "DEFORM_MODELS",
    "OUTSIDE_CHOICES",
]
