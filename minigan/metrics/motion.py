"""Physical plausibility of skeleton sequences: do bones keep their length, do joints move at human speeds?

A real skeleton's bones are rigid: over a sequence, each bone's length changes only by the sensor's
noise (Kinect: about 1 cm). A generator that learns pixels, not bodies, can make limbs stretch. And
joints of a real person rarely move faster than a few metres per second; jitter shows up as high
speeds. Both are computed on decoded sequences, for generated and real data alike, so the same
decoding error enters both numbers.
"""
import numpy as np

from minigan.skeleton import bone_lengths, xyz_norm

FPS = 30  # NTU RGB+D's Kinect v2 frame rate


def _check_sequences(fname, seqs):
    seqs = np.asarray(seqs, dtype=np.float64)
    if seqs.ndim != 4 or seqs.shape[2:] != (25, 3) or seqs.shape[1] < 2:
        raise ValueError(f"{fname}: expected sequences of shape (N, T, 25, 3) with T >= 2, got {seqs.shape}")
    return seqs


def bone_length_consistency(seqs):
    """How much each bone's length varies over time, averaged over bones and sequences.

    Shapes:
        seqs: (N, T, 25, 3) in metres -> dict with
        `std_cm`: mean over sequences and bones of the std over time of the bone's length, in cm;
        `cv`: the same std divided by the bone's mean length (coefficient of variation, unitless);
        `mean_length_cm`: (24,) list, mean length of each bone (order of `minigan.skeleton.BONES`).
    """
    seqs = _check_sequences("bone_length_consistency", seqs)
    lengths = bone_lengths(seqs)  # (N, T, 24) metres
    std = lengths.std(axis=1)  # (N, 24) over time
    mean = lengths.mean(axis=1)  # (N, 24)
    # A bone of (near) zero length has no meaningful relative variation: leave it out of the CV.
    cv = np.where(mean > 1e-6, std / np.maximum(mean, 1e-6), np.nan)  # (N, 24)
    return {
        "std_cm": float(100.0 * std.mean()),
        "cv": float(np.nanmean(cv)) if np.isfinite(cv).any() else float("nan"),
        "mean_length_cm": (100.0 * mean.mean(axis=0)).tolist(),
    }


_SPEED_SEQUENCES = 64  # sequences per step of `joint_speeds`: ~10 MB of temporaries, not image-sized ones


def joint_speeds(seqs, fps=FPS):
    """Speed of every joint between consecutive frames, in m/s. Shapes: (N, T, 25, 3) -> (N, T-1, 25).

    `norm(diff(seqs, axis=1), axis=-1) * fps` (`minigan.skeleton.xyz_norm`), a block of sequences at
    a time, so that no temporary is the size of all the sequences.
    """
    seqs = _check_sequences("joint_speeds", seqs)
    N, T = seqs.shape[:2]
    v = np.empty((N, T - 1, 25), dtype=seqs.dtype)  # (N, T-1, 25)
    for i in range(0, N, _SPEED_SEQUENCES):
        d = seqs[i:i + _SPEED_SEQUENCES, 1:] - seqs[i:i + _SPEED_SEQUENCES, :-1]  # (n, T-1, 25, 3)
        block = v[i:i + _SPEED_SEQUENCES]
        xyz_norm(d, out=block)
        block *= fps
    return v


def joint_speed_stats(seqs, fps=FPS):
    """Mean and 95th percentile of joint speeds, m/s, with frames taken `1 / fps` apart.

    Prepared sequences are resampled to 100 frames, so the speeds are per 100-frame step at `fps`:
    comparable between generated and real data, not the original recording's speeds.

    Shapes:
        seqs: (N, T, 25, 3) in metres -> dict with `mean_mps`, `p95_mps`
    """
    v = joint_speeds(seqs, fps)
    return {"mean_mps": float(v.mean()), "p95_mps": float(np.percentile(v, 95))}


def motion_quality(seqs, fps=FPS):
    """Bone-length consistency and joint speed statistics in one dict."""
    seqs = _check_sequences("motion_quality", seqs)  # one float64 copy for both, not one each
    bones = bone_length_consistency(seqs)
    return {"bone_std_cm": bones["std_cm"], "bone_cv": bones["cv"], **joint_speed_stats(seqs, fps)}
