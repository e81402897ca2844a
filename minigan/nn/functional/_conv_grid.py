"""The fast convolution: im2col on a flattened, padded grid, in chunks, with BLAS products.

This is `conv_im2col.py` with three changes that make it fast; the maths is the same.

1. **A shifted flat slice of the padded grid is one im2col row.** Pad the input, put channels first
   and flatten every sample's rows into one long row per channel: `(C, N*Hp*Wp)`. Output pixel
   (i, j) of a stride-1 convolution reads the input at (i + p, j + q), which on the flattened grid
   is column `i*Wp + j` shifted by `p*Wp + q`. So the im2col rows of kernel offset (p, q) are one
   contiguous slice, `flat[:, shift : shift + L]`: im2col is K slice copies, col2im K slice adds,
   with no index arrays. A window that runs off the right edge wraps into the next row; its output
   is computed, never used (the final crop drops it), and its upstream gradient is set to zero.
2. **A stride-2 4x4 conv is a stride-1 2x2 conv on 4C channels (space-to-depth).** Padded row
   `u*s + a` becomes row `u` of phase `a`; the s*s phases become channels, and the kernel is split
   the same way (zero taps where s does not divide k). Every convolution is then stride 1.
3. **Shift the smaller side, in chunks.** With S_k the shift of offset k and W_k the (F, Cg) matrix
   of that offset, the grid convolution and its gradients are

       y = sum_k W_k S_k x,      dx = sum_k S_k^T W_k^T dy,      dW_k = (S_k^T dy) x^T.

   Each product can shift its input (im2col, then one product) or its output (one product, then
   K shifted adds), so the code shifts whichever of x (Cg rows) and y (F rows) has fewer channels.
   Columns are processed in chunks of about 16 MB, so no image-sized im2col matrix is ever built.

All temporaries keep the dtype of the inputs (float32 stays float32). Grids carry `margin` zero
columns on both sides so that every shifted slice, forward or backward, stays inside the array.
The copies that are not products (moving to and from the grid, the shifted slice copies and adds)
run in cache-sized blocks of samples or rows on a small thread pool (`_blocks.over_samples`).
"""
from dataclasses import dataclass

import numpy as np

from ._blocks import over_samples

# Chunks of columns: the shifted copies stay in cache and no image-sized im2col matrix is built;
# 16 MB is below glibc's 32 MB mmap threshold, so chunk buffers are reused, not re-mapped each time.
_CHUNK_BYTES = 1 << 24
_MIN_CHUNK = 256
_MAX_CHUNK = 1 << 16  # a bound on the strided slices handed to BLAS; longer ones measured slower
# np.empty for the buffers every position of which is written before it is read: a name of its own
# so that a test can fill them with NaN and see that none is read unwritten.
_empty = np.empty


@dataclass(frozen=True)
class Grid:
    """Geometry of one Conv2d on the grid; all pairs are (rows, columns).

    x_shape: (N, C, H, W) of the Conv2d's input. kernel, stride, padding: as the Conv2d's.
    out_hw: (H', W'), the Conv2d's output size. phase_hw: (Hs, Ws) = ceil((H + 2*pad) / stride), the
    size of one phase of the padded input. offsets: the column shift p*Ws + q of each offset (p, q)
    of the phase kernel, whose size is ceil(kernel / stride).
    """

    x_shape: tuple
    kernel: tuple
    stride: tuple
    padding: tuple
    out_hw: tuple
    phase_hw: tuple
    offsets: tuple

    @property
    def columns(self):
        """L = N*Hs*Ws: grid positions of all samples (the flattened grid has margin + L + margin)."""
        return self.x_shape[0] * self.phase_hw[0] * self.phase_hw[1]

    @property
    def margin(self):
        """Zero columns on each side of a flat grid: every shifted slice stays inside, no border cases."""
        return self.offsets[-1]


def make_grid(x_shape, kernel, stride, padding):
    """The `Grid` of a Conv2d with input `x_shape` (N, C, H, W); sizes are assumed checked."""
    _, _, H, W = x_shape
    (kH, kW), (sh, sw), (ph, pw) = kernel, stride, padding
    out_hw = (1 + (H + 2 * ph - kH) // sh, 1 + (W + 2 * pw - kW) // sw)
    phase_hw = (-(-(H + 2 * ph) // sh), -(-(W + 2 * pw) // sw))  # ceil division
    Ws = phase_hw[1]
    offsets = tuple(p * Ws + q for p in range(-(-kH // sh)) for q in range(-(-kW // sw)))
    return Grid(tuple(x_shape), kernel, stride, padding, out_hw, phase_hw, offsets)


# -- moving arrays onto the grid and back (each pair is adjoint) --------------------------------

def _phases(g):
    """For each phase (a, b): the image rows/cols it holds (strided slices) and where they go in it."""
    _, _, H, W = g.x_shape
    (sh, sw), (ph, pw) = g.stride, g.padding
    for a in range(sh):
        h0 = (a - ph) % sh  # first image row whose padded index is a (mod s)
        u0 = (h0 + ph) // sh
        nh = len(range(h0, H, sh))
        for b in range(sw):
            w0 = (b - pw) % sw
            v0 = (w0 + pw) // sw
            nw = len(range(w0, W, sw))
            yield a, b, (slice(h0, None, sh), slice(w0, None, sw)), (slice(u0, u0 + nh), slice(v0, v0 + nw))


def _covers(phases, g):
    """Whether the copies of the phases write every position of the grid (no padding to keep zero)."""
    Hs, Ws = g.phase_hw
    return all((u.start, u.stop, v.start, v.stop) == (0, Hs, 0, Ws) for _, _, _, (u, v) in phases)


def input_to_grid(x, g):
    """(N, C, H, W) -> zero-padded, space-to-depth, flattened grid (Cg, margin + L + margin)."""
    N, C, _, _ = g.x_shape
    (sh, sw), (Hs, Ws), L, M = g.stride, g.phase_hw, g.columns, g.margin
    phases = list(_phases(g))
    if _covers(phases, g):
        # G's convolutions (reflection-padded input, padding 0): the copies write the whole grid,
        # so only the margins are zeroed, not all of it first (a 71 MB memset at the paper's last block).
        flat = _empty((C * sh * sw, M + L + M), dtype=x.dtype)
        flat[:, :M] = 0
        flat[:, M + L:] = 0
    else:
        flat = np.zeros((C * sh * sw, M + L + M), dtype=x.dtype)
    # Space-to-depth: phase (a, b) of the padded input becomes sh*sw more channels, so every
    # convolution below is stride 1 and its shifted slices are contiguous (no strided gathers).
    grid = flat[:, M:M + L].reshape(C, sh, sw, N, Hs, Ws)  # a view: writes land in flat

    def block(i0, i1):  # a few samples at a time, on the thread pool
        for a, b, (rows, cols), (u, v) in phases:
            grid[:, a, b, i0:i1, u, v] = x[i0:i1, :, rows, cols].transpose(1, 0, 2, 3)  # (C, n, ., .)

    over_samples(block, x)
    return flat


def input_from_grid(flat, g):
    """Adjoint of `input_to_grid`: (Cg, margin + L + margin) -> (N, C, H, W), padding dropped."""
    N, C, H, W = g.x_shape
    (sh, sw), (Hs, Ws), L, M = g.stride, g.phase_hw, g.columns, g.margin
    grid = flat[:, M:M + L].reshape(C, sh, sw, N, Hs, Ws)
    x = np.empty((N, C, H, W), dtype=flat.dtype)
    phases = list(_phases(g))

    def block(i0, i1):
        for a, b, (rows, cols), (u, v) in phases:
            x[i0:i1, :, rows, cols] = grid[:, a, b, i0:i1, u, v].transpose(1, 0, 2, 3)  # (n, C, ., .)

    over_samples(block, x)
    return x


def output_from_grid(y, g):
    """(F, L) -> (N, F, H', W'): keep the grid positions whose window fits (the crop)."""
    N, (Ho, Wo), (Hs, Ws) = g.x_shape[0], g.out_hw, g.phase_hw
    y = y.reshape(-1, N, Hs, Ws)[:, :, :Ho, :Wo]  # (F, N, H', W')
    out = np.empty((N, y.shape[0], Ho, Wo), dtype=y.dtype)  # (N, F, H', W')

    def block(i0, i1):
        out[i0:i1] = y[:, i0:i1].transpose(1, 0, 2, 3)

    over_samples(block, out)
    return out


def output_to_grid(dout, g):
    """Adjoint of `output_from_grid`: (N, F, H', W') -> (F, margin + L + margin), zero off the crop."""
    N, (Ho, Wo), (Hs, Ws), L, M = g.x_shape[0], g.out_hw, g.phase_hw, g.columns, g.margin
    F = dout.shape[1]
    flat = np.zeros((F, M + L + M), dtype=dout.dtype)
    grid = flat[:, M:M + L].reshape(F, N, Hs, Ws)  # a view: writes land in flat

    def block(i0, i1):
        grid[:, i0:i1, :Ho, :Wo] = dout[i0:i1].transpose(1, 0, 2, 3)  # (F, n, H', W')

    over_samples(block, dout)
    return flat


# Weights above this go tap by tap in blocks of output channels: the one-transpose version touched
# a cache line per element (the taps of a (F, C, 4, 4) weight are 64 bytes apart) and took 17-25 ms
# for D's last Conv2d(256, 512, 4, 2, 1), the blocked one 6 ms (measured, AVX-512, 2 threads).
# Small weights keep the one transpose: 16 slice copies would cost more than the work.
_TAPWISE_BYTES = 1 << 18


def _tap_phases(g):
    """For each tap (kh, kw) of the kernel: its phase-kernel offset (p, q) and phase (a, b)."""
    (kH, kW), (sh, sw) = g.kernel, g.stride
    return [(kh, kw, kh // sh, kw // sw, kh % sh, kw % sw) for kh in range(kH) for kw in range(kW)]


def kernel_to_grid(w, g):
    """(F, C, kH, kW) -> kernels (K, F, Cg): W_k for each of the K phase-kernel offsets.

    kernels[p*kWs + q, f, (c*sh + a)*sw + b] = w[f, c, p*sh + a, q*sw + b], zero past the kernel.
    """
    F, C, kH, kW = w.shape
    sh, sw = g.stride
    kHs, kWs = -(-kH // sh), -(-kW // sw)
    if w.nbytes < _TAPWISE_BYTES:
        wp = np.zeros((F, C, kHs * sh, kWs * sw), dtype=w.dtype)
        wp[:, :, :kH, :kW] = w  # zero taps where s does not divide k
        wp = wp.reshape(F, C, kHs, sh, kWs, sw).transpose(0, 1, 3, 5, 2, 4)  # (F, C, sh, sw, kHs, kWs)
        wp = wp.reshape(F, C * sh * sw, kHs * kWs)  # (F, Cg, K)
        return np.ascontiguousarray(wp.transpose(2, 0, 1))  # (K, F, Cg)
    alloc = np.zeros if (kH % sh or kW % sw) else _empty  # zero taps where s does not divide k
    out = alloc((kHs, kWs, F, C, sh, sw), dtype=w.dtype)
    taps = _tap_phases(g)

    def block(f0, f1):  # a block of output channels stays in cache while its taps are copied
        for kh, kw, p, q, a, b in taps:
            out[p, q, f0:f1, :, a, b] = w[f0:f1, :, kh, kw]  # (f, C)

    over_samples(block, w, block_bytes=_TAPWISE_BYTES)
    return out.reshape(kHs * kWs, F, C * sh * sw)


def kernel_from_grid(kernels, g):
    """Adjoint of `kernel_to_grid`: (K, F, Cg) -> (F, C, kH, kW)."""
    C, (kH, kW), (sh, sw) = g.x_shape[1], g.kernel, g.stride
    kHs, kWs = -(-kH // sh), -(-kW // sw)
    F = kernels.shape[1]
    if kernels.nbytes < _TAPWISE_BYTES:
        wp = kernels.transpose(1, 2, 0).reshape(F, C, sh, sw, kHs, kWs)  # (F, C, sh, sw, kHs, kWs)
        wp = wp.transpose(0, 1, 4, 2, 5, 3).reshape(F, C, kHs * sh, kWs * sw)  # (F, C, kHs*sh, kWs*sw)
        return np.ascontiguousarray(wp[:, :, :kH, :kW])
    src = kernels.reshape(kHs, kWs, F, C, sh, sw)
    w = _empty((F, C, kH, kW), dtype=kernels.dtype)
    taps = _tap_phases(g)

    def block(f0, f1):
        for kh, kw, p, q, a, b in taps:
            w[f0:f1, :, kh, kw] = src[p, q, f0:f1, :, a, b]  # (f, C)

    over_samples(block, w, block_bytes=_TAPWISE_BYTES)
    return w


# -- the stride-1 convolution on grids, in column chunks ---------------------------------------

def _chunks(stop, rows, itemsize):
    """Column ranges [q0, q1) of about _CHUNK_BYTES for a temporary with `rows` rows."""
    step = min(_MAX_CHUNK, max(_MIN_CHUNK, _CHUNK_BYTES // max(1, rows * itemsize)))
    return ((q0, min(q0 + step, stop)) for q0 in range(0, stop, step))


def _gather(flat, shifts, q0, q1, M):
    """im2col of one chunk, (K*R, q1 - q0) with rows (k, r).

    out[k, :, j] = flat[:, M + q0 + j + shifts[k]]
    """
    out = np.empty((len(shifts), flat.shape[0], q1 - q0), dtype=flat.dtype)  # (K, R, m)

    def block(r0, r1):  # blocks of rows on the thread pool
        for k, shift in enumerate(shifts):
            out[k, r0:r1] = flat[r0:r1, M + q0 + shift:M + q1 + shift]  # one slice copy: no index arrays

    over_samples(block, flat[:, :q1 - q0])
    return out.reshape(-1, q1 - q0)


def wide_kernels(kernels):
    """(K, F, Cg) -> W_wide (F, K*Cg), columns (k, c): one product with an im2col of rows (k, c)."""
    K, F, Cg = kernels.shape
    return np.ascontiguousarray(kernels.transpose(1, 0, 2)).reshape(F, K * Cg)


def _matmul_nt(a, b):
    """a @ b.T. With few rows in `a` (Conv2d(64, 3, 3)), OpenBLAS was 30x slower in that orientation
    than on the same product transposed, (b @ a.T).T (measured), so the longer side goes first."""
    return a @ b.T if a.shape[0] >= b.shape[0] else (b @ a.T).T


def _dx_for_products(Cg, L, M, dtype):
    """dx (Cg, margin + L + margin) for the products that write its columns from `margin` on:
    only the left margin, which none of them writes, is zeroed (a memset of all of dx cost as much
    as a pass over it; `input_from_grid` reads the L columns between the margins only)."""
    dx = _empty((Cg, M + L + M), dtype=dtype)
    dx[:, :M] = 0
    return dx


def _shifted_dy(dy_flat, g, stop):
    """im2col of dy with the negated offsets (the rows of S_k^T dy), chunk by chunk: (q0, q1, (K*F, m))."""
    negated = [-shift for shift in g.offsets]
    for q0, q1 in _chunks(stop, len(negated) * dy_flat.shape[0], dy_flat.itemsize):
        yield q0, q1, _gather(dy_flat, negated, q0, q1, g.margin)


def grid_forward(x_flat, kernels, g):
    """y = sum_k W_k S_k x: x (Cg, margin + L + margin), kernels (K, F, Cg) -> y (F, L)."""
    K, F, Cg = kernels.shape
    L, M = g.columns, g.margin
    y = np.empty((F, L), dtype=x_flat.dtype)
    # Shift the side with fewer channels: K copies of F rows instead of K copies of Cg rows.
    if F < Cg:  # shift the output: one product for all offsets, then K shifted adds of F rows each
        w_stacked = kernels.reshape(K * F, Cg)  # rows (k, f), a view
        for q0, q1 in _chunks(L, K * F, x_flat.itemsize):
            z = (w_stacked @ x_flat[:, M + q0:M + q1 + M]).reshape(K, F, -1)  # (K, F, m + margin)
            y_chunk = y[:, q0:q1]  # (F, m)

            def add_shifted(f0, f1):  # the K adds on a block of rows that stays in cache
                y_chunk[f0:f1] = z[0, f0:f1, :q1 - q0]
                for k in range(1, K):
                    y_chunk[f0:f1] += z[k, f0:f1, g.offsets[k]:g.offsets[k] + q1 - q0]

            over_samples(add_shifted, y_chunk)
    else:  # shift the input: im2col of x, one product per chunk
        w_wide = wide_kernels(kernels)  # (F, K*Cg)
        for q0, q1 in _chunks(L, K * Cg, x_flat.itemsize):
            np.matmul(w_wide, _gather(x_flat, g.offsets, q0, q1, M), out=y[:, q0:q1])  # (F, m)
    return y


def grid_input_grad(dy_flat, kernels, g):
    """dx = sum_k S_k^T W_k^T dy: dy (F, margin + L + margin) -> dx (Cg, margin + L + margin)."""
    K, F, Cg = kernels.shape
    L, M = g.columns, g.margin
    if F < Cg:  # shift dy (im2col with negated offsets), one product per chunk
        dx = _dx_for_products(Cg, L, M, dy_flat.dtype)
        w_stacked = kernels.reshape(K * F, Cg)  # rows (k, f)
        # Columns up to L + margin (those past L land in dx's margin), the chunks `grid_backward`
        # cuts for both gradients: a product with other column counts can round some columns
        # differently (BLAS on AVX2, measured), and a step with or without D's weight gradients
        # must give G the same bits.
        for q0, q1, dy_cols in _shifted_dy(dy_flat, g, L + M):
            np.matmul(w_stacked.T, dy_cols, out=dx[:, M + q0:M + q1])  # (Cg, m)
    else:  # col2im: one product per chunk, then K shifted adds into dx
        dx = np.zeros((Cg, M + L + M), dtype=dy_flat.dtype)
        w_wide_t = np.ascontiguousarray(kernels.transpose(0, 2, 1)).reshape(K * Cg, F)  # rows (k, c)
        for q0, q1 in _chunks(L, K * Cg, dy_flat.itemsize):
            dx_cols = (w_wide_t @ dy_flat[:, M + q0:M + q1]).reshape(K, Cg, q1 - q0)  # (K, Cg, m)

            def add_shifted(c0, c1):  # the K adds on a block of rows that stays in cache
                for k, shift in enumerate(g.offsets):
                    dx[c0:c1, M + q0 + shift:M + q1 + shift] += dx_cols[k, c0:c1]

            over_samples(add_shifted, dx_cols[0])
    return dx


def grid_weight_grad(x_flat, dy_flat, g):
    """dW_k = (S_k^T dy) x^T: x (Cg, ...), dy (F, ...) -> dkernels (K, F, Cg)."""
    F, Cg, K = dy_flat.shape[0], x_flat.shape[0], len(g.offsets)
    L, M = g.columns, g.margin
    if F < Cg:  # shift dy; a shifted dy can be non-zero up to column L + margin
        dw_stacked = np.zeros((K * F, Cg), dtype=dy_flat.dtype)  # rows (k, f)
        for q0, q1, dy_cols in _shifted_dy(dy_flat, g, L + M):
            dw_stacked += _matmul_nt(dy_cols, x_flat[:, M + q0:M + q1])
        return dw_stacked.reshape(K, F, Cg)
    dw_wide = np.zeros((F, K * Cg), dtype=dy_flat.dtype)  # shift x: im2col; columns (k, c)
    for q0, q1 in _chunks(L, K * Cg, dy_flat.itemsize):
        dw_wide += dy_flat[:, M + q0:M + q1] @ _gather(x_flat, g.offsets, q0, q1, M).T
    return np.ascontiguousarray(dw_wide.reshape(F, K, Cg).transpose(1, 0, 2))  # (K, F, Cg)


def grid_backward(x_flat, dy_flat, kernels, g, input_grad=True, weight_grad=True):
    """(dx, dkernels) together, as Conv2d's backward needs them; a gradient not asked for is None.

    When dy is the side to shift (F < Cg) its shifted copies feed both products, so they are made
    once per chunk instead of twice; otherwise the two gradients share nothing.
    """
    K, F, Cg = kernels.shape
    if F >= Cg or not (input_grad and weight_grad):  # skipping one saves its product and its copies
        return (grid_input_grad(dy_flat, kernels, g) if input_grad else None,
                grid_weight_grad(x_flat, dy_flat, g) if weight_grad else None)
    # One im2col of dy per chunk feeds both products: saves a second gather of K*F rows.
    L, M = g.columns, g.margin
    w_stacked = kernels.reshape(K * F, Cg)  # rows (k, f)
    dx = _dx_for_products(Cg, L, M, dy_flat.dtype)
    dw_stacked = np.zeros((K * F, Cg), dtype=dy_flat.dtype)
    for q0, q1, dy_cols in _shifted_dy(dy_flat, g, L + M):
        np.matmul(w_stacked.T, dy_cols, out=dx[:, M + q0:M + q1])  # columns past L land in the margin
        dw_stacked += _matmul_nt(dy_cols, x_flat[:, M + q0:M + q1])
    return dx, dw_stacked.reshape(K, F, Cg)
