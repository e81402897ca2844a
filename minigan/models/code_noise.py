"""The output noise of each latent code, for a generator with output noise (`noise=True`, an option).

Each code's noise image is drawn from a generator seeded with the code's own bits. So G(z, labels)
stays a function of its inputs: the same code gives the same motion in any batch, in training,
sampling and evaluation alike, and since the codes come from a seeded generator, so does the noise;
no second seed has to be passed through every caller.
"""
import numpy as np


def code_noise(z, shape, dtype):
    """Standard normal noise (N, *shape) in `dtype`, sample i's drawn from a generator seeded by z[i]'s bytes.

    Shapes: z (N, dim_z) float32 or float64 -> noise (N, *shape)
    """
    z = np.ascontiguousarray(z)
    if z.ndim != 2 or z.dtype not in (np.float32, np.float64):
        raise ValueError(f"code_noise: expected float32 or float64 codes of shape (N, dim_z), "
                         f"got {z.dtype} {z.shape}")
    words = z.view(np.uint32)  # (N, dim_z or 2 dim_z): each code's bits as a seed
    out = np.empty((len(z),) + tuple(shape), dtype=dtype)  # (N, *shape)
    for i in range(len(z)):  # a generator per code, not per pixel: the draws themselves are vectorised
        np.random.default_rng(words[i]).standard_normal(dtype=dtype, out=out[i])
    return out
