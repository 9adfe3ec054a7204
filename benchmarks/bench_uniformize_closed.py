"""Time of ``uniformize_sphere`` (genus 0) and of ``uniformize_torus`` (genus 1) as ratios to
one sparse solve of (cotan Laplacian + identity) on the same mesh, timed in the same process
by ``_timing.best_of`` (best of ``--repeat``, wall and CPU).  Goal (issue 15): ratio <= 10 at
72k vertices.  Prints every stage, and for the sphere the untangling of F.

Genus-0 meshes (``--sphere``, any of them, in turn):

- ``bunny2``: bunny.off midpoint-subdivided twice (55 730 vertices);
- ``bunny3``: bunny.off midpoint-subdivided three times (222 914 vertices);
- ``bunny-sqrt3``: bunny.off refined by three sqrt(3) subdivisions (Kobbelt 2000: a vertex
  at each face's centroid, the old edges flipped; no smoothing, so every vertex lies on the
  bunny's faces): 94 043 vertices;
- ``beetle``: beetle.off (genus 0 with 11 boundary loops) with each hole closed by a fan to
  the centroid of its loop, midpoint-subdivided once: 79 586 vertices;
- ``blob``: ``examples.bumpy_sphere`` (a generated irregular genus-0 surface), ``--blob-n`` vertices.

    python3 benchmarks/bench_uniformize_closed.py [--sphere bunny2 bunny3 bunny-sqrt3 beetle blob]
        [--torus NU NV] [--repeat 3]

Measured 2026-12-15 (sfix15) on the shared 2-core machine under load 5 - 8 (wall times
inflated ~3 - 5x against CPU; the ratios are of figures taken in one process):
bunny2 4.5x wall / 5.9x CPU (best of 3; 5 Newton iterations, first candidate, 0 flipped);
bunny3 (222 914 vertices) 4.2x wall / 3.2x CPU (best of 1; 5 iterations, 0 flipped);
blob (72 000 vertices) 2.7x wall / 2.6x CPU (best of 3), 3.0x / 2.9x (best of 1); 4 iterations,
0 flipped;
bunny-sqrt3 did not converge (every candidate point at infinity gave up; past the give-up,
the Hessian met a zero pivot); beetle (79 586 vertices) 290x wall / 480x CPU (best of 1):
it converged only at the 6th candidate, 63 Newton iterations in all.

Measured 2026-12-15 (g0fix: the line search judges each trial point on its own Delaunay
triangulation, no give-up rule, a factorization at once after a step flipping > 0.5% of the
edges, the kernel placement of a wide star's centre), best of 1, load 3.4 - 4.7:
bunny2 8.7x wall / 7.1x CPU (5 iterations, first candidate, 0 flipped);
bunny-sqrt3 (94 043 vertices) 12.6x wall / 13.1x CPU: converges at the first candidate, 17
iterations (6 of them short steps while link triangles of the removed star degenerate),
1 face inverted by the conformal positions, untangled (3 vertices), 0 flipped;
beetle 11.1x wall / 11.9x CPU: first candidate, 11 iterations, 3 inverted, untangled
(8 vertices), 0 flipped.  Both still above the goal of 10.
"""

import argparse
import os
import sys
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import best_of, cotan_laplacian, ratio  # noqa: E402

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "meshes"
if not DATA.exists():
    DATA = Path("/work/shared/data/meshes")


def sqrt3_subdivide(V, F):
    """One sqrt(3) subdivision without smoothing: the centroid c_f of every face, and each old
    edge ij (faces f on its left, g on its right) replaced by the triangles (i, c_g, c_f) and
    (j, c_f, c_g).  3 m faces, n + m vertices."""
    from hyperbary.surface.euclidean import half_edge_twins

    n, m = len(V), len(F)
    tw = half_edge_twins(F, n)
    h = np.arange(3 * m)
    h = h[h < tw]                                  # each edge once
    f, k, g = h // 3, h % 3, tw[h] // 3
    i, j = F[f, (k + 1) % 3], F[f, (k + 2) % 3]
    cf, cg = n + f, n + g
    return np.vstack([V, V[F].mean(axis=1)]), np.concatenate([np.stack([i, cg, cf], 1), np.stack([j, cf, cg], 1)])


def cap_holes(V, F):
    """Close every boundary loop by a fan to the centroid of the loop's vertices."""
    from hyperbary.mesh import mesh_topology

    loops = mesh_topology(F, len(V)).boundary_loops
    # a loop runs along its faces' half-edges or against them: the cap runs the other way
    directed = set(map(tuple, np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]).tolist()))
    Vs, Fs, n = [V], [F], len(V)
    for loop in loops:
        loop = np.asarray(loop)
        if (int(loop[0]), int(loop[1])) in directed:
            loop = loop[::-1]
        Vs.append(V[loop].mean(axis=0)[None])
        Fs.append(np.stack([loop, np.roll(loop, -1), np.full(len(loop), n)], axis=1))
        n += 1
    return np.concatenate(Vs), np.concatenate(Fs)


def genus0_mesh(name, blob_n):
    import trimesh

    from hyperbary.surface.examples import bumpy_sphere

    def load(file):
        m = trimesh.load(str(DATA / file), process=False)
        return np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)
    if name == "blob":
        return f"bumpy_sphere({blob_n}) (generated)", bumpy_sphere(blob_n)
    if not DATA.exists():
        return None, None
    if name in ("bunny2", "bunny3"):
        V, F = load("bunny.off")
        for _ in range(int(name[-1])):
            V, F = trimesh.remesh.subdivide(V, F)
        return f"bunny.off midpoint-subdivided {name[-1]} times", (V, F)
    if name == "bunny-sqrt3":
        V, F = load("bunny.off")
        for _ in range(3):
            V, F = sqrt3_subdivide(V, F)
        return "bunny.off, three sqrt(3) subdivisions", (V, F)
    if name == "beetle":
        V, F = cap_holes(*load("beetle.off"))
        V, F = trimesh.remesh.subdivide(V, F)
        return "beetle.off, 11 holes capped by fans, midpoint-subdivided once", (V, F)
    raise ValueError(f"unknown genus-0 mesh {name!r}")


def baseline(V, F, repeat):
    A = (cotan_laplacian(V, F) + sp.identity(len(V))).tocsc()
    b = np.random.default_rng(0).standard_normal(len(V))
    return best_of(lambda: spsolve(A, b), repeat=repeat)


def report(name, V, F, fn, extra, repeat):
    base = baseline(V, F, repeat)
    t = best_of(fn, repeat=repeat)
    U = t.result
    print(f"{name}: {len(V)} vertices, {len(F)} faces  (load {os.getloadavg()[0]:.1f})")
    print(f"  baseline: one spsolve of (cotan Laplacian + I): {base.wall:.3f} s wall, {base.cpu:.3f} s CPU")
    for k, v in U.timings.items():
        print(f"    {k:9s} {v:8.3f} s")
    print(f"  total {t.wall:.3f} s wall = {ratio(t, base):.1f} x the solve (goal <= 10), {t.cpu:.3f} s CPU = "
          f"{t.cpu / base.cpu:.1f} x; best of {repeat}; "
          f"{U.iterations} Newton iterations, {U.flips} flips, converged={U.converged}")
    print("  " + extra(U), flush=True)


def sphere_extra(U):
    q = U.quality
    keys = ("area_error", "angle_error", "flipped_conformal", "flipped", "untangle_moved", "untangle_rings",
            "untangle_max_displacement", "distortion_median_conformal", "distortion_median", "distortion_max",
            "metric_cross_ratio_error", "infinity_candidates_tried")
    return ", ".join(f"{k} {q[k]:.3g}" for k in keys)


def main():
    from hyperbary.surface.flat import torus_of_revolution, torus_of_revolution_modulus, uniformize_torus
    from hyperbary.surface.spherical import uniformize_sphere

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sphere", nargs="*", default=["bunny2", "bunny-sqrt3", "beetle"],
                    choices=["bunny2", "bunny3", "bunny-sqrt3", "beetle", "blob"])
    ap.add_argument("--blob-n", type=int, default=72000)
    ap.add_argument("--torus", type=int, nargs=2, default=(384, 160))
    ap.add_argument("--no-torus", action="store_true")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    for name in args.sphere:
        label, mesh = genus0_mesh(name, args.blob_n)
        if mesh is None:
            print(f"{name}: {DATA} absent, skipped")
            continue
        V, F = mesh
        report(f"{label} (sphere)", V, F, lambda: uniformize_sphere(V, F), sphere_extra, args.repeat)
    if args.no_torus:
        return
    nu, nv = args.torus
    V, F = torus_of_revolution(nu, nv, 1.0, 0.4)
    exact = torus_of_revolution_modulus(1.0, 0.4)
    report(f"torus of revolution {nu} x {nv} (R=1, r=0.4)", V, F, lambda: uniformize_torus(V, F),
           lambda U: f"tau {U.modulus.imag:.6f}i (exact {exact.imag:.6f}i, error {abs(U.modulus - exact):.2e}), "
                     + ", ".join(f"{k} {U.quality[k]:.3g}" for k in
                                 ("angle_error", "area_error", "flipped", "distortion_median", "seam_mismatch")),
           args.repeat)


if __name__ == "__main__":
    main()
