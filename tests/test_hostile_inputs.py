"""Issue 14's crashes and unclear errors: each bad input raises ValueError/TypeError
naming the argument (unit cases; the classes are fuzzed in tests/fuzz)."""

import numpy as np
import pytest
import scipy.sparse as sp

import hyperbary as hb
from hyperbary.data import disk_surface
from hyperbary.param import parameterization_quality, parameterize
from hyperbary.planar import polygon_self_intersections, polygon_signed_area

SQ = np.array([[0.3, 0.0], [0.0, 0.3], [-0.3, 0.0], [0.0, -0.3]])


@pytest.mark.parametrize("call, err, match", [
    (lambda: hb.check_polygon(SQ, "foo"), ValueError, "model"),
    (lambda: polygon_self_intersections([1.0, 2.0]), ValueError, "polygon"),
    (lambda: polygon_signed_area([1, 2, 3]), ValueError, "polygon"),
    (lambda: hb.mean_value_coordinates(np.array([]), SQ), ValueError, "points"),
    (lambda: hb.mean_value_coordinates([0.0, 0.0], np.array([])), ValueError, "polygon"),
    (lambda: parameterization_quality(np.eye(3), [[0, 1, 2]], UV="uv"), TypeError, "UV"),
    (lambda: hb.rotation("x"), TypeError, "angle"),
    (lambda: hb.lorentz_inner("abc", [0.0, 0.0, 1.0]), TypeError, "x"),
    (lambda: hb.Mobius(1e200, 1e200), ValueError, "too large"),
    (lambda: hb.boost(800.0), ValueError, "rapidity"),
    (lambda: hb.boost(np.nan), ValueError, "rapidity"),
    (lambda: hb.rotation(np.nan), ValueError, "angle"),
    (lambda: hb.regular_tiling(8, 8, 6), ValueError, "depth"),
    (lambda: hb.regular_tiling(20, 20, 1).tiles("hyperboloid"), ValueError, "hyperboloid"),
])
def test_bad_input_names_the_problem(call, err, match):
    with pytest.raises(err, match=match):
        call()


def test_mesh_files(tmp_path):
    (tmp_path / "t.off").write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n")
    with pytest.raises(ValueError, match="4 vertices"):
        hb.read_mesh(tmp_path / "t.off")
    (tmp_path / "tab.obj").write_text("v\t0 0 0\nv\t1 0 0\nv\t0 1 0\nf\t1 2 3\n")
    V, F = hb.read_mesh(tmp_path / "tab.obj")
    assert V.shape == (3, 3) and F.tolist() == [[0, 1, 2]]
    with pytest.raises(IsADirectoryError, match="folder"):
        hb.read_mesh(tmp_path)


def test_parameterize_refuses_empty_weight_rows_and_ignores_scale():
    V, F = disk_surface(200)
    with pytest.raises(ValueError, match="interior vertex"):
        parameterize(V, F, weights=sp.csr_matrix((len(V), len(V))))
    ref = parameterize(V, F)
    for scale in (1e160, 1e-160):
        np.testing.assert_allclose(parameterize(V * scale, F), ref, atol=1e-12)


def test_closed_form_is_nan_where_the_main_api_is():
    v = hb.convert([[0.9, 0.0], [0.01, 0.0]], "poincare", "hyperboloid")
    P = hb.convert(SQ, "poincare", "hyperboloid")
    for kind in hb.KINDS:
        c = hb.closed_form_coordinates(v, P, kind)
        ref = hb.barycentric_coordinates(v, P, kind, "hyperboloid")
        np.testing.assert_array_equal(np.isnan(c), np.isnan(ref))
        np.testing.assert_allclose(c[1], ref[1], rtol=1e-9)


def test_repeated_vertices_found_among_many():
    t = np.linspace(0, 2 * np.pi, 10000, endpoint=False)
    P = 0.5 * np.c_[np.cos(t), np.sin(t)]
    for model in ("poincare", "euclidean"):
        with pytest.raises(ValueError, match="repeated vertices \\(5 and 10000\\)"):
            hb.mean_value_coordinates([[0.0, 0.0]], np.vstack([P, P[5:6] + 1e-15]), model=model)
    assert np.isfinite(hb.mean_value_coordinates([[0.1, 0.05]], P)).all()
