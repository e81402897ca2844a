"""Loop-based convolutions, written to be read line by line (and to check the fast kernels against).

Both functions follow the definitions literally, one output (or input) pixel at a time. They are
slow on purpose: use `minigan.nn.functional.conv` in models.
"""
import numpy as np


def _pair(v):
    return (int(v), int(v)) if np.isscalar(v) else (int(v[0]), int(v[1]))


def conv2d_naive(x, w, b, stride, padding):
    """Cross-correlation as torch's Conv2d computes it.

        out[n, o, i, j] = b[o] + sum_{c, p, q} w[o, c, p, q] * xpad[n, c, i*sh + p, j*sw + q]

    Shapes:
        x (N, C, H, W), w (O, C, kH, kW), b (O,) or None -> out (N, O, H', W')
        H' = 1 + (H + 2*pad_h - kH) // stride_h, and the same for W'.
    """
    sh, sw = _pair(stride)
    ph, pw = _pair(padding)
    N, C, H, W = x.shape
    O, _, kH, kW = w.shape
    xpad = np.pad(x, ((0, 0), (0, 0), (ph, ph), (pw, pw)))  # (N, C, H + 2ph, W + 2pw)
    H_out = 1 + (H + 2 * ph - kH) // sh
    W_out = 1 + (W + 2 * pw - kW) // sw
    out = np.zeros((N, O, H_out, W_out), dtype=x.dtype)
    for n in range(N):
        for o in range(O):
            for i in range(H_out):
                for j in range(W_out):
                    # The window of the padded input that this output pixel sees.
                    window = xpad[n, :, i * sh:i * sh + kH, j * sw:j * sw + kW]  # (C, kH, kW)
                    out[n, o, i, j] = np.sum(window * w[o])
            if b is not None:
                out[n, o] += b[o]
    return out


def conv_transpose2d_naive(x, w, b, stride, padding):
    """Transposed convolution as torch's ConvTranspose2d computes it (output_padding 0).

    Each input pixel scatters a copy of the kernel, scaled by its value, into the output; the
    `padding` rows and columns are then cut from every border.

        full[n, o, i*sh + p, j*sw + q] += x[n, c, i, j] * w[c, o, p, q]
        out = full[:, :, pad_h : pad_h + H', pad_w : pad_w + W'] + b

    Shapes:
        x (N, C_in, H, W), w (C_in, C_out, kH, kW), b (C_out,) or None -> out (N, C_out, H', W')
        H' = (H - 1) * stride_h - 2*pad_h + kH, and the same for W'.
    """
    sh, sw = _pair(stride)
    ph, pw = _pair(padding)
    N, C_in, H, W = x.shape
    _, C_out, kH, kW = w.shape
    H_out = (H - 1) * sh - 2 * ph + kH
    W_out = (W - 1) * sw - 2 * pw + kW
    full = np.zeros((N, C_out, (H - 1) * sh + kH, (W - 1) * sw + kW), dtype=x.dtype)
    for n in range(N):
        for c in range(C_in):
            for i in range(H):
                for j in range(W):
                    # Input pixel (i, j) of channel c adds its scaled kernel at (i*sh, j*sw).
                    full[n, :, i * sh:i * sh + kH, j * sw:j * sw + kW] += x[n, c, i, j] * w[c]
    out = full[:, :, ph:ph + H_out, pw:pw + W_out].copy()  # (N, C_out, H', W')
    if b is not None:
        out += b.reshape(1, C_out, 1, 1)
    return out
