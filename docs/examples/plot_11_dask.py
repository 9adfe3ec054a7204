"""
Coordinates on a dask array
===========================

Pass a dask array of points and the coordinates come back as a lazy dask array, computed
chunk by chunk (the ``[dask]`` extra): arrays larger than memory, or work spread over a
``dask.distributed`` cluster.  The values are those of the NumPy call.
"""

import dask.array as da
import numpy as np

import hyperbary as hb
import hyperbary.plot as hp
from hyperbary.data import DEMO_PENTAGON

n = 400
xs = (np.arange(n) + 0.5) / n * 2 - 1
grid = np.stack(np.meshgrid(xs, xs[::-1]), axis=-1)                 # (n, n, 2), y up
inside = np.hypot(grid[..., 0], grid[..., 1]) < 0.999
grid = np.where(inside[..., None], grid, 0.0)                       # pixels off the disk: any valid point
points = da.from_array(grid, chunks=(100, 100, 2))                  # 16 chunks

phi = hb.barycentric_coordinates(points, DEMO_PENTAGON, kind="mean_value")
print(type(phi).__module__, type(phi).__name__, phi.shape, "in", phi.npartitions, "chunks (nothing computed yet)")
values = phi.compute()
same = np.array_equal(values, hb.barycentric_coordinates(grid, DEMO_PENTAGON, kind="mean_value"))
print("equal to the NumPy result:", same)

# %%
# The largest coordinate at each point, which vertex it belongs to as the hue.
best = np.argmax(values, axis=-1)
rgb = hp.VERTEX_COLOURS[best] * np.clip(values.max(axis=-1), 0, 1)[..., None] ** 0.5
rgb[~inside] = 1.0
fig = hp.new_figure((4.5, 4.5))
ax = hp.disk_axes(fig.add_subplot(), title="largest mean value coordinate (dask)")
ax.imshow(rgb, extent=(-1, 1, -1, 1))
hp.draw_geodesic_polygon(ax, DEMO_PENTAGON, color="k", lw=1.0)
