"""Time of ``uniformize`` on fertility subdivided twice (~72k vertices), as a ratio
to one sparse solve of (cotan Laplacian + identity) on the same mesh, measured
in the same process.  Goal: ratio <= 10.  Prints the time of every stage.

    python3 benchmarks/bench_uniformize.py [--mesh PATH] [--subdivide N] [--no-flips]
"""

import argparse
import time
import warnings
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

MESH = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "meshes" / "fertility.off"


def cotan_laplacian(V, F):
    """Positive semi-definite cotan Laplacian (n, n)."""
    L = sp.csr_matrix((len(V), len(V)))
    rows, cols, vals = [], [], []
    for k in range(3):                      # three corners, each vectorized over the faces
        i, j, o = F[:, (k + 1) % 3], F[:, (k + 2) % 3], F[:, k]
        a, b = V[i] - V[o], V[j] - V[o]
        cot = np.einsum("ij,ij->i", a, b) / np.linalg.norm(np.cross(a, b), axis=1)
        rows += [i, j, i, j]
        cols += [j, i, i, j]
        vals += [-0.5 * cot, -0.5 * cot, 0.5 * cot, 0.5 * cot]
    L = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(len(V),) * 2)
    return L


def main():
    import trimesh

    from hyperbary.surface import uniformize

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--mesh", default=str(MESH))
    ap.add_argument("--subdivide", type=int, default=2)
    ap.add_argument("--no-flips", action="store_true", help="plain Newton on F (no intrinsic flips)")
    args = ap.parse_args()
    m = trimesh.load(args.mesh, process=False)
    V, F = np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)
    for _ in range(args.subdivide):
        V, F = trimesh.remesh.subdivide(V, F)
    print(f"{Path(args.mesh).name} subdivided {args.subdivide}x: {len(V)} vertices, {len(F)} faces")
    rng = np.random.default_rng(0)
    A = (cotan_laplacian(V, F) + sp.identity(len(V))).tocsc()
    b = rng.standard_normal(len(V))
    t = time.perf_counter()
    spsolve(A, b)
    t_solve = time.perf_counter() - t
    print(f"baseline: one spsolve of (cotan Laplacian + I): {t_solve:.3f} s")
    t = time.perf_counter()
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        U = uniformize(V, F, flips=not args.no_flips)
    total = time.perf_counter() - t
    for x in w:
        print("warning:", x.message)
    for k, v in U.timings.items():
        extra = f"  ({U.iterations} Newton iterations, {U.flips} flips, converged={U.converged})" if k == "metric" else ""
        print(f"  {k:9s} {v:8.3f} s{extra}")
    q = U.quality
    print(f"uniformize: {total:.3f} s = {total / t_solve:.1f} x the solve (goal <= 10)")
    print(f"  layout angle error {q['angle_error']:.2e}, area error {q['area_error']:.2e}, flipped {q['flipped']}, "
          f"distortion median {q['distortion_median']:.4f} / max {q['distortion_max']:.3f} "
          f"(on {q['distortion_faces']} faces of F), seam mismatch {q['seam_mismatch']:.2e}, "
          f"commutator error {q['commutator_error']:.2e}, {len(U.generators)} generators")


if __name__ == "__main__":
    main()
