"""
The intrinsic morph
===================

The paper's morph interpolates the points, and an intermediate curve can cross itself.
``method="intrinsic"`` interpolates the curve's hyperbolic edge lengths and turning angles
instead (then closes it and places it with the cage), and crosses itself less.
"""

import numpy as np

import hyperbary as hb
import hyperbary.plot as hp

c0 = hb.glyph_curve("G", 200, radius=0.45)
c1 = hb.glyph_curve("Q", 200, radius=0.45)
c0, c1 = hb.align_curves(c0, c1, orientation="same")
cage = hb.enclosing_cage([c0, c1], sides=8)
t = np.linspace(0.0, 1.0, 6)

strips = {}
for method in ("paper", "intrinsic"):
    F = hb.morph_curves(c0, c1, cage, t, method=method)
    flags = hb.self_intersecting_frames(F)
    strips[method] = (F, flags)
    print(f"{method:9s}: {int(np.sum(flags))} of {len(t)} frames cross themselves")
fig = hp.morph_strip_figure(strips, cage, t, title="paper vs intrinsic (red: crosses itself)")
