"""The grid's convolution when the output has more channels than the grid's input, a few samples at a time.

D's first Conv2d(3, 64, 4, 2, 1) on 64x64 images has Cg = 12 grid channels (3 channels, four
phases) and F = 64 outputs; the input gradient of the baseline's last ConvTranspose2d(64, 3, 4, 2, 1)
is the same convolution. On the grid (`_conv_grid.py`), F >= Cg makes the products' output (F, L)
the largest array of the layer, 5x its input: the forward writes it to memory and `output_from_grid`
reads it back to transpose and crop it into NCHW, and the backward first writes dout onto a
zero grid of the same size (`output_to_grid`). Here the columns go in blocks of whole samples:

    cols (K*Cg, k*Hs*Ws) = im2col of samples n0 .. n0+k-1,   y_b = W_wide @ cols   (F, k*Hs*Ws),

and y_b, which stays in cache, is cropped straight into out[n0:n0+k]. The backward puts each
block's dout on its grid in one buffer that stays in cache, and both of its products read it
(dW_wide += dy_b cols^T, dcols = W_wide^T dy_b, added back into dx's grid). A sample's windows
never reach another sample's grid positions (the kernel fits in one sample's padded phase grid),
so a block is a convolution of its own. Tested against the same references as the grid
(tests/test_conv.py forces each case through here and through the grid).
"""
import numpy as np

from ._conv_grid import _gather, wide_kernels

# Samples per block: the block's output (F, k*Hs*Ws) about this size, in cache beside its im2col.
# D's first Conv2d and the baseline's last ConvTranspose2d, measured in turns (2 threads, Xeon
# AVX-512): 1 MB blocks (3 samples) took 1.0-1.07x the time of 2 MB ones (7), 4 MB ones 1.01x, one
# sample a block 1.1-1.27x (the products' call overhead).
_BLOCK_BYTES = 1 << 21
# The weight gradient's product, (F, m) @ (m, K*Cg) with a small output and a long sum, runs as
# (cols @ dy^T)^T: 8% faster for D's first layer's shape (K*Cg = 48 rows first; measured in turns).


def suits(g, out_channels):
    """Whether a Conv2d of grid `g` with `out_channels` outputs goes here: the grid's branch that
    shifts its input (F >= Cg), with a kernel larger than 1x1 (a 1x1 convolution has no crop)."""
    C, (sh, sw) = g.x_shape[1], g.stride
    return out_channels >= C * sh * sw and len(g.offsets) > 1


def _blocks(g, rows, itemsize):
    """Sample ranges [(n0, n1), ...] whose (rows, k*Hs*Ws) block is about `_BLOCK_BYTES`."""
    N, (Hs, Ws) = g.x_shape[0], g.phase_hw
    k = max(1, _BLOCK_BYTES // (rows * Hs * Ws * itemsize))
    return [(n0, min(n0 + k, N)) for n0 in range(0, N, k)]


def forward(x_flat, kernels, g, dy_flat=None):
    """out = the Conv2d of x on grid `g`, in NCHW; and, given dy on the grid, dkernels from the same im2col.

    x_flat (Cg, margin + L + margin), kernels (K, F, Cg) -> out (N, F, H', W').
    With `dy_flat` (F, margin + L + margin), a gradient of the Conv2d's output on the grid, also
    dkernels (K, F, Cg) = (dy S_k^T) x^T: ConvTranspose2d's backward needs both, with its dout as x.
    """
    K, F, Cg = kernels.shape
    N, (Ho, Wo), (Hs, Ws), M = g.x_shape[0], g.out_hw, g.phase_hw, g.margin
    S = Hs * Ws  # grid positions of one sample
    w_wide = wide_kernels(kernels)  # (F, K*Cg)
    out = np.empty((N, F, Ho, Wo), dtype=x_flat.dtype)
    dw_wide = None if dy_flat is None else np.zeros((F, K * Cg), dtype=x_flat.dtype)  # columns (k, c)
    # The crop is a copy on this thread: on the thread pool, right after a product, it ran 1.2x
    # slower (OpenBLAS's idle threads still spin on the cores); so did chunks of whole samples of
    # 16 MB for the weight gradient's product (measured, D's first layer's shape).
    for n0, n1 in _blocks(g, F, x_flat.itemsize):
        q0, q1 = n0 * S, n1 * S
        cols = _gather(x_flat, g.offsets, q0, q1, M)  # (K*Cg, k*S)
        y = (w_wide @ cols).reshape(F, n1 - n0, Hs, Ws)  # (F, k, Hs, Ws), in cache
        out[n0:n1] = y[:, :, :Ho, :Wo].transpose(1, 0, 2, 3)  # the crop, into NCHW: (k, F, H', W')
        if dw_wide is not None:
            dw_wide += (cols @ dy_flat[:, M + q0:M + q1].T).T  # (F, K*Cg)
    if dw_wide is None:
        return out, None
    return out, np.ascontiguousarray(dw_wide.reshape(F, K, Cg).transpose(1, 0, 2))  # (K, F, Cg)


def backward(x_flat, dout, kernels, g, input_grad=True, weight_grad=True):
    """Gradients of `forward`: (dx_flat, dkernels); a gradient not asked for is None (and skipped).

    dout (N, F, H', W') -> dx_flat (Cg, margin + L + margin), dkernels (K, F, Cg).
    """
    K, F, Cg = kernels.shape
    (Ho, Wo), (Hs, Ws), M, L = g.out_hw, g.phase_hw, g.margin, g.columns
    S = Hs * Ws
    blocks = _blocks(g, F, dout.itemsize)
    # One block's dout on its grid; the crop positions are never written, so they stay zero for
    # every block after the first.
    dy_buf = np.zeros((F, blocks[0][1] - blocks[0][0], Hs, Ws), dtype=dout.dtype)  # (F, k, Hs, Ws)
    dw_wide = np.zeros((F, K * Cg), dtype=dout.dtype) if weight_grad else None  # columns (k, c)
    dx_flat = w_wide_t = None
    if input_grad:
        dx_flat = np.zeros((Cg, M + L + M), dtype=dout.dtype)
        w_wide_t = np.ascontiguousarray(kernels.transpose(0, 2, 1)).reshape(K * Cg, F)  # rows (k, c)
    for n0, n1 in blocks:
        q0, q1 = n0 * S, n1 * S
        dy_buf[:, :n1 - n0, :Ho, :Wo] = dout[n0:n1].transpose(1, 0, 2, 3)  # (F, k, H', W')
        dy = dy_buf[:, :n1 - n0].reshape(F, q1 - q0)  # (F, k*S)
        if weight_grad:
            dw_wide += (_gather(x_flat, g.offsets, q0, q1, M) @ dy.T).T  # (F, K*Cg)
        if input_grad:
            dcols = (w_wide_t @ dy).reshape(K, Cg, q1 - q0)  # (K, Cg, k*S)
            for k, shift in enumerate(g.offsets):  # col2im: K shifted adds, inside the block's samples
                dx_flat[:, M + q0 + shift:M + q1 + shift] += dcols[k]
    dkernels = None
    if weight_grad:
        dkernels = np.ascontiguousarray(dw_wide.reshape(F, K, Cg).transpose(1, 0, 2))  # (K, F, Cg)
    return dx_flat, dkernels
