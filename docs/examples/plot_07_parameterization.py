"""
Fig. 8: hyperbolic parameterization of a mesh
=============================================

A disk-like triangle mesh laid out in the Poincaré disk (Section 7.1): the boundary on a
hyperbolic circle or a hyperbolic square, every interior vertex a combination of its
neighbours (Tutte).  The default ``method="klein"`` solves the system in the Klein model,
where a geodesically convex boundary is a convex polygon, so Tutte–Floater's theorem
guarantees an embedding: no triangle flips.
"""

import hyperbary as hb
import hyperbary.plot as hp

V, F = hb.disk_surface(800)
loop = hb.boundary_loop(F)
layouts = {name: hb.parameterize(V, F, boundary=name) for name in ("circle", "square")}
for name, UV in layouts.items():
    q = hb.parameterization_quality(V, F, UV)
    print(f"{name:6s}: {q.flipped} flipped of {q.faces}; conformal distortion (min, median, max) "
          f"{tuple(round(float(v), 3) for v in q.conformal_distortion)}")

# %%
# The layouts, every edge a geodesic arc.
fig = hp.new_figure((8.0, 4.0))
for ax, (name, UV) in zip(fig.subplots(1, 2), layouts.items()):
    hp.disk_axes(ax, title=f"hyperbolic {name}")
    hp.draw_disk_mesh(ax, UV, F, boundary=loop)
fig.tight_layout()

# %%
# The surface in 3-D, textured by a hyperbolic checkerboard through the square layout.
fig3 = hp.new_figure((5.0, 4.5))
ax3 = fig3.add_subplot(projection="3d")
hp.draw_checkered_surface(ax3, V, F, layouts["square"])
