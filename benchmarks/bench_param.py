"""Benchmark: hyperbolic parameterization, cold and against the solver's floor,
and against libigl's harmonic map.

**Cold call** (the default): for generated disk meshes (``disk_surface``) of
about 1e4, 1e5 and 1e6 vertices, each in a fresh subprocess, the first
``parameterize(V, F)`` call of the process (circle boundary, mean value
weights, ``solver="auto"``): mesh checks, weights, assembly, the solver's
library located and loaded, numba's import and cached kernels, factor, solve.
The import of hyperbary itself is timed apart and not included; the mesh is
built before.  The stages are timed by wrapping the functions ``parameterize``
calls.  Then, in the same process, the **floor**: the same linear solver's
``factor`` + ``solve`` (:func:`hyperbary.linalg.linear_solver`) on the same
matrix and right-hand side, best of ``--floor-repeat``; the goal is cold /
floor <= 1.3.  That floor is warm (the solver's library, thread pool and
workspace already set up by the cold call), so the table also gives the
**cold floor** ``cfloor``: the same factor + solve as the first call of another
fresh process (the import of hyperbary excluded again; the matrix and
right-hand side saved by the first process and loaded before the clock
starts), and ``cratio`` = cold / cfloor, first call against first call.  On a
loaded machine the factorization's own time varies by
tens of percent from run to run, so the table also gives ``outside``, the
cold call's time outside its factor and solve, and ``ratio2`` = (floor +
outside) / floor, which that noise disturbs less.  ``--shuffle`` renumbers the vertices and faces at random
(no memory locality: the worst case of the mesh checks).

**Solver table** (``--compare``): ``parameterize`` with ``method="klein"`` and
``method="poincare"``, with each linear solver that is installed (``superlu``
always; ``pardiso`` and ``amg`` from ``hyperbary[solvers]``; ``auto`` is the
default choice), and ``igl.harmonic(V, F, b, bc, 1)`` on the same mesh with the
same boundary loop and boundary positions, in the same process, one after the
other.  Each timing covers the whole call (mesh checks, weights,
factorization, solve), best of ``--repeat`` (warm).  The peak resident memory
of each call is measured by resetting the kernel's high-water mark
(``/proc/self/clear_refs``) before it, where Linux allows.  Every result is
compared with the SuperLU one (largest UV difference) and its flipped
triangles are counted.

Run:  python3 benchmarks/bench_param.py [--sizes 1e4 1e5 1e6] [--shuffle] [--floor-repeat 2]
      [--compare [--repeat 3] [--solvers auto superlu pardiso amg]] [--json out.json]
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from _timing import best_of

_T0 = time.perf_counter()
from hyperbary import boundary_positions, disk_surface, parameterize, parameterization_quality  # noqa: E402

_IMPORT_S = time.perf_counter() - _T0

#: The stages of a cold call: (label, module, attribute) of the functions timed.  The
#: compiled mean value weights come as the Tutte system itself (``mean_value_system``):
#: their assembly is then in "weights".
STAGES = (("validate", "hyperbary.param.tutte", "validated_disk_mesh"),
          ("weights", "hyperbary.param.tutte", "weight_entries"),         # before numpy_weight_entries
          ("weights", "hyperbary.param.tutte", "numpy_weight_entries"),
          ("weights", "hyperbary.param.tutte", "mean_value_system"),
          ("assemble", "hyperbary.param.tutte", "_tutte_system"),
          ("locate solver", "hyperbary.param.tutte", "resolve_solver"),
          ("factor", "hyperbary.param.tutte", "linear_solver"),
          ("boundary", "hyperbary.param.tutte", "loop_positions"))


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


def _mesh(size, shuffle):
    V, F = disk_surface(int(size))
    if shuffle:
        rng = np.random.default_rng(0)
        perm = rng.permutation(len(V))
        Vs = np.empty_like(V)
        Vs[perm] = V
        V, F = Vs, perm[F][rng.permutation(len(F))]
    return V, F


def cold_floor_child(path):
    """The first factor + solve of this (fresh) process on the system saved at ``path``
    (by :func:`cold_child`): a dict."""
    import scipy.sparse as sp

    with np.load(path + "_rhs.npz") as f:
        b, solver, spd = f["b"], str(f["solver"]), bool(f["spd"])
    M = sp.load_npz(path + "_matrix.npz")
    gc.collect()
    return dict(cold_floor_s=factor_and_solve(solver, M, spd, b), solver=solver)


def factor_and_solve(solver, M, spd, b):
    """The floor: seconds of the linear solver's factor + solve of ``M x = b``
    (:func:`hyperbary.linalg.linear_solver`), its workspace released after the clock stops."""
    from hyperbary import linalg

    t = time.perf_counter()
    s = linalg.linear_solver(solver, M, spd=spd)
    s.solve(b)
    seconds = time.perf_counter() - t
    s.release()
    return seconds


def cold_child(size, shuffle, floor_repeat, save=None):
    """One cold call in this (fresh) process, its stages, then the solver's floor (and,
    with ``save``, its system written there for :func:`cold_floor_child`): a dict."""
    import importlib

    V, F = _mesh(size, shuffle)
    times = {label: 0.0 for label, _, _ in STAGES}
    times["solve"] = 0.0
    seen = {}

    def timed(label, fn):
        def wrapper(*a, **k):
            t = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                times[label] += time.perf_counter() - t
        return wrapper

    for label, mod, name in STAGES:
        module = importlib.import_module(mod)
        fn = getattr(module, name, None)
        if fn is None:                    # an older version without that stage: it counts as "other"
            continue
        if name == "linear_solver":
            def factor(name_, M, spd=False, _fn=fn):
                seen["solver"], seen["M"], seen["spd"] = name_, M, spd
                s = _fn(name_, M, spd=spd)
                solve = s.solve

                def solve_timed(b, x0=None):
                    seen["b"] = b.copy()
                    t = time.perf_counter()
                    try:
                        return solve(b, x0)
                    finally:
                        times["solve"] += time.perf_counter() - t
                s.solve = solve_timed
                return s
            fn = factor
        setattr(module, name, timed(label, fn))
    gc.collect()
    t = time.perf_counter()
    parameterize(V, F)
    total = time.perf_counter() - t
    times["other"] = total - sum(times.values())
    M, b = seen["M"], seen["b"]
    if save is not None:
        import scipy.sparse as sp

        sp.save_npz(save + "_matrix.npz", M.tocsr(), compressed=False)
        np.savez(save + "_rhs.npz", b=b, solver=np.array(seen["solver"]), spd=np.array(seen["spd"]))

    gc.collect()
    fl = min(factor_and_solve(seen["solver"], M, seen["spd"], b) for _ in range(max(1, floor_repeat)))
    overhead = total - times["factor"] - times["solve"]
    return dict(n=len(V), faces=len(F), shuffled=bool(shuffle), solver=seen["solver"], import_s=_IMPORT_S,
                cold_s=total, stages=times, floor_s=fl, ratio=total / fl, overhead_s=overhead,
                overhead_ratio=(fl + overhead) / fl, cpus=os.cpu_count(), load=os.getloadavg()[0])


def cold_table(sizes, shuffle, floor_repeat):
    rows = []
    labels = list(dict.fromkeys(label for label, _, _ in STAGES)) + ["solve", "other"]
    print(f"cold parameterize (first call in a fresh process; import of hyperbary excluded) vs the "
          f"solver's factor + solve{' (shuffled meshes)' if shuffle else ''}")
    print(f"{'n':>9} {'solver':>8} " + " ".join(f"{lab[:9]:>9}" for lab in labels)
          + f" {'cold s':>8} {'floor s':>8} {'ratio':>6} {'outside':>7} {'ratio2':>6} {'cfloor s':>8} {'cratio':>6}"
          f" {'import':>6} {'load':>5}", flush=True)
    script = os.path.abspath(__file__)
    for size in sizes:
        with tempfile.TemporaryDirectory() as tmp:
            save = os.path.join(tmp, "system")
            cmd = [sys.executable, script, "--child", str(size), "--floor-repeat", str(floor_repeat), "--save", save]
            if shuffle:
                cmd.append("--shuffle")
            out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
            row = json.loads(out.strip().splitlines()[-1])
            out = subprocess.run([sys.executable, script, "--floor-child", save], check=True, capture_output=True,
                                 text=True).stdout
            row.update(json.loads(out.strip().splitlines()[-1]))
        row["cold_ratio"] = row["cold_s"] / row["cold_floor_s"]
        rows.append(row)
        st = row["stages"]
        print(f"{row['n']:>9} {row['solver']:>8} " + " ".join(f"{st[lab]:>9.3f}" for lab in labels)
              + f" {row['cold_s']:>8.3f} {row['floor_s']:>8.3f} {row['ratio']:>6.2f} {row['overhead_s']:>7.3f}"
              f" {row['overhead_ratio']:>6.2f} {row['cold_floor_s']:>8.3f} {row['cold_ratio']:>6.2f}"
              f" {row['import_s']:>6.2f} {row['load']:>5.1f}", flush=True)
    print("ratio: cold / floor (warm, best of --floor-repeat, same process); ratio2: (floor + outside) / floor;"
          " cratio: cold / cfloor (the solver's first call in a fresh process); goal <= 1.3")
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", type=float, default=[1e4, 1e5, 1e6])
    ap.add_argument("--shuffle", action="store_true", help="renumber vertices and faces at random")
    ap.add_argument("--floor-repeat", type=int, default=2, help="repeats of the solver's floor")
    ap.add_argument("--compare", action="store_true", help="the solver table (warm) instead of the cold call")
    ap.add_argument("--repeat", type=int, default=3, help="repeats below 5e5 vertices (1 above), --compare")
    ap.add_argument("--solvers", nargs="+", default=None,
                    help="--compare: default auto and every installed one (superlu, pardiso, amg)")
    ap.add_argument("--methods", nargs="+", default=["klein", "poincare"])
    ap.add_argument("--json", default=None)
    ap.add_argument("--child", type=float, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--save", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--floor-child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child is not None:
        print(json.dumps(cold_child(args.child, args.shuffle, args.floor_repeat, args.save)))
        return None
    if args.floor_child is not None:
        print(json.dumps(cold_floor_child(args.floor_child)))
        return None
    rows = compare_table(args) if args.compare else cold_table(args.sizes, args.shuffle, args.floor_repeat)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return rows


def compare_table(args):
    from hyperbary import available_solvers, boundary_loop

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
        V, F = _mesh(size, args.shuffle)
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
    return rows


if __name__ == "__main__":
    main()
