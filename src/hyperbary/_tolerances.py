"""Every numerical tolerance of hyperbary, stated once (and the block sizes of
the core's blockwise loops).

All of them are dimensionless.  Hyperbolic geometry has an intrinsic length
scale (curvature -1), so tolerances on hyperbolic distances are absolute;
tolerances on planar configurations are relative to the configuration's size.
"""

#: A hyperboloid point X = (x, y, z) is accepted when z > 0 and
#: |<X, X> + 1| <= HYPERBOLOID_TOL * (1 + z**2).  The right-hand side grows with
#: z**2 because that is how the rounding error of x**2 + y**2 - z**2 grows.
HYPERBOLOID_TOL = 1e-9

#: A point X of the sphere model (a unit vector of R^3) is accepted when
#: | |X|^2 - 1 | <= SPHERE_TOL (|X| = 1 to relative ~SPHERE_TOL / 2).  The
#: coordinates use only the directions of the points, so such a defect costs
#: no accuracy; ``reconstruct`` returns the point itself.
SPHERE_TOL = 1e-9

#: A spherical polygon lies "in an open hemisphere" when some unit vector m has
#: <m, v_i> > SPHERE_HEMISPHERE_TOL for every vertex (a margin of that many
#: radians short of 90 degrees); two vertices within REPEATED_VERTEX_TOL of
#: being antipodal are refused first, with their own message.
SPHERE_HEMISPHERE_TOL = 1e-12

#: Two polygon vertices closer than this hyperbolic (or, for planar polygons,
#: relative) distance are "repeated".
REPEATED_VERTEX_TOL = 1e-12

#: A query is "at a vertex" when its distance to it is below this (hyperbolic,
#: or relative to the polygon's diameter for planar polygons).  The coordinate
#: functions are continuous there, so the only purpose is to avoid 0/0.
VERTEX_TOL = 1e-14

#: A query is "on an edge" when it sees the edge's ends in opposite directions
#: and its distance to the edge's line is at most this times the size of the
#: configuration (the largest distance to a vertex; in the hyperbolic frame,
#: where the query is 0 and the polygon its gnomonic image, about 1e-14 in
#: hyperbolic distance).  Relative to the configuration, not to the edge, so
#: that points on an edge near a vertex, off the line only by rounding, count.
ON_EDGE_TOL = 1e-14

#: Mean value coordinates far outside a polygon are a sum of weights of both
#: signs that cancel.  Each query's coordinates come with a first-order bound
#: on their rounding error (the angles at the query, rounded to
#: FRAME_ROUNDING_UNITS ulps, carried through the half tangents, the weights
#: and their normalization, plus the rounding of the sum): where the bound on
#: ``sum_i |error of lambda_hat_i|`` exceeds MVC_ERROR_TOL ``sum_i |lambda_hat_i|``
#: the coordinates are NaN instead of digits of noise (far outside, near the
#: rim, or tiny polygons seen from far away, in every model).  A coordinate
#: returned is thus right to about 1e-8 of the coordinates' own size.
MVC_ERROR_TOL = 1e-8

#: Kept for callers of the former cancellation test (|sum w| against sum |w|).
MVC_CANCELLATION_TOL = 1e-13

#: Relative rounding, in ulps, of the offsets ``p_i - x`` of the query's
#: frame (one subtraction in the plane; the gnomonic image in the disk is
#: measured at 1-2 ulps): the sign, edge and error tests take it as the
#: rounding of the cross products ``X_i``.
FRAME_ROUNDING_UNITS = 8.0

#: Rounding, in ulps, of the *inputs* as the on-edge and at-vertex tests
#: see it: a query (or vertex) ``u`` is only known to ``eps |u|`` in the
#: disk, ``2 eps |u| / (1 - |u|^2)`` in the query's gnomonic frame; a query
#: within that of an edge is on it, within twice that of a vertex is at it.
INPUT_ROUNDING_UNITS = 2.0

#: Convexity and simplicity tests: a turn (or an orientation test) counts as
#: zero when |cross| <= CONVEXITY_TOL * |a| * |b|.
CONVEXITY_TOL = 1e-12

#: Lorentz / Moebius matrices are accepted when they preserve the form to this
#: relative accuracy.
GROUP_TOL = 1e-9

#: Largest |rapidity| of a Lorentz boost: cosh(r)^2 must stay finite in float64
#: for the matrix to be checked or applied.
BOOST_MAX_RAPIDITY = 350.0

#: Block sizes of the core.  Checks and conversions on many points go
#: through blocks of BLOCK_ROWS rows (bounded temporaries whatever the number
#: of points); the NumPy coordinates through blocks of BLOCK_ELEMS
#: (point, vertex) pairs, which keep the (rows, n) temporaries in cache (the
#: compiled kernel's blocks: KERNEL_CHUNK_ROWS and KERNEL_LANE_PAIRS below).
BLOCK_ROWS = 1 << 16
BLOCK_ELEMS = 1 << 15

# parameterization
#: A geodesic triangle of a parameterization is "degenerate" when its
#: hyperbolic area is at most this times the mean area of the triangles.
PARAM_DEGENERATE_AREA_TOL = 1e-10

#: A boundary polygon (in Klein coordinates) is "convex" when every turn has
#: cross product >= -PARAM_CONVEX_TOL * |d1| * |d2|.
PARAM_CONVEX_TOL = 1e-12

#: Range of the paper's parameter t of the weights lambda_ij = lambda_hat_ij / c_ij.
PARAM_T_RANGE = (1e-5, 1e-1)

#: Largest hyperbolic radius of a target boundary: beyond it tanh(r / 2) is
#: within 1e-13 of 1 and the disk coordinates lose their digits.
PARAM_MAX_RADIUS = 30.0

#: Iterative Tutte solves (``solver="amg"``) stop at this relative residual
#: ``|b - M x| / |b|``; on the shared meshes and on 1e6-vertex surfaces the
#: result then agrees with a direct solve to about 1e-10 in UV, far below the
#: size of the smallest triangles, so the embedding is kept.
PARAM_ITER_RTOL = 1e-13

#: Most Krylov iterations of an iterative Tutte solve before it is reported
#: as not converged (AMG-preconditioned BiCGSTAB needs 10-20).
PARAM_ITER_MAXITER = 300

#: Every Tutte solve, direct or iterative, is checked afterwards: a relative
#: residual above this raises instead of returning a wrong layout.
PARAM_RESIDUAL_TOL = 1e-10

#: ``method="poincare"`` accepts weight rows summing to at most 1 + this
#: (condition (18) of the paper, up to the rounding of the row sums).
PARAM_ROW_SUM_TOL = 1e-12

#: A boundary polygon (in Klein coordinates) winds once counterclockwise when
#: its total turning is within this of 2 pi.
PARAM_WINDING_TOL = 1e-6

#: ``solver="auto"`` takes PARDISO from this many interior vertices on; below,
#: its fixed costs (threads, METIS) make SciPy's SuperLU as fast or faster.
PARAM_AUTO_PARDISO_MIN_INTERIOR = 150_000

# morphing / tiling
#: The intrinsic morph closes each frame by Gauss-Newton steps on the edge
#: lengths; it stops when the walk ends within this hyperbolic distance of
#: its start (the anchor vertex).
MORPH_CLOSURE_TOL = 1e-12

#: At most this many Gauss-Newton steps per frame (closure is quadratic in the
#: step: 3-4 steps suffice for the curves of the benchmark).
MORPH_MAX_NEWTON_STEPS = 12

#: Step halvings of one Gauss-Newton step of the closure before it counts as stalled.
MORPH_MAX_HALVINGS = 30

#: Below this hyperbolic distance between a point's two positions, the paper's
#: morph on H^2 weights them by the limit (1 - t, t): sinh(t d) / sinh(d) is 0/0
#: at d = 0, and the limit is exact to rounding below 1e-8.
MORPH_SMALL_DISTANCE = 1e-8

#: Two tiles of a regular tiling are "the same" when their centres are closer
#: than this fraction of the tiles' inradius (distinct tiles are at least two
#: inradii apart, so any value below 1 is safe against rounding).
TILE_DUPLICATE_FRACTION = 0.5

#: Most candidate tiles of one layer of a regular tiling (each a 3 x 3 matrix: 72 bytes);
#: beyond, regular_tiling refuses the depth instead of running out of memory.
TILING_MAX_CANDIDATES = 4_000_000

# deformation
#: The inverse of a cage deformation has converged when the hyperbolic
#: distance d(f(x), y) is at most this.
DEFORM_INVERSE_TOL = 1e-10

#: Newton iterations of the inverse, and step halvings per iteration (each
#: accepted step decreases d(f(x), y); a point where none does has stalled).
DEFORM_MAX_NEWTON_STEPS = 40
DEFORM_MAX_HALVINGS = 30

#: Forward-difference step of the Jacobian, relative to 1 - |x|^2 (about
#: sqrt(eps): Jacobian relative error ~1e-8, ample for Newton's method).
DEFORM_FD_STEP = 2.0 ** -26

#: Newton's method of the inverse keeps its last Jacobian while d(f(x), y) is
#: below this (the chord steps then still gain ~4 digits each).
DEFORM_JAC_REUSE = 1e-5

#: A point is on a (Klein) edge of a deformation's target cage when its
#: distance to the edge's line is at most this times the edge's length.
DEFORM_EDGE_REL = 1e-13

#: The box around the target cage that the image kernel tests first is widened
#: by this (disk units), so rounding cannot put a point of the cage outside it.
DEFORM_BOX_MARGIN = 1e-9

#: Points per block of the NumPy evaluation of a deformation (bounds the
#: (block, n) temporaries).
DEFORM_BLOCK = 1 << 14

#: Points per parallel task of the compiled map and of the compiled Newton
#: solve (one scratch allocation per task).
DEFORM_MAP_CHUNK = 256
DEFORM_NEWTON_CHUNK = 64

#: Rows packed per call when a PNG is streamed (bounds the packed copy).
PNG_ROWS_PER_PACK = 64


# surfaces
# --------------------------------------------------------------------------
# hyperbary.surface: uniformization of surfaces with chi < 0.  Hyperbolic
# lengths are absolute (the curvature -1 fixes the length scale).

#: An input triangle is degenerate (refused) when twice its area is at most
#: this times the square of its longest edge (the sine of its largest angle
#: is ~0): its log-lengths would not satisfy the triangle inequality strictly.
SURFACE_DEGENERATE_TRIANGLE_TOL = 1e-14

#: Default stopping tolerance of the metric: max over vertices |angle sum -
#: target| (radians); ~100 roundings of 2 pi, so Newton reaches it in one
#: step once quadratic.
METRIC_ANGLE_TOL = 1e-12

#: An edge between triangles ijk and jil is flipped when b_k + b_l > pi + this
#: (b as in the metric's module docstring).  Positive so that co-circular quads
#: (b_k + b_l = pi up to rounding) do not flip back and forth.
METRIC_DELAUNAY_TOL = 1e-10

#: Armijo constant of the backtracking line search on the conformal energy
#: (the usual small value: any decrease proportional to the slope will do).
METRIC_ARMIJO_C = 1e-4

#: Backtracking stops (step refused, iteration ends unconverged) below this
#: step: the direction is no descent direction to rounding.
METRIC_MIN_STEP = 1e-10

#: An energy difference is "at rounding level" when it is below this times the
#: sum of the absolute values of the energy's terms; the line search then uses
#: the trapezoid estimate of the difference from directional derivatives.
METRIC_ENERGY_ROUNDING_TOL = 1e-13

#: A vertex whose Hessian diagonal is below this times the largest one (all
#: its triangles degenerate, where the extended energy is flat) gets the mean
#: diagonal added, so that the Newton system stays solvable.
METRIC_SINGULAR_ROW_TOL = 1e-14

#: Inexact Newton: CG preconditioned by the last factorization must reach a
#: relative residual min(METRIC_PCG_RTOL, 0.1 max(err, tol / err)) within its
#: step budget, or the Hessian is factored anew.  The budget is
#: METRIC_PCG_COST_FRACTION times the cost of a factorization in triangular
#: solves, METRIC_FACTOR_COST_IN_SOLVES (measured on a 72k-vertex mesh: ~40
#: SuperLU or ~15 PARDISO solves; a fixed figure, not a timing, so that the
#: same input gives the same result to the last bit on every run), at most
#: METRIC_PCG_MAXITER; when CG took more than METRIC_PCG_REFACTOR_FRACTION of
#: its budget, the next Hessian is factored.
METRIC_PCG_RTOL = 1e-2
METRIC_PCG_MAXITER = 30
METRIC_PCG_COST_FRACTION = 0.8
METRIC_FACTOR_COST_IN_SOLVES = {"superlu": 40, "pardiso": 15}
METRIC_PCG_REFACTOR_FRACTION = 0.5

#: Hessians of at least this many vertices are factored by PARDISO where
#: pypardiso works (below, SuperLU is as fast).
METRIC_AUTO_PARDISO_MIN_SIZE = 30_000

#: Newton steps are shortened to at most this change of any u (a factor
#: e^8 ~ 3000 of a length) before the line search: far from the solution
#: (all lengths tiny) the Hessian is nearly singular along constants.
METRIC_MAX_NEWTON_STEP = 8.0

#: Below this angle error the line search takes the trapezoid rule on the
#: directional derivative for the energy difference (E is quadratic there to
#: rounding) instead of evaluating the energy.
METRIC_QUADRATIC_REGIME_ERR = 1e-3

#: Before Newton, the constant mode of u is fitted (total area -2 pi chi)
#: to this relative accuracy, in at most this many 1D Newton steps: a start
#: in the right scale, not a solution.
METRIC_CONSTANT_MODE_TOL = 1e-3
METRIC_CONSTANT_MODE_MAX_ITER = 50

#: A Delaunay pass performs at most this many flips per face (a guard against
#: cycling; real meshes need far fewer).
METRIC_MAX_FLIPS_PER_FACE = 50

#: Hyperbolic distance by which a side pairing may miss a seam vertex (the
#: layout is exact to ~1e-12 on the shared meshes).
SURFACE_SEAM_TOL = 1e-9

#: Beyond this seam mismatch the seams do not match at all (a bug, or a
#: metric far from converged): an error, not a warning.
SURFACE_SEAM_GROSS_TOL = 1e-5

#: Candidate edges per seam for its representative matrix (the best-conditioned
#: of them is kept).
SURFACE_SEAM_CANDIDATES = 16

#: max |prod [a_i, b_i] - I| accepted for the canonical basis (a product of
#: 4g Lorentz matrices with entries up to ~1e4).
SURFACE_COMMUTATOR_TOL = 1e-8

#: The beam search of the canonical basis stops widening once the error is
#: below this fraction of SURFACE_COMMUTATOR_TOL.
SURFACE_COMMUTATOR_MARGIN = 0.1

#: States kept per step of the beam search of the canonical basis, tried in
#: turn until the commutator relation holds to SURFACE_COMMUTATOR_TOL
#: (fertility, genus 4: 4 -> 1e-6, 24 -> 5e-9).
SURFACE_NORMALISE_BEAMS = (4, 24, 96, 256)

#: Largest number of candidate copies ``universal_cover`` computes (the count
#: grows exponentially with the depth).
SURFACE_COVER_MAX_COPIES = 20000

#: map_points: barycentric coordinates may be this negative, and their sum
#: this far from 1 (rounding of coordinates computed elsewhere), before they
#: are refused.
SURFACE_BARY_NEGATIVE_TOL = 1e-12
SURFACE_BARY_SUM_TOL = 1e-9

# --------------------------------------------------------------------------
# sext15: the annulus on its flat cylinder (surface/cylinder.py)

#: Angle-sum tolerance of the cylinder's metric (radians).  The gauge vertex's
#: angle sum is not a Newton unknown: by Gauss-Bonnet its error is minus the
#: sum of the others' (and of the faces' rounding), which grows with the
#: vertex count; 1e-14 at the free vertices keeps it, and the seam mismatch
#: it causes, near 1e-12 up to ~25k vertices (1e-11: 1e-8 at 1.6k vertices).
CYLINDER_ANGLE_TOL = 1e-14


# param13: parameterization at the solver's speed

#: The mesh checks, the Tutte weights and the assembly of the Tutte system run
#: compiled (numba) from this many faces on.  A process's first compiled call
#: costs numba's import and code generator (~0.3 s on the 2-core reference
#: machine, measured cold), more than the NumPy statement takes below ~1e5
#: vertices; above, the compiled passes are 5-20x faster.  Fixed on the size
#: alone, so that a mesh always takes the same path (the weights of the two
#: differ in the last bits).
PARAM_COMPILED_MIN_FACES = 200_000


# --- tri13: triangle kernels and fast polygon checks (issue 13) ---

#: :func:`hyperbary.planar.close_pairs` sweeps along one axis while it meets at most this
#: many candidate pairs per point (else a k-d tree): the sweep's cost stays O(n log n).
CLOSE_PAIRS_SWEEP_LIMIT = 16

#: Rows per parallel task of the compiled triangle kernel (triangle_kernels).
TRIANGLE_KERNEL_BLOCK_ROWS = 4096

#: Rows per run of the compiled triangle kernel's two loops (triangle_kernels._rows_split_py,
#: _rows_area_py): a run's values (32 B a row; the area method's 80 B) stay in L1 between
#: them.  One thread, 2e6 points, out=, Zen 5, the area method: 64 and 128 within 1-3 % of
#: each other, 256 no better.
TRIANGLE_KERNEL_RUN_ROWS = 128

#: The fewest blocks of TRIANGLE_KERNEL_BLOCK_ROWS rows a thread of the small kernels takes
#: at a time (triangle_kernels.guided_pieces): 8192 rows, ~80 us of a triangle's work on one
#: thread against ~5 us to hand a range out (a call of the kernel on no rows).
SMALL_KERNEL_LEAST_PIECE = 2


# genus 0: the untangling of F on the sphere (sfix15)
# --------------------------------------------------------------------------
# hyperbary.surface.spherical: where the exactly conformal positions invert a
# triangle of F (the metric needed an intrinsic flip), a k-ring patch around
# the inverted triangles is re-placed by a Floater mean-value (Tutte) map.

#: Rings grown around the inverted triangles before the untangling gives up.
SPHERE_UNTANGLE_MAX_RINGS = 8

#: Untangle / re-centre passes (a re-centring can, in principle, invert a
#: nearly degenerate triangle again; each pass starts from those).
SPHERE_UNTANGLE_PASSES = 4

#: A patch is re-placed in the gnomonic chart at its mean direction c only
#: when every patch vertex p has <p, c> above this: the patch lies in the open
#: hemisphere at c (where the gnomonic chart maps geodesics to lines), within
#: about 84 degrees of c, so that the chart's coordinates stay below ~10.
SPHERE_UNTANGLE_MIN_COS = 0.1


# coordinates at the machine's limit (issue 13, coords13)
#: The compiled coordinate kernel: each parallel task takes KERNEL_CHUNK_ROWS
#: rows (large enough that a task's start and scratch cost nothing per row),
#: and runs them through the vectorised fast path in blocks of
#: KERNEL_LANE_PAIRS / n rows (within KERNEL_LANES_MIN..KERNEL_LANES_MAX): long
#: enough that each loop's start is spread over many rows, short enough that the
#: blocks' scratch (9 n doubles a row) stays in the core's caches.
KERNEL_CHUNK_ROWS = 1 << 14
KERNEL_LANE_PAIRS = 4096
KERNEL_LANES_MIN = 32
KERNEL_LANES_MAX = 512

#: Polygon coordinates of a triangle (n = 3), compiled path: every family is then the
#: unique barycentric coordinates, one quotient of cross products in the query's frame
#: (triangle_kernels.polygon3_coordinates).  A row is left to the polygon kernel (its
#: boundary values, NaN, error bounds) wherever one of that kernel's vertex and edge
#: tests could fire, or it is outside: where the angle at the query between two vertex
#: images has a sine <= POLYGON3_SINE, an image is within POLYGON3_NEAR of the query
#: relative to another one, or within POLYGON3_BLUR times the input rounding the polygon
#: kernel assumes.  With ON_EDGE_TOL = VERTEX_TOL = 1e-14 these imply the kernel's tests
#: (2 ON_EDGE_TOL / POLYGON3_NEAR < POLYGON3_SINE, FRAME_ROUNDING_UNITS eps +
#: 2 / POLYGON3_BLUR < POLYGON3_SINE: tests/backends/test_polygon3.py).  About 1e-3 of
#: the rows of a random sample are left to the polygon kernel.
POLYGON3_SINE = 1e-4
POLYGON3_NEAR = 1e-5
POLYGON3_BLUR = 4.0 / POLYGON3_SINE

#: Polygons of 4 to SMALL_POLYGON_MAX_VERTICES vertices take the same tests
#: (triangle_kernels.small_polygon_coordinates: each family without the gnomonic division,
#: in straight-line code per point).  On the sphere they also leave every query with a
#: vertex, or the polygon's hemisphere centre, within arccos(SMALL_POLYGON_SPHERE_COS) of
#: 90 degrees: there the images the polygon kernel tests (the undivided tangent images for
#: mean value, the chart at the centre for Wachspress) and the gnomonic ones tested here
#: differ in relative length and angle by up to 1 / SMALL_POLYGON_SPHERE_COS^2, far inside
#: the margin above (POLYGON3_SINE against the kernel's 2 ON_EDGE_TOL / POLYGON3_NEAR).
SMALL_POLYGON_SPHERE_COS = 0.1
#: The mean value family of the small-polygon path tests its error bound multiplied through
#: by its denominators (a few weights and image lengths, no division): it settles a row only
#: where every image length |k_j| lies within [1 / SMALL_POLYGON_SCALE, SMALL_POLYGON_SCALE],
#: where none of those products can over- or underflow; the others (a query or polygon far
#: beyond the unit's scale, in the plane) take the polygon kernel's careful path.
SMALL_POLYGON_SCALE = 2.0 ** 120
#: Past this many vertices the straight-line code would grow with n (compile time,
#: registers): larger polygons take the same statements over windows.
SMALL_POLYGON_MAX_VERTICES = 8
#: The vertices a window gives the weights of (triangle_kernels.chunked_polygon_constants;
#: its statements take K + 2 images, the two neighbours' included, so the fewer windows the
#: less is computed twice: at n = 64, 72 images instead of 80 with windows of 8; against
#: those, one core, three alternations: 0.79-1.05x the time, median 0.94, faster in 27 of
#: the 30 families x models x n = 16, 64; windows of 32 cost 16 s to compile, for no
#: gain).  Polygons of fewer vertices take one window going round them more than once
#: (each vertex counted once).
SMALL_POLYGON_WINDOW = 16
#: LLVM's full-unroll size threshold while the small-polygon kernels compile (default 300
#: at -O3): enough for every loop over the vertices at SMALL_POLYGON_MAX_VERTICES.
SMALL_POLYGON_UNROLL = 4000
#: The same while the windowed kernels compile, for loops over SMALL_POLYGON_WINDOW + 2
#: vertices (with SMALL_POLYGON_UNROLL, n = 64 runs 15x slower: the loops stay loops and
#: the points' loop is not vectorised).
SMALL_POLYGON_WINDOW_UNROLL = 20000
#: Larger polygons take the same statements over windows of SMALL_POLYGON_WINDOW
#: vertices (triangle_kernels.chunked_polygon_coordinates), runs of this many rows at a
#: time: the weights of a run (n of them per row) stay in L1 between the windows and the
#: finish (a prototype at n = 64 on one core: 190 ns per point with runs of 64, 270 with 256).
SMALL_POLYGON_SUB_ROWS = 64
#: Klein polygons of 4 to this many vertices run the small-polygon kernel in two loops over
#: runs of SMALL_POLYGON_LOAD_RUN_ROWS rows (triangle_kernels._small_rows_loaded_py): the
#: loads (the square root and three quotients of the conversion to the disk), then the
#: formulas.  In one loop the point's work waited on its conversion (~450 vector
#: instructions a row of 8 points: one in flight at a time).  One thread, 4e5 points, out=,
#: Zen 5, alternated in one process: n = 4 mean value 6.0-7.6 ns/pt in one loop, 4.8-6.5 in
#: two, Wachspress and discrete harmonic 5.5-6.2 against 4.2-4.8, n = 5 8.3 / 7.3 against
#: 6.6 / 5.2; from n = 6 two loops were slower (mean value 8.8 against 11.9), and for the
#: hyperboloid and the other models, whose loads are a few operations, too (n = 4
#: hyperboloid 4.7 against 5.0).  The same bits either way.
SMALL_POLYGON_LOADED_MAX_VERTICES = 5
#: Rows per run of those two loops: a run's loaded points (5 slots, 10 KB) stay in L1; at
#: n = 4 runs of 64, 128, 256, 512 rows took 7.1, 5.7, 4.8-5.2, 5.1 ns/pt (the vector
#: loops' set-up is paid per run).
SMALL_POLYGON_LOAD_RUN_ROWS = 256

#: The polygons of the coordinates that passed their checks, kept for the next call with
#: the same one (coordinates._validated_polygon: a cage or tile reused over batches of
#: points): how many, and the largest kept (bytes).  A call with one point took 138 us, 31
#: with its polygon kept (n = 4, Poincare, Zen 5): the checks are some 60 NumPy calls.  16 KiB
#: is 1024 disk or 682 sphere vertices: with the windowed path's constants an entry stays
#: under ~100 KB, the cache under ~6 MB (larger polygons' calls are their kernels' time).
POLYGON_CACHE_SIZE = 64
POLYGON_CACHE_MAX_BYTES = 1 << 14

#: A triangle (planar, or in the Klein frame) is simple and strictly convex without the
#: general self-intersection sweep when twice its area exceeds this times its longest
#: edge squared: the sweep's fold and touch tests work at 1e-15.
TRIANGLE_PROPER_AREA = 1e-9

#: A polygon (planar, or in the Klein frame) is simple and strictly convex without the
#: general self-intersection sweep when every turn has its sine above this (relative to its
#: two edges), all one way, and the turns sum to one full turn: a closed polyline turning
#: one way through 2 pi is a convex polygon (through 4 pi or more, a star crossing itself).
#: Far above CONVEXITY_TOL, so that the strict convexity test agrees.
PROPER_TURN_SINE = 1e-9

# --------------------------------------------------------------------------
# dh15: discrete harmonic coordinates on the sphere beyond 90 degrees

#: |<v, v_k>| at or below which the continuation of the sphere's discrete
#: harmonic coordinates cancels the factor <v, v_k> symbolically (the limit at
#: <v, v_k> = 0 exactly).  The cancellation is exact algebra, so this only
#: picks which of two equal rational forms is evaluated; above it the plain
#: form is as accurate (its 1 / <v, v_k> is a product, not a difference).
SPHERE_DH_LIMIT_COS = 1e-8

#: NaN where the normalisation sum of the continuation cancels below this
#: share of its terms: the poles of the continuation, which lie INSIDE
#: polygons wider than 90 degrees (curves where the sum of the cot weights of
#: the signed gnomonic images vanishes).  As MVC_CANCELLATION_TOL.
SPHERE_DH_CANCELLATION_TOL = 1e-13


# image warp: the inverse across pixels (warp13)
#: Columns of an image inverted together as lanes (structure of arrays): each
#: lane's start is extrapolated from the solutions of the rows above at the
#: same column.  Strips start at multiples of this absolute column.
DEFORM_LANES = 64

#: Rows of a strip inverted in one task (the extrapolation restarts at each
#: block); blocks start at multiples of this absolute row, so a tiled warp
#: inverts every pixel exactly as the whole-image warp does.
DEFORM_ROW_BLOCK = 256

#: Newton steps of a lane with the inverse Jacobian taken from the solutions
#: of the row above (differences); a lane not converged after them, or whose
#: residual does not decrease, is solved by the scalar Newton's method.
DEFORM_LANE_STEPS = 3

# genus 0: the Euclidean metric's Newton (g0fix)
# --------------------------------------------------------------------------
# hyperbary.surface.euclidean: a step that flipped more than this fraction of
# the edges changed the Hessian too much for the last factorization to
# precondition CG on the next one (capped beetle.off, 79k vertices: after
# steps flipping 76k and 2.4k of its 239k edges, CG ran out of its budget of
# 12 steps, then factored anyway): the next Newton step factors at once.
EUCLIDEAN_REFACTOR_FLIP_FRACTION = 0.005
