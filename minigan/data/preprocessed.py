"""The two common preprocessed NTU layouts, read into minigan's `(T, 25, 3)` sequences.

- CTR-GCN `NTU60_CS.npz`: `x_train`/`x_test` float32 `(N, 300, 150)`, each frame two bodies x 25
  joints x xyz, zero-padded in time and for a missing second body; one-hot `y_train`/`y_test` `(N, 60)`.
- st-gcn / 2s-AGCN `*_data_joint.npy` float32 `(N, 3, 300, 25, 2)` (xyz, time, joint, body) with a
  pickle of `(sample_names, labels)`, labels 0-based.

Both give back, per sample, one body with its all-zero (padding) frames removed, and 1-based action
numbers as in the raw files (`A023` is 23).
"""
import os
import pickle

import numpy as np

from minigan.skeleton import NUM_JOINTS

_CHUNK = 512  # samples converted at once: bounds the temporary copies of a memory-mapped array


def _main_bodies(bodies, path, offset):
    """One trimmed sequence per sample from `(n, M, T, 25, 3)`.

    Body 0 unless it is all zero; then the body that varies most over its non-zero frames.
    Frames where every joint of the chosen body is exactly 0 are padding and are dropped.
    """
    present = np.any(bodies != 0, axis=(3, 4))  # (n, M, T): frame t of body m is not padding
    out = []
    for i in range(bodies.shape[0]):  # variable lengths: one array per sample
        m = 0
        if not present[i, 0].any():
            motion = [float(np.var(bodies[i, k][present[i, k]], axis=0).sum()) if present[i, k].any()
                      else -1.0 for k in range(bodies.shape[1])]  # (M,)
            m = int(np.argmax(motion))
            if motion[m] < 0:
                raise ValueError(f"{path}: sample {offset + i} is all zero (no body in any frame)")
        out.append(np.array(bodies[i, m][present[i, m]], dtype=np.float32))  # (T_i, 25, 3)
    return out


def _layout_error(path, layout, got):
    return ValueError(f"{path}: expected {layout}, got {got}")


def load_ctrgcn_npz(path, split="train"):
    """Sequences and 1-based actions of the CTR-GCN layout (`x_{split}` (N, T, 150), one-hot `y_{split}`).

    Shapes:
        x_{split} (N, T, 150) = (N, T, 2 bodies, 25, 3), y_{split} (N, C) -> N arrays (T_i, 25, 3), (N,)
    """
    layout = f"the CTR-GCN layout: x_{split} float (N, 300, 150) and one-hot y_{split} (N, 60)"
    with np.load(path, allow_pickle=False) as npz:
        keys = sorted(npz.files)
        if f"x_{split}" not in keys or f"y_{split}" not in keys:
            raise _layout_error(path, layout, f"keys {keys}")
        x, y = npz[f"x_{split}"], npz[f"y_{split}"]
    if x.ndim != 3 or x.shape[2] != 2 * NUM_JOINTS * 3:
        raise _layout_error(path, layout, f"x_{split} of shape {x.shape}")
    if y.ndim != 2 or y.shape[0] != x.shape[0]:
        raise _layout_error(path, layout, f"y_{split} of shape {y.shape} for x_{split} {x.shape}")
    hot = y > 0  # (N, C)
    if not np.all(hot.sum(axis=1) == 1):
        bad = int(np.flatnonzero(hot.sum(axis=1) != 1)[0])
        raise _layout_error(path, layout, f"y_{split} row {bad} that is not one-hot: {y[bad].tolist()}")
    actions = np.argmax(y, axis=1).astype(np.int64) + 1  # (N,), 1-based
    n, t = x.shape[:2]
    sequences = []
    for s in range(0, n, _CHUNK):
        chunk = x[s:s + _CHUNK].reshape(-1, t, 2, NUM_JOINTS, 3)  # (n, T, M, 25, 3)
        sequences += _main_bodies(chunk.transpose(0, 2, 1, 3, 4), path, s)  # (n, M, T, 25, 3)
    return sequences, actions


def _read_labels(label_path):
    with open(label_path, "rb") as f:
        try:
            return pickle.load(f)
        except UnicodeDecodeError:  # pickles written by Python 2 versions of these pipelines
            f.seek(0)
            return pickle.load(f, encoding="latin1")


def load_stgcn_npy(data_path, label_path, mmap=True):
    """Sequences, 1-based actions and sample names of the st-gcn layout (`(N, 3, T, 25, M)` + label pickle).

    The label file is a pickle (only open trusted files); names lose a `.skeleton` suffix. With
    `mmap` the data is memory-mapped and converted in chunks, so the whole array never sits in memory.

    Shapes:
        data (N, 3, T, 25, M), labels (N,) 0-based -> N arrays (T_i, 25, 3), (N,) 1-based, N names
    """
    layout = "the st-gcn layout: data float (N, 3, 300, 25, 2) and a pickle of (sample_names, labels)"
    data = np.load(data_path, mmap_mode="r" if mmap else None, allow_pickle=False)
    if data.ndim != 5 or data.shape[1] != 3 or data.shape[3] != NUM_JOINTS:
        raise _layout_error(data_path, layout, f"data of shape {data.shape}")
    content = _read_labels(label_path)
    if not (isinstance(content, (tuple, list)) and len(content) == 2):
        raise _layout_error(label_path, layout, f"a pickle of {type(content).__name__}")
    names, labels = list(content[0]), np.asarray(content[1])
    if labels.ndim != 1 or len(names) != data.shape[0] or len(labels) != data.shape[0]:
        raise _layout_error(label_path, layout, f"{len(names)} names and labels of shape {labels.shape} "
                                                f"for data of shape {data.shape}")
    if not np.issubdtype(labels.dtype, np.integer) or (labels.size and labels.min() < 0):
        raise _layout_error(label_path, layout, f"labels of dtype {labels.dtype} (expected 0-based integers)")
    names = [os.path.basename(str(n)).removesuffix(".skeleton") for n in names]
    sequences = []
    for s in range(0, data.shape[0], _CHUNK):
        chunk = np.asarray(data[s:s + _CHUNK])  # (n, 3, T, 25, M), read from disk here
        sequences += _main_bodies(chunk.transpose(0, 4, 2, 3, 1), data_path, s)  # (n, M, T, 25, 3)
    return sequences, labels.astype(np.int64) + 1, names
