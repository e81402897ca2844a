"""Frame-to-frame differences of a pseudo-image, as extra channels for D (an option).

A TSSI image's rows are time, so `x[:, :, t + 1] - x[:, :, t]` is every joint coordinate's velocity.
Scaled by `gain`, the differences are as large as the positions themselves, and a discriminator
this small sees at once a motion that is too slow or too smooth:

    out = [x, gain * d],   d[:, :, t] = x[:, :, t + 1] - x[:, :, t]  (t < H - 1),  d[:, :, H - 1] = 0

Backward: `dx = dout[:, :C] + gain * (shift_down(g) - g)` with g = dout[:, C:] (last row of g unused).
"""
import numpy as np

from ._util import _check_4d


def time_difference_forward(x, gain):
    """Shapes: x (N, C, H, W) -> out (N, 2C, H, W). Returns (out, cache)."""
    _check_4d("time_difference_forward", x)
    N, C, H, W = x.shape
    out = np.zeros((N, 2 * C, H, W), dtype=x.dtype)  # (N, 2C, H, W); the last difference row stays 0
    out[:, :C] = x
    np.subtract(x[:, :, 1:], x[:, :, :-1], out=out[:, C:, :-1])
    out[:, C:] *= x.dtype.type(gain)
    return out, (C, gain)


def time_difference_backward(dout, cache):
    """Shapes: dout (N, 2C, H, W) -> dx (N, C, H, W)."""
    C, gain = cache
    g = dout[:, C:, :-1] * dout.dtype.type(gain)  # (N, C, H - 1, W): the used difference rows
    dx = np.array(dout[:, :C], copy=True)  # (N, C, H, W)
    dx[:, :, 1:] += g  # d[t] reads x[t + 1] with +1
    dx[:, :, :-1] -= g  # and x[t] with -1
    return dx


def time_difference_naive(x, gain, dout):
    """Loop reference: (out, dx) row by row."""
    N, C, H, W = x.shape
    out = np.zeros((N, 2 * C, H, W), dtype=x.dtype)
    dx = np.array(dout[:, :C], copy=True)
    out[:, :C] = x
    for t in range(H - 1):
        out[:, C:, t] = gain * (x[:, :, t + 1] - x[:, :, t])
        dx[:, :, t + 1] += gain * dout[:, C:, t]
        dx[:, :, t] -= gain * dout[:, C:, t]
    return out, dx
