"""hyperbary: hyperbolic barycentric coordinates and their applications.

Mean value, Wachspress and discrete harmonic coordinates on the hyperboloid,
the Poincare disk and the Klein disk (Bensad & Ikemakhen, CAGD 2022), with the
planar families under the same API, and the applications built on them.
"""

from ._backends import get_backend, set_backend, use_backend
from .models import MODELS, convert, distance, lorentz_inner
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
    closed_form_coordinates,
    discrete_harmonic_coordinates,
    gnomonic_projection,
    lift_planar,
    mean_value_coordinates,
    reconstruct,
    wachspress_coordinates,
)
# [core-exports]
from .param import (
    TutteSolver,
    available_solvers,
    boundary_loop,
    boundary_positions,
    disk_surface,
    parameterization_quality,
    parameterize,
    tutte_weights,
)
from .mesh import validated_disk_mesh
from .io.meshes import read_mesh, write_obj
from .param import parameterize_batch
# [param-exports]
# [deform-exports]
from .deform import (
    CageDeformation,
    InverseReport,
    NotInvertibleWarning,
    checkerboard_image,
    disk_from_pixels,
    example_cages,
    interpolated_cages,
    pixels_from_disk,
    warp_image,
    warp_image_to_file,
)
# [morph-exports]
from .morph import (
    align_curves,
    blob_curve,
    enclosing_cage,
    glyph_curve,
    intrinsic_description,
    morph_curves,
    read_curve,
    resample_curve,
    self_intersecting_frames,
    self_intersections,
    star_curve,
    write_curve,
)
# [tiling-exports]
from .tiling import RegularTiling, animated_tiling, regular_polygon, regular_tiling, tiled_motif

__version__ = "0.1.0"

__all__ = [
    "get_backend", "set_backend", "use_backend",
    "MODELS", "convert", "distance", "lorentz_inner",
    "Mobius", "apply_lorentz", "boost", "boost_to_apex", "is_lorentz",
    "lorentz_to_mobius", "mobius_to_lorentz", "mobius_translation", "reflection", "rotation",
    "geodesic", "geodesic_polyline",
    "polygon_self_intersections", "is_convex_polygon", "polygon_signed_area",
    "triangle_coordinates",
    "KINDS", "barycentric_coordinates", "check_polygon", "closed_form_coordinates",
    "discrete_harmonic_coordinates", "gnomonic_projection", "lift_planar",
    "mean_value_coordinates", "reconstruct", "wachspress_coordinates",
    # [core-all]
    "TutteSolver", "boundary_loop", "boundary_positions", "disk_surface",
    "parameterization_quality", "parameterize", "tutte_weights",
    "read_mesh", "validated_disk_mesh", "write_obj",
    "available_solvers", "parameterize_batch",
    # [param-all]
    # [deform-all]
    "CageDeformation", "InverseReport", "NotInvertibleWarning", "checkerboard_image",
    "disk_from_pixels", "example_cages", "interpolated_cages", "pixels_from_disk", "warp_image",
    "warp_image_to_file",
    # [morph-all]
    "align_curves", "blob_curve", "enclosing_cage", "glyph_curve", "intrinsic_description",
    "morph_curves", "read_curve", "resample_curve", "self_intersecting_frames", "self_intersections",
    "star_curve", "write_curve",
    # [tiling-all]
    "RegularTiling", "animated_tiling", "regular_polygon", "regular_tiling", "tiled_motif",
]
