"""Upsampling (nearest, bilinear and bilinear-h, integer scale) and reflection padding, forward and backward.

Bilinear follows torch's `align_corners=False`: output pixel `dst` reads the source coordinate

    src = (dst + 0.5) / s - 0.5,   clamped at 0,

and blends the two neighbours `floor(src)` and `floor(src) + 1` (the second clamped to the last row).
Bilinear is separable: with the (H*s, H) and (W*s, W) interpolation matrices U_H and U_W, each
image is `U_H @ X @ U_W^T`, and its backward is the transpose, `U_H^T @ dY @ U_W`. The fast kernel
computes exactly that as two BLAS products over the whole batch, several times faster than slice
arithmetic over the output phases (measured: 2-10x at the generator's shapes).

`mode="bilinear-h"` (not torch's, not in the paper) is bilinear along H and nearest along W: the
same two products with U_W the nearest matrix (each column copied s times). In a TSSI image H is
time and W the joints' columns, so it interpolates between frames without blending neighbouring
columns, which hold different joints (its torch twin: bilinear by (s, 1), then nearest by (1, s)).
"""
import numpy as np

from ._blocks import over_samples
from ._util import _check_4d
from .resample_naive import upsample_naive  # noqa: F401 - the public name predates resample_naive


def _check_scale(fname, scale_factor):
    s = scale_factor
    if isinstance(s, (float, np.floating)) and float(s).is_integer():
        s = int(s)
    if not isinstance(s, (int, np.integer)) or isinstance(s, bool) or s < 1:
        raise ValueError(f"{fname}: scale_factor must be a positive integer, got {scale_factor!r}")
    return int(s)


def bilinear_matrix(n_in, n_out, dtype=np.float32):
    """The `(n_out, n_in)` matrix of 1-D linear resizing with half-pixel centres, torch's align_corners=False.

    Output pixel `i` samples the input at `src = (i + 0.5) * n_in / n_out - 0.5`, clamped to
    [0, n_in - 1] (torch clamps at 0, and at the right edge both neighbours are the last pixel), and
    row `i` holds the weights `1 - l` and `l` of the pixels `floor(src)` and `floor(src) + 1`,
    `l = src - floor(src)`. Upsampling by 2 gives 0.25 / 0.75, and 1 on the border rows. No
    antialiasing when shrinking. (For an integer scale s, n_in / (n_in * s) is exactly torch's 1.0 / s.)
    """
    src = (np.arange(n_out) + 0.5) * (n_in / n_out) - 0.5  # (n_out,)
    src = np.clip(src, 0.0, n_in - 1)
    i0 = np.floor(src).astype(np.int64)
    i1 = np.minimum(i0 + 1, n_in - 1)
    frac = src - i0
    m = np.zeros((n_out, n_in), dtype=np.float64)
    rows = np.arange(n_out)
    m[rows, i0] += 1.0 - frac
    m[rows, i1] += frac  # on the last pixel i1 == i0 and the two weights add up to 1
    return m.astype(dtype)


def interpolation_matrix(n, s, dtype=np.float64):
    """The (n*s, n) matrix of bilinear upsampling by an integer `s` along one axis: `bilinear_matrix`."""
    return bilinear_matrix(n, n * s, dtype)


def nearest_matrix(n, s, dtype=np.float64):
    """The (n*s, n) matrix of nearest upsampling by an integer `s` along one axis: row i reads i // s."""
    m = np.zeros((n * s, n), dtype=dtype)
    m[np.arange(n * s), np.arange(n * s) // s] = 1
    return m


UPSAMPLE_MODES = ("nearest", "bilinear", "bilinear-h")


def _separable_matrices(H, W, s, mode, dtype):
    """(U_H, U_W) of a separable mode: bilinear on both axes, or bilinear on H and nearest on W."""
    UW = interpolation_matrix(W, s, dtype) if mode == "bilinear" else nearest_matrix(W, s, dtype)
    return interpolation_matrix(H, s, dtype), UW


def upsample_forward(x, scale_factor=2, mode="nearest"):
    """Upsample an NCHW batch by an integer factor, like torch's `F.interpolate(align_corners=False)`.

    Shapes:
        x: (N, C, H, W) -> out: (N, C, H * s, W * s)
    `mode="nearest"` copies source pixel `floor(dst / s)`; `mode="bilinear"` blends as described in
    the module docstring, `mode="bilinear-h"` along H only. Returns (out, cache).
    """
    _check_4d("upsample_forward", x)
    s = _check_scale("upsample_forward", scale_factor)
    N, C, H, W = x.shape
    if mode == "nearest":
        out = np.broadcast_to(x[:, :, :, None, :, None], (N, C, H, s, W, s))  # (N, C, H, s, W, s)
        out = out.reshape(N, C, H * s, W * s)  # (N, C, H*s, W*s), a copy
    elif mode in ("bilinear", "bilinear-h"):
        UH, UW = _separable_matrices(H, W, s, mode, x.dtype)  # (H*s, H), (W*s, W)
        out = x.reshape(N * C * H, W) @ UW.T  # (N*C*H, W*s): every row at once, one BLAS product
        out = np.matmul(UH, out.reshape(N * C, H, W * s))  # (N*C, H*s, W*s)
        out = out.reshape(N, C, H * s, W * s)
    else:
        raise ValueError(f"upsample_forward: mode must be one of {UPSAMPLE_MODES}, got {mode!r}")
    return out, (x.shape, s, mode)


def upsample_backward(dout, cache):
    """Gradient of `upsample_forward`: (N, C, H*s, W*s) -> dx (N, C, H, W)."""
    (N, C, H, W), s, mode = cache
    if dout.shape != (N, C, H * s, W * s):
        expected = (N, C, H * s, W * s)
        raise ValueError(f"upsample_backward: expected dout of shape {expected}, got {dout.shape}")
    if mode == "nearest":
        # Each source pixel was copied into an s x s block: its gradient is the block's sum.
        return dout.reshape(N, C, H, s, W, s).sum(axis=(3, 5))  # (N, C, H, W)
    # The transpose of the forward's two products, in reverse order.
    UH, UW = _separable_matrices(H, W, s, mode, dout.dtype)  # (H*s, H), (W*s, W)
    dx = np.matmul(UH.T, dout.reshape(N * C, H * s, W * s))  # (N*C, H, W*s)
    dx = dx.reshape(N * C * H, W * s) @ UW  # (N*C*H, W)
    return dx.reshape(N, C, H, W)


def _check_padding(fname, padding):
    if isinstance(padding, (int, np.integer)) and not isinstance(padding, bool):
        padding = (int(padding),) * 4
    padding = tuple(padding)
    if len(padding) != 4 or any(not isinstance(p, (int, np.integer)) or p < 0 for p in padding):
        raise ValueError(
            f"{fname}: padding must be an int or (left, right, top, bottom) of ints >= 0, got {padding}"
        )
    return tuple(int(p) for p in padding)


def reflection_pad2d_forward(x, padding):
    """Pad H and W by reflecting the border (the edge pixel itself is not repeated), like torch.

    Shapes:
        x: (N, C, H, W) -> out: (N, C, H + top + bottom, W + left + right)
    `padding` is an int or (left, right, top, bottom); each side must be smaller than its dimension.
    Returns (out, cache).
    """
    _check_4d("reflection_pad2d_forward", x)
    left, right, top, bottom = _check_padding("reflection_pad2d_forward", padding)
    N, C, H, W = x.shape
    if max(left, right) >= W or max(top, bottom) >= H:
        raise ValueError(
            f"reflection_pad2d_forward: padding (left, right, top, bottom)={(left, right, top, bottom)} "
            f"must be smaller than the input's (H, W)={(H, W)}; input shape {x.shape}"
        )
    Wp = W + left + right
    out = np.empty((N, C, H + top + bottom, Wp), dtype=x.dtype)  # (N, C, H', W')

    def block(i0, i1):  # a few samples at a time: the mirrored copies read the block from cache
        xb, ob = x[i0:i1], out[i0:i1]
        ob[:, :, top : top + H, left : left + W] = xb
        # Column left-1-j mirrors column left+1+j of the padded row (the edge column excluded),
        # column left+W+j mirrors left+W-2-j. On the flattened block a column of every row is one
        # strided slice [c::W']: one long copy per border column, where a copy of the (n, C, H, 1)
        # views ran one short loop per (sample, channel), 2x slower (290 against 144 us on a block
        # of 4x128x32x32; the whole forward 0.74-0.91x at the models' shapes). It also fills the
        # padding rows with what they hold; the row copies below overwrite them.
        flat = ob.reshape(-1)  # (n*C*H'*W',), a view: the block is whole samples
        for j in range(left):
            flat[left - 1 - j :: Wp] = flat[left + 1 + j :: Wp]
        for j in range(right):
            flat[left + W + j :: Wp] = flat[left + W - 2 - j :: Wp]
        rows = ob[:, :, top : top + H]  # (n, C, H, W')
        # Rows mirror the already padded rows, which fills the corners too.
        ob[:, :, :top] = rows[:, :, 1 : top + 1][:, :, ::-1]
        ob[:, :, top + H :] = rows[:, :, H - 1 - bottom : H - 1][:, :, ::-1]

    over_samples(block, x)
    return out, (x.shape, (left, right, top, bottom))


def reflection_pad2d_backward(dout, cache):
    """Gradient of `reflection_pad2d_forward`: fold the reflected borders back onto their sources."""
    (N, C, H, W), (left, right, top, bottom) = cache
    expected = (N, C, H + top + bottom, W + left + right)
    if dout.shape != expected:
        raise ValueError(f"reflection_pad2d_backward: expected dout of shape {expected}, got {dout.shape}")
    dx = np.empty((N, C, H, W), dtype=dout.dtype)

    def block(i0, i1):  # a few samples at a time, so that the folds read the block from cache
        db = dout[i0:i1]
        drows = db[:, :, top : top + H].copy()  # (n, C, H, W')
        drows[:, :, 1 : top + 1] += db[:, :, :top][:, :, ::-1]
        drows[:, :, H - 1 - bottom : H - 1] += db[:, :, top + H :][:, :, ::-1]
        dxb = dx[i0:i1]
        dxb[...] = drows[..., left : left + W]  # (n, C, H, W)
        # The columns fold back as (n, C, H, left) views: their strided slices measured no faster
        # here (the forward's copies are; the folds' time is in the copies around them).
        dxb[..., 1 : left + 1] += drows[..., :left][..., ::-1]
        dxb[..., W - 1 - right : W - 1] += drows[..., left + W :][..., ::-1]

    over_samples(block, dout)
    return dx
