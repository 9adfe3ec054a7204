"""Accuracy near the rim against an arbitrary-precision reference (mpmath).

The reference is the textbook construction, done in 50 digits: lift to the
hyperboloid, gnomonic projection into the tangent plane at the query (an
orthonormal frame by Gram-Schmidt in the Lorentz product), planar
coordinates there, eq. (9) and eq. (15).  It shares no code with hyperbary.
"""

import mpmath as mp
import numpy as np
import pytest

import hyperbary as hb

mp.mp.dps = 50


def _lift(u):
    x, y = mp.mpf(u[0]), mp.mpf(u[1])
    s = 1 - x * x - y * y
    return [2 * x / s, 2 * y / s, (1 + x * x + y * y) / s], s


def _lor(a, b):
    return a[0] * b[0] + a[1] * b[1] - a[2] * b[2]


def _planar_weights(p, kind):
    n = len(p)
    r = [mp.sqrt(q[0] ** 2 + q[1] ** 2) for q in p]
    A = [(p[i][0] * p[(i + 1) % n][1] - p[i][1] * p[(i + 1) % n][0]) / 2 for i in range(n)]
    if kind == "mean_value":
        alpha = [mp.atan2(2 * A[i], p[i][0] * p[(i + 1) % n][0] + p[i][1] * p[(i + 1) % n][1]) for i in range(n)]
        w = [(mp.tan(alpha[i - 1] / 2) + mp.tan(alpha[i] / 2)) / r[i] for i in range(n)]
    else:
        # Floater-Hormann-Kos three-point form: p = 0 Wachspress, p = 2 discrete harmonic
        e = 0 if kind == "wachspress" else 2
        w = []
        for i in range(n):
            a, c = p[i - 1], p[(i + 1) % n]
            B = (a[0] * c[1] - a[1] * c[0]) / 2
            w.append((r[(i + 1) % n] ** e * A[i - 1] - r[i] ** e * B + r[i - 1] ** e * A[i]) / (A[i - 1] * A[i]))
    tot = sum(w)
    return [wi / tot for wi in w]


def reference_poincare(u, polygon, kind):
    v, s = _lift(u)
    V, S = zip(*[_lift(q) for q in polygon])
    # Lorentz-orthonormal frame of the tangent plane at v
    def proj(a):
        c = _lor(a, v)
        return [a[k] + c * v[k] for k in range(3)]
    e1 = proj([mp.mpf(1), mp.mpf(0), mp.mpf(0)])
    n1 = mp.sqrt(_lor(e1, e1))
    e1 = [c / n1 for c in e1]
    e2 = proj([mp.mpf(0), mp.mpf(1), mp.mpf(0)])
    c = _lor(e2, e1)
    e2 = [e2[k] - c * e1[k] for k in range(3)]
    n2 = mp.sqrt(_lor(e2, e2))
    e2 = [c / n2 for c in e2]
    cosh = [-_lor(v, vi) for vi in V]
    hat = [[vi[k] / ch - v[k] for k in range(3)] for vi, ch in zip(V, cosh)]
    p = [[_lor(h, e1), _lor(h, e2)] for h in hat]
    lam_hat = _planar_weights(p, kind)
    return np.array([float(l / ch * s / Si) for l, ch, Si in zip(lam_hat, cosh, S)])


def _configuration(d, kind):
    """A pentagon and interior queries, carried a hyperbolic distance d toward the rim."""
    rng = np.random.default_rng(7)
    t = np.linspace(0, 2 * np.pi, 5, endpoint=False) + 0.2
    pent = 0.5 * np.c_[np.cos(t), np.sin(t)]
    q = rng.uniform(-0.25, 0.25, (6, 2))
    if kind != "mean_value":
        q = q[np.all(np.isfinite(hb.wachspress_coordinates(q, pent)), axis=1)]
    q = np.vstack([q, [[0.9, 0.4]]]) if kind == "mean_value" else q   # one outside: extrapolation
    a = np.tanh(d / 2) * np.exp(0.7j)
    m = hb.Mobius(1 / np.sqrt(1 - abs(a) ** 2), a / np.sqrt(1 - abs(a) ** 2))   # takes 0 to a
    return m(q), m(pent)


@pytest.mark.parametrize("kind", hb.KINDS)
@pytest.mark.parametrize("d, goal", [(5.0, 1e-12), (15.0, 1e-9), (20.0, 1e-6)])
def test_poincare_coordinates_near_the_rim(kind, d, goal):
    q, pent = _configuration(d, kind)
    assert 1 - np.hypot(*q.T).max() < 3 * np.exp(-d) * 1.5   # really at the rim
    got = hb.barycentric_coordinates(q, pent, kind)
    ref = np.array([reference_poincare(x, pent, kind) for x in q])
    rel = np.abs(got - ref).max(axis=1) / np.abs(ref).max(axis=1)
    inside = np.all(ref >= 0, axis=1)
    assert inside.sum() >= 4
    assert rel[inside].max() <= goal          # the goal, for interior points
    assert rel[inside].max() <= 1e-14         # what we achieve, at every distance
    # extrapolation (mean value, outside): the weights cancel, so a few digits go, at any d
    assert rel[~inside].max(initial=0.0) <= 1e-10


def test_reference_agrees_with_itself_in_the_flat_limit():
    # sanity of the reference: near the centre hyperbolic MVC of a tiny polygon ~ planar MVC
    t = np.linspace(0, 2 * np.pi, 5, endpoint=False)
    pent = 1e-6 * np.c_[np.cos(t), np.sin(t)]
    x = np.array([1e-7, -2e-7])
    ref = reference_poincare(x, pent, "mean_value")
    planar = hb.mean_value_coordinates(x, pent, model="euclidean")
    assert np.abs(ref - planar).max() < 1e-10


def test_naive_hyperboloid_route_loses_digits_at_the_rim():
    """Documents why the disk kernel exists: the closed form (10) evaluated
    from hyperboloid coordinates at d = 20 is far off, the disk kernel is not."""
    q, pent = _configuration(20.0, "mean_value")
    ref = np.array([reference_poincare(x, pent, "mean_value") for x in q[:3]])
    v, V = hb.convert(q[:3], "poincare", "hyperboloid"), hb.convert(pent, "poincare", "hyperboloid")
    with np.errstate(all="ignore"):
        lam = hb.closed_form_coordinates(v, V, "mean_value")
    s, S = 1 - (q[:3] ** 2).sum(1), 1 - (pent ** 2).sum(1)
    naive = lam * s[:, None] / S
    good = hb.mean_value_coordinates(q[:3], pent)
    assert not np.all(np.abs(naive - ref) <= 1e-6 * np.abs(ref).max())
    assert np.abs(good - ref).max() <= 1e-13 * np.abs(ref).max()
