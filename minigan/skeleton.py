"""The NTU RGB+D skeleton: 25 joints, 24 bones, the TSSI depth-first traversal, and the 60 action names.

Joint numbers in the dataset's documentation are 1-based; every array here is 0-based
(joint j of the documentation is index j - 1).
"""
import numpy as np

NUM_JOINTS = 25

JOINT_NAMES = (
    "base of spine", "middle of spine", "neck", "head",
    "left shoulder", "left elbow", "left wrist", "left hand",
    "right shoulder", "right elbow", "right wrist", "right hand",
    "left hip", "left knee", "left ankle", "left foot",
    "right hip", "right knee", "right ankle", "right foot",
    "spine", "tip of left hand", "left thumb", "tip of right hand", "right thumb",
)

# (child, parent), 1-based, in the order the TSSI traversal walks them.
_BONES_1BASED = (
    (2, 1), (21, 2), (3, 21), (4, 3), (5, 21), (6, 5), (7, 6), (8, 7), (22, 8), (23, 22),
    (9, 21), (10, 9), (11, 10), (12, 11), (24, 12), (25, 24), (13, 1), (14, 13), (15, 14),
    (16, 15), (17, 1), (18, 17), (19, 18), (20, 19),
)
BONES = np.array(_BONES_1BASED, dtype=np.int64) - 1  # (24, 2): child, parent, 0-based

# PARENTS[j]: the parent joint of j (0-based); the base of the spine is the root (-1).
PARENTS = np.full(NUM_JOINTS, -1, dtype=np.int64)
PARENTS[BONES[:, 0]] = BONES[:, 1]

_TSSI_1BASED = (
    2, 21, 3, 4, 3, 21, 5, 6, 7, 8, 22, 23, 22, 8, 7, 6, 5, 21, 9, 10, 11, 12, 24, 25, 24, 12,
    11, 10, 9, 21, 2, 1, 13, 14, 15, 16, 15, 14, 13, 1, 17, 18, 19, 20, 19, 18, 17, 1, 2,
)
# The 49 columns of a TSSI image: each bone walked down and back up (2 * 24 + 1 = 49).
TSSI_ORDER = np.array(_TSSI_1BASED, dtype=np.int64) - 1
# The paper's section 4.4 ablation: joints 1..25 in the dataset's order, no traversal.
PLAIN_ORDER = np.arange(NUM_JOINTS, dtype=np.int64)

ACTION_NAMES = {
    1: "drink water", 2: "eat meal/snack", 3: "brushing teeth", 4: "brushing hair", 5: "drop",
    6: "pickup", 7: "throw", 8: "sitting down", 9: "standing up (from sitting position)",
    10: "clapping", 11: "reading", 12: "writing", 13: "tear up paper", 14: "wear jacket",
    15: "take off jacket", 16: "wear a shoe", 17: "take off a shoe", 18: "wear on glasses",
    19: "take off glasses", 20: "put on a hat/cap", 21: "take off a hat/cap", 22: "cheer up",
    23: "hand waving", 24: "kicking something", 25: "reach into pocket",
    26: "hopping (one foot jumping)", 27: "jump up", 28: "make a phone call/answer phone",
    29: "playing with phone/tablet", 30: "typing on a keyboard",
    31: "pointing to something with finger", 32: "taking a selfie", 33: "check time (from watch)",
    34: "rub two hands together", 35: "nod head/bow", 36: "shake head", 37: "wipe face",
    38: "salute", 39: "put the palms together", 40: "cross hands in front (say stop)",
    41: "sneeze/cough", 42: "staggering", 43: "falling", 44: "touch head (headache)",
    45: "touch chest (stomachache/heart pain)", 46: "touch back (backache)",
    47: "touch neck (neckache)", 48: "nausea or vomiting condition",
    49: "use a fan (with hand or paper)/feeling warm", 50: "punching/slapping other person",
    51: "kicking other person", 52: "pushing other person", 53: "pat on back of other person",
    54: "point finger at the other person", 55: "hugging other person",
    56: "giving something to other person", 57: "touch other person's pocket",
    58: "handshaking", 59: "walking towards each other", 60: "walking apart from each other",
}


def action_name(action):
    """The NTU name of action number `action` (1-based, A001 = 1)."""
    try:
        return ACTION_NAMES[int(action)]
    except KeyError:
        raise ValueError(f"unknown NTU-60 action number {action}: expected 1..60") from None


_BONE_ROWS = 1 << 14  # skeletons (frames) per step of `bone_lengths`: ~10 MB of float64 temporaries


def xyz_norm(d, out=None):
    """Lengths of 3-vectors: `(..., 3)` -> `(..., )`, the same numbers as `np.linalg.norm(d, axis=-1)`.

    Summed in the norm's order (x^2 + y^2, then + z^2) with two adds: numpy's reduction over an axis
    of 3 values runs its loop 3 values at a time (measured 30x slower on an evaluation's 6 M bones).
    """
    return np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] + d[..., 2] * d[..., 2], out=out)


def bone_lengths(seq):
    """Lengths of the 24 bones: `(..., 25, 3)` -> `(..., 24)`, in the units of `seq`.

    The same numbers as `np.linalg.norm(child - parent, axis=-1)` (`xyz_norm`), a block of frames at
    a time: the evaluation's 2500 x 100 skeletons would otherwise make several image-sized temporaries.
    """
    seq = np.asarray(seq)
    if seq.shape[-2:] != (NUM_JOINTS, 3):
        raise ValueError(f"bone_lengths: expected skeletons of shape (..., {NUM_JOINTS}, 3), got {seq.shape}")
    flat = seq.reshape(-1, NUM_JOINTS, 3)  # (M, 25, 3)
    # Bone-major in memory, as the norm of the gathered joints always left it: a statistic over time
    # (`lengths.std(axis=1)`) then sums each bone's frames contiguously, pairwise, and gives the
    # numbers it always gave, to the last bit.
    out = np.empty((len(BONES), len(flat)), dtype=np.result_type(seq.dtype, np.float32))  # (24, M)
    for i in range(0, len(flat), _BONE_ROWS):
        block = flat[i:i + _BONE_ROWS]
        d = block[:, BONES[:, 0]] - block[:, BONES[:, 1]]  # (m, 24, 3) child - parent
        out[:, i:i + _BONE_ROWS] = xyz_norm(d).T  # (24, m)
    return out.T.reshape(seq.shape[:-2] + (len(BONES),))  # (..., 24), a view
