"""A penalty on bones that stretch over time, added to G's loss (an option; the paper has none).

A pseudo-image decodes linearly into joints (`tssi.decode`: min-max scaling, a resize of the joint
columns, the mean over repeated joints), so every bone vector of image row h is a fixed linear map
of that row: with P (W, 24) = the column resize, the averaging and child-minus-parent in one matrix,

    b[n, c, h, k] = span_c / 2 * (img[n, c, h, :] @ P)[k]       metres; the offsets cancel
    L[n, h, k]    = 100 * sqrt(sum_c b[n, c, h, k]^2 + eps)     cm
    penalty       = mean over n, k of var_h L[n, h, k]           cm^2

It is the quantity `minigan evaluate` reports as bone-length std over time, squared, measured on the
image rows instead of the decoded frames (a linear resize in between). It asks nothing about *how
long* a bone is, so bodies of different sizes stay possible; only a bone that changes length within
one sequence costs. Its gradient is the chain rule through the same matrices.
"""
import numpy as np

from minigan.data.tssi import bone_matrix  # P (W, 24), shared with the kinematic output

EPS = 1e-8  # cm^2 under the square root: a zero-length bone has a finite gradient


def bone_penalty_forward(images, P, half_span):
    """The penalty and its cache. Shapes: images (N, 3, H, W), P (W, 24), half_span (3,) metres."""
    b = (images @ P) * half_span[None, :, None, None]  # (N, 3, H, 24) metres
    L = 100.0 * np.sqrt((b**2).sum(axis=1) + EPS / 1e4)  # (N, H, 24) cm
    dev = L - L.mean(axis=1, keepdims=True)  # (N, H, 24)
    return float((dev**2).mean()), (b, L, dev)


def bone_penalty_backward(cache, P, half_span, dloss=1.0):
    """d penalty / d images (N, 3, H, W)."""
    b, L, dev = cache
    N, H, K = L.shape
    dL = dloss * 2.0 * dev / (N * H * K)  # (N, H, 24); the mean's own gradient sums to zero over h
    db = (1e4 * dL / L)[:, None] * b  # (N, 3, H, 24): d(100 |b|) / db = 1e4 b / L
    return (db * half_span[None, :, None, None]) @ P.T  # (N, 3, H, W)


def bone_penalty_naive(images, P, half_span):
    """Loop reference of the penalty value: bone by bone, row by row."""
    N, _, H, _ = images.shape
    total = 0.0
    for n in range(N):
        for k in range(P.shape[1]):
            lengths = []
            for h in range(H):
                vec = [half_span[c] * float(images[n, c, h] @ P[:, k]) for c in range(3)]
                lengths.append(100.0 * np.sqrt(sum(v * v for v in vec) + EPS / 1e4))
            total += np.var(lengths)
    return total / (N * P.shape[1])


class BonePenalty:
    """`penalty(images) -> (value, dimages)` for the images of a codec (scaler and joint order)."""

    def __init__(self, codec, dtype=np.float32):
        lo, span = codec.scaler._range()
        self.half_span = (0.5 * span).astype(dtype)  # (3,)
        self.P = bone_matrix(codec.order, codec.size, dtype)  # (W, 24)

    def __call__(self, images):
        value, cache = bone_penalty_forward(images, self.P, self.half_span)
        return value, bone_penalty_backward(cache, self.P, self.half_span).astype(images.dtype, copy=False)
