"""The coordinate families on arrays of other array-API libraries: same
results as NumPy, same library and device back, gradients through autograd.

The references are the NumPy path's (``use_backend("numpy")``): the array-API path is the
same statements on other arrays, and the compiled path is held to NumPy in test_backends.py
(a compiled reference here would compile a kernel per family and model for this hexagon
alone)."""

import numpy as np
import pytest

import hyperbary as hb

xps = pytest.importorskip("array_api_strict", reason="array-api-strict is part of the [test] extra")
torch = pytest.importorskip("torch", reason="install the CPU build: pip install torch==2.13.0")

HEX = 0.6 * np.c_[np.cos(np.arange(6) * np.pi / 3 + 0.2), np.sin(np.arange(6) * np.pi / 3 + 0.2)]


def sample(rng):
    X = rng.uniform(-0.3, 0.3, (200, 2))
    edge = hb.geodesic(HEX, np.roll(HEX, -1, 0), 0.3)
    return np.vstack([X, HEX, edge, [[0.9, 0.1], [-0.2, 0.95]]])


BACKENDS = {
    "array_api_strict": (lambda a: xps.asarray(a), lambda a: np.from_dlpack(a), lambda a: type(a).__module__),
    "torch": (lambda a: torch.asarray(a), lambda a: a.detach().numpy(), lambda a: type(a).__module__),
}


@pytest.mark.parametrize("backend", sorted(BACKENDS))
@pytest.mark.parametrize("kind", hb.KINDS)
@pytest.mark.parametrize("model", ["poincare", "hyperboloid", "klein", "euclidean"])
def test_same_results_and_library(rng, backend, kind, model):
    to, back, mod = BACKENDS[backend]
    X = sample(rng)
    P = HEX
    if model in ("hyperboloid", "klein"):
        X, P = hb.convert(X, "poincare", model), hb.convert(P, "poincare", model)
    with hb.use_backend("numpy"):
        ref = hb.barycentric_coordinates(X, P, kind, model)
    got = hb.barycentric_coordinates(to(X), to(P), kind, model)
    assert mod(got) == mod(to(X))
    g = back(got)
    np.testing.assert_array_equal(np.isnan(g), np.isnan(ref))
    np.testing.assert_allclose(g, ref, atol=1e-13, equal_nan=True)
    # mixing one foreign array with NumPy data also gives the foreign library back
    assert mod(hb.barycentric_coordinates(to(X), P, kind, model)) == mod(to(X))
    rec = hb.reconstruct(got if kind == "mean_value" else got[:200, ...], to(P), model)
    np.testing.assert_allclose(back(rec), X[: back(rec).shape[0]], atol=1e-13)


def test_float32_stays_float32(rng):
    X = torch.asarray(rng.uniform(-0.3, 0.3, (50, 2)), dtype=torch.float32)
    c = hb.mean_value_coordinates(X, torch.asarray(HEX, dtype=torch.float32))
    assert c.dtype == torch.float32
    with hb.use_backend("numpy"):
        ref = hb.mean_value_coordinates(X.double().numpy(), HEX)
    np.testing.assert_allclose(c.numpy(), ref, atol=1e-5)


def test_errors_on_foreign_arrays():
    with pytest.raises(ValueError, match="inside the unit disk"):
        hb.mean_value_coordinates(torch.tensor([[1.2, 0.0]], dtype=torch.float64), HEX)
    with pytest.raises(ValueError, match="strictly convex"):
        star = np.array([[0.6, 0], [0.1, 0.1], [0, 0.6], [-0.1, 0.1], [-0.6, 0], [0, -0.6]])
        hb.wachspress_coordinates(torch.zeros(1, 2, dtype=torch.float64), torch.asarray(star))
    with pytest.raises(ValueError, match="NaN"):
        hb.mean_value_coordinates(xps.asarray([[float("nan"), 0.0]]), HEX)


@pytest.mark.parametrize("kind", hb.KINDS)
@pytest.mark.parametrize("model", ["poincare", "hyperboloid"])
def test_autograd_matches_finite_differences(rng, kind, model):
    X0 = rng.uniform(-0.25, 0.25, (5, 2))
    P0 = HEX.copy()
    if model == "hyperboloid":
        X0, P0 = hb.convert(X0, "poincare", model), hb.convert(P0, "poincare", model)
    weights = rng.normal(size=(5, 6))

    def loss_np(X, P):
        with hb.use_backend("numpy"):
            return float((hb.barycentric_coordinates(X, P, kind, model) * weights).sum())

    X = torch.tensor(X0, requires_grad=True)
    P = torch.tensor(P0, requires_grad=True)
    loss = (hb.barycentric_coordinates(X, P, kind, model) * torch.asarray(weights)).sum()
    loss.backward()
    h = 1e-6
    for A, grad, which in ((X0, X.grad.numpy(), "points"), (P0, P.grad.numpy(), "polygon")):
        fd = np.zeros_like(A)
        # the hyperboloid constraint: perturb in the disk and lift, via the chain rule below
        for idx in np.ndindex(A.shape):
            Ap, Am = A.copy(), A.copy()
            Ap[idx] += h
            Am[idx] -= h
            args_p = (Ap, P0) if which == "points" else (X0, Ap)
            args_m = (Am, P0) if which == "points" else (X0, Am)
            if model == "hyperboloid":   # keep the perturbed points on the sheet: move z with x, y
                for a in (args_p[0] if which == "points" else args_p[1], args_m[0] if which == "points" else args_m[1]):
                    a[..., 2] = np.sqrt(1 + a[..., 0] ** 2 + a[..., 1] ** 2)
            fd[idx] = (loss_np(*args_p) - loss_np(*args_m)) / (2 * h)
        if model == "hyperboloid":
            # autograd is the gradient of the ambient formula; compare the tangential (x, y) part,
            # with z following the sheet: dL/dx_tot = dL/dx + dL/dz * x / z
            g = grad[..., :2] + grad[..., 2:] * A[..., :2] / A[..., 2:]
            np.testing.assert_allclose(g, fd[..., :2], rtol=1e-6, atol=1e-7)
        else:
            np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-7)
