"""Conv2d and ConvTranspose2d, forward and backward: the kernels the models use.

The convolution is written three times, each version tested against the one before:

1. `conv_naive.py`: loops over output pixels, the definition read line by line (forward and backward).
2. `conv_im2col.py`: im2col / col2im with explicit index arithmetic, on one screen.
3. `_conv_grid.py`: the same im2col on a flattened padded grid, fast; its docstring explains how.
   On small maps with heavy products, `_conv_samples_last.py` instead: the valid windows only,
   the batch innermost (the grid's border is then most of the work). With more outputs than grid
   channels, `_conv_by_samples.py`: the grid's products a few samples at a time, cropped in cache.
   G's 3x3 convolutions on small maps with many channels: `_conv_winograd.py`, Winograd's
   F(2x2, 3x3) on the batch-last layout of the small-map path, 2.25x fewer multiply-adds.

This file checks the arguments and wires the grid functions together. ConvTranspose2d's forward is
Conv2d's input gradient and its backward is Conv2d's forward plus its weight gradient, so both
layers are built from the same three grid products.
"""
from . import _conv_by_samples as by_samples
from . import _conv_samples_last as samples_last
from . import _conv_winograd as winograd
from ._conv_grid import (
    grid_backward,
    grid_forward,
    grid_input_grad,
    grid_weight_grad,
    input_from_grid,
    input_to_grid,
    kernel_from_grid,
    kernel_to_grid,
    make_grid,
    output_from_grid,
    output_to_grid,
)
from ._util import _pair


def _check_conv(func, x_shape, w_shape, stride, padding):
    """Checked (stride, padding) pairs of a Conv2d with input `x_shape` and weight `w_shape`."""
    if len(x_shape) != 4 or len(w_shape) != 4:
        raise ValueError(
            f"{func}: expected x (N, C, H, W) and weight (F, C, kH, kW),"
            f" got {tuple(x_shape)} and {tuple(w_shape)}"
        )
    C, C_w, kH, kW = x_shape[1], w_shape[1], w_shape[2], w_shape[3]
    if C != C_w:
        raise ValueError(f"{func}: x has {C} channels but weight expects {C_w}: {x_shape} vs {w_shape}")
    (sh, sw), (ph, pw) = _pair(stride, func, "stride"), _pair(padding, func, "padding")
    if min(sh, sw) < 1 or min(ph, pw) < 0:
        raise ValueError(f"{func}: stride must be >= 1 and padding >= 0, got {(sh, sw)} and {(ph, pw)}")
    Hp, Wp = x_shape[2] + 2 * ph, x_shape[3] + 2 * pw
    if Hp < kH or Wp < kW:
        raise ValueError(
            f"{func}: kernel {(kH, kW)} is larger than the padded input {(Hp, Wp)}"
            f" (input shape {tuple(x_shape)}, padding {(ph, pw)})"
        )
    return (sh, sw), (ph, pw)


def _add_bias(out, bias):
    if bias is not None:
        out += bias.reshape(1, -1, 1, 1)
    return out


def conv2d_forward(x, weight, bias, stride, padding):
    """2-D cross-correlation with zero padding, exactly torch's `F.conv2d`.

    Shapes:
        x (N, C, H, W), weight (F, C, kH, kW), bias (F,) or None -> out (N, F, H', W')
        H' = 1 + (H + 2*pad_h - kH) // stride_h, and the same for W'.
    Returns (out, cache); the cache holds the input's grid for the weight gradient.
    """
    stride, padding = _check_conv("conv2d_forward", x.shape, weight.shape, stride, padding)
    g = make_grid(x.shape, weight.shape[2:], stride, padding)
    if winograd.suits(g, weight.shape[0]):  # 3x3 on small maps, many channels: fewer multiply-adds
        out, transformed = winograd.forward(x, weight, g)  # (N, F, H', W'), a `winograd.Transformed`
        return _add_bias(out, bias), (g, None, transformed, bias is not None)
    kernels = kernel_to_grid(weight, g)  # (K, F, C*sh*sw)
    if samples_last.suits(g, weight.shape[0]):  # small maps: the valid windows only
        grid = samples_last.input_to_grid(x, g)  # (C*sh*sw, Hs, Ws, N)
        out = samples_last.output_from_rows(samples_last.forward(grid, kernels, g), g)  # (N, F, H', W')
        return _add_bias(out, bias), (g, kernels, grid, bias is not None)
    x_flat = input_to_grid(x, g)  # (C*sh*sw, margin + L + margin)
    if by_samples.suits(g, weight.shape[0]):  # more outputs than grid channels: no (F, L) output grid
        out, _ = by_samples.forward(x_flat, kernels, g)  # (N, F, H', W')
    else:
        out = output_from_grid(grid_forward(x_flat, kernels, g), g)  # (N, F, H', W')
    return _add_bias(out, bias), (g, kernels, x_flat, bias is not None)


def conv2d_backward(dout, cache, input_grad=True, weight_grad=True):
    """Gradients of `conv2d_forward`: (dx, dweight, dbias), dbias None when there was no bias.

    `input_grad=False` / `weight_grad=False` skip dx / (dweight, dbias), which are then None: a
    first layer needs no dx, and a network that is only passed through needs no dweight.

    Shapes:
        dout (N, F, H', W') -> dx (N, C, H, W), dweight (F, C, kH, kW), dbias (F,)
    """
    g, kernels, x_flat, has_bias = cache
    if isinstance(x_flat, winograd.Transformed):  # the forward took the Winograd path
        dx, dweight = winograd.backward(dout, x_flat, g, input_grad, weight_grad)
        return dx, dweight, (dout.sum(axis=(0, 2, 3)) if has_bias and weight_grad else None)
    if x_flat.ndim == 4:  # the forward took the small-map path: x_flat is its grid (Cg, Hs, Ws, N)
        dy = samples_last.output_to_rows(dout, g)  # (F, H'*W'*N)
        dx = samples_last.input_from_grid(samples_last.input_grad(dy, kernels, g), g) if input_grad else None
        dkernels = samples_last.weight_grad(x_flat, dy, g) if weight_grad else None  # (K, F, Cg)
    else:
        if by_samples.suits(g, kernels.shape[1]):  # as the forward chose: dout goes on the grid by blocks
            dx_flat, dkernels = by_samples.backward(x_flat, dout, kernels, g, input_grad, weight_grad)
        else:
            dy_flat = output_to_grid(dout, g)  # (F, margin + L + margin)
            dx_flat, dkernels = grid_backward(x_flat, dy_flat, kernels, g, input_grad, weight_grad)
        dx = input_from_grid(dx_flat, g) if input_grad else None  # (N, C, H, W)
    dweight = kernel_from_grid(dkernels, g) if weight_grad else None  # (F, C, kH, kW)
    dbias = dout.sum(axis=(0, 2, 3)) if has_bias and weight_grad else None  # (F,)
    return dx, dweight, dbias


def _transpose_grid(func, x, weight, stride, padding):
    """The grid of the Conv2d whose input gradient is this ConvTranspose2d: input (N, C_out, H', W')."""
    if x.ndim != 4 or weight.ndim != 4:
        raise ValueError(
            f"{func}: expected x (N, C_in, H, W) and weight (C_in, C_out, kH, kW),"
            f" got {x.shape} and {weight.shape}"
        )
    N, C_in, H, W = x.shape
    C_in_w, C_out, kH, kW = weight.shape
    if C_in != C_in_w:
        raise ValueError(
            f"{func}: x has {C_in} channels but weight expects {C_in_w}: {x.shape} vs {weight.shape}"
        )
    (sh, sw), (ph, pw) = _pair(stride, func, "stride"), _pair(padding, func, "padding")
    H_out = (H - 1) * sh - 2 * ph + kH
    W_out = (W - 1) * sw - 2 * pw + kW
    if H_out < 1 or W_out < 1:
        raise ValueError(f"{func}: output size {(H_out, W_out)} is not positive for input shape {x.shape}")
    conv_x_shape = (N, C_out, H_out, W_out)
    stride, padding = _check_conv(func, conv_x_shape, (C_in, C_out, kH, kW), (sh, sw), (ph, pw))
    return make_grid(conv_x_shape, (kH, kW), stride, padding)


def conv_transpose2d_forward(x, weight, bias, stride, padding):
    """Transposed convolution, exactly torch's `F.conv_transpose2d` with output_padding 0.

    It is the input gradient of a Conv2d with the same weight, stride and padding, so it is
    computed by that Conv2d's backward.

    Shapes:
        x (N, C_in, H, W), weight (C_in, C_out, kH, kW), bias (C_out,) or None -> out (N, C_out, H', W')
        H' = (H - 1) * stride_h - 2*pad_h + kH, and the same for W'.
    Returns (out, cache).
    """
    g = _transpose_grid("conv_transpose2d_forward", x, weight, stride, padding)
    kernels = kernel_to_grid(weight, g)  # (K, C_in, C_out*sh*sw)
    x_flat = output_to_grid(x, g)  # (C_in, margin + L + margin): x sits where the Conv2d's output would
    out_flat = grid_input_grad(x_flat, kernels, g)  # (C_out*sh*sw, margin + L + margin)
    out = _add_bias(input_from_grid(out_flat, g), bias)  # (N, C_out, H', W')
    return out, (g, kernels, x_flat, bias is not None)


def conv_transpose2d_backward(dout, cache, input_grad=True, weight_grad=True):
    """Gradients of `conv_transpose2d_forward`: (dx, dweight, dbias); skipped ones are None.

    dx is the forward of the Conv2d (weight, stride, padding) applied to dout; dweight is that
    Conv2d's weight gradient with dout as its input and x as its upstream gradient.

    Shapes:
        dout (N, C_out, H', W') -> dx (N, C_in, H, W), dweight (C_in, C_out, kH, kW), dbias (C_out,)
    """
    g, kernels, x_flat, has_bias = cache
    dout_flat = input_to_grid(dout, g)  # (C_out*sh*sw, margin + L + margin)
    dx = dkernels = None
    if input_grad and by_samples.suits(g, kernels.shape[1]):  # one im2col of dout feeds both products
        dx, dkernels = by_samples.forward(dout_flat, kernels, g, x_flat if weight_grad else None)
    elif input_grad:
        dx = output_from_grid(grid_forward(dout_flat, kernels, g), g)  # (N, C_in, H, W)
    if weight_grad and dkernels is None:
        dkernels = grid_weight_grad(dout_flat, x_flat, g)  # (K, C_in, C_out*sh*sw)
    dweight = kernel_from_grid(dkernels, g) if weight_grad else None  # (C_in, C_out, kH, kW)
    dbias = dout.sum(axis=(0, 2, 3)) if has_bias and weight_grad else None  # (C_out,)
    return dx, dweight, dbias
