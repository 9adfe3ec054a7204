"""Image warp throughput: a 2048 x 2048 RGB picture deformed with an 8-vertex cage,
as a ratio to ``scipy.ndimage.map_coordinates(order=1, mode="nearest")`` sampling
(the floor no warp can beat), run in the same process; also megapixels per
second and the inverse's convergence figures.

    python benchmarks/bench_deform.py [--size 2048] [--repeat 3] [--numpy] [--threads N]

Two floors, both timed in the same process as the warp, best of ``--repeat``:

* ``floor all``: every pixel of the image, all three channels, at coherent
  (smoothly varying) positions, as a warp samples them (the goal: the warp
  within 1.5x of it);
* ``floor same``: the warp's own sampling alone, on the same coordinate arrays
  (the preimages of the pixels inside the target cage) of the same image.  The
  warp only inverts those pixels (the benchmark says what fraction of the
  picture that is; ``--cage large`` covers most of the disk); the rest of its
  time is the inverse map, Newton's method per pixel.

Besides the wall-clock ratio, ``cpu`` is the ratio of the process's CPU time
(all threads) for the warp to that of the (single-threaded) floor: the work
done, which other programs on the machine disturb less than the wall clock.
The load average is printed beside the figures.
"""

import argparse
import os

import numpy as np
from scipy.ndimage import map_coordinates

import hyperbary as hb
from hyperbary.deform.warp import invert_block
from _timing import best_of


def large_cages():
    t = np.arange(8) * (np.pi / 4) + np.pi / 8
    P = 0.85 * np.c_[np.cos(t), np.sin(t)]
    r = np.array([0.95, 0.86, 0.93, 0.84, 0.95, 0.88, 0.86, 0.92])
    tq = t + np.array([0.15, -0.05, 0.10, 0.0, -0.15, 0.08, 0.0, -0.10])
    return P, r[:, None] * np.c_[np.cos(tq), np.sin(tq)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=2048)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cage", choices=["example", "large"], default="example",
                    help="example: the CLI's built-in Fig. 7-like octagons; large: a cage filling most of the disk")
    ap.add_argument("--numpy", action="store_true", help="also time the NumPy fallback (slow)")
    ap.add_argument("--threads", type=int, default=None, help="numba threads (default: all cores)")
    args = ap.parse_args()
    if args.threads:
        import numba
        numba.set_num_threads(args.threads)

    N = args.size
    rng = np.random.default_rng(0)
    img = hb.checkerboard_image(N)
    img = np.clip(img.astype(int) + rng.integers(-8, 9, img.shape), 0, 255).astype(np.uint8)
    P, Q = hb.example_cages() if args.cage == "example" else large_cages()
    pixels = N * N

    # the floor: bilinear sampling of every pixel, three channels, coherent positions
    r, c = np.mgrid[0:N, 0:N].astype(np.float64)
    coords = np.stack([0.97 * r.ravel() + 7.3, 0.95 * c.ravel() + 11.6])

    def floor():
        for ch in range(3):
            map_coordinates(img[:, :, ch], coords, order=1, mode="nearest", output=np.float64)

    backends = [hb.get_backend()] + (["numpy"] if args.numpy else [])
    floor()
    b = best_of(floor, args.repeat)
    base, base_cpu = b.wall, b.cpu
    print(f"{N} x {N} RGB, {len(P)}-vertex cage ({args.cage}), load {os.getloadavg()[0]:.1f}; floor all: "
          f"map_coordinates(order=1) on {pixels} pixels x 3 channels: {base * 1e3:.1f} ms "
          f"({pixels / base / 1e6:.1f} MP/s)")
    print(f"{'model':<12} {'backend':<8} {'time':>9} {'ratio':>7} {'cpu':>6} {'MP/s':>7} {'same ms':>8} "
          f"{'ratio':>6}  inverse")
    for model in ("poincare", "hyperboloid"):
        for name in backends:
            with hb.use_backend(name):
                hb.warp_image(img[:64, :64], P, Q, model=model)           # compile outside the timing
                rep = {}

                def warp():
                    rep["r"] = hb.warp_image(img, P, Q, model=model, full_output=True)[1]

                w = best_of(warp, args.repeat if name == "numba" else 1)

                dt, cpu = w.wall, w.cpu
                R = rep["r"]
                # the floor on the same coordinates: the warp's own preimages, same image, order, mode
                X, st = invert_block(hb.CageDeformation(P, Q, model=model), N, N, 0, N, 0, N)[:2]
                ok = st == 0
                same = np.stack([((1.0 - X[ok][:, 1]) * N - 1.0) * 0.5, ((X[ok][:, 0] + 1.0) * N - 1.0) * 0.5])

                def floor_same():
                    for ch in range(3):
                        map_coordinates(img[:, :, ch], same, order=1, mode="nearest", output=np.float64)

                fs = best_of(floor_same, args.repeat).wall
                inside = R.n_points - R.n_outside
                its = np.bincount(R.iterations[R.converged])
                print(f"{model:<12} {name:<8} {dt * 1e3:7.0f}ms {dt / base:6.2f}x {cpu / base_cpu:5.1f}x "
                      f"{pixels / dt / 1e6:7.2f} {fs * 1e3:8.1f} {dt / fs:5.1f}x  "
                      f"{inside} px in Q ({inside / pixels:.0%}), {R.n_failed} not invertible, iterations "
                      f"{dict(enumerate(its.tolist()))}, max residual {R.max_residual:.1e}")


if __name__ == "__main__":
    main()
