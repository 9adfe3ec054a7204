"""
Coordinate fields of the three families
=======================================

The hyperbolic mean value, Wachspress and discrete harmonic coordinates of a geodesic
pentagon in the Poincaré disk (Section 5.2 of the paper): one panel per vertex, each the
function :math:`\\varphi_i` as a colour field.  Mean value coordinates extend outside the
polygon; Wachspress and discrete harmonic ones are defined inside it only, and discrete
harmonic coordinates can be negative there (blue).
"""

import numpy as np

import hyperbary as hb
import hyperbary.plot as hp
from hyperbary.data import DEMO_PENTAGON

# %%
# The built-in pentagon, and the linear reproduction of a point by its coordinates.
u = np.array([0.1, -0.05])
phi = hb.mean_value_coordinates(u, DEMO_PENTAGON)
print("phi =", phi.round(4), " sum =", phi.sum().round(4))
print("reconstructed:", hb.reconstruct(phi, DEMO_PENTAGON), "point:", u)

# %%
# The three fields (a coarse grid keeps the example fast).
fig_mv = hp.coordinate_field_figure(DEMO_PENTAGON, "mean_value", resolution=120)

# %%
fig_wp = hp.coordinate_field_figure(DEMO_PENTAGON, "wachspress", resolution=120)

# %%
fig_dh = hp.coordinate_field_figure(DEMO_PENTAGON, "discrete_harmonic", resolution=120)

# %%
# Discrete harmonic coordinates can be negative inside a convex polygon, and where they
# are, the hyperbolic coordinates can sum to more than 1 (the paper's "sum <= 1" needs
# non-negative coordinates):
P = np.array([[0.442, 0.499], [-0.496, 0.471], [-0.076, -0.12], [0.073, -0.312], [0.308, -0.272]])
c = hb.discrete_harmonic_coordinates([0.066, -0.279], P)
print("discrete harmonic:", c.round(4), " sum =", c.sum().round(4))

# %%
# The same pentagon in the four models.
fig_models = hp.models_figure(DEMO_PENTAGON, resolution=120)
