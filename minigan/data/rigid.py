"""Rigid decoding: every bone of a skeleton sequence set back to one fixed length (not in the paper).

A generated pseudo-image decodes to joints whose bones stretch and shrink over time. `rigid` keeps each
bone's direction and replaces its length by a given one (the training data's mean, from
`mean_bone_lengths`), walking the kinematic tree from the root (joint 0, the base of the spine) so that
a moved parent carries its children along:

    child' = parent' + L_bone * (child - parent) / |child - parent|

It is post-processing of decoded output: metrics of the raw decoding never go through it.
"""
import numpy as np

from minigan.skeleton import BONES, NUM_JOINTS, PARENTS, bone_lengths

ROOT = 0  # the base of the spine: the one joint without a parent


def _parents_first():
    """The 24 non-root joints ordered by their depth in the tree (so every parent comes before its child)."""
    depth = np.zeros(NUM_JOINTS, dtype=np.int64)  # (25,)
    for j in range(NUM_JOINTS):
        k = j
        while PARENTS[k] >= 0:
            depth[j] += 1
            k = PARENTS[k]
    order = np.argsort(depth, kind="stable")  # (25,), the root first
    assert order[0] == ROOT and PARENTS[ROOT] == -1
    return order[1:]  # (24,)


CHILDREN_ORDER = _parents_first()  # (24,) joints, parents before children
BONE_OF = np.full(NUM_JOINTS, -1, dtype=np.int64)  # (25,): the index into BONES of each joint's bone
BONE_OF[BONES[:, 0]] = np.arange(len(BONES))


def _check(seqs, lengths, func):
    seqs = np.asarray(seqs)
    if seqs.ndim != 4 or seqs.shape[-2:] != (NUM_JOINTS, 3):
        raise ValueError(f"{func}: expected sequences of shape (N, T, {NUM_JOINTS}, 3), got {seqs.shape}")
    if lengths is None:
        return seqs, None
    lengths = np.asarray(lengths, dtype=np.float64)
    if lengths.shape != (len(BONES),) or not np.all(np.isfinite(lengths)) or np.any(lengths < 0):
        raise ValueError(f"{func}: bone lengths must be {len(BONES)} finite values >= 0, "
                         f"got shape {lengths.shape}")
    return seqs, lengths


def mean_bone_lengths(seqs):
    """The mean length of each bone of `minigan.skeleton.BONES` over all samples and frames.

    Shapes: `(N, T, 25, 3)` metres -> `(24,)` float64 metres.
    """
    seqs, _ = _check(seqs, None, "mean_bone_lengths")
    if seqs.shape[0] * seqs.shape[1] == 0:
        raise ValueError(f"mean_bone_lengths: no frames to average, got shape {seqs.shape}")
    lengths = bone_lengths(seqs.astype(np.float64, copy=False))  # (N, T, 24)
    return lengths.reshape(-1, len(BONES)).mean(axis=0)  # (24,)


def rigid(seqs, bone_lengths):
    """Each bone set to `bone_lengths[bone]` along its raw direction, parents first; the root stays.

    Shapes: seqs `(N, T, 25, 3)`, bone_lengths `(24,)` -> `(N, T, 25, 3)`, the dtype of `seqs`
    (float32 for integer input). Vectorised over samples and frames; one step per bone.
    """
    seqs, lengths = _check(seqs, bone_lengths, "rigid")
    dtype = seqs.dtype if np.issubdtype(seqs.dtype, np.floating) else np.float32
    raw = seqs.astype(np.float64, copy=False)  # (N, T, 25, 3), float64 so rounding stays below 1e-12
    out = raw.copy()  # (N, T, 25, 3); the root keeps its position
    for child in CHILDREN_ORDER:
        parent = PARENTS[child]
        offset = raw[:, :, child] - raw[:, :, parent]  # (N, T, 3)
        norm = np.linalg.norm(offset, axis=-1, keepdims=True)  # (N, T, 1)
        # A zero-length raw bone has no direction: it keeps its raw (zero) offset, i.e. scale 1.
        scale = np.divide(lengths[BONE_OF[child]], norm, out=np.ones_like(norm), where=norm > 0)  # (N, T, 1)
        out[:, :, child] = out[:, :, parent] + offset * scale  # (N, T, 3)
    return out.astype(dtype, copy=False)


def rigid_naive(seqs, bone_lengths):
    """`rigid` written out frame by frame and bone by bone: the reference the tests compare it with."""
    seqs, lengths = _check(seqs, bone_lengths, "rigid_naive")
    dtype = seqs.dtype if np.issubdtype(seqs.dtype, np.floating) else np.float32
    raw = seqs.astype(np.float64)
    out = raw.copy()
    for n in range(raw.shape[0]):
        for t in range(raw.shape[1]):
            for child in CHILDREN_ORDER:
                parent = PARENTS[child]
                offset = raw[n, t, child] - raw[n, t, parent]  # (3,)
                norm = np.sqrt(np.sum(offset**2))
                if norm > 0:
                    offset = offset / norm * lengths[BONE_OF[child]]
                # else: no direction to keep, so the raw (zero) offset stays.
                out[n, t, child] = out[n, t, parent] + offset
    return out.astype(dtype)
