"""
Fig. 7: deforming a picture with a cage
=======================================

A map of the disk defined by two cages (Section 7.2): a point's coordinates with respect
to the source cage ``P`` are applied to the target cage ``Q``.  The paper's map works in
the Poincaré disk (``model="poincare"``); the same coordinates applied on the hyperboloid
give a second map.  Pictures cover the disk's bounding square, and each output pixel is
pulled back through the exact inverse of the map.
"""

import hyperbary as hb
import hyperbary.plot as hp

img = hb.checkerboard_image(200)
P, Q = hb.example_cages()
warped = [hb.warp_image(img, P, Q, model=m) for m in ("poincare", "hyperboloid")]
fig = hp.deformation_figure(img, warped, P, Q, titles=[
    "before: source cage P", "after: f (Poincare)", "after: f through H^2"])
