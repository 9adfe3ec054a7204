"""
The Klein method vs the paper's Poincaré system
===============================================

The paper's system (20) makes every interior vertex a Euclidean combination of its
neighbours *in the Poincaré disk*.  Geodesics there are circular arcs that bow toward the
centre, so nothing prevents geodesic triangles from overlapping: on a hyperbolic square
of radius 8 (corners near the rim) many triangles flip, and :func:`hyperbary.parameterize`
warns with their number.  The Klein method, the library's default, solves the same kind
of system in the Klein model and flips none.
"""

import warnings

import numpy as np

import hyperbary as hb
import hyperbary.plot as hp
from hyperbary.param.quality import signed_hyperbolic_areas

V, F = hb.disk_surface(300)
loop = hb.boundary_loop(F)
layouts = {}
for method in ("poincare", "klein"):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        layouts[method] = hb.parameterize(V, F, boundary="square", radius=8.0, method=method)
    q = hb.parameterization_quality(V, F, layouts[method])
    print(f"{method:8s}: {q.flipped} of {q.faces} triangles flipped")
    for w in caught:
        print("  warning:", w.message)

# %%
# Flipped triangles in orange (negative hyperbolic orientation); the boundary in red.
fig = hp.new_figure((8.0, 4.0))
for ax, (method, UV) in zip(fig.subplots(1, 2), layouts.items()):
    hp.disk_axes(ax, title=f'method="{method}"')
    hp.draw_disk_mesh(ax, UV, F, boundary=loop)
    flipped = signed_hyperbolic_areas(UV[F]) < 0
    for tri in UV[F[flipped]]:
        ax.fill(*tri.T, color="tab:orange", alpha=0.9, lw=0)
    ax.text(0.0, -1.08, f"{int(np.sum(flipped))} flipped", ha="center", fontsize=9)
fig.tight_layout()
