"""Batch normalisation over (N, H, W) per channel, forward and backward, torch's BatchNorm2d rules.

Training mode normalises with the batch mean and the *biased* batch variance (divide by M = N*H*W),

    xhat = (x - mean) / sqrt(var + eps),   out = weight * xhat + bias,

and moves the running statistics towards the batch's with the *unbiased* variance (divide by M - 1):

    running = (1 - momentum) * running + momentum * batch.

Evaluation mode uses the running statistics instead, so the layer is a fixed per-channel affine map.

Backward in training mode. The mean and variance depend on every input, so dx is not just
dxhat * inv_std. With dxhat = dout * weight, differentiating through mean and var and simplifying:

    dx = (1 / M) * inv_std * (M * dxhat - sum(dxhat) - xhat * sum(dxhat * xhat))

(sums over N, H, W per channel). Since sum(dxhat) = weight * dbias and sum(dxhat * xhat) =
weight * dweight, the kernel reuses the parameter gradients it computes anyway.
"""
import numpy as np

from ._blocks import SUM_BLOCK_BYTES, over_samples
from ._util import _check_4d

# Inside, every pass sees the batch as (N, C*H*W), one row per sample, and every per-channel vector
# as one (C*H*W,) row: numpy's inner loop then runs over a whole sample, where broadcasting a
# (C, 1, 1) vector runs it over W or H*W elements only (16 in D's last block), 2x slower per pass.


def _flat(a):
    """An (N, C, H, W) array as (N, C*H*W), a view."""
    return a.reshape(a.shape[0], -1)  # (N, C*H*W)


def _row(v, hw):
    """A (C,) per-channel vector repeated over H*W: one (C*H*W,) row that broadcasts against `_flat`."""
    return np.repeat(v, hw)  # (C*H*W,)


def _dot_per_channel(a2, b2, C):
    """Per-channel sums (C,) of a * b over the samples of two (n, C*H*W) blocks, without a temporary."""
    n, hw = a2.shape[0], a2.shape[1] // C
    if hw < 64:
        # Small images: sum over the samples first, along whole rows, then fold each channel's H*W
        # entries; an inner loop over H*W alone (16 in D's last block) is 1.7x slower.
        return np.einsum("nk,nk->k", a2, b2).reshape(C, hw).sum(axis=1)  # (C,)
    # Larger images: numpy's dot loop over each (sample, channel)'s H*W contiguous entries; summing
    # over the samples first would read and write a (C*H*W,) row once per sample.
    return np.einsum("ncl,ncl->c", a2.reshape(n, C, hw), b2.reshape(n, C, hw))  # (C,)


def _sum_per_channel(a2, C):
    """Per-channel sums (C,) over the samples of an (n, C*H*W) block, the same two ways as the dot."""
    # Not a BLAS product: OpenBLAS threads a matrix-vector product itself, and on busy cores its
    # threads' hand-offs made it 3x slower than numpy in the block pool (measured at 64x256x8x8).
    n, hw = a2.shape[0], a2.shape[1] // C
    if hw < 64:
        return np.einsum("nk->k", a2).reshape(C, hw).sum(axis=1)  # (C,)
    return np.einsum("ncl->c", a2.reshape(n, C, hw))  # (C,)


def batchnorm2d_forward(x, weight, bias, running_mean, running_var, training, momentum=0.1, eps=1e-5):
    """Batch norm of an NCHW batch.

    Shapes:
        x: (N, C, H, W) -> out: (N, C, H, W); weight, bias, running_mean, running_var: (C,)
    `weight` / `bias` may be None (affine=False). `running_mean` / `running_var` may be None (no running
    statistics: batch statistics are used in both modes). Returns
    (out, new_running_mean, new_running_var, cache); the running arrays are new arrays (or the
    unchanged inputs in eval mode), never modified in place.
    """
    _check_4d("batchnorm2d_forward", x)
    N, C, H, W = x.shape
    M = N * H * W
    use_batch = training or running_mean is None
    if use_batch and M < 2:
        raise ValueError(
            "batchnorm2d_forward: expected more than 1 value per channel when training,"
            f" got input shape {x.shape}"
        )
    x2 = _flat(x)  # (N, C*H*W)
    if use_batch:
        parts = over_samples(lambda i0, i1: _sum_per_channel(x2[i0:i1], C), x, SUM_BLOCK_BYTES)
        mean = sum(parts) / M  # (C,)
    else:
        mean = running_mean  # (C,)
    mean_row = _row(mean, H * W)  # (C*H*W,)
    out = np.empty_like(x)  # (N, C, H, W)
    out2 = _flat(out)  # (N, C*H*W)

    # xc = x - mean is written into `out`, which the affine map then updates in place: one full-size
    # allocation per call instead of two (a second one made glibc hand the memory back and page-fault
    # it in again on every call: 4x slower), and in place is a pass that writes no new memory.
    def centre(i0, i1):  # the sum of squares reads the block just written, from cache
        np.subtract(x2[i0:i1], mean_row, out=out2[i0:i1])
        if use_batch:
            return _dot_per_channel(out2[i0:i1], out2[i0:i1], C)  # (C,)

    parts = over_samples(centre, x, SUM_BLOCK_BYTES)
    var = sum(parts) / M if use_batch else running_var  # (C,) biased: this is what normalises
    inv_std = 1.0 / np.sqrt(var + eps)  # (C,)
    # out = weight * xhat + bias straight from xc with the combined scale: one pass over the batch
    # fewer than forming xhat first.
    scale = inv_std if weight is None else weight * inv_std  # (C,)
    scale_row = _row(scale, H * W)  # (C*H*W,)
    bias_row = None if bias is None else _row(bias, H * W)  # (C*H*W,)

    def affine(i0, i1):  # the bias is added while the block is still in cache
        out2[i0:i1] *= scale_row
        if bias_row is not None:
            out2[i0:i1] += bias_row

    over_samples(affine, x)

    new_mean, new_var = running_mean, running_var
    if training and running_mean is not None:
        unbiased = var * (M / (M - 1))  # (C,)
        new_mean = (1 - momentum) * running_mean + momentum * mean.astype(running_mean.dtype)
        new_var = (1 - momentum) * running_var + momentum * unbiased.astype(running_var.dtype)
    # The cache keeps x and the mean, not xc: backward recomputes xc block by block (the same
    # subtraction, so the same values), which saves writing and keeping a full-size array.
    cache = (x, mean_row, inv_std, scale, weight is not None, bias is not None, use_batch)
    return out, new_mean, new_var, cache


def batchnorm2d_backward(dout, cache):
    """Gradients of `batchnorm2d_forward`: (dx, dweight, dbias); dweight / dbias are None without affine.

    Shapes:
        dout: (N, C, H, W) -> dx: (N, C, H, W), dweight: (C,), dbias: (C,)
    """
    x, mean_row, inv_std, scale, has_weight, has_bias, use_batch = cache
    if dout.shape != x.shape:
        raise ValueError(f"batchnorm2d_backward: expected dout of shape {x.shape}, got {dout.shape}")
    N, C, H, W = dout.shape
    M = N * H * W
    dx = np.empty_like(dout)  # (N, C, H, W)
    x2, dout2, dx2 = _flat(x), _flat(dout), _flat(dx)  # (N, C*H*W)

    # xc = x - mean goes into dx, where the formula below then works in place (see the forward).
    def centre(i0, i1):  # both sums read the blocks just used, from cache
        np.subtract(x2[i0:i1], mean_row, out=dx2[i0:i1])
        return _dot_per_channel(dout2[i0:i1], dx2[i0:i1], C), _sum_per_channel(dout2[i0:i1], C)  # (C,) x 2

    parts = over_samples(centre, dout, SUM_BLOCK_BYTES)
    dweight = sum(p[0] for p in parts) * inv_std  # (C,) sum(dout * xhat), xhat = xc * inv_std
    dbias = sum(p[1] for p in parts)  # (C,)
    scale_row = _row(scale, H * W)  # (C*H*W,)
    if use_batch:
        # dx = scale * (dout - mean(dout) - xhat * mean(dout * xhat)), the compact formula above;
        # scale = weight * inv_std is d out / d x at fixed statistics.
        slope_row, shift_row = _row(dweight * inv_std / M, H * W), _row(dbias / M, H * W)  # (C*H*W,)

        def block(i0, i1):  # four passes over one block of xc: only the first reads from memory
            dx_b = dx2[i0:i1]
            dx_b *= slope_row
            dx_b += shift_row
            np.subtract(dout2[i0:i1], dx_b, out=dx_b)
            dx_b *= scale_row
    else:
        def block(i0, i1):
            np.multiply(dout2[i0:i1], scale_row, out=dx2[i0:i1])
    over_samples(block, dout)
    return dx, (dweight if has_weight else None), (dbias if has_bias else None)
