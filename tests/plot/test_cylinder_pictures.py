"""Pictures of an annulus's flat cylinder: the strip with its period rectangle, square cells."""

import numpy as np

from hyperbary.plot import cylinder_checkerboard_figure, cylinder_strip_figure
from hyperbary.surface.cylinder import circular_cylinder, uniformize_annulus


def test_strip_shows_the_period_rectangle_and_square_cells():
    V, F = circular_cylinder(9, 24, 1.0, 1.5)
    C = uniformize_annulus(V, F)
    fig = cylinder_strip_figure(C)
    ax = fig.axes[0]
    red = ax.lines[-1].get_xydata()
    np.testing.assert_allclose(red, [[0, 0], [1, 0], [1, C.modulus], [0, C.modulus], [0, 0]])
    cells = int(min(64, max(8, np.ceil(4.0 / C.modulus))))
    rows = int(round(cells * C.modulus))
    assert f"{cells} x {rows} square cells" in fig._suptitle.get_text()
    assert abs((1 / cells) / (C.modulus / rows) - 1) < 0.1            # (nearly) square cells
    assert len(cylinder_checkerboard_figure(V, F, C, level=2).axes) == 1
