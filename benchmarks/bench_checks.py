"""Polygon checks: milliseconds per check (repeated vertices, simplicity, convexity,
the domain) for n = 16 ... 4096 vertices, convex (a regular n-gon) and star-shaped
non-convex, in every model, next to a floor (``np.diff`` of the same array, timed in
the same process).  The goal of issue 13: below 1 ms for n <= 1024.

    python benchmarks/bench_checks.py [--repeat 7]
"""

import argparse
import os

import numpy as np

import hyperbary as hb
from hyperbary.coordinates import check_polygon, check_sphere_polygon
from hyperbary.planar import check_planar_polygon
from _timing import best_of


def polygon(n, star):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 0.6 * (1.0 + (0.3 * np.cos(7 * t) if star else 0.0))       # star: 7 lobes, simple, not convex
    return np.c_[r * np.cos(t), r * np.sin(t)]


def on_sphere(A):
    S = np.c_[A, np.ones(len(A))]
    return S / np.linalg.norm(S, axis=1)[:, None]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--sizes", type=int, nargs="*", default=[16, 64, 256, 1024, 4096])
    args = ap.parse_args()
    print(f"load {os.getloadavg()[0]:.2f}; ms per check (best of {args.repeat}); last column: the floor, "
          "np.diff of the same array, in microseconds; goal < 1 ms for n <= 1024")
    models = ("poincare", "klein", "hyperboloid", "euclidean", "sphere")
    print(f"{'n':>5} {'shape':<7} " + " ".join(f"{m:>12}" for m in models) + f" {'floor us':>9}")
    for n in args.sizes:
        for star in (False, True):
            P = polygon(n, star)
            cells = []
            floor = best_of(lambda: np.diff(P, axis=0), args.repeat, warmup=1).wall
            for model in models:
                if model == "sphere":
                    X = on_sphere(P)
                    fn = lambda: check_sphere_polygon(X, convex=not star)
                elif model == "euclidean":
                    fn = lambda: check_planar_polygon(P, "polygon", not star)
                else:
                    X = hb.convert(P, "poincare", model) if model != "poincare" else P
                    fn = lambda: check_polygon(X, model, convex=not star)
                t = best_of(fn, args.repeat, warmup=1).wall
                cells.append(f"{t * 1e3:12.3f}")
            print(f"{n:>5} {'star' if star else 'convex':<7} " + " ".join(cells) + f" {floor * 1e6:9.2f}")


if __name__ == "__main__":
    main()
