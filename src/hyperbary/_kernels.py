"""Compiled CPU kernels (numba, the ``[fast]`` extra), used automatically when
numba imports; every kernel has a NumPy reference that it must match to 1e-13
(tests/test_kernels.py).  Set ``HYPERBARY_DISABLE_NUMBA=1`` to force NumPy.

The coordinate kernel fuses, per query, the Moebius translation to the origin,
the Klein (= gnomonic) image, the planar weights with the boundary cases, the
normalisation and the model's rescaling, in the same operation order as the
NumPy path in :mod:`hyperbary.planar` and :mod:`hyperbary.coordinates`.
"""

from __future__ import annotations

import os

import numpy as np

from ._tolerances import MVC_CANCELLATION_TOL, ON_EDGE_TOL, VERTEX_TOL

__all__ = ["available", "coordinates_kernel", "KIND_ID", "MODEL_ID"]

KIND_ID = {"mean_value": 0, "wachspress": 1, "discrete_harmonic": 2}
MODEL_ID = {"euclidean": 0, "hyperboloid": 1, "poincare": 2, "klein": 3}

_numba = None
if os.environ.get("HYPERBARY_DISABLE_NUMBA", "") in ("", "0"):
    try:
        import numba as _numba
    except ImportError:  # the [fast] extra is optional
        _numba = None


def available():
    """Whether the compiled kernels are in use."""
    return _numba is not None


_BLOCK = 512


def _coordinates_kernel_py(u, s, Z, S, kind, model, out):
    m, n = u.shape[0], Z.shape[0]
    nblocks = (m + _BLOCK - 1) // _BLOCK
    for b in _prange(nblocks):
        kx = np.empty(n)
        ky = np.empty(n)
        sw = np.empty(n)
        r = np.empty(n)
        X = np.empty(n)
        D = np.empty(n)
        w = np.empty(n)
        T = np.empty(n)
        for i in range(b * _BLOCK, min(m, (b + 1) * _BLOCK)):
            ux, uy = u[i, 0], u[i, 1]
            si = s[i]
            rmax = 0.0
            for j in range(n):
                dx = Z[j, 0] - ux
                dy = Z[j, 1] - uy
                if model == 0:
                    kx[j] = dx
                    ky[j] = dy
                    sw[j] = 0.0
                else:
                    dd = dx * dx + dy * dy
                    ssc = S[j] * si
                    mm = dd + ssc
                    re = si - (ux * dx + uy * dy)
                    im = uy * dx - ux * dy
                    # k = 2 w / (2 - sw) with w = delta conj(1 - conj(u) z) / m: one division
                    g = 2.0 / (mm + dd)
                    sw[j] = ssc / mm
                    kx[j] = (dx * re + dy * im) * g
                    ky[j] = (dy * re - dx * im) * g
                rj = np.sqrt(kx[j] * kx[j] + ky[j] * ky[j])
                r[j] = rj
                if rj > rmax:
                    rmax = rj
            xsum = 0.0
            for j in range(n):
                jn = j + 1 if j + 1 < n else 0
                Xj = kx[j] * ky[jn] - ky[j] * kx[jn]
                Dj = kx[j] * kx[jn] + ky[j] * ky[jn]
                X[j] = Xj
                D[j] = Dj
                xsum += Xj
                if kind == 0:   # tan(alpha_j / 2), the form without cancellation
                    rr = r[j] * r[jn]
                    T[j] = Xj / (rr + Dj) if Dj >= 0.0 else (rr - Dj) / Xj
            # boundary cases first: vertex, then edge
            iv = -1
            best = np.inf
            for j in range(n):
                if r[j] <= VERTEX_TOL * rmax and r[j] < best:
                    best = r[j]
                    iv = j
            ie = -1
            if iv < 0:
                for j in range(n):
                    jn = j + 1 if j + 1 < n else 0
                    if abs(X[j]) <= ON_EDGE_TOL * r[j] * r[jn] and D[j] < 0.0:
                        ie = j
                        break
            if iv >= 0 or ie >= 0:
                for j in range(n):
                    w[j] = 0.0
                if iv >= 0:
                    w[iv] = 1.0
                else:
                    jn = ie + 1 if ie + 1 < n else 0
                    a, c = r[ie], r[jn]
                    w[ie] = c / (a + c)
                    w[jn] = a / (a + c)
            else:
                nan = False
                if kind != 0:
                    sigma = 1.0 if xsum > 0 else (-1.0 if xsum < 0 else 0.0)
                    for j in range(n):
                        if X[j] * sigma < 0.0:
                            nan = True
                            break
                tot = 0.0
                atot = 0.0
                if not nan:
                    for j in range(n):
                        jp = j - 1 if j > 0 else n - 1
                        jn = j + 1 if j + 1 < n else 0
                        if kind == 0:
                            wj = (T[jp] + T[j]) / r[j]
                        elif kind == 1:
                            ex, ey = kx[jn] - kx[j], ky[jn] - ky[j]
                            px, py = kx[j] - kx[jp], ky[j] - ky[jp]
                            wj = (px * ey - py * ex) / (X[jp] * X[j])
                        else:
                            wj = (r[jp] * r[jp] - D[jp]) / X[jp] + (r[jn] * r[jn] - D[j]) / X[j]
                        w[j] = wj
                        tot += wj
                        atot += abs(wj)
                    if kind == 0 and not (abs(tot) > MVC_CANCELLATION_TOL * atot):
                        nan = True
                if nan:
                    for j in range(n):
                        out[i, j] = np.nan
                    continue
                for j in range(n):
                    w[j] = w[j] / tot
            for j in range(n):
                v = w[j]
                if model != 0:
                    v = v * (sw[j] / (2.0 - sw[j]))
                    if model == 2:
                        v = v * (si / S[j])
                    elif model == 3:
                        v = v * ((2.0 - S[j]) / S[j]) * (si / (2.0 - si))
                out[i, j] = v


if _numba is not None:
    _prange = _numba.prange
    _compiled = _numba.njit(parallel=True, cache=True, nogil=True)(_coordinates_kernel_py)
else:  # pragma: no cover - exercised when numba is absent
    _prange = range
    _compiled = None


def coordinates_kernel(u, s, Z, S, kind, model, out=None):
    """Model coordinates of disk queries ``u (m, 2)`` (with ``s = 1 - |u|^2``)
    w.r.t. the validated disk polygon ``Z (n, 2)`` (with ``S``); for
    ``model="euclidean"`` ``u``, ``Z`` are planar and ``s``, ``S`` unused.
    Written into ``out (m, n)`` (C-contiguous) when given."""
    if out is None:
        out = np.empty((u.shape[0], Z.shape[0]))
    _compiled(np.ascontiguousarray(u), np.ascontiguousarray(s), np.ascontiguousarray(Z),
              np.ascontiguousarray(S), KIND_ID[kind], MODEL_ID[model], out)
    return out
