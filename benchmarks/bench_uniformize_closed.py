"""Time of ``uniformize_sphere`` (bunny subdivided twice, ~56k vertices) and of
``uniformize_torus`` (a torus of revolution, 384 x 160 = 61k vertices) as ratios
to one sparse solve of (cotan Laplacian + identity) on the same mesh, timed in
the same process by ``_timing.best_of``.  Goal: ratio <= 10.  Prints every stage.

    python3 benchmarks/bench_uniformize_closed.py [--mesh PATH] [--subdivide N] [--torus NU NV]
"""

import argparse
import sys
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import best_of, cotan_laplacian, ratio  # noqa: E402

MESH = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "meshes" / "bunny.off"




def baseline(V, F):
    A = (cotan_laplacian(V, F) + sp.identity(len(V))).tocsc()
    b = np.random.default_rng(0).standard_normal(len(V))
    return best_of(lambda: spsolve(A, b), repeat=3)


def report(name, V, F, fn, extra):
    base = baseline(V, F)
    t = best_of(fn, repeat=1)
    U = t.result
    print(f"{name}: {len(V)} vertices, {len(F)} faces")
    print(f"  baseline: one spsolve of (cotan Laplacian + I): {base.wall:.3f} s")
    for k, v in U.timings.items():
        print(f"    {k:9s} {v:8.3f} s")
    print(f"  total {t.wall:.3f} s = {ratio(t, base):.1f} x the solve (goal <= 10); "
          f"{U.iterations} Newton iterations, {U.flips} flips, converged={U.converged}")
    print("  " + extra(U))


def main():
    import trimesh

    from hyperbary.surface.flat import torus_of_revolution, torus_of_revolution_modulus, uniformize_torus
    from hyperbary.surface.spherical import uniformize_sphere

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--mesh", default=str(MESH))
    ap.add_argument("--subdivide", type=int, default=2)
    ap.add_argument("--torus", type=int, nargs=2, default=(384, 160))
    args = ap.parse_args()
    if Path(args.mesh).exists():
        m = trimesh.load(args.mesh, process=False)
        V, F = np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)
        for _ in range(args.subdivide):
            V, F = trimesh.remesh.subdivide(V, F)
        report(f"{Path(args.mesh).name} subdivided {args.subdivide}x (sphere)", V, F, lambda: uniformize_sphere(V, F),
               lambda U: ", ".join(f"{k} {U.quality[k]:.3g}" for k in
                                   ("area_error", "flipped", "distortion_median", "distortion_max",
                                    "metric_cross_ratio_error", "infinity_candidates_tried")))
    else:
        print(f"{args.mesh} absent: sphere benchmark skipped")
    nu, nv = args.torus
    V, F = torus_of_revolution(nu, nv, 1.0, 0.4)
    exact = torus_of_revolution_modulus(1.0, 0.4)
    report(f"torus of revolution {nu} x {nv} (R=1, r=0.4)", V, F, lambda: uniformize_torus(V, F),
           lambda U: f"tau {U.modulus.imag:.6f}i (exact {exact.imag:.6f}i, error {abs(U.modulus - exact):.2e}), "
                     + ", ".join(f"{k} {U.quality[k]:.3g}" for k in
                                 ("angle_error", "area_error", "flipped", "distortion_median", "seam_mismatch")))


if __name__ == "__main__":
    main()
