"""How good a parameterization into the Poincare disk is: flips,
degenerate triangles, area and conformal distortion, boundary error."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._tolerances import PARAM_DEGENERATE_AREA_TOL
from .._validate import as_float_array, one_minus_norm2
from ..mesh import validated_disk_mesh
from ..models import distance, from_disk, to_disk
from .boundary import DEFAULT_RADIUS, loop_positions

__all__ = ["ParameterizationQuality", "parameterization_quality", "quality_of", "signed_hyperbolic_areas"]


@dataclass(frozen=True)
class ParameterizationQuality:
    """How good a parameterization is.

    Attributes
    ----------
    faces : int
    flipped : int
        Geodesic triangles with negative orientation.
    degenerate : int
        Geodesic triangles with hyperbolic area below
        ``PARAM_DEGENERATE_AREA_TOL`` times the mean (either orientation).
    area_distortion : tuple (min, median, max)
        Per face, (hyperbolic area / total) / (3-D area / total); 1 is ideal.
    conformal_distortion : tuple (min, median, max)
        Per face, sigma_1 / sigma_2 of the piecewise-linear map from the
        3-D triangle to the disk triangle (>= 1; 1 is conformal).  The disk
        is a conformal model, so this is the hyperbolic angle distortion.
    boundary_error : float or None
        Largest hyperbolic distance from a boundary vertex to its target
        position (when a target was given).
    hyperbolic_area : float
        Total hyperbolic area of the image.
    """

    faces: int
    flipped: int
    degenerate: int
    area_distortion: tuple
    conformal_distortion: tuple
    boundary_error: float | None
    hyperbolic_area: float

    def lines(self):
        """The figures as printable lines."""
        ad, cd = self.area_distortion, self.conformal_distortion
        out = [
            f"faces                {self.faces}",
            f"flipped triangles    {self.flipped}",
            f"degenerate triangles {self.degenerate}",
            f"hyperbolic area      {self.hyperbolic_area:.6g}",
            f"area distortion      min {ad[0]:.4g}  median {ad[1]:.4g}  max {ad[2]:.4g}",
            f"conformal distortion min {cd[0]:.4g}  median {cd[1]:.4g}  max {cd[2]:.4g}",
        ]
        if self.boundary_error is not None:
            out.append(f"boundary error       {self.boundary_error:.3g} (hyperbolic distance)")
        return out

    def __str__(self):
        return "\n".join(self.lines())


def signed_hyperbolic_areas(U):
    """Signed areas of the geodesic triangles with Poincare vertices ``U``.

    On the hyperboloid, tan(A/2) = det[X1 X2 X3] / (1 + cosh a + cosh b + cosh c)
    (the hyperbolic analogue of Van Oosterom-Strackee); the sign of the
    determinant is the orientation of the (straight) Klein triangle.

    Parameters
    ----------
    U : ndarray, shape (m, 3, 2)
        Poincare coordinates of the triangles' vertices.

    Returns
    -------
    ndarray, shape (m,)
        Positive for counterclockwise triangles.

    Examples
    --------
    >>> U = np.array([[[0.0, 0.0], [0.5, 0.0], [0.0, 0.5]]])
    >>> A = signed_hyperbolic_areas(U)
    >>> bool(A[0] > 0), bool(signed_hyperbolic_areas(U[:, ::-1])[0] < 0)
    (True, True)
    """
    u, s = to_disk(U, "poincare")
    X = from_disk(u, s, "hyperboloid")                  # (m, 3, 3)
    det = np.linalg.det(X)
    ch = lambda p, q: 1.0 + 2.0 * np.sum((U[:, p] - U[:, q]) ** 2, axis=-1) / (s[:, p] * s[:, q])  # noqa: E731
    den = 1.0 + ch(0, 1) + ch(1, 2) + ch(2, 0)
    return 2.0 * np.arctan2(det, den)


def _stats(x):
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return (float("nan"),) * 3
    return (float(np.min(x)), float(np.median(x)), float(np.max(x)))


def parameterization_quality(V, F, UV, boundary=None, radius=DEFAULT_RADIUS, sides=None):
    """Flips, degeneracies and distortion of a parameterization into D.

    Parameters
    ----------
    V : array_like, shape (n, 3), float
    F : array_like, shape (m, 3), int
    UV : array_like, shape (n, 2)
        Poincare coordinates (rows of unreferenced vertices are ignored).
    boundary, radius, sides : optional
        The intended boundary (as in :func:`parameterize`); when given, the
        boundary error is measured against it.

    Returns
    -------
    ParameterizationQuality

    Examples
    --------
    >>> from hyperbary.data import disk_surface
    >>> from hyperbary.param import parameterize
    >>> V, F = disk_surface(300)
    >>> q = parameterization_quality(V, F, parameterize(V, F), boundary="circle")
    >>> q.flipped, q.degenerate, q.boundary_error < 1e-12
    (0, 0, True)
    """
    return quality_of(validated_disk_mesh(V, F), UV, boundary, radius, sides)


def quality_of(mesh, UV, boundary=None, radius=DEFAULT_RADIUS, sides=None):
    """:func:`parameterization_quality` of an already checked mesh (no second check).

    Parameters
    ----------
    mesh : hyperbary.mesh.DiskMesh
        From :func:`hyperbary.mesh.validated_disk_mesh`.
    UV, boundary, radius, sides
        As in :func:`parameterization_quality`.

    Returns
    -------
    ParameterizationQuality

    Examples
    --------
    >>> from hyperbary.mesh import validated_disk_mesh
    >>> from hyperbary.data import disk_surface
    >>> from hyperbary.param import parameterize
    >>> V, F = disk_surface(200)
    >>> quality_of(validated_disk_mesh(V, F), parameterize(V, F)).flipped
    0
    """
    V, F = mesh.V, mesh.F
    UV = as_float_array(UV, "UV", finite=False)
    if UV.shape != (mesh.n, 2):
        raise ValueError(f"UV must have shape ({mesh.n}, 2); got {UV.shape}")
    used = np.unique(F)
    if not np.all(np.isfinite(UV[used])):
        raise ValueError("UV has NaN or infinite rows for vertices that faces use")
    if np.any(one_minus_norm2(UV[used]) <= 0.0):
        raise ValueError("UV must lie strictly inside the unit disk (Poincare coordinates)")
    U = UV[F]
    A_h = signed_hyperbolic_areas(U)
    P = V[F]
    n3 = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    A_3 = 0.5 * np.linalg.norm(n3, axis=1)
    mean_abs = np.mean(np.abs(A_h))
    degenerate = np.abs(A_h) <= PARAM_DEGENERATE_AREA_TOL * mean_abs
    flipped = (A_h < 0) & ~degenerate
    with np.errstate(divide="ignore", invalid="ignore"):
        area_ratio = (A_h / A_h.sum()) / (A_3 / A_3.sum())
        # affine map from the 3-D triangle (in its own plane) to the disk triangle
        e1 = P[:, 1] - P[:, 0]
        e2 = P[:, 2] - P[:, 0]
        l1 = np.linalg.norm(e1, axis=1)
        x2 = np.einsum("ij,ij->i", e2, e1) / l1
        y2 = 2.0 * A_3 / l1
        d1 = U[:, 1] - U[:, 0]
        d2 = U[:, 2] - U[:, 0]
        # J [l1 x2; 0 y2] = [d1 d2]  ->  J = [d1, (d2 - x2 d1 / l1) / y2] columnwise
        c1 = d1 / l1[:, None]
        c2 = (d2 - x2[:, None] * c1) / y2[:, None]
        # singular values of [[a, b], [c, d]] without cancellation: sigma = Q +- R
        a_, b_, c_, d_ = c1[:, 0], c2[:, 0], c1[:, 1], c2[:, 1]
        Q = np.hypot(0.5 * (a_ + d_), 0.5 * (c_ - b_))
        R = np.hypot(0.5 * (a_ - d_), 0.5 * (c_ + b_))
        conformal = (Q + R) / np.abs(Q - R)
    b_err = None
    if boundary is not None:
        target = loop_positions(V, mesh.loop, boundary, radius, sides)
        b_err = float(np.max(distance(UV[mesh.loop], target)))
    return ParameterizationQuality(
        faces=len(F), flipped=int(flipped.sum()), degenerate=int(degenerate.sum()),
        area_distortion=_stats(area_ratio), conformal_distortion=_stats(conformal),
        boundary_error=b_err, hyperbolic_area=float(A_h.sum()))
