"""Element-wise activations, forward and backward; every function keeps the input's shape and dtype.

Shapes:
    x: any shape -> out: the same shape
"""
import numpy as np

from ._blocks import over_samples


def _by_blocks(a, block):
    """Run `block(rows)` over cache-sized blocks `rows` of a's first axis, on the thread pool
    (`_blocks`); a 0-d array is one block, `...`."""
    if a.ndim == 0:
        return block(...)
    over_samples(lambda i0, i1: block(slice(i0, i1)), a)


def _sample_of(x, value):
    """One sample of x's shape and dtype filled with `value`: a constant to broadcast over a block.

    numpy's maximum against a scalar ran 3-5x slower than against an array (numpy 2.4, AVX2,
    measured on a 2 MB block: 525 against 140 us), so a constant operand is an array, one
    sample long (a 0-d x: a 0-d array)."""
    return np.full(x.shape[1:], value, dtype=x.dtype)


def relu_forward(x):
    """out = max(x, 0). Returns (out, cache)."""
    out = np.empty_like(x)
    zero = _sample_of(x, 0)  # (C, H, W) zeros: see `_sample_of`
    _by_blocks(x, lambda rows: np.maximum(x[rows], zero, out=out[rows]))
    return out, out


def relu_backward(dout, cache):
    """dx = dout where the output is positive, else 0 (torch's choice at x == 0: gradient 0)."""
    out = cache
    dx = np.empty_like(dout)
    # Multiplying by the boolean mask is one fused pass, several times faster than np.where; the
    # mask of one block is a small temporary that stays in cache.
    _by_blocks(dout, lambda rows: np.multiply(dout[rows], out[rows] > 0, out=dx[rows]))
    return dx


def leaky_relu_forward(x, negative_slope=0.01):
    """out = x for x > 0, negative_slope * x otherwise. Returns (out, cache): the cache is x itself.

    For a slope s <= 1 this is max(x, s * x) (min for s > 1): two passes at memory speed, where
    np.where or a mixed bool-float product would be several times slower.
    """
    s = x.dtype.type(negative_slope)
    out = np.empty_like(x)
    pick = np.maximum if s <= 1 else np.minimum

    def block(rows):  # the second pass reads the block from cache
        np.multiply(x[rows], s, out=out[rows])
        pick(x[rows], out[rows], out=out[rows])

    _by_blocks(x, block)
    return out, (x, s)


def leaky_relu_backward(dout, cache):
    """dx = dout for x > 0, negative_slope * dout otherwise (at x == 0 the slope, as torch does)."""
    x, s = cache
    # The local slope 1 or s from the 0/1 mask b, written into the new buffer that becomes dx in
    # place: every pass a plain same-dtype loop over a block in cache.
    dx = np.empty_like(x)
    one_minus_s = x.dtype.type(1) - s
    s_sample = _sample_of(x, s)  # (C, H, W) of s: see `_sample_of`

    def block(rows):
        dx_b = dx[rows]
        np.greater(x[rows], 0, out=dx_b)  # 0/1 in x's dtype
        if 0 <= s <= 1:
            np.maximum(dx_b, s_sample, out=dx_b)  # max(b, s) is 1 or s exactly: one pass fewer than below
        else:
            dx_b *= one_minus_s  # b * (1 - s) + s: exact, since 1 - s + s rounds to 1
            dx_b += s
        dx_b *= dout[rows]

    _by_blocks(x, block)
    return dx


def tanh_forward(x):
    """out = tanh(x). Returns (out, cache): the output, since tanh' = 1 - tanh^2."""
    out = np.empty_like(x)
    # In blocks on the thread pool: numpy's tanh is compute-bound on one core (G's last layer,
    # 64x3x64x64: 1.6x torch's time in one call).
    _by_blocks(x, lambda rows: np.tanh(x[rows], out=out[rows]))
    return out, out


def tanh_backward(dout, cache):
    out = cache
    dx = np.empty_like(dout)
    one = dout.dtype.type(1)

    def block(rows):  # dout * (1 - out^2) in three in-cache passes, no full-size temporaries
        dx_b = dx[rows]
        np.multiply(out[rows], out[rows], out=dx_b)
        np.subtract(one, dx_b, out=dx_b)
        dx_b *= dout[rows]

    _by_blocks(dout, block)
    return dx


def sigmoid_forward(x):
    """out = 1 / (1 + exp(-x)), computed without overflow for large |x|. Returns (out, cache)."""
    # exp(-|x|) is in (0, 1]: no overflow. For x < 0 the equivalent form exp(x) / (1 + exp(x)) keeps
    # tiny outputs accurate instead of rounding 1 - something to 0.
    e, denom = np.empty_like(x), np.empty_like(x)  # out= buffers keep even a 0-d input an array
    np.abs(x, out=e)
    np.negative(e, out=e)  # in place: the same values as exp(-abs(x)), two temporaries fewer
    np.exp(e, out=e)
    np.add(e, 1, out=denom)
    out = np.divide(e, denom, out=e)  # the x < 0 branch, in e's buffer
    np.divide(1, denom, out=denom)
    np.copyto(out, denom, where=x >= 0)  # the x >= 0 branch: no np.where result to cast back
    return out, out


def sigmoid_backward(dout, cache):
    """dx = dout * (1 - out) * out, torch's formula."""
    out = cache
    dx = np.empty_like(out)
    np.subtract(1, out, out=dx)
    dx *= dout  # in place on the new buffer: the same products as dout * (1 - out) * out
    dx *= out
    return dx
