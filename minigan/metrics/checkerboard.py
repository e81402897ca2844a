"""How much of an image is a period-2 pattern: the artefact of transposed convolutions (paper section 4.3).

A stride-2 transposed convolution with a 4 x 4 kernel adds its kernel's taps to the output unevenly:
even and odd rows (and columns) receive different sums, and the image alternates from one pixel to
the next (Odena et al. 2016, "Deconvolution and checkerboard artifacts"). In the 2-D DFT of an
`H x W` image, a pattern that alternates along the height sits at the row frequency `u = H / 2`
(period exactly 2 pixels), whatever it does along the width; one that alternates along the width
sits at `v = W / 2`. So the measure is

    share = sum_{(u, v) in P} |X[u, v]|^2 / sum_{all (u, v)} |X[u, v]|^2,
    P = {(u, v): u in U_H or v in U_W},   X = DFT2(x - mean(x)),

with energies summed over the channels of one image (a colour checkerboard counts once). The
Nyquist sets are `U_H = {H / 2}` for an even `H`; an odd `H` has no bin at period 2, and a pure
alternation `(-1)^h` spreads its energy around the half-sampling frequency, most of it in the two
nearest bins, so `U_H = {(H - 1) / 2, (H + 1) / 2}` (they hold 8 / pi^2 ~ 81% of that energy when H
is large). Removing each channel's mean empties the DC bin, so a constant image has no energy at
all: its share is defined as 0. A smooth image keeps its energy at low frequencies (share ~0); a
pure checkerboard has all of it in P (share 1). Real TSSI pseudo-images are bilinear resizes of
smooth motions (the embedded synthetic data: ~1e-4; the untrained upsample generator ~3e-4); an
untrained ConvTranspose generator puts ~0.3 of its energy there.
"""
import numpy as np

_BLOCK_BYTES = 1 << 23  # complex spectra per block of images (8 MB)


def nyquist_bins(n):
    """The DFT bins of a length-`n` axis nearest period 2: `[n // 2]` (n even) or the two around n / 2."""
    if n < 2:
        raise ValueError(f"checkerboard_energy: an axis of length {n} has no period-2 frequency (need >= 2)")
    return [n // 2] if n % 2 == 0 else [(n - 1) // 2, (n + 1) // 2]


def checkerboard_energy(images):
    """The share of each image's spectral energy (mean removed) at the period-2 frequencies.

    Shapes:
        images: (N, C, H, W), H, W >= 2 -> (N,) float64 in [0, 1]; 0 for an image with no energy
    """
    x = np.asarray(images)  # cast to float64 a block at a time, below
    if x.ndim != 4:
        raise ValueError(f"checkerboard_energy: expected images of shape (N, C, H, W), got {x.shape}")
    N, C, H, W = x.shape
    rows, cols = nyquist_bins(H), nyquist_bins(W)
    mask = np.zeros((H, W), dtype=bool)
    mask[rows, :] = True  # alternates along the height, any frequency along the width
    mask[:, cols] = True  # alternates along the width
    total, at_period_2 = np.empty(N), np.empty(N)  # (N,) each
    # A block of images at a time: each image's share is its own, and the complex spectra of all
    # 2500 images of an evaluation (0.5 GB) would cost more in fresh memory than in the FFTs.
    step = max(1, _BLOCK_BYTES // (16 * C * H * W))
    for i in range(0, N, step):
        xb = np.asarray(x[i:i + step], dtype=np.float64)  # (n, C, H, W)
        xb = xb - xb.mean(axis=(2, 3), keepdims=True)  # the DC bin is now empty
        power = np.abs(np.fft.fft2(xb)) ** 2  # (n, C, H, W) over the last two axes
        power = power.sum(axis=1)  # (n, H, W): one spectrum per image, channels pooled
        total[i:i + step] = power.sum(axis=(1, 2))
        at_period_2[i:i + step] = power[:, mask].sum(axis=1)
    # Round-off leaves ~1e-30 of energy in a constant image; below this it counts as none.
    tiny = 1e-20 * H * W * C
    return np.where(total > tiny, at_period_2 / np.maximum(total, tiny), 0.0)
