"""
Figs. 5–6: morphing curves with a cage
======================================

The paper's morph (Section 7.3): both curves get coordinates with respect to one cage,
and the frames interpolate them.  In the Poincaré disk this equals pointwise Euclidean
interpolation of the curves, and on the hyperboloid pointwise geodesic interpolation,
whatever the cage.
"""

import numpy as np

import hyperbary as hb
import hyperbary.plot as hp

c0 = hb.glyph_curve("G", 200, radius=0.45)
c1 = hb.glyph_curve("Q", 200, radius=0.45)
c0, c1 = hb.align_curves(c0, c1, orientation="same")
cage = hb.enclosing_cage([c0, c1], sides=8)
t = np.linspace(0.0, 1.0, 6)

# %%
# The frames in the disk and through the hyperboloid.
strips = {}
for model in ("poincare", "hyperboloid"):
    a, b, C = (hb.convert(x, "poincare", model) for x in (c0, c1, cage))
    F = hb.morph_curves(a, b, C, t, model=model)
    strips[model] = (hb.convert(F, model, "poincare"), hb.self_intersecting_frames(F, model=model))
fig = hp.morph_strip_figure(strips, cage, t, title="the paper's morph (red: the curve crosses itself)")

# %%
# In the disk the frames are the pointwise Euclidean interpolation, exactly as the
# paper's Section 7.3 says.
F = hb.morph_curves(c0, c1, cage, t)
print("max |frame - ((1-t) c0 + t c1)| =", float(np.abs(F - ((1 - t)[:, None, None] * c0 + t[:, None, None] * c1)).max()))
