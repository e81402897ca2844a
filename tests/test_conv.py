"""Conv2d and ConvTranspose2d: finite differences, torch, the naive loops, state dicts, bad input."""
import re

import numpy as np
import pytest

import minigan.nn.functional._conv_by_samples as by_samples
import minigan.nn.functional._conv_grid as conv_grid
import minigan.nn.functional._conv_samples_last as samples_last
import minigan.nn.functional._conv_winograd as winograd
from minigan.nn import Conv2d, ConvTranspose2d, gradcheck, rel_error
from minigan.nn.functional.conv import (
    conv2d_backward,
    conv2d_forward,
    conv_transpose2d_backward,
    conv_transpose2d_forward,
)
from minigan.nn.functional.conv_naive import conv2d_naive, conv_transpose2d_naive

# (x shape, out_channels, kernel, stride, padding, bias): odd unequal H and W, batch 1 and 3,
# borders through padding 1 and 2, strides that do and do not divide the kernel.
CONV_CASES = [
    ((3, 4, 7, 10), 5, 3, 1, 1, True),
    ((1, 3, 5, 9), 2, 3, 2, 0, False),
    ((3, 2, 7, 10), 3, 4, 2, 1, True),
    ((1, 3, 5, 9), 4, 1, 1, 0, True),
    ((3, 2, 7, 10), 3, 1, 2, 2, False),
    ((3, 3, 5, 9), 2, (3, 2), 2, 1, True),
    ((1, 2, 7, 10), 3, (3, 2), 1, (2, 1), False),
    ((3, 2, 9, 7), 3, 3, (2, 3), 2, True),
    ((1, 3, 4, 4), 1, 4, 1, 0, False),  # the discriminator's last layer: one output pixel
]
# ConvTranspose2d: (x shape, out_channels, kernel, stride, padding, bias).
TRANSPOSE_CASES = [
    ((3, 4, 4, 5), 3, 4, 2, 1, True),  # the DC-GAN baseline's upsampling layer
    ((1, 3, 5, 3), 2, 3, 1, 0, False),
    ((3, 2, 5, 7), 3, 3, 2, 1, True),
    ((1, 2, 3, 5), 4, (3, 2), (2, 3), (1, 0), True),
    ((3, 3, 5, 4), 2, 1, 1, 0, False),
    ((1, 2, 3, 4), 3, 4, 3, 2, True),
]


def _make(cls, x_shape, out_channels, kernel, stride, padding, bias, dtype=np.float64):
    layer = cls(x_shape[1], out_channels, kernel, stride, padding, bias,
                rng=np.random.default_rng(7), dtype=dtype)
    if bias:
        # Non-zero biases of the size of the weights, so a dropped bias would show.
        layer.bias.data = np.random.default_rng(8).standard_normal(out_channels).astype(dtype)
    return layer


def _torch_layer(torch, cls_name, layer):
    cls = getattr(torch.nn, cls_name)
    tl = cls(layer.in_channels, layer.out_channels, layer.kernel_size, layer.stride, layer.padding,
             bias=layer.bias is not None)
    tl = tl.to(torch.float64 if layer.weight.dtype == np.float64 else torch.float32)
    tl.load_state_dict({k: torch.from_numpy(v) for k, v in layer.state_dict().items()})
    return tl


ALL_CASES = [(Conv2d, c) for c in CONV_CASES] + [(ConvTranspose2d, c) for c in TRANSPOSE_CASES]
IDS = [f"{cls.__name__}-{c[0]}-o{c[1]}-k{c[2]}-s{c[3]}-p{c[4]}-b{int(c[5])}" for cls, c in ALL_CASES]


@pytest.mark.parametrize("cls, case", ALL_CASES, ids=IDS)
def test_gradcheck(cls, case, rng):
    layer = _make(cls, *case)
    x = rng.standard_normal(case[0])
    errors = gradcheck(layer.double(), x, tol=1e-6)
    expected = {"input", "weight"} | ({"bias"} if case[5] else set())
    assert set(errors) == expected


@pytest.mark.parametrize("cls, case", ALL_CASES, ids=IDS)
def test_matches_torch_float64(cls, case, rng, torch):
    layer = _make(cls, *case)
    tl = _torch_layer(torch, cls.__name__, layer)
    x = rng.standard_normal(case[0])
    out = layer(x)
    dout = rng.standard_normal(out.shape)
    dx = layer.backward(dout)

    tx = torch.from_numpy(x).requires_grad_()
    tout = tl(tx)
    tout.backward(torch.from_numpy(dout))
    assert out.shape == tuple(tout.shape)
    np.testing.assert_allclose(out, tout.detach().numpy(), rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(dx, tx.grad.numpy(), rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(layer.weight.grad, tl.weight.grad.numpy(), rtol=1e-8, atol=1e-8)
    if case[5]:
        np.testing.assert_allclose(layer.bias.grad, tl.bias.grad.numpy(), rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("cls, case", ALL_CASES, ids=IDS)
def test_matches_torch_float32(cls, case, rng, torch):
    layer = _make(cls, *case, dtype=np.float32)
    tl = _torch_layer(torch, cls.__name__, layer)
    x = rng.standard_normal(case[0]).astype(np.float32)
    out = layer(x)
    dout = rng.standard_normal(out.shape).astype(np.float32)
    dx = layer.backward(dout)
    tx = torch.from_numpy(x).requires_grad_()
    tout = tl(tx)
    tout.backward(torch.from_numpy(dout))
    assert rel_error(out, tout.detach().numpy()) < 1e-4
    assert rel_error(dx, tx.grad.numpy()) < 1e-4
    assert rel_error(layer.weight.grad, tl.weight.grad.numpy()) < 1e-4
    if case[5]:
        assert rel_error(layer.bias.grad, tl.bias.grad.numpy()) < 1e-4


@pytest.mark.parametrize("case", CONV_CASES)
def test_conv2d_fast_equals_naive(case, rng):
    x_shape, out_channels, kernel, stride, padding, bias = case
    k = (kernel, kernel) if np.isscalar(kernel) else kernel
    x = rng.standard_normal(x_shape)
    w = rng.standard_normal((out_channels, x_shape[1]) + tuple(k))
    b = rng.standard_normal(out_channels) if bias else None
    out, _ = conv2d_forward(x, w, b, stride, padding)
    np.testing.assert_allclose(out, conv2d_naive(x, w, b, stride, padding), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("case", TRANSPOSE_CASES)
def test_conv_transpose2d_fast_equals_naive(case, rng):
    x_shape, out_channels, kernel, stride, padding, bias = case
    k = (kernel, kernel) if np.isscalar(kernel) else kernel
    x = rng.standard_normal(x_shape)
    w = rng.standard_normal((x_shape[1], out_channels) + tuple(k))
    b = rng.standard_normal(out_channels) if bias else None
    out, _ = conv_transpose2d_forward(x, w, b, stride, padding)
    np.testing.assert_allclose(out, conv_transpose2d_naive(x, w, b, stride, padding), rtol=1e-12, atol=1e-12)


def test_naive_references_match_torch(rng, torch):
    # The references are what a reader trusts: check them against torch too, not only the fast kernels.
    x = rng.standard_normal((2, 3, 6, 5))
    w = rng.standard_normal((4, 3, 3, 2))
    b = rng.standard_normal(4)
    tx, tw, tb = torch.from_numpy(x), torch.from_numpy(w), torch.from_numpy(b)
    ref = torch.nn.functional.conv2d(tx, tw, tb, (2, 1), (1, 2))
    np.testing.assert_allclose(conv2d_naive(x, w, b, (2, 1), (1, 2)), ref.numpy(), rtol=1e-10, atol=1e-10)
    wt = rng.standard_normal((3, 4, 4, 3))
    ref = torch.nn.functional.conv_transpose2d(tx, torch.from_numpy(wt), tb, 2, 1)
    np.testing.assert_allclose(conv_transpose2d_naive(x, wt, b, 2, 1), ref.numpy(), rtol=1e-10, atol=1e-10)


def test_transpose_is_adjoint_of_conv(rng):
    # <conv(x), y> == <x, conv_transpose(y)> for the same weight: the identity the kernels rely on.
    x = rng.standard_normal((2, 3, 8, 6))
    w = rng.standard_normal((5, 3, 4, 4))
    y, _ = conv2d_forward(x, w, None, 2, 1)
    dy = rng.standard_normal(y.shape)
    xt, _ = conv_transpose2d_forward(dy, w, None, 2, 1)
    assert xt.shape == x.shape
    assert np.isclose(np.sum(y * dy), np.sum(x * xt), rtol=1e-12)


@pytest.mark.parametrize("cls, case", [
    (Conv2d, ((3, 4, 7, 10), 5, 3, 1, 1, True)),  # O >= C*s*s: im2col of x, col2im into dx
    (Conv2d, ((3, 3, 7, 10), 4, (3, 2), 2, 1, True)),  # O < C*s*s: shifted output, im2col of dout
    (Conv2d, ((3, 2, 7, 10), 3, 4, 2, 1, False)),  # the same with O * offsets >= C*s*s
    (ConvTranspose2d, ((3, 4, 5, 7), 3, 4, 2, 1, True)),
    (ConvTranspose2d, ((3, 2, 5, 7), 5, 3, 1, 1, True)),
])
def test_chunk_boundaries(cls, case, rng, torch, monkeypatch):
    # The kernels walk the grid in column chunks; with 7-column chunks every shifted slice
    # crosses chunk boundaries, which the one-chunk cases above never do.
    monkeypatch.setattr(conv_grid, "_CHUNK_BYTES", 1)
    monkeypatch.setattr(conv_grid, "_MIN_CHUNK", 7)
    test_matches_torch_float64(cls, case, rng, torch)


@pytest.mark.parametrize("cls, case", ALL_CASES + [
    (Conv2d, ((2, 4, 6, 6), 3, 3, 1, 0, False)),  # G's blocks: a reflection-padded input, padding 0
    (Conv2d, ((2, 3, 6, 8), 4, 4, 2, 0, True)),  # stride 2 without padding: four phases fill the grid
])
def test_buffers_left_unzeroed_are_written_before_they_are_read(cls, case, rng, torch, monkeypatch):
    # The grid buffers made with `_empty` skip the memset: filled with NaN here, any position read
    # before it is written would reach the output or a gradient. Small chunks cross every boundary.
    def nan_empty(shape, dtype):
        return np.full(shape, np.nan, dtype=dtype)

    monkeypatch.setattr(conv_grid, "_empty", nan_empty)
    monkeypatch.setattr(conv_grid, "_CHUNK_BYTES", 1)
    monkeypatch.setattr(conv_grid, "_MIN_CHUNK", 7)
    test_matches_torch_float64(cls, case, rng, torch)


def test_kernels_without_bias_return_none(rng):
    x = rng.standard_normal((1, 2, 5, 5))
    out, cache = conv2d_forward(x, rng.standard_normal((3, 2, 3, 3)), None, 1, 1)
    assert conv2d_backward(out, cache)[2] is None
    out, cache = conv_transpose2d_forward(x, rng.standard_normal((2, 3, 3, 3)), None, 1, 1)
    assert conv_transpose2d_backward(out, cache)[2] is None


@pytest.mark.parametrize("cls_name, cls", [("Conv2d", Conv2d), ("ConvTranspose2d", ConvTranspose2d)])
@pytest.mark.parametrize("bias", [True, False])
def test_state_dict_round_trip_with_torch(cls_name, cls, bias, rng, torch):
    layer = cls(6, 4, (3, 2), 2, 1, bias=bias, rng=np.random.default_rng(3))
    tl = getattr(torch.nn, cls_name)(6, 4, (3, 2), 2, 1, bias=bias)
    sd = layer.state_dict()
    assert list(sd) == list(tl.state_dict())
    assert {k: v.shape for k, v in sd.items()} == {k: tuple(v.shape) for k, v in tl.state_dict().items()}
    tl.load_state_dict({k: torch.from_numpy(v) for k, v in sd.items()})
    x = rng.standard_normal((2, 6, 7, 9)).astype(np.float32)
    with torch.no_grad():
        np.testing.assert_allclose(layer(x), tl(torch.from_numpy(x)).numpy(), rtol=1e-5, atol=1e-5)

    # And back: a torch-initialised layer loaded into ours gives torch's output exactly.
    fresh = getattr(torch.nn, cls_name)(6, 4, (3, 2), 2, 1, bias=bias).double()
    ours = cls(6, 4, (3, 2), 2, 1, bias=bias, dtype=np.float64)
    ours.load_state_dict({k: v.detach().numpy() for k, v in fresh.state_dict().items()})
    x64 = x.astype(np.float64)
    with torch.no_grad():
        np.testing.assert_allclose(ours(x64), fresh(torch.from_numpy(x64)).numpy(), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("cls", [Conv2d, ConvTranspose2d])
def test_init_matches_torch_bounds(cls):
    # torch: U(-1/sqrt(fan_in), 1/sqrt(fan_in)) with fan_in = weight.shape[1] * kH * kW.
    layer = cls(8, 20, 3, rng=np.random.default_rng(1))
    fan_in = layer.weight.shape[1] * 9
    bound = 1 / np.sqrt(fan_in)
    for p in (layer.weight.data, layer.bias.data):
        assert np.abs(p).max() <= bound
        assert np.abs(p).max() > 0.8 * bound  # drawn from the full range, not a narrower one
    w = layer.weight.data
    assert w.dtype == np.float32 and w.std() == pytest.approx(bound / np.sqrt(3), rel=0.1)
    assert np.array_equal(w, cls(8, 20, 3, rng=np.random.default_rng(1)).weight.data)
    assert not np.array_equal(w, cls(8, 20, 3, rng=np.random.default_rng(2)).weight.data)


def test_attributes_and_repr(torch):
    conv = Conv2d(63, 64, 4, 2, 1, bias=False)
    assert (conv.kernel_size, conv.stride, conv.padding) == ((4, 4), (2, 2), (1, 1))
    assert repr(conv) == repr(torch.nn.Conv2d(63, 64, 4, 2, 1, bias=False))
    assert repr(Conv2d(3, 5, (3, 2))) == repr(torch.nn.Conv2d(3, 5, (3, 2)))
    assert repr(ConvTranspose2d(512, 256, 4, 2, 1)) == repr(torch.nn.ConvTranspose2d(512, 256, 4, 2, 1))
    assert conv.bias is None and [n for n, _ in conv.named_parameters()] == ["weight"]


@pytest.mark.parametrize("cls", [Conv2d, ConvTranspose2d])
def test_bad_input(cls):
    layer = cls(3, 4, 3, padding=1, dtype=np.float64)
    name = cls.__name__
    with pytest.raises(ValueError, match=rf"{name}.*\(2, 3, 5\)"):
        layer(np.zeros((2, 3, 5)))
    with pytest.raises(ValueError, match=rf"{name}.*3 channels.*\(2, 4, 5, 5\)"):
        layer(np.zeros((2, 4, 5, 5)))
    with pytest.raises(ValueError, match=rf"{name}.*float32.*float64"):
        layer(np.zeros((2, 3, 5, 5), dtype=np.float32))
    with pytest.raises(ValueError, match=rf"{name}.*int64"):
        layer(np.zeros((2, 3, 5, 5), dtype=np.int64))
    with pytest.raises(RuntimeError, match=name):
        layer.backward(np.zeros((2, 4, 5, 5)))
    out = layer(np.zeros((2, 3, 5, 5)))
    pattern = f"{name}.*" + re.escape(f"{out.shape}") + ".*" + re.escape("(2, 4, 5, 6)")
    with pytest.raises(ValueError, match=pattern):
        layer.backward(np.zeros((2, 4, 5, 6)))


def test_kernel_errors_are_clear():
    with pytest.raises(ValueError, match="conv2d_forward.*kernel"):
        conv2d_forward(np.zeros((1, 1, 2, 2)), np.zeros((1, 1, 3, 3)), None, 1, 0)
    with pytest.raises(ValueError, match=re.escape("conv2d_forward: x has 2 channels but weight expects 3")):
        conv2d_forward(np.zeros((1, 2, 5, 5)), np.zeros((4, 3, 3, 3)), None, 1, 0)
    with pytest.raises(ValueError, match="conv_transpose2d_forward.*channels"):
        conv_transpose2d_forward(np.zeros((1, 2, 5, 5)), np.zeros((3, 4, 3, 3)), None, 1, 0)
    with pytest.raises(ValueError, match="conv_transpose2d_forward.*not positive"):
        conv_transpose2d_forward(np.zeros((1, 2, 1, 1)), np.zeros((2, 4, 1, 1)), None, 1, 1)


@pytest.mark.parametrize("cls", [Conv2d, ConvTranspose2d])
def test_float32_stays_float32(cls, rng):
    layer = cls(3, 4, 4, 2, 1)
    x = rng.standard_normal((2, 3, 6, 5)).astype(np.float32)
    out = layer(x)
    dx = layer.backward(rng.standard_normal(out.shape).astype(np.float32))
    assert out.dtype == dx.dtype == np.float32
    assert layer.weight.grad.dtype == layer.bias.grad.dtype == np.float32


def test_gradients_accumulate(rng):
    layer = Conv2d(2, 3, 3, padding=1, dtype=np.float64)
    x = rng.standard_normal((1, 2, 5, 4))
    dout = rng.standard_normal((1, 3, 5, 4))
    layer(x)
    layer.backward(dout)
    once = layer.weight.grad.copy()
    layer(x)
    layer.backward(dout)
    np.testing.assert_allclose(layer.weight.grad, 2 * once, rtol=1e-12)


@pytest.mark.parametrize("case", [((2, 3, 7, 6), 5, 3, 1, 1), ((2, 6, 8, 7), 3, 4, 2, 1)])
def test_backward_skips_the_gradients_not_asked_for(rng, case):
    # Each gradient alone equals the one computed with both (F < C*s*s shares one im2col of dout).
    x_shape, F, k, s, p = case
    x = rng.standard_normal(x_shape)
    w = rng.standard_normal((F, x_shape[1], k, k))
    b = rng.standard_normal(F)
    out, cache = conv2d_forward(x, w, b, s, p)
    dout = rng.standard_normal(out.shape)
    dx, dw, db = conv2d_backward(dout, cache)
    dx_only = conv2d_backward(dout, cache, weight_grad=False)
    dw_only = conv2d_backward(dout, cache, input_grad=False)
    np.testing.assert_array_equal(dx_only[0], dx)
    assert dx_only[1] is None and dx_only[2] is None and dw_only[0] is None
    np.testing.assert_allclose(dw_only[1], dw, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dw_only[2], db, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("chunk_bytes", [None, 1])
def test_backward_with_or_without_the_weight_gradient_gives_the_same_bits(rng, monkeypatch, chunk_bytes):
    # D's backward in G's step skips its weight gradients; a hand-written step that computes them
    # must still give G the same input gradient, to the last bit (notebook 03 checks it). In float32
    # at a tiny D block's shape: there, on an AVX2 machine with two BLAS threads, a product with 18
    # more columns split its columns elsewhere and rounded some differently (measured), so both
    # paths must cut dy into the same chunks. chunk_bytes=1: the smallest chunks, many of them.
    if chunk_bytes:
        monkeypatch.setattr(conv_grid, "_CHUNK_BYTES", chunk_bytes)
    x = rng.standard_normal((64, 8, 32, 32)).astype(np.float32)
    w = rng.standard_normal((16, 8, 4, 4)).astype(np.float32)
    out, cache = conv2d_forward(x, w, None, 2, 1)
    dout = rng.standard_normal(out.shape).astype(np.float32)
    dx, dw, _ = conv2d_backward(dout, cache)
    np.testing.assert_array_equal(conv2d_backward(dout, cache, weight_grad=False)[0], dx)
    np.testing.assert_array_equal(conv2d_backward(dout, cache, input_grad=False)[1], dw)


# -- the small-map path (`_conv_samples_last.py`) and the tap-wise kernel transforms ------------

CONV_ONLY = [(Conv2d, c) for c in CONV_CASES] + [
    (Conv2d, ((2, 4, 6, 6), 3, 3, 1, 0, False)),  # G's blocks: a reflection-padded input, padding 0
    (Conv2d, ((2, 3, 6, 8), 4, 4, 2, 0, True)),  # stride 2 without padding: four phases fill the grid
]
CONV_ONLY_IDS = [f"{c[0]}-o{c[1]}-k{c[2]}-s{c[3]}-p{c[4]}-b{int(c[5])}" for _, c in CONV_ONLY]


# The tiny preset's convolutions at its batch (G of width 96, D of width 8): (x shape, out
# channels, kernel, stride, padding). The paths for the paper's shapes leave every one of them where
# it was, so the tiny preset's runs (the results tables, the shipped generator) keep their bits.
TINY_CONVS = [
    ((32, 96, 10, 10), 48, 3, 1, 0), ((32, 48, 18, 18), 24, 3, 1, 0), ((32, 24, 34, 34), 12, 3, 1, 0),
    ((32, 12, 66, 66), 3, 3, 1, 0), ((32, 3, 64, 64), 8, 4, 2, 1), ((32, 8, 32, 32), 16, 4, 2, 1),
    ((32, 16, 16, 16), 32, 4, 2, 1), ((32, 32, 8, 8), 64, 4, 2, 1), ((32, 64, 4, 4), 1, 4, 1, 0),
]


def _takes(path, x_shape, out_channels, kernel, stride, padding):
    """Whether a square-kernel Conv2d of these arguments takes `path` (a module with `suits`)."""
    grid = conv_grid.make_grid(x_shape, (kernel, kernel), (stride,) * 2, (padding,) * 2)
    return path.suits(grid, out_channels)


def _count_calls(monkeypatch, module, *names):
    """Wrap module.<name> for each name so that every call appends to the returned list."""
    taken = []

    def counted(real):
        def call(*args, **kwargs):
            taken.append(real.__name__)
            return real(*args, **kwargs)
        return call

    for name in names:
        monkeypatch.setattr(module, name, counted(getattr(module, name)))
    return taken


@pytest.fixture
def small_maps(monkeypatch):
    """Every Conv2d through the small-map path, whatever its size; yields the calls it took."""
    monkeypatch.setattr(samples_last, "MIN_BORDER", 0.0)
    monkeypatch.setattr(samples_last, "MIN_MULTIPLY_ADDS", 0.0)
    taken = _count_calls(monkeypatch, samples_last, "forward")
    yield taken
    assert taken, "no convolution took the small-map path"


@pytest.mark.parametrize("cls, case", CONV_ONLY, ids=CONV_ONLY_IDS)
def test_small_maps_match_torch(cls, case, rng, torch, small_maps):
    test_matches_torch_float64(cls, case, rng, torch)
    test_matches_torch_float32(cls, case, rng, torch)


@pytest.mark.parametrize("cls, case", CONV_ONLY, ids=CONV_ONLY_IDS)
def test_small_maps_gradcheck_and_naive(cls, case, rng, small_maps):
    test_gradcheck(cls, case, rng)
    test_conv2d_fast_equals_naive(case, rng)


@pytest.mark.parametrize("cls, case", CONV_ONLY, ids=CONV_ONLY_IDS)
def test_small_maps_row_chunks_and_unzeroed_buffers(cls, case, rng, torch, small_maps, monkeypatch):
    # One output row per product (every chunk boundary crossed), and the buffers made with `_empty`
    # filled with NaN: a position read before it is written would reach the output or a gradient.
    monkeypatch.setattr(samples_last, "_COLS_BYTES", 1)
    monkeypatch.setattr(samples_last, "_empty", lambda shape, dtype: np.full(shape, np.nan, dtype=dtype))
    test_matches_torch_float64(cls, case, rng, torch)


def test_small_maps_skip_the_gradients_not_asked_for(rng, small_maps):
    for case in [((2, 3, 7, 6), 5, 3, 1, 1), ((2, 6, 8, 7), 3, 4, 2, 1)]:
        test_backward_skips_the_gradients_not_asked_for(rng, case)
    x = rng.standard_normal((8, 16, 8, 8)).astype(np.float32)  # float32: the same bits either way
    out, cache = conv2d_forward(x, rng.standard_normal((32, 16, 4, 4)).astype(np.float32), None, 2, 1)
    dout = rng.standard_normal(out.shape).astype(np.float32)
    dx, dw, _ = conv2d_backward(dout, cache)
    np.testing.assert_array_equal(conv2d_backward(dout, cache, weight_grad=False)[0], dx)
    np.testing.assert_array_equal(conv2d_backward(dout, cache, input_grad=False)[1], dw)


def test_small_maps_serve_the_paper_model_and_nothing_of_tiny():
    # Where it pays (measured, the bounds' comment): G's first block and D's last, on 8x8 and 4x4
    # maps at batch 64. The tiny preset's convolutions stay on the grid, so its runs (the results
    # tables, the shipped generator) train to the bits they were measured with.
    def takes(*case):
        return _takes(samples_last, *case)

    assert takes((64, 512, 10, 10), 256, 3, 1, 0) and takes((64, 256, 8, 8), 512, 4, 2, 1)
    assert not takes((64, 256, 18, 18), 128, 3, 1, 0)  # G's second block: border 1.27x, slower here
    assert not takes((64, 128, 16, 16), 256, 4, 2, 1)  # D's 8x8 block: the same
    assert not takes((64, 160, 1, 1), 8192, 1, 1, 0)  # G's projection: no border at all
    assert not any(takes(*case) for case in TINY_CONVS)


# -- more outputs than grid channels, a few samples at a time (`_conv_by_samples.py`) -----------

@pytest.fixture
def by_samples_everywhere(monkeypatch):
    """Every Conv2d (and ConvTranspose2d backward) through `_conv_by_samples`, one sample a block, so
    that every block boundary is crossed; fails the test if the path was never taken."""
    monkeypatch.setattr(by_samples, "suits", lambda g, out_channels: True)
    monkeypatch.setattr(by_samples, "_BLOCK_BYTES", 1)
    taken = _count_calls(monkeypatch, by_samples, "forward", "backward")
    yield taken
    assert taken, "no convolution took the by-samples path"


@pytest.mark.parametrize("cls, case", ALL_CASES, ids=IDS)
def test_by_samples_match_torch_and_finite_differences(cls, case, rng, torch, by_samples_everywhere):
    test_matches_torch_float64(cls, case, rng, torch)
    test_matches_torch_float32(cls, case, rng, torch)
    test_gradcheck(cls, case, rng)


@pytest.mark.parametrize("cls, case", ALL_CASES, ids=IDS)
def test_grid_alone_matches_torch(cls, case, rng, torch, monkeypatch):
    # The grid's own branch for more outputs than grid channels, which the cases above that have
    # them no longer take by default.
    monkeypatch.setattr(by_samples, "suits", lambda g, out_channels: False)
    test_matches_torch_float64(cls, case, rng, torch)


def test_by_samples_skip_the_gradients_not_asked_for(rng, by_samples_everywhere):
    for case in [((2, 3, 7, 6), 5, 3, 1, 1), ((2, 6, 8, 7), 3, 4, 2, 1)]:
        test_backward_skips_the_gradients_not_asked_for(rng, case)
    x = rng.standard_normal((3, 6, 8, 7)).astype(np.float32)  # float32: the same bits either way
    w = rng.standard_normal((6, 2, 4, 4)).astype(np.float32)
    out, cache = conv_transpose2d_forward(x, w, None, 2, 1)
    dout = rng.standard_normal(out.shape).astype(np.float32)
    dx, dw, _ = conv_transpose2d_backward(dout, cache)
    np.testing.assert_array_equal(conv_transpose2d_backward(dout, cache, weight_grad=False)[0], dx)
    assert conv_transpose2d_backward(dout, cache, input_grad=False)[0] is None


def test_by_samples_serve_d_first_layer_and_the_baseline_nothing_of_tiny():
    # Where it pays (measured, the module's comment): D's first Conv2d (3 image channels, 64 outputs)
    # and the input gradient of the baseline's last ConvTranspose2d(64, 3, 4, 2, 1), the same
    # convolution. The tiny preset's convolutions stay on the grid: its runs (the results tables,
    # the shipped generator) train to the bits they were measured with.
    def takes(*case):
        return _takes(by_samples, *case)

    assert takes((64, 3, 64, 64), 64, 4, 2, 1)
    assert not takes((64, 64, 32, 32), 128, 4, 2, 1)  # D's second layer: 256 grid channels
    assert not takes((64, 160, 1, 1), 8192, 1, 1, 0)  # G's projection: a 1x1 convolution, no crop
    assert not any(takes(*case) for case in TINY_CONVS)


@pytest.mark.parametrize("cls, case", ALL_CASES, ids=IDS)
def test_tapwise_kernel_transforms_match_torch(cls, case, rng, torch, monkeypatch):
    # Large weights go to and from the grid tap by tap in blocks of output channels; at 0 bytes
    # every weight of the cases above does, so both versions are checked on the same cases. Its
    # buffers left unzeroed (`_empty`) are filled with NaN: every position must be written.
    monkeypatch.setattr(conv_grid, "_TAPWISE_BYTES", 0)
    monkeypatch.setattr(conv_grid, "_empty", lambda shape, dtype: np.full(shape, np.nan, dtype=dtype))
    test_matches_torch_float64(cls, case, rng, torch)


def test_tapwise_kernel_transforms_equal_the_one_transpose(rng, monkeypatch):
    for w_shape, stride in [((12, 5, 4, 4), 2), ((7, 3, 3, 2), (2, 3)), ((6, 4, 5, 3), 3), ((5, 4, 3, 3), 1)]:
        g = conv_grid.make_grid((2, w_shape[1], 11, 13), w_shape[2:], _pair_of(stride), (1, 1))
        w = rng.standard_normal(w_shape)
        kernels = conv_grid.kernel_to_grid(w, g)
        dkernels = rng.standard_normal(kernels.shape)
        dw = conv_grid.kernel_from_grid(dkernels, g)
        monkeypatch.setattr(conv_grid, "_TAPWISE_BYTES", 0)
        np.testing.assert_array_equal(conv_grid.kernel_to_grid(w, g), kernels)
        np.testing.assert_array_equal(conv_grid.kernel_from_grid(dkernels, g), dw)
        monkeypatch.undo()


def _pair_of(v):
    return v if isinstance(v, tuple) else (v, v)


# -- G's 3x3 convolutions by Winograd's F(2x2, 3x3) (`_conv_winograd.py`) ------------------------

# 3x3, stride 1, even outputs (the path's bounds): G's blocks (padding 0 on a reflection-padded
# input), zero padding 1 and 2 with unequal H and W, a bias, one tile, batch 1.
WINOGRAD_CASES = [
    ((2, 4, 6, 6), 3, 3, 1, 0, False),
    ((3, 4, 6, 8), 5, 3, 1, 1, True),
    ((1, 3, 4, 10), 2, 3, 1, 2, False),
    ((2, 2, 4, 4), 3, 3, 1, 0, True),
    ((2, 5, 2, 2), 4, 3, 1, 1, False),
]
WINOGRAD_IDS = [f"{c[0]}-o{c[1]}-p{c[4]}-b{int(c[5])}" for c in WINOGRAD_CASES]


@pytest.fixture
def winograd_everywhere(monkeypatch):
    """Every 3x3 stride-1 Conv2d with even outputs through Winograd's path, whatever its size, one
    channel a block (every block boundary crossed); fails the test if the path was never taken."""
    monkeypatch.setattr(winograd, "MIN_CHANNELS", 0)
    monkeypatch.setattr(winograd, "MAX_OUT_PIXELS", 10 ** 9)
    monkeypatch.setattr(winograd, "MIN_MULTIPLY_ADDS", 0.0)
    monkeypatch.setattr(winograd, "_BLOCK_BYTES", 1)
    taken = _count_calls(monkeypatch, winograd, "forward", "backward")
    yield taken
    assert "forward" in taken and "backward" in taken, "no convolution took Winograd's path"


@pytest.mark.parametrize("case", WINOGRAD_CASES, ids=WINOGRAD_IDS)
def test_winograd_matches_torch(case, rng, torch, winograd_everywhere):
    test_matches_torch_float64(Conv2d, case, rng, torch)
    test_matches_torch_float32(Conv2d, case, rng, torch)


@pytest.mark.parametrize("case", WINOGRAD_CASES, ids=WINOGRAD_IDS)
def test_winograd_gradcheck_and_naive(case, rng, winograd_everywhere):
    test_gradcheck(Conv2d, case, rng)
    test_conv2d_fast_equals_naive(case, rng)


@pytest.mark.parametrize("case", WINOGRAD_CASES, ids=WINOGRAD_IDS)
def test_winograd_unzeroed_buffers_are_written_before_they_are_read(case, rng, torch, winograd_everywhere,
                                                                    monkeypatch):
    # Every buffer made with `_empty` filled with NaN: a position read before it is written would
    # reach the output or a gradient (the tiles' overlaps in the input gradient above all).
    monkeypatch.setattr(winograd, "_empty", lambda shape, dtype: np.full(shape, np.nan, dtype=dtype))
    test_matches_torch_float64(Conv2d, case, rng, torch)


def test_winograd_skips_the_gradients_not_asked_for(rng, winograd_everywhere):
    x = rng.standard_normal((4, 6, 8, 6)).astype(np.float32)  # float32: the same bits either way
    out, cache = conv2d_forward(x, rng.standard_normal((5, 6, 3, 3)).astype(np.float32), None, 1, 1)
    dout = rng.standard_normal(out.shape).astype(np.float32)
    dx, dw, _ = conv2d_backward(dout, cache)
    dx_only = conv2d_backward(dout, cache, weight_grad=False)
    dw_only = conv2d_backward(dout, cache, input_grad=False)
    np.testing.assert_array_equal(dx_only[0], dx)
    np.testing.assert_array_equal(dw_only[1], dw)
    assert dx_only[1] is None and dw_only[0] is None


def test_winograd_transforms_are_each_others_adjoints(rng):
    # <T a, b> = <a, T^T b> for the three transforms and their adjoints (the backward is built from
    # them), at a grid with unequal tile counts, in float64.
    g = conv_grid.make_grid((3, 4, 6, 10), (3, 3), (1, 1), (1, 1))  # grid 8x12: 3x5 tiles a sample
    grid = rng.standard_normal((4, 8, 12, 3))
    dV = rng.standard_normal((16, 4, 3 * 5 * 3))
    assert np.isclose(np.vdot(winograd.input_transform(grid, g), dV),
                      np.vdot(grid, winograd.input_transform_adjoint(dV, g)), rtol=1e-12)
    M, dy = rng.standard_normal((16, 2, 45)), rng.standard_normal((2, 6 * 10 * 3))
    assert np.isclose(np.vdot(winograd.output_transform(M, g), dy),
                      np.vdot(M, winograd.output_transform_adjoint(dy, g)), rtol=1e-12)
    w, dU = rng.standard_normal((2, 4, 3, 3)), rng.standard_normal((16, 2, 4))
    assert np.isclose(np.vdot(winograd.kernel_transform(w), dU),
                      np.vdot(w, winograd.kernel_transform_adjoint(dU)), rtol=1e-12)


def test_winograd_float32_error_is_that_of_the_grid(rng):
    # The transforms round in float32 too: at G's second block's channels (a smaller batch), the
    # output's and the gradients' errors against float64 stay within 4x the grid's and 1e-5 relative.
    x = rng.standard_normal((4, 256, 10, 10)).astype(np.float32)
    w = (rng.standard_normal((32, 256, 3, 3)) / 48).astype(np.float32)
    g = conv_grid.make_grid(x.shape, (3, 3), (1, 1), (0, 0))
    out64, cache64 = conv2d_forward(x.astype(np.float64), w.astype(np.float64), None, 1, 0)
    dout = rng.standard_normal(out64.shape).astype(np.float32)
    dx64, dw64, _ = conv2d_backward(dout.astype(np.float64), cache64)
    out_w, transformed = winograd.forward(x, w, g)
    dx_w, dw_w = winograd.backward(dout, transformed, g)
    out_g, cache_g = conv2d_forward(x, w, None, 1, 0)  # the grid: these are small for Winograd's bounds
    dx_g, dw_g, _ = conv2d_backward(dout, cache_g)
    for ours, grid, exact in [(out_w, out_g, out64), (dx_w, dx_g, dx64), (dw_w, dw_g, dw64)]:
        assert ours.dtype == np.float32
        assert rel_error(ours, exact) < 1e-5
        assert np.abs(ours - exact).max() < 4 * np.abs(grid - exact).max()


def test_winograd_serves_g_first_two_blocks_and_nothing_of_tiny():
    # Where it pays (measured, the bounds' comment): G's Conv2d(512, 256, 3) on 8x8 outputs and
    # Conv2d(256, 128, 3) on 16x16, at batch 64. The tiny preset's convolutions keep their paths,
    # so its runs (the results tables, the shipped generator) train to the bits they were measured with.
    def takes(*case):
        return _takes(winograd, *case)

    assert takes((64, 512, 10, 10), 256, 3, 1, 0) and takes((64, 256, 18, 18), 128, 3, 1, 0)
    assert not takes((64, 128, 34, 34), 64, 3, 1, 0)  # G's third block: 32x32 outputs, no faster
    assert not takes((64, 128, 32, 32), 64, 3, 1, 1)  # the layer table's reference Conv2d
    assert not takes((64, 64, 66, 66), 3, 3, 1, 0)  # G's last
    assert not takes((64, 256, 8, 8), 512, 4, 2, 1)  # a 4x4 kernel, stride 2: D's
    assert not takes((64, 256, 19, 19), 128, 3, 1, 0)  # odd outputs
    assert not any(takes(*case) for case in TINY_CONVS)


def test_winograd_can_be_turned_off_from_the_environment():
    # MINIGAN_WINOGRAD=0: G's first block, which takes the path by default, keeps the small-map one.
    import os
    import subprocess
    import sys

    code = ("from minigan.nn.functional import _conv_winograd as w, _conv_grid as g; "
            "print(w.suits(g.make_grid((64, 512, 10, 10), (3, 3), (1, 1), (0, 0)), 256))")
    runs = {value: subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                                  env={**os.environ, "MINIGAN_WINOGRAD": value}).stdout.strip()
            for value in ("0", "1")}
    assert runs == {"0": "False", "1": "True"}
