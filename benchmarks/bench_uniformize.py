"""Time of ``uniformize`` on fertility subdivided twice (~72k vertices), as a ratio
to one sparse solve of (cotan Laplacian + identity) on the same mesh, measured
in the same process with the shared helper (``_timing.best_of``).  Goal: ratio
<= 10.  Prints the time of every stage.

    python3 benchmarks/bench_uniformize.py [--mesh PATH] [--subdivide N]
        [--flips auto|true|false] [--repeat N]
"""

import argparse
import warnings
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from _timing import best_of, cotan_laplacian, ratio

MESH = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "meshes" / "fertility.off"
FLIPS = {"auto": "auto", "true": True, "false": False}




def main():
    import trimesh

    from hyperbary import read_mesh
    from hyperbary.surface import uniformize

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--mesh", default=str(MESH))
    ap.add_argument("--subdivide", type=int, default=2)
    ap.add_argument("--flips", choices=sorted(FLIPS), default="auto",
                    help="intrinsic flips of the metric: auto (default: only if plain Newton fails), true, false")
    ap.add_argument("--repeat", type=int, default=1, help="best of this many uniformize calls (the solve: best of 3)")
    args = ap.parse_args()
    V, F = read_mesh(args.mesh)
    for _ in range(args.subdivide):
        V, F = trimesh.remesh.subdivide(V, F)
    V, F = np.asarray(V, float), np.asarray(F, np.int64)
    print(f"{Path(args.mesh).name} subdivided {args.subdivide}x: {len(V)} vertices, {len(F)} faces")
    rng = np.random.default_rng(0)
    A = (cotan_laplacian(V, F) + sp.identity(len(V))).tocsc()
    b = rng.standard_normal(len(V))
    solve = best_of(lambda: spsolve(A, b), repeat=3)
    print(f"baseline: one spsolve of (cotan Laplacian + I): {solve.wall:.3f} s (best of 3; cpu {solve.cpu:.3f} s)")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        run = best_of(lambda: uniformize(V, F, flips=FLIPS[args.flips]), repeat=args.repeat)
    U = run.result
    for x in w:
        print("warning:", x.message)
    for k, v in U.timings.items():
        extra = f"  ({U.iterations} Newton iterations, {U.flips} flips, converged={U.converged})" if k == "metric" else ""
        print(f"  {k:9s} {v:8.3f} s{extra}")
    q = U.quality
    print(f"uniformize (flips={args.flips}): {run.wall:.3f} s = {ratio(run, solve):.1f} x the solve (goal <= 10), "
          f"cpu {run.cpu:.3f} s = {run.cpu / solve.cpu:.1f} x the solve's cpu, {run.parallelism:.1f} busy cores")
    print(f"  layout angle error {q['angle_error']:.2e}, area error {q['area_error']:.2e}, flipped {q['flipped']}, "
          f"distortion median {q['distortion_median']:.4f} / max {q['distortion_max']:.3f} "
          f"(on {q['distortion_faces']} faces of F), seam mismatch {q['seam_mismatch']:.2e}, "
          f"commutator error {q['commutator_error']:.2e}, {len(U.generators)} generators")


if __name__ == "__main__":
    main()
