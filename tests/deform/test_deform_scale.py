"""Cage deformation at scale (issue 6): the analytic Jacobian, the chained image
inverse, array-API inputs with autograd, dask, and the tiled warp to a file."""

import tracemalloc
import warnings

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

import hyperbary as hb
from hyperbary._backends import kernels as K
from hyperbary._backends import deform_kernels
from hyperbary.deform.warp import invert_block, pixel_centres
from hyperbary._validate import one_minus_norm2
from hyperbary.cli import cli

MODELS = ("poincare", "hyperboloid")
# the cages and the numpy/numba backend fixture are those of test_deform
from test_deform import P8, PENT, PENT_Q, Q8, cages  # noqa: E402,F401


def needs_numba():
    pytest.importorskip("numba")
    if not K.available() or deform_kernels.compiled() is None:
        pytest.skip("numba disabled")


# ---------------------------------------------------------------- analytic Jacobian

def _weights(fn, u, Z, kind):
    S = one_minus_norm2(Z)
    n = len(Z)
    kx, ky, cc, r, X, Dd, T, w = (np.empty(n) for _ in range(8))
    si = K._one_minus_norm2_py(u[0], u[1])
    bad = fn(u[0], u[1], si, Z, S, kind, False, kx, ky, cc, r, X, Dd, T, w)
    return w, cc, bad


@pytest.mark.parametrize("compiled", [False, True])
@pytest.mark.parametrize("kind", hb.KINDS)
def test_point_weights_jac_is_the_kernel_and_its_derivative(rng, kind, compiled):
    if compiled and not K.available():
        pytest.skip("numba disabled")
    fw = K.point_weights if compiled else K._point_weights_py
    fj = K.point_weights_jac if compiled else K._point_weights_jac_py
    Z = cages(kind)[0]
    kid = K.KIND_ID[kind]
    n = len(Z)
    S = one_minus_norm2(Z)
    checked = 0
    for u in rng.uniform(-0.55, 0.55, (40, 2)):
        kx, ky, cc, r, X, Dd, T, w = (np.empty(n) for _ in range(8))
        d = np.empty((16, n))
        code = fj(u[0], u[1], K._one_minus_norm2_py(u[0], u[1]), Z, S, kid, kx, ky, cc, r, X, Dd, T, w, d)
        w0, c0, bad = _weights(fw, u, Z, kid)
        assert (code == 1) == bad
        if code == 1:
            continue
        np.testing.assert_array_equal(w, w0)        # the same operations
        np.testing.assert_array_equal(cc, c0)
        if code == 2:
            continue
        h = 1e-6
        for a in range(2):
            e = np.zeros(2)
            e[a] = h
            (wp, cp, _), (wm, cm, _) = _weights(fw, u + e, Z, kid), _weights(fw, u - e, Z, kid)
            np.testing.assert_allclose(d[a], (wp - wm) / (2 * h), atol=1e-7 * (1 + np.abs(d[a]).max()))
            np.testing.assert_allclose(d[2 + a], (cp - cm) / (2 * h), atol=1e-7 * (1 + np.abs(d[2 + a]).max()))
        checked += 1
    assert checked >= 10


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("kind", hb.KINDS)
def test_map_jacobian_matches_differences(rng, kind, model):
    needs_numba()
    P, Q = cages(kind)
    f = hb.CageDeformation(P, Q, kind=kind, model=model)
    c = f.prepared.forward
    n = len(P)
    u = rng.uniform(-0.3, 0.3, (30, 2))
    fu = f(u)
    for p, fp in zip(u, fu):
        if np.isnan(fp).any():
            continue
        scratch = [np.empty(n) for _ in range(8)]
        out = deform_kernels.compiled().point_jac(p[0], p[1], c, (*scratch, np.empty((16, n))))
        assert out[6] == 0
        np.testing.assert_allclose(out[:2], fp, atol=1e-14)
        J = np.array(out[2:6]).reshape(2, 2)
        h = 1e-6
        num = np.stack([(f(p + h * e) - f(p - h * e)) / (2 * h) for e in np.eye(2)], axis=1)
        np.testing.assert_allclose(J, num, atol=1e-7)


@pytest.mark.parametrize("model", MODELS)
def test_chained_image_inverse_is_the_pointwise_inverse(model):
    """The lanes' predicted starts give each pixel the preimage that f.inverse gives, to the
    tolerance, and every converged pixel passed the convergence test."""
    needs_numba()
    H, W, r0, r1 = 1024, 1024, 400, 440          # a band of a 1024 x 1024 image
    f = hb.CageDeformation(P8, Q8, model=model)
    x, status, it, z2 = invert_block(f, H, W, r0, r1, 0, W)
    ok = status == 0
    y = pixel_centres(H, W)[r0:r1]
    inq = np.zeros(y.shape[:2], dtype=bool)
    ind = one_minus_norm2(y) > 0
    inq[ind] = f.contains_target(y[ind])
    np.testing.assert_array_equal(ok, inq)
    assert ok.sum() > 15000
    assert (2 * np.arcsinh(np.sqrt(z2[ok]))).max() <= hb._tolerances.DEFORM_INVERSE_TOL
    assert hb.distance(f(x[ok]), y[ok]).max() < 1.5e-10
    np.testing.assert_allclose(x[ok], f.inverse(y[ok]), atol=1e-9)
    assert np.mean(it[ok] <= 1) > 0.95              # at most one Newton step for nearly all pixels,
    assert it[ok].mean() < 0.5                      # none for most (the start within the tolerance)


def test_target_box_holds_the_target_cage(rng):
    """The image kernel skips pixels outside a box around Q (vertices and origin): check that
    no point of Q is outside it, for random cages reaching towards the rim."""
    for _ in range(60):
        n = rng.integers(3, 9)
        t = np.sort(rng.uniform(0, 2 * np.pi, n))
        Q = rng.uniform(0.2, 0.97, n)[:, None] * np.c_[np.cos(t), np.sin(t)] * 0.75 + rng.uniform(-0.1, 0.1, 2)
        try:
            f = hb.CageDeformation(Q, Q)
        except ValueError:
            continue
        u = rng.uniform(-1, 1, (5000, 2))
        u = u[np.hypot(*u.T) < 0.9999]
        b = f.prepared.target_box
        inbox = (u[:, 0] >= b[0]) & (u[:, 0] <= b[1]) & (u[:, 1] >= b[2]) & (u[:, 1] <= b[3])
        assert not (f.contains_target(u) & ~inbox).any()


# ---------------------------------------------------------------- array API

xps = pytest.importorskip("array_api_strict")
torch = pytest.importorskip("torch")

LIBS = {
    "torch": (lambda a: torch.asarray(a), lambda a: a.detach().numpy()),
    "array_api_strict": (lambda a: xps.asarray(a), lambda a: np.from_dlpack(a)),
}


@pytest.mark.parametrize("lib", sorted(LIBS))
@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("kind", hb.KINDS)
def test_call_on_array_api_arrays(rng, lib, kind, model):
    to, back = LIBS[lib]
    P, Q = cages(kind)
    u = rng.uniform(-0.7, 0.7, (150, 2)).reshape(10, 15, 2)
    ref = hb.CageDeformation(P, Q, kind=kind, model=model)(u)
    for f, pts in ((hb.CageDeformation(P, Q, kind=kind, model=model), to(u)),
                   (hb.CageDeformation(to(P), to(Q), kind=kind, model=model), u),
                   (hb.CageDeformation(to(P), Q, kind=kind, model=model), to(u))):
        got = f(pts)
        assert type(got) is type(to(u))
        if lib == "torch":
            assert got.device == torch.asarray(u).device
        g = back(got)
        assert g.shape == (10, 15, 2)
        np.testing.assert_array_equal(np.isnan(g), np.isnan(ref))
        np.testing.assert_allclose(g, ref, atol=1e-13, equal_nan=True)
    assert np.isnan(ref).any()                                    # NaN where f is undefined, in every library


def test_float32_stays_float32(rng):
    u = rng.uniform(-0.4, 0.4, (40, 2))
    f = hb.CageDeformation(P8, Q8)
    got = f(torch.asarray(u, dtype=torch.float32))
    assert got.dtype == torch.float32
    np.testing.assert_allclose(got.numpy(), f(u), atol=1e-4)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("kind", ["mean_value", "wachspress"])
def test_autograd_through_points_and_both_cages_matches_differences(rng, kind, model):
    P, Q = cages(kind)
    u0 = rng.uniform(-0.2, 0.2, (6, 2))
    wts = torch.asarray(rng.normal(size=(6, 2)))

    def loss(u, P, Q):
        return (hb.CageDeformation(P, Q, kind=kind, model=model)(u) * wts).sum()

    args = [torch.tensor(a, requires_grad=True) for a in (u0, P, Q)]
    loss(*args).backward()
    h = 1e-6
    for k, a in enumerate((u0, P, Q)):
        num = np.zeros_like(a)
        for idx in np.ndindex(a.shape):
            vals = []
            for sgn in (1, -1):
                b = [torch.asarray(np.array(v)) for v in (u0, P, Q)]
                c = b[k].numpy().copy()
                c[idx] += sgn * h
                b[k] = torch.asarray(c)
                vals.append(float(loss(*b)))
            num[idx] = (vals[0] - vals[1]) / (2 * h)
        np.testing.assert_allclose(args[k].grad.numpy(), num, atol=1e-7, rtol=1e-6)


def test_fitting_a_cage_by_gradient_descent_reduces_the_loss(rng):
    """The point of the gradients: move the target cage so that f takes some points to goals."""
    u = torch.asarray(rng.uniform(-0.3, 0.3, (20, 2)))
    goal = torch.asarray(hb.CageDeformation(P8, Q8)(u.numpy()))
    Q = torch.tensor(P8, requires_grad=True)
    opt = torch.optim.Adam([Q], lr=0.02)
    losses = []
    for _ in range(40):
        opt.zero_grad()
        loss = ((hb.CageDeformation(P8, Q)(u) - goal) ** 2).sum()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert losses[-1] < 0.05 * losses[0]


def test_inverse_refuses_foreign_arrays():
    f = hb.CageDeformation(P8, Q8)
    with pytest.raises(TypeError, match="points: the inverse takes NumPy arrays"):
        f.inverse(torch.zeros(3, 2, dtype=torch.float64))
    with pytest.raises(ValueError, match="inside the unit disk"):
        f(torch.asarray([[1.5, 0.0]], dtype=torch.float64))


# ---------------------------------------------------------------- dask

def test_call_on_dask_arrays_is_lazy_and_chunked(rng):
    da = pytest.importorskip("dask.array")
    u = rng.uniform(-0.6, 0.6, (1000, 2))
    f = hb.CageDeformation(P8, Q8, model="hyperboloid")
    du = da.from_array(u, chunks=(128, 2))
    calls = []
    orig = f._call_numpy

    def spy(b):
        calls.append(len(b))
        return orig(b)

    f._call_numpy = spy
    lazy = f(du)
    assert type(lazy).__name__ == "Array" and not any(calls)      # nothing computed yet (dask may probe with 0 rows)
    assert lazy.chunks == ((128,) * 7 + (104,), (2,))
    got = lazy.compute()
    assert max(calls) <= 128 and sum(c for c in calls if c) == 1000
    np.testing.assert_array_equal(got, orig(u))
    bad = f(da.from_array(np.array([[0.1, 0.0], [1.2, 0.0]]), chunks=(1, 2)))
    with pytest.raises(ValueError, match="inside the unit disk"):
        bad.compute()


# ---------------------------------------------------------------- tiled warp

@pytest.mark.parametrize("outside", ["keep", "transparent"])
def test_tiled_warp_has_the_pixels_of_warp_image(tmp_path, rng, backend, outside):
    size = 150 if backend == "numpy" else 300
    img = hb.checkerboard_image(size)
    img = np.clip(img.astype(int) + rng.integers(-9, 10, img.shape), 0, 255).astype(np.uint8)
    np.save(tmp_path / "in.npy", img)
    ref = hb.warp_image(img, P8, Q8, model="hyperboloid", outside=outside)
    for tile, name in ((37, "a.npy"), (64, "b.png"), (1000, "c.npy")):
        out = hb.warp_image_to_file(tmp_path / "in.npy", tmp_path / name, P8, Q8, model="hyperboloid",
                                    outside=outside, tile=tile)
        got = np.load(out) if name.endswith(".npy") else np.array(Image.open(out))
        np.testing.assert_array_equal(got, ref)


def test_half_precision_images_are_warped(rng, backend):
    img = rng.random((40, 50, 3)).astype(np.float16)
    out = hb.warp_image(img, P8, Q8)
    assert out.dtype == np.float16
    np.testing.assert_allclose(out.astype(float), hb.warp_image(img.astype(np.float32), P8, Q8), atol=1e-3)


def test_tiled_warp_gray_16_bit_float_and_memmap(tmp_path, rng):
    g = (rng.random((90, 70)) * 65535).astype(np.uint16)
    out = hb.warp_image_to_file(g, tmp_path / "g.png", P8, Q8, tile=32)
    np.testing.assert_array_equal(np.array(Image.open(out)).astype(np.uint16), hb.warp_image(g, P8, Q8))
    fl = rng.random((64, 80, 2)).astype(np.float32)
    mm = np.lib.format.open_memmap(tmp_path / "f.npy", mode="w+", dtype=fl.dtype, shape=fl.shape)
    mm[:] = fl
    out = hb.warp_image_to_file(mm, tmp_path / "o.npy", P8, Q8, model="hyperboloid", tile=16)
    np.testing.assert_array_equal(np.load(out), hb.warp_image(fl, P8, Q8, model="hyperboloid"))
    with pytest.raises(ValueError, match="out_path: PNG holds 8- or 16-bit"):
        hb.warp_image_to_file(fl, tmp_path / "o.png", P8, Q8)
    with pytest.raises(ValueError, match="out_path must end in"):
        hb.warp_image_to_file(g, tmp_path / "o.jpg", P8, Q8)
    with pytest.raises(ValueError, match="tile"):
        hb.warp_image_to_file(g, tmp_path / "o.npy", P8, Q8, tile=4)
    with pytest.raises(ValueError, match="image: no such file"):
        hb.warp_image_to_file(tmp_path / "missing.npy", tmp_path / "o.npy", P8, Q8)


def test_tiled_warp_memory_is_bounded(tmp_path):
    """A 2048 x 2048 RGB memory-mapped image, tiles of 256: the Python-heap peak (tracemalloc;
    the memory maps are not on it) stays a fraction of the image, which warp_image exceeds."""
    needs_numba()
    N, tile = 2048, 256
    mm = np.lib.format.open_memmap(tmp_path / "big.npy", mode="w+", dtype=np.uint8, shape=(N, N, 3))
    for r0 in range(0, N, 512):  # a loop over bands, to make the input without holding it
        mm[r0:r0 + 512] = (np.arange(N, dtype=np.uint16)[None, :, None] * 7 + r0 + np.arange(512)[:, None, None]
                           * 3 + np.arange(3)) % 251
    mm.flush()
    del mm
    hb.warp_image_to_file(tmp_path / "big.npy", tmp_path / "w.npy", P8, Q8, tile=64)   # compile first
    tracemalloc.start()
    _, rep = hb.warp_image_to_file(tmp_path / "big.npy", tmp_path / "out.npy", P8, Q8, tile=tile,
                                   full_output=True)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    image_bytes = N * N * 3
    assert peak < 0.25 * image_bytes, peak                        # measured: 2.1 MiB of a 12 MiB image
    assert peak < 40 * tile ** 2 + 3 * np.prod(rep["max_window"]) + 2 ** 20, peak   # the documented bound
    # the preimage window of a tile is bounded (the built-in cages stretch by less than 2)
    assert max(rep["max_window"]) <= 2 * tile * np.sqrt(2) + 2
    assert rep["inverted"] > 0.25 * N * N and rep["not_invertible"] == 0
    # same pixels as the in-memory warp, on a band of rows
    out = np.load(tmp_path / "out.npy", mmap_mode="r")
    img = np.load(tmp_path / "big.npy")
    ref = hb.warp_image(img, P8, Q8)
    np.testing.assert_array_equal(out, ref)


def test_tiled_warp_memory_without_numba_is_as_documented(tmp_path):
    """The NumPy backend's peak (warp_image_to_file's docstring): about 480 bytes per tile
    pixel plus ~26 MiB of coordinate blocks, measured 33 MiB at tile 128; bounded by that
    whatever the image's size."""
    N, tile = 512, 128
    img = ((np.arange(N, dtype=np.uint16)[None, :, None] * 7 + np.arange(N)[:, None, None] * 3
            + np.arange(3)) % 251).astype(np.uint8)
    np.save(tmp_path / "in.npy", img)
    with hb.use_backend("numpy"):
        tracemalloc.start()
        _, rep = hb.warp_image_to_file(tmp_path / "in.npy", tmp_path / "out.npy", P8, Q8, tile=tile,
                                       full_output=True)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert peak < 600 * tile ** 2 + 3 * np.prod(rep["max_window"]) + 28 * 2 ** 20, peak
    np.testing.assert_array_equal(np.load(tmp_path / "out.npy"), hb.warp_image(img, P8, Q8))


def test_cli_tile(tmp_path):
    img = hb.checkerboard_image(200)
    np.save(tmp_path / "in.npy", img)
    r = CliRunner().invoke(cli, ["deform", str(tmp_path / "in.npy"), "--tile", "64", "--outside", "keep",
                                 "-o", str(tmp_path / "o.npy")])
    assert r.exit_code == 0, r.output
    assert "tiles of 64" in r.output and "0 not invertible" in r.output
    np.testing.assert_array_equal(np.load(tmp_path / "o.npy"), hb.warp_image(img, P8, Q8))
    Image.fromarray(img).save(tmp_path / "in.png")
    r = CliRunner().invoke(cli, ["deform", str(tmp_path / "in.png"), "--tile", "50", "-o", str(tmp_path / "o.png"),
                                 "--outside", "transparent"])
    assert r.exit_code == 0, r.output
    np.testing.assert_array_equal(np.array(Image.open(tmp_path / "o.png")),
                                  hb.warp_image(img, P8, Q8, outside="transparent"))
    r = CliRunner().invoke(cli, ["deform", "--tile", "64", "-o", str(tmp_path / "o.gif.npy"),
                                 "--gif", str(tmp_path / "a.gif")])
    assert r.exit_code != 0 and "--gif" in r.output
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = CliRunner().invoke(cli, ["deform", "--tile", "64", "-o", str(tmp_path / "o.tif")])
    assert r.exit_code != 0 and ".npy or .png" in r.output


# ---------------------------------------------------------------- the warp's lanes

def _circle_cage(rng, n):
    """n vertices in convex position (on a circle about 0, so hyperbolically convex too)."""
    t = np.sort(rng.uniform(0, 2 * np.pi, n))
    while np.max(np.diff(np.r_[t, t[0] + 2 * np.pi])) >= 0.9 * np.pi:
        t = np.sort(rng.uniform(0, 2 * np.pi, n))
    return rng.uniform(0.3, 0.9) * np.c_[np.cos(t), np.sin(t)]


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("kind", hb.KINDS)
def test_lanes_map_is_the_scalar_kernel_bit_for_bit(rng, kind, model):
    """The warp's lane evaluation of f (all lanes at once) gives, at every lane it does not
    flag, exactly the scalar kernel's f (same operations, same order), and flags every lane
    where the scalar kernel takes another branch (NaN, or a vertex/edge case): random points
    inside the cage, at and near its vertices and on chords, n = 3..16."""
    needs_numba()
    kern = deform_kernels.compiled()
    L, m = 64, 61
    flagged = total = 0
    for n in range(3, 17):
        A = _circle_cage(rng, n)
        B = A + rng.uniform(-0.05, 0.05, A.shape) * (1 - np.hypot(*A.T))[:, None]
        cage = deform_kernels.make_cage(A, one_minus_norm2(A), B, one_minus_norm2(B), kind, model)
        ls = kern.lanes_scratch(n, L)
        scr = deform_kernels._py_scratch(n)
        for trial in range(6):
            # inside the cage: convex combinations in the Klein model, back to the Poincare disk
            KA = 2 * A / (1 + (A ** 2).sum(axis=1))[:, None]
            kq = rng.dirichlet(np.full(n, 0.5), m) @ KA
            u = kq / (1 + np.sqrt(1 - (kq ** 2).sum(axis=1)))[:, None]
            k = rng.integers(0, n, 12)
            u[:12] = A[k] * (1 + rng.choice([0.0, 1e-14, 1e-9], 12)[:, None])     # at / near vertices
            s = rng.uniform(0, 1, 8)[:, None]
            u[12:20] = (1 - s) * A[k[:8]] + s * A[(k[:8] + 1) % n]                  # on Euclidean chords
            ux, uy = u[:, 0].copy(), u[:, 1].copy()
            fx, fy, bad = np.empty(L), np.empty(L), np.zeros(L, dtype=bool)
            kern.lanes_point(m, ux, uy, cage, ls, fx, fy, bad)
            ref = np.array([kern.point(p[0], p[1], cage, scr) for p in u])
            good = ~bad[:m]
            np.testing.assert_array_equal(fx[:m][good], ref[good, 0])
            np.testing.assert_array_equal(fy[:m][good], ref[good, 1])
            assert np.all(bad[:m][np.isnan(ref[:, 0])])
            assert bad[:12][np.all(u[:12] == A[k], axis=1)].all()                  # exactly at a vertex
            flagged += int(bad[20:m].sum())
            total += m - 20
    assert flagged < 0.2 * total                     # the random points are mostly ordinary lanes


@pytest.mark.parametrize("model", MODELS)
def test_lane_inverse_does_not_depend_on_the_block(model):
    """The strips and row blocks sit at absolute positions: a block cut across them (rows and
    columns not multiples of the strip and block sizes) gets the whole image's values exactly."""
    needs_numba()
    f = hb.CageDeformation(P8, Q8, model=model)
    H = W = 700
    whole = invert_block(f, H, W, 0, H, 0, W)
    part = invert_block(f, H, W, 301, 517, 99, 411)
    for a, b in zip(whole, part):
        np.testing.assert_array_equal(a[301:517, 99:411], b)


def test_preimage_window_compiled_is_the_numpy_one(rng):
    """The compiled extent of the preimages (one pass) gives NumPy's nanmin/nanmax window."""
    needs_numba()
    from hyperbary.deform.warp import preimage_window
    for trial in range(20):
        x = rng.uniform(-0.9, 0.9, (37, 53, 2))
        x[rng.uniform(size=x.shape) < rng.uniform(0.0, 1.0)] = np.nan
        if trial == 0:
            x[:] = np.nan
        got = preimage_window(x, 300, 200)
        with hb.use_backend("numpy"):
            assert preimage_window(x, 300, 200) == got
