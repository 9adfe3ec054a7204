"""Uniformization of triangle meshes: surfaces of Euler characteristic < 0 in the
hyperbolic plane; closed surfaces of genus 0 on the sphere and of genus 1 on a flat torus.

``uniformize(V, F)`` computes the discrete conformal hyperbolic metric of a
closed surface of genus >= 2 (or of a surface with boundary and chi < 0, the
boundary made geodesic), lays a fundamental domain out in the Poincare disk
and returns its deck group (side pairings, a canonical basis or the boundary
holonomies).  ``universal_cover`` tiles the disk with copies of the domain.
``uniformize_sphere`` (genus 0) and ``uniformize_torus`` (genus 1, with its
lattice and modulus) cover the other closed surfaces, on the Euclidean
discrete conformal metric of :mod:`~hyperbary.surface.euclidean`;
``uniformize_annulus`` puts an annulus (genus 0, two boundary loops) on its
flat cylinder, with its modulus; ``uniformize`` sends a closed genus-0 or
genus-1 mesh and an annulus to them (``.geometry`` of every result:
"spherical", "euclidean" or "hyperbolic").
"""

from .topology import SurfaceTopology, check_hyperbolic, cut_graph, half_edges, orient_faces, surface_topology
from .layout import corner_angles, layout_metric
from .group import commutator_product, isometry_from_frames, lorentz_inverse, translation_length
from .uniformize import Uniformization, UniversalCover, layout_quality, uniformize, universal_cover
from .examples import genus_surface
from .euclidean import EuclideanMetric, euclidean_metric
from .spherical import SphericalUniformization, uniformize_sphere
from .flat import FlatUniformization, torus_of_revolution, torus_of_revolution_modulus, uniformize_torus
from .cylinder import (CylinderUniformization, circular_cylinder, circular_cylinder_modulus, round_annulus,
                       round_annulus_modulus, uniformize_annulus)

__all__ = [
    "uniformize", "Uniformization", "universal_cover", "UniversalCover", "layout_quality",
    "surface_topology", "SurfaceTopology", "check_hyperbolic", "orient_faces", "cut_graph", "half_edges",
    "layout_metric", "corner_angles",
    "commutator_product", "isometry_from_frames", "lorentz_inverse", "translation_length",
    "genus_surface",
    "uniformize_sphere", "SphericalUniformization", "uniformize_torus", "FlatUniformization",
    "euclidean_metric", "EuclideanMetric", "torus_of_revolution", "torus_of_revolution_modulus",
    "uniformize_annulus", "CylinderUniformization", "round_annulus", "round_annulus_modulus",
    "circular_cylinder", "circular_cylinder_modulus",
]
