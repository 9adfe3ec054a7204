"""
Fig. 4: a {7,3} tiling with a motif
===================================

A regular tiling of the hyperbolic plane by heptagons, three at each vertex, and a motif
drawn in the central tile carried into every tile by its Lorentz-invariant coordinates
with respect to the tile (:func:`hyperbary.tiled_motif`).  Morphing the motif in the
central tile morphs it in all of them (:func:`hyperbary.animated_tiling`, as in the
animation of ``hyperbary demo``).
"""

import numpy as np

import hyperbary as hb
import hyperbary.plot as hp

T = hb.regular_tiling(7, 3, 3)
print(len(T.transforms), "tiles; inradius of a tile:", round(float(T.inradius()), 4))

# %%
# Two motifs inside the central tile: a seven-armed star and the letter S, scaled to
# the tile's Poincaré inradius.
r = np.tanh(0.5 * T.inradius())
a = hb.star_curve(120, arms=7, inner=0.25 * r, outer=0.65 * r, rotation=np.pi / 7)
b = hb.glyph_curve("S", 120, radius=0.6 * r)
a, b = hb.align_curves(a, b, orientation="same")

fig_star = hp.tiling_figure(T, hb.tiled_motif(a, T), title="{7,3}: a star in every tile")

# %%
# Halfway through the morph from the star to the S, in every tile at once.
M = hb.animated_tiling(a, b, T, [0.5])[0]
fig_half = hp.tiling_figure(T, M, title="{7,3}: the motif halfway to an S")
