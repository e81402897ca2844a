"""The CTR-GCN `.npz` and st-gcn `.npy` + label pickle layouts, built small in tmp_path."""
import pickle

import numpy as np
import pytest

from minigan.data.preprocessed import load_ctrgcn_npz, load_stgcn_npy

T_PAD = 30  # the real files pad to 300 frames; the readers take any length


def make_samples(rng):
    """Four samples as (T_PAD, 2 bodies, 25, 3) arrays and the sequence each should come back as.

    0: one body, 12 frames; 1: two bodies, 20 frames; 2: body 0 all zero, body 1 moving, 9 frames;
    3: one body with a zero frame in the middle (an all-zero frame is padding wherever it is).
    """
    samples, expected = [], []
    for length, layout in ((12, "one"), (20, "two"), (9, "second only"), (15, "gap")):
        padded = np.zeros((T_PAD, 2, 25, 3), dtype=np.float32)
        motion = rng.normal(size=(length, 25, 3)).astype(np.float32)  # (length, 25, 3)
        if layout == "second only":
            padded[:length, 1] = motion
        else:
            padded[:length, 0] = motion
        if layout == "two":
            padded[:length, 1] = 0.01 * rng.normal(size=(length, 25, 3))
        keep = np.ones(length, dtype=bool)
        if layout == "gap":
            padded[4, 0] = 0.0
            keep[4] = False
        samples.append(padded)
        expected.append(motion[keep])
    return np.stack(samples), expected  # (4, T_PAD, 2, 25, 3)


ACTIONS = np.array([1, 23, 60, 7])  # 1-based


def check(sequences, expected):
    assert len(sequences) == len(expected)
    for got, want in zip(sequences, expected):
        assert got.dtype == np.float32
        np.testing.assert_array_equal(got, want)


def write_ctrgcn(tmp_path, samples, **extra):
    n = samples.shape[0]
    one_hot = np.zeros((n, 60), dtype=np.float32)
    one_hot[np.arange(n), ACTIONS - 1] = 1.0
    path = tmp_path / "NTU60_CS.npz"
    arrays = dict(x_train=samples.reshape(n, T_PAD, 150), y_train=one_hot,
                  x_test=samples[:2].reshape(2, T_PAD, 150), y_test=one_hot[:2])
    arrays.update(extra)
    np.savez(path, **arrays)
    return path


def test_ctrgcn_npz(tmp_path, rng):
    samples, expected = make_samples(rng)
    path = write_ctrgcn(tmp_path, samples)
    sequences, actions = load_ctrgcn_npz(path)
    check(sequences, expected)
    assert actions.tolist() == ACTIONS.tolist() and actions.dtype == np.int64
    sequences, actions = load_ctrgcn_npz(path, split="test")
    check(sequences, expected[:2])
    assert actions.tolist() == [1, 23]


def test_ctrgcn_npz_bad_layouts(tmp_path, rng):
    samples, _ = make_samples(rng)
    path = write_ctrgcn(tmp_path, samples)
    with pytest.raises(ValueError, match=r"NTU60_CS\.npz.*x_val.*keys"):
        load_ctrgcn_npz(path, split="val")
    np.savez(path, x_train=np.zeros((4, T_PAD, 75), np.float32), y_train=np.eye(60)[:4])
    with pytest.raises(ValueError, match=r"NTU60_CS\.npz.*\(N, 300, 150\).*\(4, 30, 75\)"):
        load_ctrgcn_npz(path)
    not_one_hot = np.eye(60)[:4]
    not_one_hot[2, 5] = 1.0
    path = write_ctrgcn(tmp_path, samples, y_train=not_one_hot)
    with pytest.raises(ValueError, match="row 2 that is not one-hot"):
        load_ctrgcn_npz(path)
    path = write_ctrgcn(tmp_path, samples, y_train=np.eye(60)[:3])
    with pytest.raises(ValueError, match=r"y_train of shape \(3, 60\)"):
        load_ctrgcn_npz(path)


def write_stgcn(tmp_path, samples, names, labels):
    data_path = tmp_path / "train_data_joint.npy"
    label_path = tmp_path / "train_label.pkl"
    np.save(data_path, np.ascontiguousarray(samples.transpose(0, 4, 1, 3, 2)))  # (N, 3, T, 25, M)
    with open(label_path, "wb") as f:
        pickle.dump((names, labels), f)
    return data_path, label_path


@pytest.mark.parametrize("mmap", [True, False])
def test_stgcn_npy(tmp_path, rng, mmap):
    samples, expected = make_samples(rng)
    names = ["S001C001P001R001A001.skeleton", "S001C001P001R001A023.skeleton",
             "S001C001P001R001A060.skeleton", "S001C001P001R001A007"]
    data_path, label_path = write_stgcn(tmp_path, samples, names, list(ACTIONS - 1))
    sequences, actions, got_names = load_stgcn_npy(data_path, label_path, mmap=mmap)
    check(sequences, expected)
    assert actions.tolist() == ACTIONS.tolist()
    assert got_names == [n.removesuffix(".skeleton") for n in names]
    assert not any(isinstance(s, np.memmap) for s in sequences)


def test_stgcn_bad_layouts(tmp_path, rng):
    samples, _ = make_samples(rng)
    names = [f"S001C001P001R001A00{k}" for k in range(1, 5)]
    data_path, label_path = write_stgcn(tmp_path, samples, names[:3], [0, 1, 2])
    with pytest.raises(ValueError, match=r"train_label\.pkl.*3 names"):
        load_stgcn_npy(data_path, label_path)
    data_path, label_path = write_stgcn(tmp_path, samples, names, [0, -1, 2, 3])
    with pytest.raises(ValueError, match="0-based"):
        load_stgcn_npy(data_path, label_path)
    np.save(data_path, np.zeros((4, T_PAD, 25, 3, 2), np.float32))
    with pytest.raises(ValueError, match=r"train_data_joint\.npy.*\(N, 3, 300, 25, 2\)"):
        load_stgcn_npy(data_path, label_path)
    data_path, label_path = write_stgcn(tmp_path, samples * 0, names, [0, 1, 2, 3])
    with pytest.raises(ValueError, match="sample 0 is all zero"):
        load_stgcn_npy(data_path, label_path)
