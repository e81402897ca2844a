"""Minibatch standard deviation: one extra channel that tells D how varied its batch is (an option).

Karras et al., "Progressive Growing of GANs" (ICLR 2018), section 3. A generator that collapses to
a few motions per class makes batches that vary less than real ones, but a discriminator that
scores one sample at a time cannot see that. This layer splits the batch into groups of `group`
samples (sample n is member n // M of subgroup n % M, M = N / group, as in the original), takes
the standard deviation of every feature over each group, averages it to one number per group and
appends it to every sample of the group as a constant channel:

    y[g, m, f] = x[g*M + m, f]                  f runs over (C, H, W)
    s[m]       = mean_f sqrt(var_g y[g, m, f] + eps)
    out[n]     = [x[n], s[n % M] (one (H, W) plane)]

Backward: d s[m] collects the extra plane's gradient of the group's samples; through the mean,
the square root and the (biased) variance, `dy[g, m, f] = ds[m] / F * (y - mean_g y) / (group * std)`.
"""
import numpy as np

from ._util import _check_4d

EPS = 1e-8


def group_size(n, group):
    """The largest group size <= `group` that divides a batch of `n` (a last, smaller batch still works)."""
    g = max(1, min(int(group), int(n)))
    while n % g:
        g -= 1
    return g


def minibatch_std_forward(x, group=4, eps=EPS):
    """Append the group standard-deviation channel.

    Shapes:
        x (N, C, H, W) -> out (N, C + 1, H, W)
    Returns (out, cache).
    """
    _check_4d("minibatch_std_forward", x)
    N, C, H, W = x.shape
    G = group_size(N, group)
    M = N // G
    y = x.reshape(G, M, C * H * W)  # (G, M, F)
    centred = y - y.mean(axis=0)  # (G, M, F)
    std = np.sqrt((centred**2).mean(axis=0) + eps)  # (M, F)
    s = std.mean(axis=1)  # (M,)
    plane = np.broadcast_to(np.tile(s, G)[:, None, None, None], (N, 1, H, W)).astype(x.dtype)  # (N, 1, H, W)
    return np.concatenate([x, plane], axis=1), (centred, std, G, M)  # (N, C + 1, H, W)


def minibatch_std_backward(dout, cache):
    """dL/d(out) (N, C + 1, H, W) -> dL/dx (N, C, H, W)."""
    centred, std, G, M = cache
    N, C1, H, W = dout.shape
    ds = dout[:, C1 - 1].sum(axis=(1, 2)).reshape(G, M).sum(axis=0)  # (M,)
    F = std.shape[1]
    dy = (ds[:, None] / (F * G)) / std * centred  # (G, M, F)
    return dout[:, : C1 - 1] + dy.reshape(N, C1 - 1, H, W)  # (N, C, H, W)


def minibatch_std_naive(x, dout, group=4, eps=EPS):
    """Loop reference: (out, dx), every group and feature by hand, the derivative term by term."""
    N, C, H, W = x.shape
    G = group_size(N, group)
    M = N // G
    out = np.zeros((N, C + 1, H, W), dtype=x.dtype)
    out[:, :C] = x
    dx = np.array(dout[:, :C], copy=True)
    for m in range(M):
        members = [g * M + m for g in range(G)]
        stds = np.zeros((C, H, W))
        for c in range(C):
            for i in range(H):
                for j in range(W):
                    v = [x[n, c, i, j] for n in members]
                    stds[c, i, j] = np.sqrt(np.var(v) + eps)
        s = stds.mean()
        ds = sum(dout[n, C].sum() for n in members)  # every member's plane holds s
        for n in members:
            out[n, C] = s
            for c in range(C):
                for i in range(H):
                    for j in range(W):
                        mu = np.mean([x[k, c, i, j] for k in members])
                        # d s / d x[n] = 1/F * 1/(2 std) * 2 (x[n] - mu) / G
                        dx[n, c, i, j] += ds / (C * H * W) * (x[n, c, i, j] - mu) / (G * stds[c, i, j])
    return out, dx
