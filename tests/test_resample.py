"""Upsample and ReflectionPad2d: naive reference, finite differences, torch, bad input."""
import re

import numpy as np
import pytest

from minigan.data import tssi
from minigan.nn.functional import _blocks, resample
from minigan.nn.functional.resample import (
    reflection_pad2d_backward,
    reflection_pad2d_forward,
    upsample_backward,
    upsample_forward,
    upsample_naive,
)
from minigan.nn.functional.resample_naive import (
    reflection_pad2d_backward_naive,
    reflection_pad2d_forward_naive,
)
from minigan.nn.gradcheck import gradcheck
from minigan.nn.resample import ReflectionPad2d, Upsample

SHAPES = [(1, 2, 5, 7), (3, 2, 3, 8), (3, 1, 1, 4)]
PADDINGS = [1, 2, (1, 2, 0, 2), (3, 0, 2, 1)]
MODES = ["nearest", "bilinear", "bilinear-h"]


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("scale", [2, 3])
@pytest.mark.parametrize("shape", SHAPES)
def test_upsample_matches_naive_reference(rng, mode, scale, shape):
    x = rng.standard_normal(shape)
    out, _ = upsample_forward(x, scale, mode)
    np.testing.assert_allclose(out, upsample_naive(x, scale, mode), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("mode", MODES)
def test_upsample_backward_is_the_transpose(rng, mode):
    # <dout, A x> == <A^T dout, x> for the linear map A, in float64.
    x = rng.standard_normal((2, 3, 5, 7))
    out, cache = upsample_forward(x, 2, mode)
    dout = rng.standard_normal(out.shape)
    dx = upsample_backward(dout, cache)
    assert dx.shape == x.shape
    np.testing.assert_allclose(np.sum(out * dout), np.sum(x * dx), rtol=1e-12)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("scale", [2, 3])
@pytest.mark.parametrize("shape", SHAPES)
def test_upsample_gradcheck(rng, mode, scale, shape):
    errors = gradcheck(Upsample(scale_factor=scale, mode=mode).double(), rng.standard_normal(shape), seed=7)
    assert errors["input"] <= 1e-6


@pytest.mark.parametrize("padding", PADDINGS)
@pytest.mark.parametrize("shape", [(1, 2, 5, 7), (3, 2, 3, 8)])
def test_reflection_pad_gradcheck(rng, padding, shape):
    assert gradcheck(ReflectionPad2d(padding).double(), rng.standard_normal(shape), seed=3)["input"] <= 1e-6


@pytest.mark.parametrize("dtype, tol", [(np.float64, 1e-8), (np.float32, 1e-4)])
@pytest.mark.parametrize("mode", ["nearest", "bilinear"])
@pytest.mark.parametrize("scale", [2, 3])
def test_upsample_matches_torch(torch, rng, dtype, tol, mode, scale):
    """torch's own Upsample and interpolate (the twin's `torch_upsample` is torch's own for these)."""
    x = rng.standard_normal((3, 2, 5, 7)).astype(dtype)
    layer = Upsample(scale_factor=scale, mode=mode)
    out = layer(x)
    dout = rng.standard_normal(out.shape).astype(dtype)
    dx = layer.backward(dout)
    xt = torch.from_numpy(x).requires_grad_()
    ref = torch.nn.Upsample(scale_factor=scale, mode=mode)(xt)
    ref.backward(torch.from_numpy(dout))
    assert out.dtype == dtype and dx.dtype == dtype
    np.testing.assert_allclose(out, ref.detach().numpy(), rtol=tol, atol=tol)
    np.testing.assert_allclose(dx, xt.grad.numpy(), rtol=tol, atol=tol)
    interp = torch.nn.functional.interpolate(xt, scale_factor=scale, mode=mode)
    np.testing.assert_allclose(out, interp.detach().numpy(), rtol=tol, atol=tol)


@pytest.mark.parametrize("dtype, tol", [(np.float64, 1e-8), (np.float32, 1e-4)])
@pytest.mark.parametrize("scale", [2, 3])
def test_bilinear_h_matches_its_torch_twin(torch, rng, dtype, tol, scale):
    """Bilinear along H and nearest along W against its torch twin (two torch interpolations), and
    against torch's bilinear along H with every column repeated."""
    from minigan.models.torch_twin import torch_upsample

    x = rng.standard_normal((3, 2, 5, 7)).astype(dtype)
    layer = Upsample(scale_factor=scale, mode="bilinear-h")
    out = layer(x)
    dout = rng.standard_normal(out.shape).astype(dtype)
    dx = layer.backward(dout)
    xt = torch.from_numpy(x).requires_grad_()
    ref = torch_upsample(torch, "bilinear-h", scale)(xt)
    ref.backward(torch.from_numpy(dout))
    assert out.dtype == dtype and dx.dtype == dtype
    np.testing.assert_allclose(out, ref.detach().numpy(), rtol=tol, atol=tol)
    np.testing.assert_allclose(dx, xt.grad.numpy(), rtol=tol, atol=tol)
    # Each output column is column j // scale of x interpolated along H by torch's bilinear: no
    # blend of two columns (which, in a TSSI image, hold different joints).
    cols = torch.nn.functional.interpolate(torch.from_numpy(x), scale_factor=(scale, 1), mode="bilinear")
    np.testing.assert_allclose(out, np.repeat(cols.numpy(), scale, axis=3), rtol=tol, atol=tol)
    both = torch.nn.functional.interpolate(torch.from_numpy(x), scale_factor=scale, mode="bilinear")
    assert not np.allclose(out, both.numpy(), atol=1e-3)  # not torch's bilinear on both axes


@pytest.mark.parametrize("dtype, tol", [(np.float64, 1e-8), (np.float32, 1e-4)])
@pytest.mark.parametrize("padding", PADDINGS)
def test_reflection_pad_matches_torch(torch, rng, dtype, tol, padding):
    x = rng.standard_normal((3, 2, 5, 7)).astype(dtype)
    layer = ReflectionPad2d(padding)
    out = layer(x)
    dout = rng.standard_normal(out.shape).astype(dtype)
    dx = layer.backward(dout)
    xt = torch.from_numpy(x).requires_grad_()
    ref = torch.nn.ReflectionPad2d(padding)(xt)
    ref.backward(torch.from_numpy(dout))
    assert out.shape == tuple(ref.shape) and out.dtype == dtype
    np.testing.assert_allclose(out, ref.detach().numpy(), rtol=tol, atol=tol)
    np.testing.assert_allclose(dx, xt.grad.numpy(), rtol=tol, atol=tol)


@pytest.mark.parametrize("blocks", ["one", "one sample each"])
@pytest.mark.parametrize("padding", PADDINGS)
def test_reflection_pad_equals_the_naive_reference(rng, monkeypatch, padding, blocks):
    # The fast kernel copies each border column as one strided slice of a whole block; with one
    # sample a block on the thread pool, every block's slices start on its own first row. A copy is
    # exact, so the forward must give the reference's bits; the backward's folds add in its order.
    if blocks != "one":
        monkeypatch.setattr(_blocks, "_BLOCK_BYTES", 1)
        monkeypatch.setattr(_blocks, "_MIN_PARALLEL_BYTES", 0)
    x = rng.standard_normal((5, 3, 6, 7))
    out, cache = reflection_pad2d_forward(x, padding)
    ref, ref_cache = reflection_pad2d_forward_naive(x, padding)
    np.testing.assert_array_equal(out, ref)
    dout = rng.standard_normal(out.shape)
    np.testing.assert_allclose(reflection_pad2d_backward(dout, cache),
                               reflection_pad2d_backward_naive(dout, ref_cache), rtol=1e-12, atol=1e-12)


def test_reflection_pad_kernel_output_size(rng):
    x = rng.standard_normal((2, 3, 5, 7))
    out, cache = reflection_pad2d_forward(x, (1, 2, 3, 4))
    assert out.shape == (2, 3, 5 + 3 + 4, 7 + 1 + 2)
    # Reflection excludes the edge: the first padded column mirrors column 1.
    np.testing.assert_array_equal(out[:, :, 3:8, 0], x[:, :, :, 1])
    assert reflection_pad2d_backward(np.ones_like(out), cache).shape == x.shape


def test_padding_not_smaller_than_input_raises(rng):
    x = rng.standard_normal((1, 2, 3, 8))
    with pytest.raises(ValueError, match=r"ReflectionPad2d.*\(1, 2, 3, 8\)"):
        ReflectionPad2d(3)(x)
    with pytest.raises(ValueError, match="reflection_pad2d_forward"):
        reflection_pad2d_forward(x, (0, 0, 3, 0))


def test_upsample_rejects_bad_arguments():
    with pytest.raises(ValueError, match="align_corners=True"):
        Upsample(scale_factor=2, mode="bilinear", align_corners=True)
    with pytest.raises(ValueError, match="mode"):
        Upsample(scale_factor=2, mode="bicubic")
    with pytest.raises(ValueError, match="scale_factor"):
        Upsample(scale_factor=1.5)
    assert Upsample(scale_factor=2.0, mode="bilinear", align_corners=False).scale_factor == 2


@pytest.mark.parametrize("layer", [Upsample(scale_factor=2, mode="bilinear"), ReflectionPad2d(1)])
def test_bad_input(rng, layer):
    name = type(layer).__name__
    with pytest.raises(ValueError, match=rf"{name}.*\(N, C, H, W\).*\(2, 5, 7\)"):
        layer(rng.standard_normal((2, 5, 7)))
    with pytest.raises(ValueError, match=rf"{name}.*int64"):
        layer(np.zeros((1, 2, 5, 7), dtype=np.int64))
    with pytest.raises(RuntimeError, match="before forward"):
        fresh = type(layer)(**({"scale_factor": 2} if name == "Upsample" else {"padding": 1}))
        fresh.backward(np.zeros((1, 1, 2, 2)))
    out = layer(rng.standard_normal((1, 2, 5, 7)))
    pattern = re.escape(name) + ".*" + re.escape(f"{out.shape}") + r".*\(1, 2, 5, 7\)"
    with pytest.raises(ValueError, match=pattern):
        layer.backward(np.zeros((1, 2, 5, 7)))


def test_one_interpolation_matrix_for_upsample_and_tssi():
    # TSSI resizing and Upsample share one definition; for an integer scale both spellings agree
    # bit for bit with the (n*s, n) matrix the kernel uses.
    assert tssi.bilinear_matrix is resample.bilinear_matrix
    U = resample.interpolation_matrix(5, 2)
    assert U.shape == (10, 5) and U.dtype == np.float64
    np.testing.assert_array_equal(U, resample.bilinear_matrix(5, 10, np.float64))
    np.testing.assert_array_equal(U[1, :2], [0.75, 0.25])
    np.testing.assert_array_equal(U[[0, -1]].max(axis=1), [1.0, 1.0])
