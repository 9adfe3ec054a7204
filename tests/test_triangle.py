import numpy as np
import pytest

import hyperbary as hb

TK = np.array([[0.7, 0.05], [-0.3, 0.6], [-0.35, -0.55]])     # Klein vertices


def inside(rng, m):
    return hb.convert(rng.dirichlet([1, 1, 1], m) @ TK, "klein", "hyperboloid")


T = hb.convert(TK, "klein", "hyperboloid")


def test_three_expressions_agree(rng):
    v = inside(rng, 500)
    ref = hb.triangle_coordinates(v, T, "cramer")
    np.testing.assert_allclose(ref @ T, v, atol=1e-12)                    # eq. (3) is the definition
    np.testing.assert_allclose(hb.triangle_coordinates(v, T, "sinh"), ref, atol=1e-13)
    # L'Huilier's side-length formula loses a few digits on slivers (points near an edge)
    np.testing.assert_allclose(hb.triangle_coordinates(v, T, "area"), ref, atol=1e-11)
    assert np.all(ref.sum(-1) <= 1 + 1e-15)


@pytest.mark.parametrize("method", ["cramer", "sinh", "area"])
def test_lagrange_and_edges(method):
    np.testing.assert_allclose(hb.triangle_coordinates(T, T, method), np.eye(3), atol=1e-12)
    v = hb.geodesic(T[1], T[2], 0.3, model="hyperboloid")
    lam = hb.triangle_coordinates(v, T, method)
    c = hb.distance(T[1], T[2], "hyperboloid")
    # v is on the edge to the rounding of geodesic() (its last bits follow the CPU's SIMD
    # sinh); the area form loses half its digits there (formulas.md, "Triangles")
    atol = 1e-7 if method == "area" else 1e-12
    np.testing.assert_allclose(lam, [0, np.sinh(0.7 * c) / np.sinh(c), np.sinh(0.3 * c) / np.sinh(c)], atol=atol)


def test_area_formula_matches_angle_defect():
    from hyperbary.triangle import _area
    a, b, c = (hb.distance(T[(i + 1) % 3], T[(i + 2) % 3], "hyperboloid") for i in range(3))
    from hyperbary.coordinates import _angle_at
    angles = [_angle_at(T[i], T[(i + 1) % 3], T[(i + 2) % 3]) for i in range(3)]
    assert _area(a, b, c) == pytest.approx(np.pi - sum(angles), rel=1e-12)


@pytest.mark.parametrize("model", ["poincare", "klein"])
def test_other_models_reproduce(rng, model):
    v = hb.convert(inside(rng, 50), "hyperboloid", model)
    Tm = hb.convert(T, "hyperboloid", model)
    for method in ("cramer", "sinh", "area"):
        c = hb.triangle_coordinates(v, Tm, method, model=model)
        np.testing.assert_allclose(hb.reconstruct(c, Tm, model), v, atol=1e-11)


def test_outside_points():
    out = hb.convert([0.9, 0.3], "klein", "hyperboloid")
    lam = hb.triangle_coordinates(out, T)
    assert lam.min() < 0
    np.testing.assert_allclose(lam @ T, out, atol=1e-12)
    for method in ("sinh", "area"):
        with pytest.raises(ValueError, match="must lie in the triangle"):
            hb.triangle_coordinates(out, T, method)


def test_bad_triangles():
    with pytest.raises(ValueError, match=r"shape \(3, 3\)"):
        hb.triangle_coordinates(T[0], np.vstack([T, T[:1]]))
    with pytest.raises(ValueError, match="degenerate"):
        hb.triangle_coordinates(T[0], np.stack([T[0], T[0], T[1]]))
    line = hb.convert([[-0.5, 0], [0.0, 0], [0.5, 0]], "poincare", "hyperboloid")
    with pytest.raises(ValueError, match="degenerate"):
        hb.triangle_coordinates(line[1], line)
    with pytest.raises(ValueError, match="method must be one of"):
        hb.triangle_coordinates(T[0], T, method="heron")


def _reference(v, T):
    """Eq. (3) solved with 50 digits: the exact coordinates of the float64 point v."""
    mp = pytest.importorskip("mpmath")
    with mp.workdps(50):
        M = mp.matrix([[mp.mpf(float(T[j][i])) for j in range(3)] for i in range(3)])
        return np.array([float(x) for x in mp.lu_solve(M, mp.matrix([mp.mpf(float(t)) for t in v]))])


def test_area_form_loses_half_its_digits_near_an_edge():
    """The documented behaviour (module docstring): within 1e-8 of an edge, L'Huilier's
    sliver area costs the area form about half its digits; Cramer and sinh keep them all."""
    mid = hb.geodesic(T[1], T[2], 0.37, model="hyperboloid")
    d = hb.distance(mid, T[0], "hyperboloid")
    err = {}
    for delta in (1e-4, 1e-8):
        v = hb.geodesic(mid, T[0], delta / d, model="hyperboloid")      # delta from the edge [v2, v3]
        ref = _reference(v, T)
        err[delta] = {m: np.abs(hb.triangle_coordinates(v, T, m) - ref).max() for m in ("cramer", "sinh", "area")}
        assert err[delta]["cramer"] <= 1e-13 and err[delta]["sinh"] <= 1e-13
    assert 1e-12 < err[1e-8]["area"] < 1e-6
    assert err[1e-4]["area"] < err[1e-8]["area"]
