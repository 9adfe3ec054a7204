"""triangle_coordinates throughput: nanoseconds per point and the ratio to the floor of
allocating and writing the (m, 3) output (``np.ones((m, 3))``), timed in the same process, in
turn with the call (``_timing.interleaved``: both meet the same state of the memory pool), in
fresh pages (``_timing.fresh_allocations``; ``--allocator as-is``: glibc's own reuse);
with ``out=`` reused, the ratio to the floor of writing into an existing buffer (``buf.fill``).
``cpu/pt``: process time per point (all threads together; on a loaded machine, or with
``NUMBA_NUM_THREADS=1``, the steadier figure of the work itself).

    python benchmarks/bench_triangle.py [--points 2000000] [--repeat 5] [--allocator fresh|as-is]

Every method ("cramer", "sinh", "area") x model (hyperboloid, poincare, klein) x backend
that imports (``hyperbary.use_backend``); the goal of issue 13 is a ratio <= 3.
"""

import argparse
import inspect
import os

import numpy as np

import hyperbary as hb
from _timing import add_allocator_option, allocator, best_of, cache_note, floor_summary, interleaved

TK = np.array([[0.7, 0.05], [-0.3, 0.6], [-0.35, -0.55]])     # the Klein triangle of the tests


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=2_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    add_allocator_option(ap)
    args = ap.parse_args()
    alloc_line = allocator(args.allocator)
    m = args.points
    rng = np.random.default_rng(0)
    K = rng.dirichlet([1, 1, 1], m) @ TK                       # inside the triangle
    has_out = "out" in inspect.signature(hb.triangle_coordinates).parameters
    floor = best_of(lambda: np.ones((m, 3)), args.repeat, warmup=1).wall
    buf = np.empty((m, 3))
    floor_out = best_of(lambda: buf.fill(1.0), args.repeat, warmup=1).wall
    print(alloc_line)
    print(f"{m:.0e} points in a triangle; load {os.getloadavg()[0]:.2f}; floor np.ones((m, 3)): "
          f"{floor / m * 1e9:.2f} ns/point; buf.fill: {floor_out / m * 1e9:.2f} ns/point")
    note = cache_note(24 * m)
    if note:
        print(note)
    if not has_out:
        print("out= not available")
    paths = []
    for name in ("numpy", "numba"):
        try:
            with hb.use_backend(name):
                paths.append(name)
        except ImportError:
            print(f"backend {name!r} is not installed")
    head = f"{'method':<7} {'model':<12} {'backend':<7} {'ns/pt':>8} {'ratio':>6} {'floor':>7} {'cpu/pt':>7}"
    print(head + (f" {'out= ns/pt':>10} {'ratio':>6}" if has_out else ""))
    rows = []
    for model in ("hyperboloid", "poincare", "klein"):
        X, T = hb.convert(K, "klein", model), hb.convert(TK, "klein", model)
        for method in ("cramer", "sinh", "area"):
            for name in paths:
                with hb.use_backend(name):
                    hb.triangle_coordinates(X[:10], T, method, model)          # compile outside the timing
                    tt, fl = interleaved(lambda: hb.triangle_coordinates(X, T, method, model),
                                         lambda: np.ones((m, 3)), args.repeat)
                    t = tt.wall
                    line = (f"{method:<7} {model:<12} {name:<7} {t / m * 1e9:8.1f} {t / fl:6.2f} "
                            f"{fl / m * 1e9:7.2f} {tt.cpu / m * 1e9:7.1f}")
                    rows.append((name, t, fl))
                    if has_out:
                        o = np.empty((m, 3))
                        t2 = best_of(lambda: hb.triangle_coordinates(X, T, method, model, out=o), args.repeat).wall
                        line += f" {t2 / m * 1e9:10.1f} {t2 / floor_out:6.2f}"
                print(line)
    for name in paths:
        print(f"{name}: {floor_summary([(t, fl) for p, t, fl in rows if p == name], floor, m)}")
    print("ratio = time / np.ones((m, 3)) timed in turn with it (its floor column; _timing.interleaved); "
          "with out=: / buf.fill; same process; goal <= 3")


if __name__ == "__main__":
    main()
