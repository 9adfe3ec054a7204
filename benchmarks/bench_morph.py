"""Morphing benchmark: self-intersecting frames and frames per second, paper vs intrinsic.

    python3 benchmarks/bench_morph.py [--vertices 500] [--frames 21] [--timing-frames 100]

For each curve pair (stars, glyph outlines of the bundled DejaVu Sans font,
random blobs), both curves are resampled to the same number of points by
hyperbolic arc length and aligned (cyclic shift, same orientation); the same
correspondence and the same convex cage serve both methods.  The table counts
the frames (of ``--frames`` equally spaced times, ends included) whose geodesic
edges cross, in the Poincare disk and on the hyperboloid.  The timing morphs a
500-vertex pair to ``--timing-frames`` frames in one call (best of 5) and
reports frames per second and the ratio intrinsic / paper time per frame.
"""

from __future__ import annotations

import argparse

import numpy as np
from _timing import best_of

from hyperbary import (Mobius, align_curves, blob_curve, convert, enclosing_cage, glyph_curve, morph_curves,
                       self_intersecting_frames, star_curve)

R = 0.45   # Poincare radius of the shapes


def curve_pairs(n):
    """The benchmark's curve pairs, ``name -> (curve0, curve1)`` (Poincare, n points, ccw)."""
    g = lambda c: glyph_curve(c, n, radius=R)  # noqa: E731
    f = g("F")
    return {
        "star5 -> star7": (star_curve(n, inner=R / 2, outer=R), star_curve(n, arms=7, inner=0.6 * R, outer=R)),
        "star5 -> blob": (star_curve(n, inner=R / 2, outer=R), blob_curve(n, seed=2, radius=0.7 * R)),
        "blob -> blob": (blob_curve(n, seed=1, radius=0.7 * R), blob_curve(n, seed=5, radius=0.7 * R)),
        "F -> F turned": (f, Mobius.rotation(2.0)(f)),
        "S -> Z": (g("S"), g("Z")),
        "C -> L": (g("C"), g("L")),
        "M -> W": (g("M"), g("W")),
        "T -> Y": (g("T"), g("Y")),
        "E -> 3": (g("E"), g("3")),
        "2 -> S": (g("2"), g("S")),
        "G -> Q": (g("G"), g("Q")),
        "K -> X": (g("K"), g("X")),
        "N -> Z": (g("N"), g("Z")),
        "L -> V": (g("L"), g("V")),
    }


def prepared(c0, c1, model):
    c0, c1 = align_curves(c0, c1, orientation="same")
    cage = enclosing_cage([c0, c1], sides=12)
    if model == "hyperboloid":
        c0, c1, cage = (convert(x, "poincare", "hyperboloid") for x in (c0, c1, cage))
    return c0, c1, cage


def crossing_table(n, frames):
    t = np.linspace(0.0, 1.0, frames)
    rows, totals = [], {}
    for name, (a, b) in curve_pairs(n).items():
        row = [name]
        for model in ("poincare", "hyperboloid"):
            c0, c1, cage = prepared(a, b, model)
            for method in ("paper", "intrinsic"):
                try:
                    F = morph_curves(c0, c1, cage, t, model=model, method=method)
                    k = int(self_intersecting_frames(F, model=model).sum())
                except RuntimeError:          # an intrinsic frame that cannot be closed
                    k = frames
                row.append(k)
                totals[model, method] = totals.get((model, method), 0) + k
        rows.append(row)
    return rows, totals


def timing(n, frames, repeats=5):
    a, b = curve_pairs(n)["G -> Q"]
    out = {}
    t = np.linspace(0.0, 1.0, frames)
    for model in ("poincare", "hyperboloid"):
        c0, c1, cage = prepared(a, b, model)
        for method in ("paper", "intrinsic"):
            best = best_of(lambda: morph_curves(c0, c1, cage, t, model=model, method=method), repeats)
            out[model, method] = best.wall / frames
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vertices", type=int, default=500)
    ap.add_argument("--frames", type=int, default=21)
    ap.add_argument("--timing-frames", type=int, default=100)
    args = ap.parse_args(argv)

    rows, totals = crossing_table(args.vertices, args.frames)
    print(f"self-intersecting frames out of {args.frames} ({args.vertices} vertices per curve)\n")
    print(f"| {'pair':16s} | D paper | D intrinsic | H2 paper | H2 intrinsic |")
    print(f"|{'-' * 18}|---------|-------------|----------|--------------|")
    for r in rows:
        print(f"| {r[0]:16s} | {r[1]:7d} | {r[2]:11d} | {r[3]:8d} | {r[4]:12d} |")
    print(f"| {'total':16s} | {totals['poincare', 'paper']:7d} | {totals['poincare', 'intrinsic']:11d} "
          f"| {totals['hyperboloid', 'paper']:8d} | {totals['hyperboloid', 'intrinsic']:12d} |")

    tm = timing(args.vertices, args.timing_frames)
    print(f"\ntime per frame, {args.vertices} vertices, {args.timing_frames} frames per call (best of 5)\n")
    print("| model       | paper ms | paper fps | intrinsic ms | intrinsic fps | intrinsic / paper |")
    print("|-------------|----------|-----------|--------------|---------------|-------------------|")
    for model in ("poincare", "hyperboloid"):
        p, i = tm[model, "paper"], tm[model, "intrinsic"]
        print(f"| {model:11s} | {1e3 * p:8.3f} | {1 / p:9.0f} | {1e3 * i:12.3f} | {1 / i:13.0f} | {i / p:17.2f} |")


if __name__ == "__main__":
    main()
