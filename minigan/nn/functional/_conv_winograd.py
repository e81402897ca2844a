"""G's 3x3 convolutions on few pixels and many channels: Winograd's F(2x2, 3x3), 2.25x fewer products.

A 3x3 convolution computes each 2x2 block of outputs from a 4x4 tile of the input with 36
multiplications; Winograd's minimal filtering algorithm (Lavin and Gray, "Fast Algorithms for
Convolutional Neural Networks", CVPR 2016) does it with 16, after transforms that only add:

    Y = A^T [ (G g G^T) * (B^T d B) ] A,     d: a 4x4 input tile, g: the 3x3 kernel, Y: 2x2 outputs,

    B^T = [[1, 0, -1, 0], [0, 1, 1, 0], [0, -1, 1, 0], [0, 1, 0, -1]],
    G   = [[1, 0, 0], [1/2, 1/2, 1/2], [1/2, -1/2, 1/2], [0, 0, 1]],
    A^T = [[1, 1, 1, 0], [0, 1, -1, -1]],

with `*` element by element over the 16 positions xi of the 4x4 transformed tile. Over channels
the element-wise product becomes a sum, so position xi is one matrix product over all tiles:

    M[xi] (F, P) = U[xi] (F, C) @ V[xi] (C, P),   U = G g G^T per (f, c),  V = B^T d B per (c, tile),

16 products of F*C*P multiply-adds for the P = N*H'*W'/4 tiles: 4*F*C*N*H'*W' in all, against
9*F*C*N*H'*W' computed directly (and more on the grid, which also computes its border).
The backward passes are the adjoints of the same three steps:

    dM = A dY A^T,   dV[xi] = U[xi]^T dM[xi],   dU[xi] = dM[xi] V[xi]^T,
    dd = B dV B^T (added over the overlapping tiles),   dg = G^T dU G.

The transforms are exact in exact arithmetic (G's 1/2 is a power of two); in float32 they round
too, and the errors stay within a few times the grid's (tested). They are element-wise passes over
arrays 4x the input (V) and 4x the output (M), so they pay only where the products are heavy and
the maps small (`suits`). The layout is the batch-last grid of `_conv_samples_last.py`,
(C, Hp, Wp, N), so every pass runs over runs of N contiguous numbers, and the transforms go in
blocks of channels on the thread pool. Tested against the naive loops, finite differences and
torch, and each transform against its adjoint (tests/test_conv.py).
"""
import os
from typing import NamedTuple

import numpy as np

from . import _conv_samples_last as samples_last
from ._blocks import over_samples

# MINIGAN_WINOGRAD=0 keeps every convolution on the other paths (their rounding, as before this one).
ENABLED = os.environ.get("MINIGAN_WINOGRAD", "1") != "0"

# The kernel transform G (4x3): its rows are the 4 positions of a transformed tile along one axis.
_G = np.array([[1.0, 0.0, 0.0], [0.5, 0.5, 0.5], [0.5, -0.5, 0.5], [0.0, 0.0, 1.0]])

# Measured (2 threads, float32, batch 64; Intel Xeon AVX-512, in turns with the path the layer takes
# otherwise), forward / backward ms, before -> here: G's Conv2d(512, 256, 3) on 8x8 outputs
# (small-map path) 137 -> 104 / 278 -> 158, its Conv2d(256, 128, 3) on 16x16 (grid) 168 -> 132 /
# 309 -> 191; a `paper` step 0.90x its time without (8 rounds, each faster). On 32x32 outputs with
# 128 channels (G's third block, the layer table's reference Conv2d) 195 -> 197 / 337 -> 282, and
# the step no faster for it than with the first two alone, for 96 MB more memory: not taken.
MIN_CHANNELS = 256  # input channels
MAX_OUT_PIXELS = 16 * 16  # output pixels a sample
MIN_MULTIPLY_ADDS = 5e8  # as the small-map path's: no convolution of the tiny preset comes near it
# Blocks of channels for the transforms: 1 MB blocks measured 0.5-0.8x the time of 64-256 KB ones
# (fewer numpy calls on small arrays), and 2-8 MB ones up to 2x slower (out of cache).
_BLOCK_BYTES = 1 << 20
# np.empty for the buffers every position of which is written before it is read: a name of its
# own so that a test can fill them with NaN and see that none is read unwritten.
_empty = np.empty


def suits(g, out_channels):
    """Whether a Conv2d of grid `g` with `out_channels` outputs takes this path."""
    N, C, _, _ = g.x_shape
    (Ho, Wo) = g.out_hw
    work = 9.0 * C * out_channels * N * Ho * Wo
    return (ENABLED and g.kernel == (3, 3) and g.stride == (1, 1) and Ho % 2 == 0 and Wo % 2 == 0
            and C >= MIN_CHANNELS and Ho * Wo <= MAX_OUT_PIXELS and work >= MIN_MULTIPLY_ADDS)


def _along(a, axis, index):
    """a[..., index, ...] with `index` (a slice) on `axis`: a view."""
    return a[(slice(None),) * axis + (index,)]


def _tiles(a, axis, T):
    """The 4 rows of every tile along `axis` (tiles start every 2nd row): 4 views of T rows each."""
    return [_along(a, axis, slice(r, r + 2 * T, 2)) for r in range(4)]


def _bt(d, out):
    """B^T along one axis: out[0..3] = (d0 - d2, d1 + d2, d2 - d1, d1 - d3)."""
    np.subtract(d[0], d[2], out=out[0])
    np.add(d[1], d[2], out=out[1])
    np.subtract(d[2], d[1], out=out[2])
    np.subtract(d[1], d[3], out=out[3])


def _bt_adjoint(v, even, odd, axis):
    """The adjoint of `_bt` on overlapping tiles: v[0..3] (T rows on `axis`) -> rows 2t (`even`)
    and 2t + 1 (`odd`), T + 1 each. Tile t's rows r = 0..3 are grid rows 2t + r, so its rows 2 and 3
    land on rows 0 and 1 of tile t + 1:

        even[t] = v0[t] + (v1 + v2 - v0)[t - 1],   odd[t] = (v1 - v2 + v3)[t] - v3[t - 1],

    a term whose tile is outside 0..T-1 being zero.
    """
    T = v[0].shape[axis]

    def at(a, start, stop):  # rows start..stop-1 of `a` on `axis`
        return _along(a, axis, slice(start, stop))

    carried = np.add(v[1], v[2])  # v1 + v2 - v0: row 2 of each tile, onto row 0 of the next
    carried -= v[0]
    at(even, 0, 1)[...] = at(v[0], 0, 1)
    np.add(at(v[0], 1, T), at(carried, 0, T - 1), out=at(even, 1, T))
    at(even, T, T + 1)[...] = at(carried, T - 1, T)
    np.subtract(v[1], v[2], out=at(odd, 0, T))  # v1 - v2 + v3: row 1 of each tile
    at(odd, 0, T)[...] += v[3]
    at(odd, 1, T)[...] -= at(v[3], 0, T - 1)  # -v3: row 3 of each tile, onto row 1 of the next
    np.negative(at(v[3], T - 1, T), out=at(odd, T, T + 1))


def _at(m, out):
    """A^T along one axis: out[0] = m0 + m1 + m2, out[1] = m1 - m2 - m3."""
    np.add(m[0], m[1], out=out[0])
    out[0] += m[2]
    np.subtract(m[1], m[2], out=out[1])
    out[1] -= m[3]


def _at_adjoint(y, out):
    """The adjoint of `_at`: out[0..3] = (y0, y0 + y1, y0 - y1, -y1)."""
    out[0][...] = y[0]
    np.add(y[0], y[1], out=out[1])
    np.subtract(y[0], y[1], out=out[2])
    np.negative(y[1], out=out[3])


def _kernel_matrix(dtype):
    """kron(G, G) (16, 9): row 4a + b, column 3i + j holds G[a, i] * G[b, j]."""
    return np.kron(_G, _G).astype(dtype)


def kernel_transform(w):
    """U = G w G^T for every (f, c): (F, C, 3, 3) -> (16, F, C), position xi = 4a + b first."""
    F, C = w.shape[:2]
    # One product (16, 9) @ (9, F*C) over the weight's taps, the transpose a BLAS flag: the two
    # small products per (f, c) batched by numpy took 24 ms for G's first block, this 1-3 ms.
    return (_kernel_matrix(w.dtype) @ w.reshape(F * C, 9).T).reshape(16, F, C)


def kernel_transform_adjoint(du):
    """dw = G^T dU G for every (f, c): (16, F, C) -> (F, C, 3, 3)."""
    _, F, C = du.shape
    return (du.reshape(16, F * C).T @ _kernel_matrix(du.dtype)).reshape(F, C, 3, 3)


def _tile_counts(g):
    return g.out_hw[0] // 2, g.out_hw[1] // 2


def input_transform(grid, g):
    """V = B^T d B of every tile: grid (C, Hp, Wp, N) -> V (16, C, P), P = (Th, Tw, N) tiles."""
    C, Hp, Wp, N = grid.shape
    Th, Tw = _tile_counts(g)
    V = _empty((4, 4, C, Th, Tw, N), dtype=grid.dtype)

    def block(c0, c1):  # along the rows into a small temporary, then along the columns into V
        rows = _empty((4, c1 - c0, Th, Wp, N), dtype=grid.dtype)  # (a, c, Th, Wp, N)
        _bt(_tiles(grid[c0:c1], 1, Th), rows)
        _bt(_tiles(rows, 3, Tw), [V[:, b, c0:c1] for b in range(4)])  # each (a, c, Th, Tw, N)

    over_samples(block, grid, block_bytes=_BLOCK_BYTES)
    return V.reshape(16, C, Th * Tw * N)


def input_transform_adjoint(dV, g):
    """The adjoint of `input_transform`: dV (16, C, P) -> dgrid (C, Hp, Wp, N), the tiles' overlaps added."""
    N = g.x_shape[0]
    Th, Tw = _tile_counts(g)
    C = dV.shape[1]
    Hp, Wp = g.phase_hw  # 2*Th + 2, 2*Tw + 2
    dV = dV.reshape(4, 4, C, Th, Tw, N)
    dgrid = _empty((C, Hp, Wp, N), dtype=dV.dtype)

    def block(c0, c1):  # the columns' adjoint into a temporary, then the rows' into dgrid
        rows = _empty((4, c1 - c0, Th, Wp, N), dtype=dV.dtype)  # (a, c, Th, Wp, N)
        _bt_adjoint([dV[:, b, c0:c1] for b in range(4)], rows[:, :, :, 0::2], rows[:, :, :, 1::2], 3)
        out = dgrid[c0:c1]
        _bt_adjoint(list(rows), out[:, 0::2], out[:, 1::2], 1)

    over_samples(block, dgrid, block_bytes=_BLOCK_BYTES)
    return dgrid


def output_transform(M, g):
    """Y = A^T M A of every tile: M (16, F, P) -> y (F, H'*W'*N), columns (i, j, n) as `samples_last`."""
    N = g.x_shape[0]
    Th, Tw = _tile_counts(g)
    F = M.shape[1]
    M = M.reshape(4, 4, F, Th, Tw, N)
    y = _empty((F, Th, 2, Tw, 2, N), dtype=M.dtype)  # (F, H', W', N) with i = 2*ti + alpha

    def block(f0, f1):
        rows = _empty((2, 4, f1 - f0, Th, Tw, N), dtype=M.dtype)  # (alpha, b, f, Th, Tw, N)
        _at(M[:, :, f0:f1], rows)
        for alpha in range(2):
            _at(rows[alpha], [y[f0:f1, :, alpha, :, beta] for beta in range(2)])

    over_samples(block, y, block_bytes=_BLOCK_BYTES)
    return y.reshape(F, -1)


def output_transform_adjoint(dy, g):
    """The adjoint of `output_transform`: dy (F, H'*W'*N) -> dM (16, F, P)."""
    N = g.x_shape[0]
    Th, Tw = _tile_counts(g)
    F = dy.shape[0]
    dy = dy.reshape(F, Th, 2, Tw, 2, N)
    dM = _empty((4, 4, F, Th, Tw, N), dtype=dy.dtype)

    def block(f0, f1):
        rows = _empty((2, 4, f1 - f0, Th, Tw, N), dtype=dy.dtype)  # (alpha, b, f, Th, Tw, N)
        for alpha in range(2):
            _at_adjoint([dy[f0:f1, :, alpha, :, beta] for beta in range(2)], rows[alpha])
        _at_adjoint(rows, [dM[a, :, f0:f1] for a in range(4)])

    over_samples(block, dy, block_bytes=_BLOCK_BYTES)
    return dM.reshape(16, F, -1)


class Transformed(NamedTuple):
    """What the backward needs of a forward: the transformed kernel and input."""

    U: np.ndarray  # (16, F, C)
    V: np.ndarray  # (16, C, P)


def forward(x, weight, g):
    """Conv2d of `x` (N, C, H, W) with a 3x3 `weight` (F, C, 3, 3), stride 1, on grid `g`.

    Returns (out (N, F, H', W'), `Transformed`)."""
    grid = samples_last.input_to_grid(x, g)  # (C, Hp, Wp, N), zero-padded
    U = kernel_transform(weight)  # (16, F, C)
    V = input_transform(grid, g)  # (16, C, P)
    del grid
    M = _empty((16, U.shape[1], V.shape[2]), dtype=V.dtype)  # (16, F, P)
    for xi in range(16):
        np.matmul(U[xi], V[xi], out=M[xi])
    out = samples_last.output_from_rows(output_transform(M, g), g)  # (N, F, H', W')
    return out, Transformed(U, V)


def backward(dout, transformed, g, input_grad=True, weight_grad=True):
    """(dx (N, C, H, W), dweight (F, C, 3, 3)) of `forward`; a gradient not asked for is None."""
    U, V = transformed
    dM = output_transform_adjoint(samples_last.output_to_rows(dout, g), g)  # (16, F, P)
    dx = dweight = None
    if input_grad:
        dV = _empty(V.shape, dtype=V.dtype)  # (16, C, P)
        for xi in range(16):
            np.matmul(U[xi].T, dM[xi], out=dV[xi])
        dx = samples_last.input_from_grid(input_transform_adjoint(dV, g), g)  # (N, C, H, W)
    if weight_grad:
        dU = _empty(U.shape, dtype=U.dtype)  # (16, F, C)
        for xi in range(16):
            np.matmul(dM[xi], V[xi].T, out=dU[xi])
        dweight = kernel_transform_adjoint(dU)
    return dx, dweight
