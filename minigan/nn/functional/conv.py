"""Conv2d and ConvTranspose2d as im2col + one matrix product, forward and backward.

Every convolution here is reduced to a stride-1 convolution on a "grid": the zero-padded input,
channel-major and flattened to a matrix `(C, N*Hs*Ws)`.

* Stride s > 1 becomes stride 1 by space-to-depth (polyphase): padded row `u*s + a` goes to row
  `u` of phase `a`, so the input has `C*s*s` channels of size `Hs = ceil(Hp / s)`, and the kernel
  is split the same way into `C*s*s` channels of size `ceil(k / s)` (zero-padded when s does not
  divide k). A stride-2 4x4 convolution is then a stride-1 2x2 convolution with 4x the channels.
* On the flattened grid, the input window of kernel offset (p, q) is the column slice that starts
  at `p*Ws + q`: im2col is one contiguous slice copy per kernel offset, and col2im one slice add.
  Grid positions whose window runs off the row (or the sample) wrap around; their outputs are
  computed and thrown away by the final crop. Their upstream gradient is set to zero, so they
  add nothing to any gradient.

ConvTranspose2d's forward is Conv2d's input gradient and its backward is Conv2d's forward plus
the weight gradient, so both layers are built from the same helpers.
All temporaries keep the dtype of the inputs (float32 stays float32).
"""
from types import SimpleNamespace

import numpy as np


def _pair(v, name):
    pair = (int(v), int(v)) if np.isscalar(v) else tuple(int(t) for t in v)
    if len(pair) != 2:
        raise ValueError(f"conv: {name} must be an int or a pair, got {v!r}")
    return pair


def _plan(x_shape, w_shape, stride, padding, func):
    """Sizes of a Conv2d of input `x_shape` (N, C, H, W) and weight `w_shape` (O, C, kH, kW)."""
    N, C, H, W = x_shape
    O, _, kH, kW = w_shape
    sh, sw = _pair(stride, "stride")
    ph, pw = _pair(padding, "padding")
    if min(sh, sw) < 1 or min(ph, pw) < 0:
        raise ValueError(f"{func}: stride must be >= 1 and padding >= 0, got {(sh, sw)} and {(ph, pw)}")
    if H + 2 * ph < kH or W + 2 * pw < kW:
        raise ValueError(
            f"{func}: kernel {(kH, kW)} is larger than the padded input {(H + 2 * ph, W + 2 * pw)}"
            f" (input shape {tuple(x_shape)}, padding {(ph, pw)})"
        )
    g = SimpleNamespace(N=N, C=C, H=H, W=W, O=O, kH=kH, kW=kW, sh=sh, sw=sw, ph=ph, pw=pw)
    g.Ho = 1 + (H + 2 * ph - kH) // sh
    g.Wo = 1 + (W + 2 * pw - kW) // sw
    g.Hs = -(-(H + 2 * ph) // sh)  # rows of one phase: ceil(Hp / s)
    g.Ws = -(-(W + 2 * pw) // sw)
    g.kHs = -(-kH // sh)  # kernel rows of one phase: ceil(k / s)
    g.kWs = -(-kW // sw)
    g.L = N * g.Hs * g.Ws  # grid positions, all samples
    g.tail = (g.kHs - 1) * g.Ws + (g.kWs - 1)  # zeros after the last sample for the largest shift
    g.offsets = [p * g.Ws + q for p in range(g.kHs) for q in range(g.kWs)]
    return g


def _phases(g, size_h, size_w):
    """For each phase (a, b): rows/cols of the unpadded image it holds and where they go in the grid."""
    for a in range(g.sh):
        h0 = (a - g.ph) % g.sh  # first image row whose padded index is a (mod s)
        u0 = (h0 + g.ph) // g.sh
        nh = len(range(h0, size_h, g.sh))
        for b in range(g.sw):
            w0 = (b - g.pw) % g.sw
            v0 = (w0 + g.pw) // g.sw
            nw = len(range(w0, size_w, g.sw))
            yield a, b, (slice(h0, None, g.sh), slice(w0, None, g.sw)), (slice(u0, u0 + nh), slice(v0, v0 + nw))


def _to_grid(x, g):
    """(N, C, H, W) -> zero-padded, space-to-depth, flattened grid (C*sh*sw, L + tail)."""
    flat = np.zeros((g.C * g.sh * g.sw, g.L + g.tail), dtype=x.dtype)
    grid = flat[:, :g.L].reshape(g.C, g.sh, g.sw, g.N, g.Hs, g.Ws)
    for a, b, (rows, cols), (urows, vcols) in _phases(g, g.H, g.W):
        grid[:, a, b, :, urows, vcols] = x[:, :, rows, cols].transpose(1, 0, 2, 3)  # (C, N, ., .)
    return flat


def _from_grid(flat, g):
    """Adjoint of `_to_grid`: (C*sh*sw, L + tail) -> (N, C, H, W), padding dropped."""
    grid = flat[:, :g.L].reshape(g.C, g.sh, g.sw, g.N, g.Hs, g.Ws)
    x = np.empty((g.N, g.C, g.H, g.W), dtype=flat.dtype)
    for a, b, (rows, cols), (urows, vcols) in _phases(g, g.H, g.W):
        x[:, :, rows, cols] = grid[:, a, b, :, urows, vcols].transpose(1, 0, 2, 3)  # (N, C, ., .)
    return x


def _im2col(flat, g):
    """(Cg, L + tail) -> cols (Cg*kHs*kWs, L): one contiguous slice copy per kernel offset."""
    Cg = flat.shape[0]
    cols = np.empty((Cg, len(g.offsets), g.L), dtype=flat.dtype)
    for k, off in enumerate(g.offsets):
        cols[:, k] = flat[:, off:off + g.L]
    return cols.reshape(Cg * len(g.offsets), g.L)


def _col2im(cols, g):
    """Adjoint of `_im2col`: (Cg*kHs*kWs, L) -> (Cg, L + tail), one slice add per kernel offset."""
    cols = cols.reshape(-1, len(g.offsets), g.L)  # (Cg, kHs*kWs, L)
    flat = np.zeros((cols.shape[0], g.L + g.tail), dtype=cols.dtype)
    for k, off in enumerate(g.offsets):
        flat[:, off:off + g.L] += cols[:, k]
    return flat


def _kernel_to_grid(w, g):
    """(O, C, kH, kW) -> (O, C*sh*sw*kHs*kWs), the kernel split into phases like the input."""
    O, C = w.shape[:2]
    wp = np.zeros((O, C, g.kHs * g.sh, g.kWs * g.sw), dtype=w.dtype)
    wp[:, :, :g.kH, :g.kW] = w  # zero taps where s does not divide k
    wp = wp.reshape(O, C, g.kHs, g.sh, g.kWs, g.sw).transpose(0, 1, 3, 5, 2, 4)  # (O, C, sh, sw, kHs, kWs)
    return np.ascontiguousarray(wp).reshape(O, -1)


def _kernel_from_grid(wmat, g):
    """Adjoint of `_kernel_to_grid`: (O, C*sh*sw*kHs*kWs) -> (O, C, kH, kW)."""
    O = wmat.shape[0]
    wp = wmat.reshape(O, g.C, g.sh, g.sw, g.kHs, g.kWs).transpose(0, 1, 4, 2, 5, 3)  # (O, C, kHs, sh, kWs, sw)
    wp = wp.reshape(O, g.C, g.kHs * g.sh, g.kWs * g.sw)
    return np.ascontiguousarray(wp[:, :, :g.kH, :g.kW])


def _out_from_grid(y, g):
    """(O, L) on the grid -> (N, O, Ho, Wo): keep the positions whose window fits."""
    y = y.reshape(g.O, g.N, g.Hs, g.Ws)[:, :, :g.Ho, :g.Wo]  # (O, N, Ho, Wo)
    return np.ascontiguousarray(y.transpose(1, 0, 2, 3))  # (N, O, Ho, Wo)


def _out_to_grid(dout, g):
    """Adjoint of `_out_from_grid`: (N, O, Ho, Wo) -> (O, L), zero at the thrown-away positions."""
    grid = np.zeros((g.O, g.N, g.Hs, g.Ws), dtype=dout.dtype)
    grid[:, :, :g.Ho, :g.Wo] = dout.transpose(1, 0, 2, 3)  # (O, N, Ho, Wo)
    return grid.reshape(g.O, g.L)


def _add_bias(out, bias):
    if bias is not None:
        out += bias.reshape(1, -1, 1, 1)
    return out


def conv2d_forward(x, weight, bias, stride, padding):
    """2-D cross-correlation with zero padding, exactly torch's `F.conv2d`.

    Shapes:
        x (N, C, H, W), weight (O, C, kH, kW), bias (O,) or None -> out (N, O, H', W')
        H' = 1 + (H + 2*pad_h - kH) // stride_h, and the same for W'.
    Returns (out, cache); the cache holds the im2col matrix for the weight gradient.
    """
    g = _plan(x.shape, weight.shape, stride, padding, "conv2d_forward")
    wmat = _kernel_to_grid(weight, g)  # (O, C*s*s*kHs*kWs)
    cols = _im2col(_to_grid(x, g), g)  # (C*s*s*kHs*kWs, L)
    out = _add_bias(_out_from_grid(wmat @ cols, g), bias)  # (N, O, H', W')
    return out, (g, wmat, cols, bias is not None)


def conv2d_backward(dout, cache):
    """Gradients of `conv2d_forward`: (dx, dweight, dbias), dbias None when there was no bias.

    Shapes:
        dout (N, O, H', W') -> dx (N, C, H, W), dweight (O, C, kH, kW), dbias (O,)
    """
    g, wmat, cols, has_bias = cache
    dgrid = _out_to_grid(dout, g)  # (O, L)
    dweight = _kernel_from_grid(dgrid @ cols.T, g)  # (O, C, kH, kW)
    dx = _from_grid(_col2im(wmat.T @ dgrid, g), g)  # (N, C, H, W)
    dbias = dout.sum(axis=(0, 2, 3)) if has_bias else None  # (O,)
    return dx, dweight, dbias


def _transpose_plan(x, weight, stride, padding, func):
    """The Conv2d whose input gradient is this ConvTranspose2d: input (N, C_out, H', W'), weight as given."""
    N, C_in, H, W = x.shape
    C_in_w, C_out, kH, kW = weight.shape
    if C_in != C_in_w:
        raise ValueError(f"{func}: x has {C_in} channels but weight expects {C_in_w}: {x.shape} vs {weight.shape}")
    sh, sw = _pair(stride, "stride")
    ph, pw = _pair(padding, "padding")
    H_out = (H - 1) * sh - 2 * ph + kH
    W_out = (W - 1) * sw - 2 * pw + kW
    if H_out < 1 or W_out < 1:
        raise ValueError(f"{func}: output size {(H_out, W_out)} is not positive for input shape {x.shape}")
    return _plan((N, C_out, H_out, W_out), weight.shape, (sh, sw), (ph, pw), func)


def conv_transpose2d_forward(x, weight, bias, stride, padding):
    """Transposed convolution, exactly torch's `F.conv_transpose2d` with output_padding 0.

    It is the input gradient of a Conv2d with the same weight, stride and padding, so it is
    computed by that Conv2d's backward matrix product and col2im.

    Shapes:
        x (N, C_in, H, W), weight (C_in, C_out, kH, kW), bias (C_out,) or None -> out (N, C_out, H', W')
        H' = (H - 1) * stride_h - 2*pad_h + kH, and the same for W'.
    Returns (out, cache).
    """
    g = _transpose_plan(x, weight, stride, padding, "conv_transpose2d_forward")
    wmat = _kernel_to_grid(weight, g)  # (C_in, C_out*s*s*kHs*kWs)
    xgrid = _out_to_grid(x, g)  # (C_in, L): x sits where the Conv2d's output would
    out = _add_bias(_from_grid(_col2im(wmat.T @ xgrid, g), g), bias)  # (N, C_out, H', W')
    return out, (g, wmat, xgrid, bias is not None)


def conv_transpose2d_backward(dout, cache):
    """Gradients of `conv_transpose2d_forward`: (dx, dweight, dbias).

    dx is the forward of the Conv2d (weight, stride, padding) applied to dout; dweight is that
    Conv2d's weight gradient with dout as its input and x as its upstream gradient.

    Shapes:
        dout (N, C_out, H', W') -> dx (N, C_in, H, W), dweight (C_in, C_out, kH, kW), dbias (C_out,)
    """
    g, wmat, xgrid, has_bias = cache
    cols = _im2col(_to_grid(dout, g), g)  # (C_out*s*s*kHs*kWs, L)
    dx = _out_from_grid(wmat @ cols, g)  # (N, C_in, H, W)
    dweight = _kernel_from_grid(xgrid @ cols.T, g)  # (C_in, C_out, kH, kW)
    dbias = dout.sum(axis=(0, 2, 3)) if has_bias else None  # (C_out,)
    return dx, dweight, dbias
