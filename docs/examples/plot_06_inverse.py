"""
The exact inverse of a cage deformation
=======================================

:meth:`hyperbary.CageDeformation.inverse` solves ``f(x) = y`` by Newton's method in the
disk, to 1e-10 in the hyperbolic metric, and reports what it could not invert
(:class:`hyperbary.InverseReport`): points outside the target cage are not attempted.
"""

import numpy as np

import hyperbary as hb
import hyperbary.plot as hp

P, Q = hb.example_cages()
f = hb.CageDeformation(P, Q, "mean_value")

rng = np.random.default_rng(0)
y = rng.uniform(-0.9, 0.9, (2000, 2))
y = y[np.hypot(*y.T) < 0.95]
x, report = f.inverse(y, errors="nan", full_output=True)
ok = report.converged
print(f"{int(ok.sum())} inverted, {int(report.outside.sum())} outside Q, "
      f"max Newton iterations {int(report.iterations[ok].max())}")
print("max d(f(x), y) =", float(hb.distance(f(x[ok]), y[ok]).max()))

# %%
# The points of Q's inside (left) and their preimages in P (right).
fig = hp.new_figure((8.0, 4.0))
axl, axr = fig.subplots(1, 2)
for ax, pts, cage, title in ((axl, y[ok], Q, "y inside Q"), (axr, x[ok], P, "x = f^-1(y) inside P")):
    hp.disk_axes(ax, title=title)
    hp.draw_geodesic_polygon(ax, cage, color="k", lw=1.2)
    ax.scatter(*pts.T, s=2, c=np.arctan2(y[ok, 1], y[ok, 0]), cmap="twilight")
fig.tight_layout()
