"""Hyperbolic mesh parameterization into the Poincare disk (Section 7.1, Fig. 8).

Modules, from the bottom up: :mod:`~hyperbary.param.weights` (Tutte weights),
:mod:`~hyperbary.param.boundary` (where the boundary loop goes),
:mod:`~hyperbary.param.quality` (flips and distortion),
:mod:`~hyperbary.param.tutte` (:class:`TutteSolver`, :func:`parameterize`).  The mesh
checks are in :mod:`hyperbary.mesh`, the linear solvers (behind one interface, shared with
:mod:`hyperbary.surface`) in :mod:`hyperbary.linalg`; many meshes on a Dask cluster in
:mod:`hyperbary.batch`.
"""

from ..mesh import boundary_loop
from .boundary import BOUNDARY_KINDS, DEFAULT_RADIUS, boundary_positions
from .quality import ParameterizationQuality, parameterization_quality, quality_of
from ..linalg import SOLVERS, available_solvers
from .tutte import METHODS, TutteSolver, parameterize
from .weights import WEIGHT_KINDS, tutte_weights

__all__ = [
    "BOUNDARY_KINDS",
    "DEFAULT_RADIUS",
    "METHODS",
    "SOLVERS",
    "WEIGHT_KINDS",
    "ParameterizationQuality",
    "TutteSolver",
    "available_solvers",
    "boundary_loop",
    "boundary_positions",
    "parameterization_quality",
    "parameterize",
    "quality_of",
    "tutte_weights",
]
