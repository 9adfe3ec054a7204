"""Benchmark: hyperbolic parameterization vs libigl's harmonic map.

For generated disk meshes (``hyperbary.param.disk_surface``) of about 1e4,
1e5 and 1e6 vertices, time ``parameterize`` (circle boundary, mean value
weights) with ``method="klein"`` and ``method="poincare"``, with each linear
solver that is installed (``superlu`` always; ``pardiso`` and ``amg`` from
``hyperbary[solvers]``; ``auto`` is the default choice), and
``igl.harmonic(V, F, b, bc, 1)`` on the same mesh with the same boundary loop
and boundary positions, in the same process, one after the other.  Each
timing covers the whole call (mesh checks, weights, factorization, solve).
The peak resident memory of each call is measured by resetting the kernel's
high-water mark (``/proc/self/clear_refs``) before it, where Linux allows.
Every result is compared with the SuperLU one (largest UV difference) and its
flipped triangles are counted.

Run:  python3 benchmarks/bench_param.py [--sizes 1e4 1e5 1e6] [--repeat 3]
      [--solvers auto superlu pardiso amg] [--json out.json]
"""

from __future__ import annotations

import argparse
import gc
import json
import os

import numpy as np

from _timing import best_of

from hyperbary import boundary_positions, disk_surface, parameterize, parameterization_quality


def _reset_peak():
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _peak_mib():
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def measure(fn, repeat):
    """Best wall time of ``repeat`` calls, peak RSS (MiB) over them, last result."""
    best, peak, out = np.inf, 0.0, None
    for _ in range(repeat):
        out = None
        gc.collect()
        _reset_peak()
        timing = best_of(fn, 1)
        out = timing.result
        best = min(best, timing.wall)
        peak = max(peak, _peak_mib())
    return best, peak, out


def main(argv=None):
    from hyperbary import available_solvers, boundary_loop

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", type=float, default=[1e4, 1e5, 1e6])
    ap.add_argument("--repeat", type=int, default=3, help="repeats below 5e5 vertices (1 above)")
    ap.add_argument("--solvers", nargs="+", default=None,
                    help="default: auto and every installed one (superlu, pardiso, amg)")
    ap.add_argument("--methods", nargs="+", default=["klein", "poincare"])
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    solvers = args.solvers or ["auto", "superlu"] + [s for s in ("pardiso", "amg") if s in available_solvers()]
    if "superlu" in solvers:                      # the reference of the UV differences comes first
        solvers = ["superlu"] + [s for s in solvers if s != "superlu"]
    try:
        import igl
    except ImportError:  # pragma: no cover
        igl = None
        print("libigl is not installed: no igl.harmonic comparison")

    rows = []
    print(f"{'n':>9} {'faces':>9} {'method':>8} {'solver':>8} {'time s':>8} {'igl s':>8} {'ratio':>6} "
          f"{'MiB':>6} {'igl MiB':>7} {'flips':>5} {'max |dUV|':>9}", flush=True)
    for size in args.sizes:
        V, F = disk_surface(int(size))
        rep = args.repeat if size < 5e5 else 1
        ti = mi = float("nan")
        if igl is not None:
            b = boundary_loop(F)
            bc = boundary_positions(V, F, "circle")
            Fi = np.ascontiguousarray(F.astype(np.int64))
            ti, mi, UVi = measure(lambda: igl.harmonic(V, Fi, b, bc, 1), rep)
            del UVi
        for method in args.methods:
            ref = None
            for solver in solvers:
                tk, mk, UV = measure(lambda: parameterize(V, F, boundary="circle", method=method,
                                                          solver=solver), rep)
                q = parameterization_quality(V, F, UV)
                if ref is None:
                    ref = UV
                diff = float(np.nanmax(np.abs(UV - ref)))
                row = dict(n=len(V), faces=len(F), method=method, solver=solver, seconds=tk, igl_s=ti,
                           ratio=tk / ti, peak_mib=mk, igl_peak_mib=mi, flipped=q.flipped,
                           max_uv_diff_vs_superlu=diff, cpus=os.cpu_count())
                rows.append(row)
                print(f"{row['n']:>9} {row['faces']:>9} {method:>8} {solver:>8} {tk:>8.3f} {ti:>8.3f} "
                      f"{tk / ti:>6.2f} {mk:>6.0f} {mi:>7.0f} {q.flipped:>5} {diff:>9.1e}", flush=True)
                del UV
                gc.collect()
            del ref
        del V, F
        gc.collect()
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return rows


if __name__ == "__main__":
    main()
