"""Hyperbolic mesh parameterization into the Poincare disk (Section 7.1, Fig. 8).

Modules, from the bottom up: :mod:`~hyperbary.param.weights` (Tutte weights),
:mod:`~hyperbary.param.boundary` (where the boundary loop goes),
:mod:`~hyperbary.param.solvers` (the linear solvers behind one interface),
:mod:`~hyperbary.param.quality` (flips and distortion),
:mod:`~hyperbary.param.tutte` (:class:`TutteSolver`, :func:`parameterize`) and
:mod:`~hyperbary.param.batch` (many meshes on a Dask cluster).  The mesh
checks are in :mod:`hyperbary.mesh`.
"""

from ..mesh import boundary_loop
from ._examples import disk_surface
from .boundary import BOUNDARY_KINDS, DEFAULT_RADIUS, boundary_positions
from .quality import ParameterizationQuality, parameterization_quality, quality_of
from .solvers import SOLVERS, available_solvers
from .tutte import METHODS, TutteSolver, parameterize
from .weights import WEIGHT_KINDS, tutte_weights
from .batch import parameterize_batch

# the CLI's name for quality_of until it imports the public one
_quality = quality_of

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
    "disk_surface",
    "parameterization_quality",
    "parameterize",
    "parameterize_batch",
    "quality_of",
    "tutte_weights",
]
