"""A mode-seeking term in G's loss (an option; the paper has none).

A conditional G may learn to ignore z: every "hand waving" is then the same motion, D is fooled all
the same, and nothing in the GAN loss objects. Mao et al., "Mode Seeking Generative Adversarial
Networks for Diverse Image Synthesis" (CVPR 2019), ask G for outputs that move apart as their codes do.
The trainer asks G for each label twice, with two codes: sample i and sample i + P of the batch share
a label (`paired_labels`), and for each pair

    r_i  = mean_chw |G(z_i) - G(z_{i+P})| / mean_k |z_i - z_{i+P}|     image distance per code distance
    term = mean_i 1 / (r_i + eps)                                       large when a pair collapses

MSGAN takes the two means over the whole batch; here each pair has its own ratio, so one collapsed
class costs even when the others vary. Its gradient reaches only the images (z is drawn, not learned).
"""
import numpy as np

EPS = 1e-5  # MSGAN's: the term stays finite for two identical images


def paired_labels(y):
    """The labels G is asked for: the first P = N // 2 labels twice, then (N odd) the last one.

    Shapes: y (N,) -> (N,). Sample i and sample i + P then share a label, for i < P.
    """
    y = np.asarray(y)
    P = len(y) // 2
    return np.concatenate([y[:P], y[:P], y[2 * P:]])  # (N,)


def share_pairs(draws):
    """In place: sample i + P gets sample i's draws (P = N // 2), as its label is sample i's
    (`paired_labels`). For G's joint noise, so that a pair's images differ by their codes alone and
    this term cannot reward noise. Works on numpy arrays and torch tensors alike; returns `draws`."""
    P = len(draws) // 2
    draws[P:2 * P] = draws[:P]
    return draws


def mode_seeking_forward(images, z):
    """The term and its cache. Shapes: images (N, C, H, W), z (N, dim_z), N >= 2; pairs (i, i + N//2)."""
    P = len(images) // 2
    diff = images[:P] - images[P:2 * P]  # (P, C, H, W)
    a = np.abs(diff).reshape(P, -1).mean(axis=1)  # (P,) image distance
    b = np.abs(z[:P] - z[P:2 * P]).mean(axis=1)  # (P,) code distance
    r = a / b  # (P,)
    return float(np.mean(1.0 / (r + EPS))), (diff, b, r)


def mode_seeking_backward(cache, n, dloss=1.0):
    """d term / d images (n, C, H, W); the unpaired last sample (n odd) gets zero."""
    diff, b, r = cache
    P = len(diff)
    dr = -dloss / (P * (r + EPS) ** 2)  # (P,)
    da = dr / b  # (P,)
    ddiff = (da / diff[0].size)[:, None, None, None] * np.sign(diff)  # (P, C, H, W): d|d|/dd = sign(d)
    grad = np.zeros((n,) + diff.shape[1:], dtype=diff.dtype)  # (n, C, H, W)
    grad[:P] = ddiff
    grad[P:2 * P] = -ddiff
    return grad


def mode_seeking_naive(images, z):
    """Loop reference of the term's value: pair by pair, element by element."""
    P = len(images) // 2
    total = 0.0
    for i in range(P):
        a = sum(abs(float(u) - float(v)) for u, v in zip(images[i].ravel(), images[i + P].ravel()))
        b = sum(abs(float(u) - float(v)) for u, v in zip(z[i], z[i + P]))
        total += 1.0 / (a / images[i].size / (b / z.shape[1]) + EPS)
    return total / P


class ModeSeeking:
    """`term(images, z) -> (value, dimages)`, the images' dtype kept."""

    def __call__(self, images, z):
        value, cache = mode_seeking_forward(images, z)
        return value, mode_seeking_backward(cache, len(images)).astype(images.dtype, copy=False)
