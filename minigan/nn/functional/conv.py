"""Conv2d and ConvTranspose2d, forward and backward, as im2col and BLAS matrix products.

Every convolution here is reduced to a stride-1 convolution on a "grid": the zero-padded input,
channel-major and flattened to a matrix `(Cg, N*Hs*Ws)` (an internal layout; inputs and outputs
are NCHW).

* Stride s > 1 becomes stride 1 by space-to-depth (polyphase): padded row `u*s + a` goes to row
  `u` of phase `a`, so the input has `Cg = C*s*s` channels of size `Hs = ceil(Hp / s)`, and the
  kernel is split the same way into `Cg` channels of size `ceil(k / s)` (zero-padded when s does
  not divide k). A stride-2 4x4 convolution is then a stride-1 2x2 convolution with 4x the channels.
* On the flattened grid, the window of kernel offset (p, q) is the column slice that starts at
  `p*Ws + q`: im2col is one contiguous slice copy per kernel offset, col2im one slice add.
  Grid positions whose window runs off the row (or the sample) wrap around; their outputs are
  computed and thrown away by the final crop, and their upstream gradient is set to zero, so
  they add nothing to any gradient.

ConvTranspose2d's forward is Conv2d's input gradient and its backward is Conv2d's forward plus
its weight gradient, so both layers are built from the same grid functions.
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
    if len(x_shape) != 4 or len(w_shape) != 4:
        raise ValueError(f"{func}: expected x (N, C, H, W) and weight (O, C, kH, kW), got {x_shape} and {w_shape}")
    N, C, H, W = x_shape
    O, C_w, kH, kW = w_shape
    if C != C_w:
        raise ValueError(f"{func}: x has {C} channels but weight expects {C_w}: {x_shape} vs {w_shape}")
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
    # Kernel offset (p, q) is the column shift p*Ws + q. The flattened grids carry M = span zero
    # columns on each side, so every shifted slice, forward or backward, stays inside the array.
    g.offsets = [p * g.Ws + q for p in range(g.kHs) for q in range(g.kWs)]
    g.span = g.offsets[-1]
    g.M = g.span
    return g


def _phases(g):
    """For each phase (a, b): rows/cols of the unpadded image it holds and where they go in the grid."""
    for a in range(g.sh):
        h0 = (a - g.ph) % g.sh  # first image row whose padded index is a (mod s)
        u0 = (h0 + g.ph) // g.sh
        nh = len(range(h0, g.H, g.sh))
        for b in range(g.sw):
            w0 = (b - g.pw) % g.sw
            v0 = (w0 + g.pw) // g.sw
            nw = len(range(w0, g.W, g.sw))
            yield a, b, (slice(h0, None, g.sh), slice(w0, None, g.sw)), (slice(u0, u0 + nh), slice(v0, v0 + nw))


def _to_grid(x, g):
    """(N, C, H, W) -> zero-padded, space-to-depth, flattened grid (C*sh*sw, M + L + M)."""
    flat = np.zeros((g.C * g.sh * g.sw, g.L + 2 * g.M), dtype=x.dtype)
    grid = flat[:, g.M:g.M + g.L].reshape(g.C, g.sh, g.sw, g.N, g.Hs, g.Ws)
    for a, b, (rows, cols), (urows, vcols) in _phases(g):
        grid[:, a, b, :, urows, vcols] = x[:, :, rows, cols].transpose(1, 0, 2, 3)  # (C, N, ., .)
    return flat


def _from_grid(flat, g):
    """Adjoint of `_to_grid`: (C*sh*sw, M + L + M) -> (N, C, H, W), padding dropped."""
    grid = flat[:, g.M:g.M + g.L].reshape(g.C, g.sh, g.sw, g.N, g.Hs, g.Ws)
    x = np.empty((g.N, g.C, g.H, g.W), dtype=flat.dtype)
    for a, b, (rows, cols), (urows, vcols) in _phases(g):
        x[:, :, rows, cols] = grid[:, a, b, :, urows, vcols].transpose(1, 0, 2, 3)  # (N, C, ., .)
    return x


def _out_from_grid(y, g):
    """(O, L) on the grid -> (N, O, Ho, Wo): keep the positions whose window fits."""
    y = y.reshape(g.O, g.N, g.Hs, g.Ws)[:, :, :g.Ho, :g.Wo]  # (O, N, Ho, Wo)
    return np.ascontiguousarray(y.transpose(1, 0, 2, 3))  # (N, O, Ho, Wo)


def _out_to_grid(dout, g):
    """Adjoint of `_out_from_grid`: (N, O, Ho, Wo) -> (O, M + L + M), zero at the thrown-away positions."""
    flat = np.zeros((g.O, g.L + 2 * g.M), dtype=dout.dtype)
    grid = flat[:, g.M:g.M + g.L].reshape(g.O, g.N, g.Hs, g.Ws)
    grid[:, :, :g.Ho, :g.Wo] = dout.transpose(1, 0, 2, 3)  # (O, N, Ho, Wo)
    return flat


def _kernel_to_grid(w, g):
    """(O, C, kH, kW) -> (O, Cg, K) with Cg = C*sh*sw channels and K = kHs*kWs offsets, split like the input."""
    O, C = w.shape[:2]
    wp = np.zeros((O, C, g.kHs * g.sh, g.kWs * g.sw), dtype=w.dtype)
    wp[:, :, :g.kH, :g.kW] = w  # zero taps where s does not divide k
    wp = wp.reshape(O, C, g.kHs, g.sh, g.kWs, g.sw).transpose(0, 1, 3, 5, 2, 4)  # (O, C, sh, sw, kHs, kWs)
    return np.ascontiguousarray(wp).reshape(O, C * g.sh * g.sw, g.kHs * g.kWs)


def _kernel_from_grid(wk, g):
    """Adjoint of `_kernel_to_grid`: (O, Cg, K) -> (O, C, kH, kW)."""
    O = wk.shape[0]
    wp = wk.reshape(O, g.C, g.sh, g.sw, g.kHs, g.kWs).transpose(0, 1, 4, 2, 5, 3)  # (O, C, kHs, sh, kWs, sw)
    wp = wp.reshape(O, g.C, g.kHs * g.sh, g.kWs * g.sw)
    return np.ascontiguousarray(wp[:, :, :g.kH, :g.kW])


# -- the stride-1 convolution on grids, in column chunks ---------------------------------------
#
# With S_k the shift by offset k, the grid convolution is y = sum_k W_k S_k x, and
#     dx = sum_k S_k^T W_k^T dy,        dW_k = (S_k^T dy) x^T = dy (S_k x)^T.
# Each product can shift its input (im2col: K shifted copies, then one matrix product) or its
# output (one matrix product, then K shifted adds: col2im). Shifting the side with fewer
# channels moves less memory, so the functions below pick by O < Cg. (In the models O < Cg
# almost everywhere: stride 2 multiplies Cg by 4, and the generator halves the channels.)
# Work is split into chunks of grid columns so that the shifted copies stay in cache and
# reuse the allocator's memory: no image-sized im2col matrix is ever built.

_CHUNK_BYTES = 1 << 24  # below glibc's 32 MB mmap ceiling, so chunk buffers are recycled
_MIN_CHUNK = 256
_MAX_CHUNK = 1 << 16  # a bound on the strided slices handed to BLAS; longer ones measured slower


def _chunks(stop, rows, itemsize):
    step = min(_MAX_CHUNK, max(_MIN_CHUNK, _CHUNK_BYTES // max(1, rows * itemsize)))
    return ((q0, min(q0 + step, stop)) for q0 in range(0, stop, step))


def _gather(flat, offsets, q0, q1, M):
    """Shifted copies (R, K, q1 - q0): out[:, k, j] = flat[:, M + q0 + j + offsets[k]]."""
    out = np.empty((flat.shape[0], len(offsets), q1 - q0), dtype=flat.dtype)
    for k, off in enumerate(offsets):
        out[:, k] = flat[:, M + q0 + off:M + q1 + off]
    return out


def _grid_forward(xflat, wk, g):
    """y = sum_k W_k S_k x on the grid: x (Cg, M+L+M), wk (O, Cg, K) -> y (O, L)."""
    O, Cg, K = wk.shape
    y = np.empty((O, g.L), dtype=xflat.dtype)
    if O < Cg:  # one product for all offsets, then K shifted adds of the smaller output
        wst = np.ascontiguousarray(wk.transpose(2, 0, 1)).reshape(K * O, Cg)  # rows (k, o)
        for q0, q1 in _chunks(g.L, K * O, xflat.itemsize):
            z = (wst @ xflat[:, g.M + q0:g.M + q1 + g.span]).reshape(K, O, -1)  # (K, O, m + span)
            yc = y[:, q0:q1]  # (O, m)
            yc[...] = z[0, :, :q1 - q0]
            for k in range(1, K):
                yc += z[k, :, g.offsets[k]:g.offsets[k] + q1 - q0]
    else:  # im2col of x, one product per chunk
        wmat = wk.reshape(O, Cg * K)
        for q0, q1 in _chunks(g.L, Cg * K, xflat.itemsize):
            cols = _gather(xflat, g.offsets, q0, q1, g.M)  # (Cg, K, m)
            np.matmul(wmat, cols.reshape(Cg * K, q1 - q0), out=y[:, q0:q1])
    return y


def _grid_backward(xflat, dyflat, wk, g, need_dx=True, need_dw=True):
    """dx (Cg, M+L+M) and dW (O, Cg, K) of `_grid_forward` from dy (O, M+L+M); None when not needed.

    `xflat` may be None when only dx is needed, `wk` None when only dW is needed.
    """
    O = dyflat.shape[0]
    Cg = wk.shape[1] if wk is not None else xflat.shape[0]
    K = len(g.offsets)
    dx = np.zeros((Cg, g.L + 2 * g.M), dtype=dyflat.dtype) if need_dx else None
    if O < Cg:
        # im2col of dy with the negated offsets (S_k^T dy), shared by both products. dW sums over
        # every position where a shifted dy can be non-zero: up to L + span.
        dw = np.zeros((O * K, Cg), dtype=dyflat.dtype) if need_dw else None  # rows (o, k)
        if need_dx:
            wt = np.ascontiguousarray(wk.transpose(1, 0, 2)).reshape(Cg, O * K)  # columns (o, k)
        neg = [-off for off in g.offsets]
        for q0, q1 in _chunks(g.L + g.span if need_dw else g.L, O * K, dyflat.itemsize):
            cols = _gather(dyflat, neg, q0, q1, g.M).reshape(O * K, q1 - q0)  # (O*K, m)
            if need_dx:
                np.matmul(wt, cols, out=dx[:, g.M + q0:g.M + q1])
            if need_dw and O * K >= Cg:
                dw += cols @ xflat[:, g.M + q0:g.M + q1].T
            elif need_dw:
                # Same product, transposed: with very few rows in cols (Conv2d(64, 3, 3)), OpenBLAS
                # was 30x slower on cols @ x.T than on x @ cols.T (measured).
                dw += (xflat[:, g.M + q0:g.M + q1] @ cols.T).T
        dw = np.ascontiguousarray(dw.reshape(O, K, Cg).transpose(0, 2, 1)) if need_dw else None  # (O, Cg, K)
        return dx, dw
    dw = np.zeros((O, Cg * K), dtype=dyflat.dtype) if need_dw else None
    if need_dx:  # col2im: one product, then shifted adds into dx
        wmt = np.ascontiguousarray(wk.reshape(O, Cg * K).T)  # (Cg*K, O)
        for q0, q1 in _chunks(g.L, Cg * K, dyflat.itemsize):
            dcols = (wmt @ dyflat[:, g.M + q0:g.M + q1]).reshape(Cg, K, q1 - q0)
            for k, off in enumerate(g.offsets):
                dx[:, g.M + q0 + off:g.M + q1 + off] += dcols[:, k]
    if need_dw:  # im2col of x
        for q0, q1 in _chunks(g.L, Cg * K, dyflat.itemsize):
            cols = _gather(xflat, g.offsets, q0, q1, g.M)  # (Cg, K, m)
            dw += dyflat[:, g.M + q0:g.M + q1] @ cols.reshape(Cg * K, q1 - q0).T
        dw = dw.reshape(O, Cg, K)
    return dx, dw


def _add_bias(out, bias):
    if bias is not None:
        out += bias.reshape(1, -1, 1, 1)
    return out


def conv2d_forward(x, weight, bias, stride, padding):
    """2-D cross-correlation with zero padding, exactly torch's `F.conv2d`.

    Shapes:
        x (N, C, H, W), weight (O, C, kH, kW), bias (O,) or None -> out (N, O, H', W')
        H' = 1 + (H + 2*pad_h - kH) // stride_h, and the same for W'.
    Returns (out, cache); the cache holds the input's grid for the weight gradient.
    """
    g = _plan(x.shape, weight.shape, stride, padding, "conv2d_forward")
    wk = _kernel_to_grid(weight, g)  # (O, C*sh*sw, kHs*kWs)
    xflat = _to_grid(x, g)  # (C*sh*sw, M + L + M)
    out = _add_bias(_out_from_grid(_grid_forward(xflat, wk, g), g), bias)  # (N, O, H', W')
    return out, (g, wk, xflat, bias is not None)


def conv2d_backward(dout, cache):
    """Gradients of `conv2d_forward`: (dx, dweight, dbias), dbias None when there was no bias.

    Shapes:
        dout (N, O, H', W') -> dx (N, C, H, W), dweight (O, C, kH, kW), dbias (O,)
    """
    g, wk, xflat, has_bias = cache
    dyflat = _out_to_grid(dout, g)  # (O, M + L + M)
    dxflat, dwk = _grid_backward(xflat, dyflat, wk, g)
    dx = _from_grid(dxflat, g)  # (N, C, H, W)
    dweight = _kernel_from_grid(dwk, g)  # (O, C, kH, kW)
    dbias = dout.sum(axis=(0, 2, 3)) if has_bias else None  # (O,)
    return dx, dweight, dbias


def _transpose_plan(x, weight, stride, padding, func):
    """The Conv2d whose input gradient is this ConvTranspose2d: input (N, C_out, H', W'), weight as given."""
    if x.ndim != 4 or weight.ndim != 4:
        raise ValueError(f"{func}: expected x (N, C_in, H, W) and weight (C_in, C_out, kH, kW), got {x.shape} and {weight.shape}")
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
    computed by that Conv2d's backward.

    Shapes:
        x (N, C_in, H, W), weight (C_in, C_out, kH, kW), bias (C_out,) or None -> out (N, C_out, H', W')
        H' = (H - 1) * stride_h - 2*pad_h + kH, and the same for W'.
    Returns (out, cache).
    """
    g = _transpose_plan(x, weight, stride, padding, "conv_transpose2d_forward")
    wk = _kernel_to_grid(weight, g)  # (C_in, C_out*sh*sw, kHs*kWs)
    xflat = _out_to_grid(x, g)  # (C_in, M + L + M): x sits where the Conv2d's output would
    outflat, _ = _grid_backward(None, xflat, wk, g, need_dw=False)  # (C_out*sh*sw, M + L + M)
    out = _add_bias(_from_grid(outflat, g), bias)  # (N, C_out, H', W')
    return out, (g, wk, xflat, bias is not None)


def conv_transpose2d_backward(dout, cache):
    """Gradients of `conv_transpose2d_forward`: (dx, dweight, dbias).

    dx is the forward of the Conv2d (weight, stride, padding) applied to dout; dweight is that
    Conv2d's weight gradient with dout as its input and x as its upstream gradient.

    Shapes:
        dout (N, C_out, H', W') -> dx (N, C_in, H, W), dweight (C_in, C_out, kH, kW), dbias (C_out,)
    """
    g, wk, xflat, has_bias = cache
    dflat = _to_grid(dout, g)  # (C_out*sh*sw, M + L + M)
    dx = _out_from_grid(_grid_forward(dflat, wk, g), g)  # (N, C_in, H, W)
    _, dwk = _grid_backward(dflat, xflat, None, g, need_dx=False)
    dweight = _kernel_from_grid(dwk, g)  # (C_in, C_out, kH, kW)
    dbias = dout.sum(axis=(0, 2, 3)) if has_bias else None  # (C_out,)
    return dx, dweight, dbias
