"""Reading and writing: meshes, point sets and curves, images.

One reader per kind of file, used by the library and every CLI command.
"""

from .atomic import atomic_output, output_transaction, same_file
from .images import PNG_DTYPES, read_image, write_png
from .points import CURVE_MODELS, POINT_SUFFIXES, read_curve, read_points, write_curve, write_points

__all__ = ["CURVE_MODELS", "POINT_SUFFIXES", "read_curve", "read_points", "write_curve", "write_points",
           "PNG_DTYPES", "read_image", "write_png", "atomic_output", "output_transaction", "same_file"]
