"""Coordinates throughput against the machine's floor and against libigl and CGAL, in one run.

For n = 3, 4, 8, 16, 64 vertices (a regular n-gon, the same random points inside it for
every code), every kind x model: nanoseconds per point and the ratio to

(a) the floor of allocating and writing the same (m, n) output (``np.ones((m, n))``, timed
    in turn with the call: ``_timing.interleaved``), both in fresh pages
    (``_timing.fresh_allocations``; ``--allocator as-is``: glibc's reuse of its heap, where
    a row can meet the floor of (b) instead), and
(b) with ``out=`` reused (where the function takes it), the floor of writing into an
    existing buffer (``buf.fill(1.0)``),

both timed in the same process; then the per-point fixed cost ``a`` of the least-squares
fit ``t = a + b n`` (ns per point, ns per point-vertex pair).  The goal of issue 13 is a
ratio <= 3 and ``a`` <= 10 ns.  Baselines on the same planar points: libigl's ``igl.mvc``
(the ``[bench]`` extra) and CGAL 5.x ``Mean_value_coordinates_2`` (FAST policy), from a
small C++ driver written here, compiled at run time with ``g++ -O3 -march=native`` (Debian's
``libcgal-dev``, header-only); each is skipped with one line when absent.

    python benchmarks/bench_coordinates.py [--points 2000000] [--repeat 3] [--sizes 3 4 8 16 64]
                                           [--models ...] [--kinds ...] [--no-baselines]
                                           [--allocator fresh|as-is]
"""

import argparse
import inspect
import os
import shutil
import subprocess
import tempfile

import numpy as np

import hyperbary as hb
from _timing import add_allocator_option, allocator, best_of, cache_note, floor_summary, interleaved
from hyperbary._backends import kernels as _kernels
from hyperbary.coordinates import check_planar_polygon, check_polygon, check_sphere_polygon

MODELS = ("poincare", "hyperboloid", "klein", "euclidean", "sphere")

CGAL_DRIVER = r"""
// Times CGAL's planar mean value coordinates on the points of a binary file:
// int64 m, int64 n, m x 2 doubles (queries), n x 2 doubles (polygon, counter-clockwise).
// Prints the best wall time of `repeat` passes over all queries (seconds) and writes the
// coordinates of the last pass (m x n doubles) to the output file.
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Barycentric_coordinates_2/Mean_value_coordinates_2.h>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <vector>

using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_2;
namespace BC = CGAL::Barycentric_coordinates;

int main(int argc, char** argv) {
  if (argc != 4) return 2;
  std::FILE* f = std::fopen(argv[1], "rb");
  if (!f) return 3;
  std::int64_t m = 0, n = 0;
  if (std::fread(&m, 8, 1, f) != 1 || std::fread(&n, 8, 1, f) != 1) return 4;
  std::vector<double> q(2 * m), p(2 * n);
  if (std::fread(q.data(), 8, 2 * m, f) != std::size_t(2 * m)) return 4;
  if (std::fread(p.data(), 8, 2 * n, f) != std::size_t(2 * n)) return 4;
  std::fclose(f);
  std::vector<Point> polygon, queries;
  for (std::int64_t j = 0; j < n; ++j) polygon.emplace_back(p[2 * j], p[2 * j + 1]);
  for (std::int64_t i = 0; i < m; ++i) queries.emplace_back(q[2 * i], q[2 * i + 1]);
  BC::Mean_value_coordinates_2<std::vector<Point>, Kernel> mvc(polygon, BC::Computation_policy_2::FAST);
  std::vector<double> out(m * n);
  double best = 1e300;
  for (int r = 0; r < std::atoi(argv[2]); ++r) {
    auto t0 = std::chrono::steady_clock::now();
    for (std::int64_t i = 0; i < m; ++i) mvc(queries[i], out.data() + i * n);
    double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (t < best) best = t;
  }
  std::FILE* g = std::fopen(argv[3], "wb");
  std::fwrite(out.data(), 8, m * n, g);
  std::fclose(g);
  std::printf("%.9f\n", best);
  return 0;
}
"""


class Cgal:
    """The C++ driver, compiled once per run into a temporary folder (None: skipped)."""

    def __init__(self):
        self.dir = None
        self.exe = None
        self.why = None
        gxx = shutil.which("g++")
        if gxx is None:
            self.why = "g++ not found"
            return
        if not os.path.exists("/usr/include/CGAL/Barycentric_coordinates_2/Mean_value_coordinates_2.h"):
            self.why = "CGAL headers not found (apt-get install libcgal-dev)"
            return
        self.dir = tempfile.mkdtemp(prefix="bench_cgal_")
        src = os.path.join(self.dir, "mvc.cpp")
        with open(src, "w") as fh:
            fh.write(CGAL_DRIVER)
        exe = os.path.join(self.dir, "mvc")
        base = [gxx, "-O3", "-march=native", "-std=c++17", "-DNDEBUG", "-DCGAL_NDEBUG", src, "-o", exe]
        for extra in ([], ["-lgmp", "-lmpfr"]):
            res = subprocess.run(base + extra, capture_output=True, text=True)
            if res.returncode == 0:
                self.exe = exe
                return
        self.why = "the CGAL driver does not compile: " + res.stderr.strip().splitlines()[-1][:200]

    def run(self, pts, poly, repeat):
        """Best seconds over ``repeat`` passes, and the coordinates it computed."""
        inp, outp = os.path.join(self.dir, "in.bin"), os.path.join(self.dir, "out.bin")
        with open(inp, "wb") as fh:
            np.array([len(pts), len(poly)], dtype=np.int64).tofile(fh)
            np.ascontiguousarray(pts, dtype=np.float64).tofile(fh)
            np.ascontiguousarray(poly, dtype=np.float64).tofile(fh)
        res = subprocess.run([self.exe, inp, str(repeat), outp], capture_output=True, text=True, check=True)
        return float(res.stdout.strip()), np.fromfile(outp).reshape(len(pts), len(poly))

    def close(self):
        if self.dir:
            shutil.rmtree(self.dir, ignore_errors=True)


def on_sphere(A):
    """Disk points as points of the sphere, through the gnomonic chart at the pole."""
    S = np.c_[A, np.ones(len(A))]
    return S / np.linalg.norm(S, axis=1)[:, None]


def inside_ngon(rng, m, n, radius=0.7):
    """The regular n-gon of circumradius ``radius`` and m random points of its inscribed disk
    (a planar disk: for the hyperbolic polygon, see :func:`in_model`)."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    poly = radius * np.c_[np.cos(t), np.sin(t)]
    r = 0.95 * radius * np.cos(np.pi / n) * np.sqrt(rng.uniform(0, 1, m))
    a = rng.uniform(0, 2 * np.pi, m)
    return poly, np.c_[r * np.cos(a), r * np.sin(a)]


def in_model(poly, pts, model, radius=0.7):
    """The polygon and the points in ``model``: the hyperbolic models take the points
    inside the geodesic polygon (the planar sample scaled into its Klein image, whose
    edges are straight), the sphere the gnomonic image at the pole (great circles are
    lines there), the plane the sample itself."""
    if model == "sphere":
        return on_sphere(poly), on_sphere(pts)
    if model == "euclidean":
        return poly, pts
    klein_radius = 2.0 * radius / (1.0 + radius * radius)
    X = hb.convert(pts * (klein_radius / radius), "klein", model)
    return (poly if model == "poincare" else hb.convert(poly, "poincare", model)), X


def polygon_arguments(P, model):
    """The polygon kernel's ``Z, S`` for the polygon ``P`` of ``model``."""
    if model == "sphere":
        return check_sphere_polygon(P, return_centre=True)
    if model == "euclidean":
        Z = check_planar_polygon(P)
        return Z, Z[:, 0]
    return check_polygon(P, model)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=2_000_000)     # issue 13: past the mmap threshold and a 32 MiB L3
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sizes", type=int, nargs="*", default=[3, 4, 8, 16, 64])
    ap.add_argument("--backend", default="auto", choices=("auto", "numba", "numpy"))
    ap.add_argument("--models", nargs="*", default=list(MODELS), choices=MODELS)
    ap.add_argument("--kinds", nargs="*", default=list(hb.KINDS), choices=hb.KINDS)
    ap.add_argument("--baselines", action=argparse.BooleanOptionalAction, default=True,
                    help="time libigl and CGAL beside (--no-baselines: a quicker look at a few rows)")
    add_allocator_option(ap)
    args = ap.parse_args()
    alloc_line = allocator(args.allocator)
    m = args.points
    hb.set_backend(args.backend)
    has_out = "out" in inspect.signature(hb.barycentric_coordinates).parameters
    print(alloc_line)
    print(f"{m:.0e} points in a regular n-gon; backend {hb.get_backend()}; load {os.getloadavg()[0]:.2f}; "
          f"best of {args.repeat}")
    if not has_out:
        print("out= not available (barycentric_coordinates takes no out=): column (b) left out")
    igl, cgal = None, Cgal() if args.baselines else None
    if args.baselines:
        try:
            import igl
        except ImportError:
            print("libigl: skipped (not installed: pip install libigl, the [bench] extra)")
        if cgal.exe is None:
            print(f"CGAL: skipped ({cgal.why})")
    rng = np.random.default_rng(0)
    fits = {}
    try:
        for n in args.sizes:
            poly, pts = inside_ngon(rng, m, n)
            alloc = best_of(lambda: np.ones((m, n)), args.repeat, warmup=1).wall
            rows = []
            buf = np.empty((m, n))
            write = best_of(lambda: buf.fill(1.0), args.repeat, warmup=1).wall
            print(f"\nn = {n}: floor (a) np.ones((m, n)) {alloc / m * 1e9:.2f} ns/pt, "
                  f"(b) buf.fill {write / m * 1e9:.2f} ns/pt")
            note = cache_note(8 * m * n)
            if note:
                print(note)
            head = f"  {'kind':<18} {'model':<12} {'ns/pt':>8} {'(a)':>6} {'floor':>7}"
            kernel = has_out and hb.get_backend() == "numba"
            print(head + (f" {'out= ns/pt':>10} {'(b)':>6}" if has_out else "")
                  + (f" {'polygon kernel':>14} {'gain':>6}" if kernel else ""))
            for model in args.models:
                P, X = in_model(poly, pts, model)
                Z, S = polygon_arguments(P, model)
                for kind in args.kinds:
                    # compile outside the timing; on this VM the first calls on new inputs run up to
                    # 2x slower (n = 3: 10.9 ns per point, then 6.1; the cause not established)
                    hb.barycentric_coordinates(X, P, kind, model)
                    t, floor = interleaved(lambda: hb.barycentric_coordinates(X, P, kind, model),
                                           lambda: np.ones((m, n)), args.repeat)
                    t = t.wall
                    line = f"  {kind:<18} {model:<12} {t / m * 1e9:8.1f} {t / floor:6.2f} {floor / m * 1e9:7.2f}"
                    if has_out:
                        o = np.empty((m, n))
                        t2 = best_of(lambda: hb.barycentric_coordinates(X, P, kind, model, out=o),
                                     args.repeat, warmup=1).wall
                        line += f" {t2 / m * 1e9:10.1f} {t2 / write:6.2f}"
                    if kernel:
                        # what every n ran before the triangle, small-polygon and windowed paths:
                        # the polygon kernel alone, with out=, timed beside them (the noise of this
                        # machine shifts both alike)
                        t3 = best_of(lambda: _kernels.coordinates_kernel(X, Z, S, kind, model, out=o),
                                     args.repeat, warmup=1).wall
                        line += f" {t3 / m * 1e9:14.1f} {t3 / t2:5.2f}x"
                    print(line)
                    fits.setdefault((kind, model), []).append((n, t / m * 1e9))
                    rows.append((t, floor))
            print(f"  (a): {floor_summary(rows, alloc, m)}")
            ref = hb.barycentric_coordinates(pts, poly, "mean_value", "euclidean") if args.baselines else None
            if igl is not None:
                ccw = np.ascontiguousarray(poly)
                # igl.mvc runs 100x slower than the floor: one timed pass (its cost is linear in the
                # points, and far above the timing noise) keeps the whole benchmark to minutes
                t = best_of(lambda: igl.mvc(pts, ccw), 1)
                err = np.abs(t.result - ref).max()
                print(f"  {'igl.mvc (planar)':<31} {t.wall / m * 1e9:8.1f} {t.wall / alloc:6.2f}"
                      f"   (max |igl - hyperbary euclidean| {err:.1e})")
            if cgal is not None and cgal.exe is not None:
                sec, got = cgal.run(pts, poly, args.repeat)
                err = np.abs(got - ref).max()
                print(f"  {'CGAL MVC_2 FAST (planar)':<31} {sec / m * 1e9:8.1f} {sec / alloc:6.2f}"
                      f" {'':>10} {sec / write:6.2f}   (one core, into a reused buffer; max |CGAL - hyperbary| "
                      f"{err:.1e})")
    finally:
        if cgal is not None:
            cgal.close()
    if len(args.sizes) >= 2:
        print("\nleast-squares fit t = a + b n (relative residuals): a = fixed cost per point (ns), "
              "b = ns per point-vertex pair")
        print(f"  {'kind':<18} {'model':<12} {'a':>8} {'b':>8}")
        for (kind, model), pts_ in fits.items():
            ns, ts = np.array(pts_).T
            b, a = np.polyfit(ns, ts, 1, w=1.0 / ts)       # relative residuals: n = 64 does not drown n = 3
            print(f"  {kind:<18} {model:<12} {a:8.1f} {b:8.2f}")
    print("\n(a) = time / np.ones((m, n)) timed in turn with it (its floor column; with --allocator as-is "
          "2-3x apart as glibc reuses faulted pages or maps fresh ones); (b) = time with out= / buf.fill; "
          "gain = polygon kernel / out=; same process, same points; goal <= 3")


if __name__ == "__main__":
    main()
