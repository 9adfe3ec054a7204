"""Pictures of everything the library computes (matplotlib, no pyplot state).

Every function draws on a :class:`matplotlib.figure.Figure` made by
:func:`new_figure` (an Agg canvas of its own), so importing this package
never switches the caller's matplotlib backend; ``fig.savefig(path)`` writes
a tight figure.

Examples
--------
>>> import numpy as np, hyperbary.plot as hp
>>> fig = hp.new_figure((3, 3))
>>> ax = hp.disk_axes(fig.add_subplot(), title="a triangle")
>>> _ = hp.draw_geodesic_polygon(ax, np.array([[0.0, 0.0], [0.6, 0.0], [0.0, 0.6]]))
"""

from .animation import check_animation_path, figure_frames, write_animation
from .base import (SphereView, as_disk, closed_curve, disk_axes, draw_geodesic_polygon, geodesic_edges, new_figure,
                   save_figure)
from .coordinates import VERTEX_COLOURS, coordinate_field_figure, disk_grid, models_figure
from .deform import deformation_figure, show_disk_image
from .geometries import (cylinder_checkerboard_figure, cylinder_strip_figure, sphere_checkerboard_figure,
                         torus_checkerboard_figure, torus_lattice_figure)
from .morph import morph_animation, morph_strip_figure
from .param import draw_checkered_surface, draw_disk_mesh, hyperbolic_checkerboard, parameterization_figures
from .surface import textured_surface_figure, universal_cover_figure
from .tiling import tiling_animation, tiling_figure

__all__ = [
    "new_figure", "disk_axes", "draw_geodesic_polygon", "geodesic_edges", "save_figure", "as_disk",
    "closed_curve", "SphereView",
    "figure_frames", "check_animation_path", "write_animation",
    "disk_grid", "coordinate_field_figure", "models_figure", "VERTEX_COLOURS",
    "draw_disk_mesh", "hyperbolic_checkerboard", "draw_checkered_surface", "parameterization_figures",
    "show_disk_image", "deformation_figure",
    "morph_strip_figure", "morph_animation",
    "tiling_figure", "tiling_animation",
    "universal_cover_figure", "textured_surface_figure",
    "sphere_checkerboard_figure", "torus_lattice_figure", "torus_checkerboard_figure",
    "cylinder_strip_figure", "cylinder_checkerboard_figure",
]
