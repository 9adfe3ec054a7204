"""
Fitting a cage with PyTorch
===========================

The coordinates accept arrays of any array-API library and are differentiable there
(the ``[array]`` extra).  Here the *source* cage of a deformation is unknown: we observe
points ``x`` and where a deformation with the known target cage ``Q`` sends them, and
recover the source cage by gradient descent on it, through
:func:`hyperbary.mean_value_coordinates` and :func:`hyperbary.reconstruct` on PyTorch
tensors.

This example needs PyTorch; the documentation build skips running it when PyTorch is
not installed.
"""

import warnings

import numpy as np
import torch

import hyperbary as hb
import hyperbary.plot as hp

# array-api-compat's torch.asarray notes a change of its requires_grad default: not ours
warnings.filterwarnings("ignore", message=r"torch\.asarray: unspecified requires_grad")

P_true, Q = hb.example_cages()
rng = np.random.default_rng(0)
x = rng.uniform(-0.45, 0.45, (400, 2))
x = x[np.isfinite(hb.wachspress_coordinates(x, P_true)).all(axis=1)]   # inside the true cage
y = hb.CageDeformation(P_true, Q, "mean_value")(x)                  # what we observe

# %%
# Start from a regular octagon and descend on its vertices.
t = np.arange(len(P_true)) * 2 * np.pi / len(P_true)
P0 = 0.7 * np.c_[np.cos(t), np.sin(t)]
P = torch.tensor(P0, requires_grad=True)
xt, yt, Qt = (torch.tensor(a) for a in (x, y, Q))
opt = torch.optim.Adam([P], lr=0.02)
history = []
for step in range(250):
    opt.zero_grad()
    phi = hb.mean_value_coordinates(xt, P)                          # (m, 8), differentiable in P
    loss = ((hb.reconstruct(phi, Qt) - yt) ** 2).sum(dim=1).mean()
    loss.backward()
    opt.step()
    history.append(loss.item())
P_fit = P.detach().numpy()
print(f"loss {history[0]:.2e} -> {history[-1]:.2e}; "
      f"largest vertex error {float(hb.distance(P_fit, P_true).max()):.3f} (hyperbolic)")

# %%
fig = hp.new_figure((8.0, 4.0))
ax, axl = fig.subplots(1, 2)
hp.disk_axes(ax, title="source cage: start, fitted, true")
hp.draw_geodesic_polygon(ax, P0, color="0.55", lw=1.0, ls="--", label="start")
hp.draw_geodesic_polygon(ax, P_fit, color="crimson", lw=5, alpha=0.35, label="fitted")
hp.draw_geodesic_polygon(ax, P_true, color="k", lw=0.9, label="true")
ax.scatter(*x.T, s=2, color="tab:blue")
ax.legend(loc="lower center", fontsize=7, ncol=3, frameon=False)
axl.semilogy(history)
axl.set_xlabel("Adam step")
axl.set_ylabel("mean squared error of f(x)")
axl.grid(alpha=0.3)
fig.tight_layout()
