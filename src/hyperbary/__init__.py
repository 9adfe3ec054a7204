"""hyperbary: hyperbolic barycentric coordinates and their applications.

Mean value, Wachspress and discrete harmonic coordinates on the hyperboloid,
the Poincare disk and the Klein disk (Bensad & Ikemakhen, CAGD 2022), with the
planar families under the same API, and the applications built on them.

The layers, bottom to top (a module imports only from the layers below it):
the core (``models``, ``isometries``, ``geodesics``, ``planar``, ``triangle``,
``coordinates``) with its compiled and array-API ``_backends``; ``io`` (file
formats); ``mesh`` (half-edges, topology); the applications (``param``,
``deform``, ``morph``, ``tiling``, ``surface``); ``data`` (built-in examples);
``plot``; ``batch`` (many meshes on Dask); ``cli``.  Everything public is
re-exported here.
"""

from ._backends import get_backend, set_backend, use_backend
from .models import GEOMETRIES, MODELS, SPHERE_MODEL, convert, distance, lorentz_inner, sphere_distance
from .isometries import (
    Mobius,
    apply_lorentz,
    boost,
    boost_to_apex,
    is_lorentz,
    lorentz_to_mobius,
    mobius_to_lorentz,
    mobius_translation,
    reflection,
    rotation,
)
from .geodesics import geodesic, geodesic_polyline
from .planar import polygon_self_intersections, is_convex_polygon, polygon_signed_area
from .triangle import triangle_coordinates
from .coordinates import (
    KINDS,
    barycentric_coordinates,
    check_polygon,
    check_sphere_polygon,
    closed_form_coordinates,
    discrete_harmonic_coordinates,
    gnomonic_projection,
    lift_planar,
    mean_value_coordinates,
    reconstruct,
    wachspress_coordinates,
)
from .param import (
    TutteSolver,
    available_solvers,
    boundary_loop,
    boundary_positions,
    parameterization_quality,
    parameterize,
    tutte_weights,
)
from .mesh import validated_disk_mesh
from .io.meshes import read_mesh, write_obj
from .batch import parameterize_batch
from .deform import (
    CageDeformation,
    InverseReport,
    InverseStatus,
    NotInvertibleWarning,
    disk_from_pixels,
    interpolated_cages,
    pixels_from_disk,
    warp_image,
    warp_image_to_file,
)
from .morph import (
    align_curves,
    enclosing_cage,
    intrinsic_description,
    morph_curves,
    resample_curve,
    self_intersecting_frames,
    self_intersections,
)
from .tiling import RegularTiling, animated_tiling, regular_polygon, regular_tiling, tiled_motif
from .surface import (CylinderUniformization, FlatUniformization, SphericalUniformization, Uniformization,
                      UniversalCover, circular_cylinder, circular_cylinder_modulus, genus_surface, round_annulus,
                      round_annulus_modulus, surface_topology, uniformize, uniformize_annulus, uniformize_sphere,
                      uniformize_torus, universal_cover)
from .data import blob_curve, checkerboard_image, disk_surface, example_cages, glyph_curve, star_curve
from .io import read_curve, read_image, read_points, write_curve, write_points

__version__ = "0.1.0"

__all__ = [
    # backends
    "get_backend", "set_backend", "use_backend",
    # core
    "MODELS", "GEOMETRIES", "SPHERE_MODEL", "convert", "distance", "lorentz_inner", "sphere_distance",
    "Mobius", "apply_lorentz", "boost", "boost_to_apex", "is_lorentz",
    "lorentz_to_mobius", "mobius_to_lorentz", "mobius_translation", "reflection", "rotation",
    "geodesic", "geodesic_polyline",
    "polygon_self_intersections", "is_convex_polygon", "polygon_signed_area",
    "triangle_coordinates",
    "KINDS", "barycentric_coordinates", "check_polygon", "check_sphere_polygon", "closed_form_coordinates",
    "discrete_harmonic_coordinates", "gnomonic_projection", "lift_planar",
    "mean_value_coordinates", "reconstruct", "wachspress_coordinates",
    # parameterization
    "TutteSolver", "available_solvers", "boundary_loop", "boundary_positions",
    "parameterization_quality", "parameterize", "parameterize_batch", "tutte_weights",
    "validated_disk_mesh",
    # deformation
    "CageDeformation", "InverseReport", "InverseStatus", "NotInvertibleWarning", "disk_from_pixels",
    "interpolated_cages", "pixels_from_disk", "warp_image", "warp_image_to_file",
    # morphing and tilings
    "align_curves", "enclosing_cage", "intrinsic_description", "morph_curves", "resample_curve",
    "self_intersecting_frames", "self_intersections",
    "RegularTiling", "animated_tiling", "regular_polygon", "regular_tiling", "tiled_motif",
    # surfaces of negative Euler characteristic
    "Uniformization", "UniversalCover", "surface_topology", "uniformize", "universal_cover",
    # closed surfaces of genus 0 and 1
    "SphericalUniformization", "FlatUniformization", "uniformize_sphere", "uniformize_torus",
    "CylinderUniformization", "uniformize_annulus", "round_annulus", "round_annulus_modulus",
    "circular_cylinder", "circular_cylinder_modulus",
    # built-in data
    "blob_curve", "checkerboard_image", "disk_surface", "example_cages", "genus_surface", "glyph_curve",
    "star_curve",
    # files
    "read_curve", "read_image", "read_mesh", "read_points", "write_curve", "write_obj", "write_points",
]
