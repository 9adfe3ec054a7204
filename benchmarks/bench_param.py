"""Benchmark: hyperbolic parameterization vs libigl's harmonic map.

For generated disk meshes (``hyperbary.param.disk_surface``) of about 1e4,
1e5 and 1e6 vertices, time ``parameterize`` (circle boundary, mean value
weights) with ``method="klein"`` and ``method="poincare"``, and
``igl.harmonic(V, F, b, bc, 1)`` on the same mesh with the same boundary loop
and boundary positions, in the same process, one after the other.  Each
timing covers the whole call (mesh checks, weights, factorization, solve).
The peak resident memory of each call is measured by resetting the kernel's
high-water mark (``/proc/self/clear_refs``) before it, where Linux allows.

Run:  python3 benchmarks/bench_param.py [--sizes 1e4 1e5 1e6] [--repeat 3] [--json out.json]
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import time

import numpy as np

from hyperbary.param import boundary_positions, disk_surface, parameterize, parameterization_quality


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
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
        peak = max(peak, _peak_mib())
    return best, peak, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", type=float, default=[1e4, 1e5, 1e6])
    ap.add_argument("--repeat", type=int, default=3, help="repeats below 5e5 vertices (1 above)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    try:
        import igl
    except ImportError:  # pragma: no cover
        igl = None
        print("libigl is not installed: no igl.harmonic comparison")

    rows = []
    print(f"{'n':>9} {'faces':>9} {'klein s':>9} {'poinc. s':>9} {'igl s':>9} "
          f"{'klein/igl':>9} {'poinc/igl':>9} {'klein MiB':>9} {'poinc MiB':>9} {'igl MiB':>9} flips")
    for size in args.sizes:
        V, F = disk_surface(int(size))
        rep = args.repeat if size < 5e5 else 1
        tk, mk, UVk = measure(lambda: parameterize(V, F, boundary="circle", method="klein"), rep)
        tp, mp, UVp = measure(lambda: parameterize(V, F, boundary="circle", method="poincare"), rep)
        qk = parameterization_quality(V, F, UVk)
        qp = parameterization_quality(V, F, UVp)
        ti = mi = float("nan")
        if igl is not None:
            from hyperbary.param import boundary_loop

            b = boundary_loop(F)
            bc = boundary_positions(V, F, "circle")
            Fi = np.ascontiguousarray(F.astype(np.int64))
            ti, mi, UVi = measure(lambda: igl.harmonic(V, Fi, b, bc, 1), rep)
            del UVi
        row = dict(n=len(V), faces=len(F), klein_s=tk, poincare_s=tp, igl_s=ti,
                   klein_ratio=tk / ti, poincare_ratio=tp / ti, klein_peak_mib=mk,
                   poincare_peak_mib=mp, igl_peak_mib=mi, klein_flipped=qk.flipped,
                   poincare_flipped=qp.flipped, cpus=os.cpu_count())
        rows.append(row)
        print(f"{row['n']:>9} {row['faces']:>9} {tk:>9.3f} {tp:>9.3f} {ti:>9.3f} {tk / ti:>9.2f} "
              f"{tp / ti:>9.2f} {mk:>9.0f} {mp:>9.0f} {mi:>9.0f} {qk.flipped}/{qp.flipped}", flush=True)
        del V, F, UVk, UVp
        gc.collect()
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return rows


if __name__ == "__main__":
    main()
