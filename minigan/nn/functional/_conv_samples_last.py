"""The convolutions on small maps: im2col of the valid windows only, with the samples innermost.

`_conv_grid.py` computes every position of the flattened, padded grid and crops afterwards. On
small maps most of a sample's grid is border: D's last Conv2d(256, 512, 4, 2, 1) has 5x5 phase
grids for 4x4 outputs and G's first Conv2d(512, 256, 3) 10x10 for 8x8, so 1.56x of the products'
work is thrown away. Here only the valid windows are computed, and the copies that cost are kept
long by a layout of its own (inside this file only; inputs and outputs stay NCHW):

    grid (Cg, Hs, Ws, N):   the padded, space-to-depth input of `_conv_grid.py` with the batch last.

Output pixel (i, j) of offset (p, q) reads `grid[:, i + p, j + q, :]`, so the im2col rows of offset
(p, q) are the block `grid[:, p:p + H', q:q + W', :]`, whose rows are runs of W'*N contiguous numbers
(8 * 64 in G's first block): one block copy per offset, and one product

    y (F, H'*W'*N) = W_wide (F, K*Cg) @ cols (K*Cg, H'*W'*N),

with dW_wide = dy @ cols^T and dcols = W_wide^T @ dy, dcols added back block by block (col2im).
Cheaper only where the border is large and the products heavy (`suits`); elsewhere the grid wins.
Tested against the same references as the grid (tests/test_conv.py forces every case through here).
"""
import numpy as np

from ._blocks import over_samples
from ._conv_grid import _covers, _phases, wide_kernels

# np.empty for the buffers every position of which is written before it is read (as in the grid):
# a name of its own so that a test can fill them with NaN and see that none is read unwritten.
_empty = np.empty

# Measured (2 threads, float32, batch 64; Intel Xeon AVX-512), forward / backward ms, grid -> here:
# G's Conv2d(512, 256, 3) on 8x8 maps (grid 1.56x the valid windows) 205 -> 156 / 360 -> 319, D's
# Conv2d(256, 512, 4, 2, 1) on 4x4 (1.56x) 100 -> 67 / 157 -> 134; where the grid is 1.27x the
# windows, slower: D's 8x8 Conv2d(128, 256, 4, 2, 1) 78 -> 69 / 116 -> 144, G's 16x16 Conv2d(256, 128,
# 3) 146 -> 186 / 208 -> 377 (K copies of the input cost more than a quarter of the products). The
# tiny preset's convolutions (under 0.1 G multiply-adds) were slower here too: copy overheads.
MIN_BORDER = 1.4  # grid columns per valid window
MIN_MULTIPLY_ADDS = 5e8
# Output rows per product: cols of about this many bytes (G's first block: 3 of its 8 rows).
_COLS_BYTES = 1 << 25
# Blocks of channels for the layout copies: the batch-last transposes stay in cache.
_COPY_BYTES = 1 << 19


def suits(g, out_channels):
    """Whether a Conv2d of grid `g` with `out_channels` outputs takes this path (see the bounds)."""
    N, C = g.x_shape[:2]
    (Ho, Wo), K, (sh, sw) = g.out_hw, len(g.offsets), g.stride
    windows = N * Ho * Wo
    work = float(K) * C * sh * sw * out_channels * windows
    return g.columns >= MIN_BORDER * windows and work >= MIN_MULTIPLY_ADDS


def _offsets(g):
    """The (p, q) of each phase-kernel offset, in the order of `g.offsets` and of the kernels' K axis:
    the grid's column shift p*Ws + q taken apart (q < Ws, since the kernel fits in the padded input)."""
    return [divmod(shift, g.phase_hw[1]) for shift in g.offsets]


def input_to_grid(x, g):
    """(N, C, H, W) -> grid (Cg, Hs, Ws, N): zero-padded, space-to-depth, the batch last."""
    N, C, _, _ = g.x_shape
    (sh, sw), (Hs, Ws) = g.stride, g.phase_hw
    phases = list(_phases(g))
    alloc = _empty if _covers(phases, g) else np.zeros  # G's reflection-padded inputs fill it all
    grid = alloc((C, sh, sw, Hs, Ws, N), dtype=x.dtype)

    def block(c0, c1):  # a few channels at a time, on the thread pool
        for a, b, (rows, cols), (u, v) in phases:
            grid[c0:c1, a, b, u, v, :] = x[:, c0:c1, rows, cols].transpose(1, 2, 3, 0)  # (c, ., ., N)

    over_samples(block, grid, block_bytes=_COPY_BYTES)
    return grid.reshape(C * sh * sw, Hs, Ws, N)


def input_from_grid(grid, g):
    """Adjoint of `input_to_grid`: (Cg, Hs, Ws, N) -> (N, C, H, W), padding dropped."""
    N, C, H, W = g.x_shape
    (sh, sw), (Hs, Ws) = g.stride, g.phase_hw
    grid = grid.reshape(C, sh, sw, Hs, Ws, N)
    x = _empty((N, C, H, W), dtype=grid.dtype)
    phases = list(_phases(g))

    def block(c0, c1):
        for a, b, (rows, cols), (u, v) in phases:
            x[:, c0:c1, rows, cols] = grid[c0:c1, a, b, u, v, :].transpose(3, 0, 1, 2)  # (N, c, ., .)

    over_samples(block, grid, block_bytes=_COPY_BYTES)
    return x


def _row_chunks(g, rows, itemsize):
    """Ranges [i0, i1) of output rows whose cols, `rows` rows of (W'*N) columns each, fill ~_COLS_BYTES."""
    Ho, Wo = g.out_hw
    per_row = rows * Wo * g.x_shape[0] * itemsize
    step = max(1, min(Ho, _COLS_BYTES // per_row))
    return [(i0, min(i0 + step, Ho)) for i0 in range(0, Ho, step)]


def _gather(grid, g, i0, i1):
    """im2col of output rows [i0, i1): (K*Cg, (i1 - i0)*W'*N), rows (k, c), columns (i, j, n).

    cols[k, c, i, j, n] = grid[c, i0 + i + p_k, j + q_k, n]
    """
    Cg, Wo, N = grid.shape[0], g.out_hw[1], g.x_shape[0]
    offsets = _offsets(g)
    cols = _empty((len(offsets), Cg, i1 - i0, Wo, N), dtype=grid.dtype)  # (K, Cg, rows, W', N)

    def block(c0, c1):
        for k, (p, q) in enumerate(offsets):
            cols[k, c0:c1] = grid[c0:c1, i0 + p:i1 + p, q:q + Wo, :]  # runs of W'*N numbers

    over_samples(block, grid, block_bytes=_COPY_BYTES)
    return cols.reshape(len(offsets) * Cg, -1)


def output_from_rows(y, g):
    """(F, H'*W'*N) -> (N, F, H', W')."""
    N, (Ho, Wo) = g.x_shape[0], g.out_hw
    y = y.reshape(-1, Ho, Wo, N)  # (F, H', W', N)
    out = _empty((N, y.shape[0], Ho, Wo), dtype=y.dtype)

    def block(f0, f1):
        out[:, f0:f1] = y[f0:f1].transpose(3, 0, 1, 2)  # (N, f, H', W')

    over_samples(block, y, block_bytes=_COPY_BYTES)
    return out


def output_to_rows(dout, g):
    """Adjoint of `output_from_rows`: (N, F, H', W') -> (F, H'*W'*N)."""
    N, F, Ho, Wo = dout.shape
    dy = _empty((F, Ho, Wo, N), dtype=dout.dtype)

    def block(f0, f1):
        dy[f0:f1] = dout[:, f0:f1].transpose(1, 2, 3, 0)  # (f, H', W', N)

    over_samples(block, dy, block_bytes=_COPY_BYTES)
    return dy.reshape(F, -1)


def forward(grid, kernels, g):
    """y = W_wide @ im2col(grid): grid (Cg, Hs, Ws, N), kernels (K, F, Cg) -> y (F, H'*W'*N)."""
    K, F, Cg = kernels.shape
    Wo, N = g.out_hw[1], g.x_shape[0]
    w_wide = wide_kernels(kernels)  # (F, K*Cg)
    y = _empty((F, g.out_hw[0] * Wo * N), dtype=grid.dtype)
    for i0, i1 in _row_chunks(g, K * Cg, grid.itemsize):
        np.matmul(w_wide, _gather(grid, g, i0, i1), out=y[:, i0 * Wo * N:i1 * Wo * N])  # (F, m)
    return y


def input_grad(dy, kernels, g):
    """dgrid = col2im(W_wide^T @ dy): dy (F, H'*W'*N) -> dgrid (Cg, Hs, Ws, N)."""
    K, F, Cg = kernels.shape
    (Hs, Ws), Wo, N = g.phase_hw, g.out_hw[1], g.x_shape[0]
    w_wide_t = wide_kernels(kernels).T  # (K*Cg, F), a view: BLAS takes the transpose flag
    offsets = _offsets(g)
    dgrid = np.zeros((Cg, Hs, Ws, N), dtype=dy.dtype)
    for i0, i1 in _row_chunks(g, K * Cg, dy.itemsize):
        dcols = (w_wide_t @ dy[:, i0 * Wo * N:i1 * Wo * N]).reshape(K, Cg, i1 - i0, Wo, N)

        def add(c0, c1):  # col2im: the K blocks added back where `_gather` took them
            for k, (p, q) in enumerate(offsets):
                dgrid[c0:c1, i0 + p:i1 + p, q:q + Wo, :] += dcols[k, c0:c1]

        over_samples(add, dgrid, block_bytes=_COPY_BYTES)
    return dgrid


def weight_grad(grid, dy, g):
    """dW_wide = dy @ im2col(grid)^T: grid (Cg, ...), dy (F, H'*W'*N) -> dkernels (K, F, Cg)."""
    F, Cg, K = dy.shape[0], grid.shape[0], len(g.offsets)
    Wo, N = g.out_hw[1], g.x_shape[0]
    dw_wide = np.zeros((F, K * Cg), dtype=dy.dtype)  # columns (k, c)
    for i0, i1 in _row_chunks(g, K * Cg, dy.itemsize):
        dw_wide += dy[:, i0 * Wo * N:i1 * Wo * N] @ _gather(grid, g, i0, i1).T  # (F, K*Cg)
    return np.ascontiguousarray(dw_wide.reshape(F, K, Cg).transpose(1, 0, 2))  # (K, F, Cg)
