"""How much each joint of the data trembles from one image row to the next, in metres per axis.

A learned joint noise (`minigan.models.joint_noise`) adds a fresh draw to every joint in every image
row; bounded by nothing, one joint's scale can run away (seen at 11 cm on a head whose data trembles
by a few millimetres). The bound it can take instead (`--g-noise-cap`) is a multiple of this measure:
the roughness of the data's own rows, as the standard deviation of the white noise that would make it.

Decoded one frame per image row (the rows the noise is drawn on), a joint's second difference

    r[h] = x[h] - (x[h - 1] + x[h + 1]) / 2          h = 1 .. H - 2

is about zero for a smooth motion; white noise of std s on every row makes it s * sqrt(1 + 1/4 + 1/4)
= s * sqrt(1.5). So tremble = std(r) / sqrt(1.5), over sequences and rows, per axis and joint: the
noise level at which a still joint would be as rough as the data's. It counts the sensor's noise and
the motion's own sharp turns alike, as the generator's images have to.
"""
import numpy as np

from minigan.data import tssi

_WHITE_GAIN = np.sqrt(1.5)  # the std of r for unit white noise on every row


def row_tremble(seqs):
    """The tremble of sequences decoded one frame per row: (N, H, 25, 3) metres -> (3, 25) metres.

    The std is taken in float64, one per axis and joint, over a (N, H-2, 25, 3) temporary of the
    sequences' size."""
    seqs = np.asarray(seqs)
    if seqs.ndim != 4 or seqs.shape[2:] != (25, 3) or seqs.shape[1] < 3:
        raise ValueError(f"row_tremble: expected sequences of shape (N, H, 25, 3) with H >= 3, "
                         f"got {seqs.shape}")
    r = seqs[:, 1:-1] - 0.5 * (seqs[:, :-2] + seqs[:, 2:])  # (N, H-2, 25, 3)
    std = r.reshape(-1, 25, 3).std(axis=0, dtype=np.float64)  # (25, 3)
    return (std / _WHITE_GAIN).T  # (3, 25), as the joint noise's scales


def image_tremble(images, scaler, order):
    """The tremble of pseudo-images `(N, 3, H, W)` in [-1, 1] with their scaler and joint order:
    (3, 25) metres, each row decoded as one frame (`tssi.decode` with frames=H)."""
    images = np.asarray(images)
    return row_tremble(tssi.decode(images, scaler, order, frames=images.shape[2]))  # (N, H, 25, 3) -> (3, 25)


def tremble_naive(seqs):
    """`row_tremble` with loops over joints and axes, in float64: the reference it is tested against."""
    seqs = np.asarray(seqs, dtype=np.float64)
    out = np.zeros((3, 25))
    for j in range(25):
        for c in range(3):
            x = seqs[:, :, j, c]  # (N, H) one coordinate of one joint
            r = [x[n, h] - (x[n, h - 1] + x[n, h + 1]) / 2
                 for n in range(len(x)) for h in range(1, x.shape[1] - 1)]
            out[c, j] = np.std(r) / np.sqrt(1.5)
    return out
