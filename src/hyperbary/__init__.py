"""hyperbary: hyperbolic barycentric coordinates and their applications.

Mean value, Wachspress and discrete harmonic coordinates on the hyperboloid,
the Poincare disk and the Klein disk (Bensad & Ikemakhen, CAGD 2022), with the
planar families under the same API, and the applications built on them.
"""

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
# [param-exports]
# [deform-exports]
# [morph-exports]
# [tiling-exports]

__version__ = "0.1.0"

__all__ = [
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
    # [param-all]
    # [deform-all]
    # [morph-all]
    # [tiling-all]
]
