"""Coordinates throughput: nanoseconds per (point, vertex) pair, and the ratio to
libigl's planar ``igl.mvc`` (C++) on the same points, run in the same process.

    python benchmarks/bench_coordinates.py [--points 1000000] [--vertices 16]

libigl is the ``[bench]`` extra (``pip install -e .[bench]``); without it the
ratios are left out.  Every backend that imports is timed (``hyperbary.use_backend``).
"""

import argparse

import numpy as np

import hyperbary as hb
from _timing import best_of


def on_sphere(A):
    """Disk points as points of the sphere, through the gnomonic chart at the pole."""
    S = np.c_[A, np.ones(len(A))]
    return S / np.linalg.norm(S, axis=1)[:, None]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--vertices", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    try:
        import igl
    except ImportError:
        igl = None
        print("libigl is not installed (pip install -e '.[bench]'): no baseline, no ratios")

    m, n = args.points, args.vertices
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    poly = 0.7 * np.c_[np.cos(t), np.sin(t)]
    rng = np.random.default_rng(0)
    r = 0.6 * np.sqrt(rng.uniform(0, 1, m))
    a = rng.uniform(0, 2 * np.pi, m)
    pts = np.c_[r * np.cos(a), r * np.sin(a)]            # inside the polygon (also its Klein image)
    pairs = m * n

    base = best_of(lambda: igl.mvc(pts, poly), args.repeat).wall if igl is not None else np.nan
    print(f"{m:.0e} points x {n}-gon; baseline igl.mvc (planar, C++): {base / pairs * 1e9:.1f} ns/pair")
    paths = []
    for name in ("numpy", "numba"):
        try:
            with hb.use_backend(name):
                paths.append(name)
        except ImportError:
            print(f"backend {name!r} is not installed")
    print(f"{'kind':<18} {'model':<12} " + " ".join(f"{p + ' ns/pair':>15} {'ratio':>6}" for p in paths))
    for model in ("poincare", "hyperboloid", "klein", "euclidean", "sphere"):
        if model == "sphere":
            P, X = on_sphere(poly), on_sphere(pts)
        else:
            P = poly if model in ("euclidean", "poincare") else hb.convert(poly, "poincare", model)
            X = pts if model in ("euclidean", "poincare") else hb.convert(pts, "poincare", model)
        for kind in hb.KINDS:
            cells = []
            for name in paths:
                with hb.use_backend(name):
                    hb.barycentric_coordinates(X[:10], P, kind, model)      # compile outside the timing
                    dt = best_of(lambda: hb.barycentric_coordinates(X, P, kind, model), args.repeat).wall
                cells.append(f"{dt / pairs * 1e9:15.1f} {dt / base:6.3f}")
            print(f"{kind:<18} {model:<12} " + " ".join(cells))
    print("ratio = time / time of igl.mvc on the same points (lower is faster)")


if __name__ == "__main__":
    main()
