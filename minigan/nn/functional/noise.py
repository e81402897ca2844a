"""Noise injection, forward and backward: a given noise image added with a learned scale per channel.

    out = x + weight[c] * noise

StyleGAN's noise inputs (Karras et al., "A Style-Based Generator Architecture for Generative
Adversarial Networks", CVPR 2019): the noise is an input like x, drawn by the caller, and only its
scale is learned. The gradients follow from the sum:

    dx = dout,   dweight[c] = sum over n, h, w of dout * noise

Shapes:
    x (N, C, H, W), weight (C,), noise (N, C, H, W) -> out (N, C, H, W)
"""


def noise_injection_forward(x, weight, noise):
    """x plus `weight`-scaled `noise`. Returns (out, cache); the cache is the noise."""
    if x.ndim != 4 or weight.shape != (x.shape[1],) or noise.shape != x.shape:
        raise ValueError(f"expected x (N, C, H, W), weight (C,) and noise of x's shape, got x {x.shape}, "
                         f"weight {weight.shape}, noise {noise.shape}")
    if noise.dtype != x.dtype:
        raise ValueError(f"noise dtype {noise.dtype} does not match the input's {x.dtype}")
    out = weight[None, :, None, None] * noise  # (N, C, H, W)
    out += x
    return out, noise


def noise_injection_backward(dout, cache):
    """(dx, dweight): dx is dout itself (a sum passes it through), dweight (C,) its product with the noise."""
    noise = cache
    dweight = (dout * noise).sum(axis=(0, 2, 3))  # (C,)
    return dout, dweight
