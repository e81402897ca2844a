"""A random shift in time of each pseudo-image, differentiable: D's data augmentation (an option).

Zhao et al., "Differentiable Augmentation for Data-Efficient GAN Training" (NeurIPS 2020): D sees
real *and* generated images through the same random transformation, and G's gradient flows back
through it, so D cannot memorise a small training set and G is not taught the transformation. On
a TSSI pseudo-image the rows are time, so the transformation here is a shift in time by `s` rows,
the vacated rows repeating the first (or last) frame, as if the person held still a moment longer:

    out[n, c, t, j] = x[n, c, clip(t - s_n, 0, H - 1), j]

Each shift is a (H, H) 0/1 row-selection matrix S_n, so `out[n, c] = S_n @ x[n, c]` and the
backward is its transpose, `dx[n, c] = S_n^T @ dout[n, c]` (rows that were repeated sum their
gradients). Both are one batched BLAS product.
"""
import numpy as np

from ._util import _check_4d


def shift_matrices(shifts, size, dtype=np.float32):
    """(N, H, H) row selections: row t of matrix n picks source row clip(t - shifts[n], 0, H - 1)."""
    shifts = np.asarray(shifts, dtype=np.int64).reshape(-1)  # (N,)
    src = np.clip(np.arange(size)[None, :] - shifts[:, None], 0, size - 1)  # (N, H)
    m = np.zeros((len(shifts), size, size), dtype=dtype)  # (N, H, H)
    m[np.arange(len(shifts))[:, None], np.arange(size)[None, :], src] = 1
    return m


def time_shift_forward(x, shifts):
    """Shift each image of the batch by its own number of rows (positive: later in time).

    Shapes:
        x (N, C, H, W), shifts (N,) int -> out (N, C, H, W)
    Returns (out, cache).
    """
    _check_4d("time_shift_forward", x)
    if np.shape(shifts) != (x.shape[0],):
        raise ValueError(f"time_shift_forward: expected one shift per sample, shape ({x.shape[0]},), "
                         f"got {np.shape(shifts)}")
    m = shift_matrices(shifts, x.shape[2], x.dtype)  # (N, H, H)
    return m[:, None] @ x, m  # (N, 1, H, H) @ (N, C, H, W) -> (N, C, H, W)


def time_shift_backward(dout, cache):
    """dL/d(out) (N, C, H, W) -> dL/dx (N, C, H, W): the transposed row selections."""
    m = cache  # (N, H, H)
    return m.transpose(0, 2, 1)[:, None] @ dout  # (N, C, H, W)


def time_shift_naive(x, shifts, dout):
    """Loop reference: (out, dx) by copying rows one by one and sending each gradient row back."""
    N, C, H, W = x.shape
    out = np.zeros_like(x)
    dx = np.zeros_like(x)
    for n in range(N):
        for t in range(H):
            src = min(max(t - int(shifts[n]), 0), H - 1)
            out[n, :, t] = x[n, :, src]
            dx[n, :, src] += dout[n, :, t]  # a repeated edge row collects every copy's gradient
    return out, dx


def random_shifts(rng, n, max_shift):
    """(n,) shifts drawn uniformly from [-max_shift, max_shift] with `rng`."""
    return rng.integers(-max_shift, max_shift + 1, size=n)
