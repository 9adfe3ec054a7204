"""Every numerical tolerance of hyperbary, stated once.

All of them are dimensionless.  Hyperbolic geometry has an intrinsic length
scale (curvature -1), so tolerances on hyperbolic distances are absolute;
tolerances on planar configurations are relative to the configuration's size.
"""

#: A hyperboloid point X = (x, y, z) is accepted when z > 0 and
#: |<X, X> + 1| <= HYPERBOLOID_TOL * (1 + z**2).  The right-hand side grows with
#: z**2 because that is how the rounding error of x**2 + y**2 - z**2 grows.
HYPERBOLOID_TOL = 1e-9

#: Two polygon vertices closer than this hyperbolic (or, for planar polygons,
#: relative) distance are "repeated".
REPEATED_VERTEX_TOL = 1e-12

#: A query is "at a vertex" when its distance to it is below this (hyperbolic,
#: or relative to the polygon's diameter for planar polygons).  The coordinate
#: functions are continuous there, so the only purpose is to avoid 0/0.
VERTEX_TOL = 1e-14

#: A query is "on an edge" when the angle it subtends over the edge is within
#: this of pi (|sin(alpha)| <= ON_EDGE_TOL with cos(alpha) < 0).
ON_EDGE_TOL = 1e-14

#: Convexity and simplicity tests: a turn (or an orientation test) counts as
#: zero when |cross| <= CONVEXITY_TOL * |a| * |b|.
CONVEXITY_TOL = 1e-12

#: Lorentz / Moebius matrices are accepted when they preserve the form to this
#: relative accuracy.
GROUP_TOL = 1e-9
