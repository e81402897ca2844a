"""Loop references of `resample.py`: upsampling and reflection padding, one output pixel at a time.

Same signatures as the fast kernels (`*_forward_naive(x, ...) -> (out, cache)`,
`*_backward_naive(dout, cache) -> dx`). Each backward loops over the same output pixels as its
forward and sends each gradient back to the inputs that pixel read, with the same weights.
"""
import math

import numpy as np


def _sources(dst, size, s, mode):
    """The two source pixels of output pixel `dst` along one axis and the weight of the second.

    torch computes with the reciprocal scale 1/s when given a scale factor. Bilinear uses half-pixel
    centres (align_corners=False): src = (dst + 0.5) / s - 0.5, clamped at 0; the second neighbour
    is clamped to the last pixel.
    """
    if mode == "nearest":
        return min(int(math.floor(dst * (1.0 / s))), size - 1), 0, 0.0
    src = max((dst + 0.5) * (1.0 / s) - 0.5, 0.0)
    i0 = min(int(math.floor(src)), size - 1)
    return i0, min(i0 + 1, size - 1), src - i0


def _taps(H, W, s, mode):
    """Every output pixel (i, j) with the four (row, col, weight) it blends. `bilinear-h` is bilinear
    along the rows and nearest along the columns: the second column neighbour has weight 0."""
    row_mode = "nearest" if mode == "nearest" else "bilinear"
    col_mode = "bilinear" if mode == "bilinear" else "nearest"
    for i in range(H * s):
        i0, i1, a = _sources(i, H, s, row_mode)
        for j in range(W * s):
            j0, j1, b = _sources(j, W, s, col_mode)
            if mode == "nearest":
                yield i, j, [(i0, j0, 1.0)]
            else:
                yield i, j, [(i0, j0, (1 - a) * (1 - b)), (i0, j1, (1 - a) * b),
                             (i1, j0, a * (1 - b)), (i1, j1, a * b)]


def upsample_forward_naive(x, scale_factor=2, mode="nearest"):
    """out[:, :, i, j] = the weighted sum of its source pixels. Shapes: (N, C, H, W) -> (N, C, H*s, W*s)."""
    if mode not in ("nearest", "bilinear", "bilinear-h"):
        raise ValueError(f"upsample_forward_naive: mode must be 'nearest', 'bilinear' or 'bilinear-h', "
                         f"got {mode!r}")
    s = int(scale_factor)
    N, C, H, W = x.shape
    out = np.zeros((N, C, H * s, W * s), dtype=x.dtype)
    for i, j, taps in _taps(H, W, s, mode):
        for r, c, weight in taps:
            out[:, :, i, j] += weight * x[:, :, r, c]
    return out, (x.shape, s, mode)


def upsample_backward_naive(dout, cache):
    """Each output pixel returns weight * dout to each of its source pixels."""
    (N, C, H, W), s, mode = cache
    dx = np.zeros((N, C, H, W), dtype=dout.dtype)
    for i, j, taps in _taps(H, W, s, mode):
        for r, c, weight in taps:
            dx[:, :, r, c] += weight * dout[:, :, i, j]
    return dx


def upsample_naive(x, scale_factor=2, mode="nearest"):
    """The output of `upsample_forward_naive` alone."""
    return upsample_forward_naive(x, scale_factor, mode)[0]


def _reflect(k, size):
    """Index into [0, size) of padded position k (k = -1 is pixel 1: the edge is not repeated)."""
    if k < 0:
        return -k
    if k >= size:
        return 2 * (size - 1) - k
    return k


def reflection_pad2d_forward_naive(x, padding):
    """out[:, :, i, j] = x[:, :, reflect(i - top), reflect(j - left)]; padding (left, right, top, bottom)."""
    left, right, top, bottom = (padding,) * 4 if np.isscalar(padding) else padding
    N, C, H, W = x.shape
    out = np.zeros((N, C, H + top + bottom, W + left + right), dtype=x.dtype)
    for i in range(out.shape[2]):
        for j in range(out.shape[3]):
            out[:, :, i, j] = x[:, :, _reflect(i - top, H), _reflect(j - left, W)]
    return out, (x.shape, (left, right, top, bottom))


def reflection_pad2d_backward_naive(dout, cache):
    """Each padded pixel's gradient goes back to the pixel it copied."""
    x_shape, (left, right, top, bottom) = cache
    H, W = x_shape[2:]
    dx = np.zeros(x_shape, dtype=dout.dtype)
    for i in range(dout.shape[2]):
        for j in range(dout.shape[3]):
            dx[:, :, _reflect(i - top, H), _reflect(j - left, W)] += dout[:, :, i, j]
    return dx
