"""The one timing helper of the benchmarks (best wall and CPU time of repeated runs), and the
baselines several benchmarks share.

Each benchmark prints its figures as ratios against a baseline timed by the
same helper in the same process, so machine speed cancels out.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

__all__ = ["Timing", "best_of", "interleaved", "floor_summary", "ratio", "cache_note", "fresh_allocations",
           "add_allocator_option", "allocator", "cotan_laplacian"]


@dataclass(frozen=True)
class Timing:
    """Best wall-clock and CPU seconds over the repeats, and the last result."""

    wall: float
    cpu: float
    result: object = None

    @property
    def parallelism(self):
        """CPU seconds per wall second (about the number of busy cores)."""
        return self.cpu / self.wall if self.wall > 0 else float("nan")


def best_of(fn, repeat=3, warmup=0):
    """Time ``fn()``: ``warmup`` untimed calls, then the best of ``repeat`` timed calls."""
    for _ in range(warmup):
        fn()
    wall = cpu = float("inf")
    result = None
    for _ in range(max(1, int(repeat))):
        t, c = time.perf_counter(), time.process_time()
        result = fn()
        wall = min(wall, time.perf_counter() - t)
        cpu = min(cpu, time.process_time() - c)
    return Timing(wall, cpu, result)


def interleaved(fn, floor, repeat=3):
    """``(Timing of fn, best wall seconds of floor)``, the two called in turn ``repeat``
    times, each result dropped before the next call, so that both allocate from the same
    state of the memory pool (the Timing's ``result`` is None).  On this project's VM the
    balloon's free page reporting hands memory freed for about 2 s back to the host, and
    touching it again costs 4-7x (128 MB of ``np.ones``: 22 ms right after a free, 165 ms
    4 s after); a floor timed apart from the call it divides can meet the other state."""
    wall = cpu = best_floor = float("inf")
    for _ in range(max(1, int(repeat))):
        t = time.perf_counter()
        r = floor()
        best_floor = min(best_floor, time.perf_counter() - t)
        del r
        t, c = time.perf_counter(), time.process_time()
        r = fn()
        wall = min(wall, time.perf_counter() - t)
        cpu = min(cpu, time.process_time() - c)
        del r
    return Timing(wall, cpu), best_floor


def floor_summary(pairs, floor, m, goal=3.0):
    """The goal's count over ``pairs`` of (call seconds, the floor timed in turn with it), and
    against the least floor (the pairs' and ``floor``, one timed apart): the fresh pages the
    host still backs, the memory's own speed and the strictest reading; ``m`` points."""
    t = np.array([c for c, _ in pairs])
    paired = t / np.array([f for _, f in pairs])
    least = min([floor] + [f for _, f in pairs])
    strict = t / least
    return (f"{np.sum(paired <= goal)} of {len(t)} within {goal:g} against the floor timed in turn; "
            f"{np.sum(strict <= goal)} against the least floor, {least / m * 1e9:.2f} ns/pt "
            f"(ratios {strict.min():.2f}-{strict.max():.2f})")


def _last_level_cache_bytes():
    """The size of the CPU's last-level cache (Linux sysfs), or None."""
    import glob

    best = (0, None)
    for d in glob.glob("/sys/devices/system/cpu/cpu0/cache/index*"):
        try:
            with open(f"{d}/level") as f:
                level = int(f.read())
            with open(f"{d}/size") as f:
                text = f.read().strip()
        except (OSError, ValueError):
            continue
        unit = {"K": 2 ** 10, "M": 2 ** 20, "G": 2 ** 30}.get(text[-1:], 1)
        size = int(text.rstrip("KMG")) * unit
        best = max(best, (level, size))
    return best[1]


def cache_note(nbytes):
    """A line to print when an output of ``nbytes`` fits in the last-level cache (else
    ""): its allocating floor is then the cache's speed, not the memory's (on the 2-core
    machine, 32 MiB of L3: np.ones((1e6, 3)) 1.1-1.5 ns/pt, (2e6, 3) 2.9-3.3, the same
    triangle kernel 3.2-11 ns/pt at both sizes)."""
    llc = _last_level_cache_bytes()
    if llc is None or nbytes > llc:
        return ""
    return (f"note: the output ({nbytes / 2 ** 20:.0f} MiB) fits in the last-level cache "
            f"({llc / 2 ** 20:.0f} MiB): the floor is the cache's, not the memory's; use more points")


#: glibc's documented default mmap threshold (mallopt(3)), before its dynamic adjustment.
GLIBC_MMAP_THRESHOLD = 128 * 1024
_M_MMAP_THRESHOLD = -3              # mallopt's parameter number (malloc.h)


def fresh_allocations(threshold=GLIBC_MMAP_THRESHOLD):
    """Hold glibc's mmap threshold at ``threshold`` bytes, so that every allocation at
    least that large maps fresh pages, and an allocating floor (``np.ones((m, n))``) and
    the call it divides both pay for the pages they write; returns a line to print.

    Why: glibc raises the threshold as large blocks are freed (up to 32 MiB on 64-bit)
    and keeps up to twice that free at the top of its heap, where a later array of 48 or
    64 MiB can land on pages already faulted in.  np.ones((2e6, 3)) then costs its fill
    alone (1.2-1.8 ns/pt at n = 3-4 on the 2-core VM, no page fault), against 2.8-3.3 in
    a fresh mapping (477 faults): the floor of writing into a buffer that exists, the
    benchmarks' out= column, not the one of allocating.  Which of the two a row met
    depended on the allocations before it (the floors of one run moved 2-3x, which
    earlier notes put down to the host).  ``mallopt`` with this parameter also turns
    the dynamic adjustment off.  Not glibc (or no ``mallopt``): the allocator is left
    as it is, and the line says so."""
    import ctypes

    try:
        ok = ctypes.CDLL(None).mallopt(_M_MMAP_THRESHOLD, int(threshold))
    except (OSError, AttributeError):
        ok = 0
    if not ok:
        return "allocator as it is (no glibc mallopt): a floor may reuse pages faulted in before"
    return (f"allocator: glibc's mmap threshold held at {threshold // 1024} KiB (every array of "
            f"that size or more gets fresh pages; --allocator as-is leaves glibc's own)")


def add_allocator_option(parser):
    """The benchmarks' ``--allocator fresh|as-is`` option (read by :func:`allocator`)."""
    parser.add_argument("--allocator", default="fresh", choices=("fresh", "as-is"),
                        help="fresh: every large array gets fresh pages (the allocating floor; "
                             "_timing.fresh_allocations); as-is: glibc's own reuse of its heap")


def allocator(choice):
    """Set the allocator as ``--allocator`` chose (:func:`fresh_allocations` for
    ``"fresh"``, nothing for ``"as-is"``); returns the line to print."""
    return fresh_allocations() if choice == "fresh" else "allocator: glibc's own (as-is)"


def ratio(a, b):
    """``a / b`` of two Timings (or seconds), as printed by every benchmark."""
    a = a.wall if isinstance(a, Timing) else a
    b = b.wall if isinstance(b, Timing) else b
    return a / b


def cotan_laplacian(V, F):
    """Positive semi-definite cotan Laplacian (n, n): the baseline system of the surface benchmarks."""
    rows, cols, vals = [], [], []
    for k in range(3):                      # three corners, each vectorized over the faces
        i, j, o = F[:, (k + 1) % 3], F[:, (k + 2) % 3], F[:, k]
        a, b = V[i] - V[o], V[j] - V[o]
        cot = np.einsum("ij,ij->i", a, b) / np.linalg.norm(np.cross(a, b), axis=1)
        rows += [i, j, i, j]
        cols += [j, i, i, j]
        vals += [-0.5 * cot, -0.5 * cot, 0.5 * cot, 0.5 * cot]
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(len(V),) * 2)
