"""
Accuracy near the rim
=====================

A pentagon and points inside it are carried toward the rim by a hyperbolic translation
of length ``d``; their coordinates do not change (they are invariant under isometries),
but every point's ``1 - |u|^2`` shrinks like ``4 exp(-d)``.  The library evaluates the
gnomonic projection in the disk, after a Möbius translation of the query to 0, so it keeps
about 14 digits; the textbook route through the hyperboloid (the paper's closed forms on
``(x, y, z)`` with ``z ~ exp(d)``) loses them all.  The reference is computed with
50 digits (mpmath) from the Klein coordinates, which are the planar Wachspress coordinates
of the Klein points (projective invariance).
"""

import mpmath as mp
import numpy as np

import hyperbary as hb
import hyperbary.plot as hp

t = np.arange(5) * 2 * np.pi / 5 + 0.2
pentagon = 0.3 * np.c_[np.cos(t), np.sin(t)]
w = np.random.default_rng(1).dirichlet(np.ones(5), 20)
inner = hb.convert(w @ hb.convert(pentagon, "poincare", "klein"), "klein", "poincare")


def reference(u, P):
    """Poincare Wachspress coordinates with 50 digits: Klein Wachspress, then eq. (15)."""
    with mp.workdps(50):
        def klein(p):
            x, y = mp.mpf(float(p[0])), mp.mpf(float(p[1]))
            n2 = x * x + y * y
            return 2 * x / (1 + n2), 2 * y / (1 + n2), (1 + n2) / (1 - n2)     # Klein point, z

        k, Ks = klein(u), [klein(p) for p in P]
        n = len(P)

        def area(a, b, c):
            return ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])) / 2

        A = [area(k, Ks[i], Ks[(i + 1) % n]) for i in range(n)]
        wts = [area(Ks[i - 1], Ks[i], Ks[(i + 1) % n]) / (A[i - 1] * A[i]) for i in range(n)]
        kappa = [wi / sum(wts) for wi in wts]
        # kappa_i = lambda_i z_i / z and phi_i = lambda_i (1 + z_i) / (1 + z)
        z = k[2]
        return np.array([float(kappa[i] * z / Ks[i][2] * (1 + Ks[i][2]) / (1 + z)) for i in range(n)])


distances = [1, 3, 5, 8, 11, 14, 17, 20]
err_lib, err_naive = [], []
for d in distances:
    move = hb.mobius_translation([-np.tanh(d / 2), 0.0])        # takes 0 to tanh(d/2) on the x axis
    P, U = move(pentagon), move(inner)
    ref = np.array([reference(u, P) for u in U])
    lib = hb.wachspress_coordinates(U, P)
    # the textbook route: the closed forms on the hyperboloid, then eq. (15)
    Vh, Ph = hb.convert(U, "poincare", "hyperboloid"), hb.convert(P, "poincare", "hyperboloid")
    with np.errstate(all="ignore"):
        lam = hb.closed_form_coordinates(Vh, Ph, "wachspress")
        naive = lam * (1 + Ph[:, 2]) / (1 + Vh[:, 2:3])
    scale = np.abs(ref).max(axis=1, keepdims=True)
    err_lib.append(float(np.max(np.abs(lib - ref) / scale)))
    err_naive.append(float(np.nanmax(np.abs(naive - ref) / scale)) if np.isfinite(naive).any() else np.inf)
    print(f"d = {d:2d}  1-|u| = {1 - np.hypot(*U.T).max():.1e}  library {err_lib[-1]:.1e}  "
          f"through H^2 {err_naive[-1]:.1e}")

# %%
fig = hp.new_figure((6.0, 4.0))
ax = fig.add_subplot()
ax.semilogy(distances, np.maximum(err_lib, 1e-17), "o-", label="hyperbary (Moebius to 0, in the disk)")
ax.semilogy(distances, np.minimum(np.maximum(err_naive, 1e-17), 10.0), "s--", label="closed forms on the hyperboloid")
ax.axhline(np.finfo(float).eps, color="0.6", lw=0.8)
ax.set_xlabel("hyperbolic distance d of the polygon from the centre")
ax.set_ylabel("relative error vs a 50-digit reference")
ax.legend(fontsize=8)
ax.grid(alpha=0.3)
fig.tight_layout()
