"""Element-wise activations, forward and backward; every function keeps the input's shape and dtype.

Shapes:
    x: any shape -> out: the same shape
"""
import numpy as np


def relu_forward(x):
    """out = max(x, 0). Returns (out, cache)."""
    out = np.maximum(x, x.dtype.type(0))  # a typed zero keeps the loop in x's dtype
    return out, out


def relu_backward(dout, cache):
    """dx = dout where the output is positive, else 0 (torch's choice at x == 0: gradient 0)."""
    out = cache
    # Multiplying by the boolean mask is one fused pass, several times faster than np.where.
    return dout * (out > 0)


def leaky_relu_forward(x, negative_slope=0.01):
    """out = x for x > 0, negative_slope * x otherwise. Returns (out, cache): the cache is x itself.

    For a slope s <= 1 this is max(x, s * x) (min for s > 1): two passes at memory speed, where
    np.where or a mixed bool-float product would be several times slower.
    """
    s = x.dtype.type(negative_slope)
    out = x * s  # like x
    (np.maximum if s <= 1 else np.minimum)(x, out, out=out)
    return out, (x, s)


def leaky_relu_backward(dout, cache):
    """dx = dout for x > 0, negative_slope * dout otherwise (at x == 0 the slope, as torch does)."""
    x, s = cache
    # The local slope 1 or s, as b * (1 - s) + s from the 0/1 mask b: exact, since 1 - s + s rounds
    # to 1, and every pass a plain same-dtype loop. The slope buffer then becomes dx in place.
    dx = (x > 0).astype(x.dtype)  # like x
    dx *= x.dtype.type(1) - s
    dx += s
    dx *= dout
    return dx


def tanh_forward(x):
    """out = tanh(x). Returns (out, cache): the output, since tanh' = 1 - tanh^2."""
    out = np.tanh(x)
    return out, out


def tanh_backward(dout, cache):
    out = cache
    return dout * (1 - out * out)


def sigmoid_forward(x):
    """out = 1 / (1 + exp(-x)), computed without overflow for large |x|. Returns (out, cache)."""
    # exp(-|x|) is in (0, 1]: no overflow. For x < 0 the equivalent form exp(x) / (1 + exp(x)) keeps
    # tiny outputs accurate instead of rounding 1 - something to 0.
    e = np.exp(-np.abs(x))
    denom = 1 + e
    out = np.where(x >= 0, 1 / denom, e / denom).astype(x.dtype, copy=False)
    return out, out


def sigmoid_backward(dout, cache):
    """dx = dout * (1 - out) * out, torch's formula."""
    out = cache
    return dout * (1 - out) * out
