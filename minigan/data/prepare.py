"""Build a `PseudoImageDataset` from any source (paper section 3.3).

Every source gives a list of `(T, 25, 3)` sequences in metres and their NTU action numbers; from
there the steps are shared: classes = the actions present, a seeded stratified train/test split,
optional centring, a scaler fitted on the training split only, and TSSI encoding of every sample.
"""
import time

import numpy as np
from tqdm import tqdm

from minigan.data import ntu, preprocessed, synthetic, tssi
from minigan.data.dataset import PseudoImageDataset
from minigan.skeleton import ACTION_NAMES, action_name

CHUNK = 256  # sequences encoded per step: a progress bar that moves, and bounded memory


def stratified_split(labels, test_fraction=0.2, rng=None):
    """`(N,)` bool, True for training samples: each class keeps `round(n_c * test_fraction)` for test.

    A class with at least two samples always keeps one for training and, when `test_fraction > 0`,
    gives at least one to the test split.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    if not 0.0 <= test_fraction < 1.0:
        raise ValueError(f"test_fraction must be in [0, 1), got {test_fraction}")
    labels = np.asarray(labels)
    is_train = np.ones(len(labels), dtype=bool)
    for c in np.unique(labels):  # a loop over classes, not samples
        idx = rng.permutation(np.flatnonzero(labels == c))
        n_test = int(round(len(idx) * test_fraction))
        if test_fraction > 0 and len(idx) >= 2:
            n_test = min(max(n_test, 1), len(idx) - 1)
        is_train[idx[:n_test]] = False
    return is_train


def prepare_sequences(sequences, actions, source, seed=0, test_fraction=0.2, order="tssi", centre=True,
                      progress=True, extra_meta=None, names=None):
    """Sequences `(T_i, 25, 3)` with NTU action numbers `(N,)` -> a `PseudoImageDataset` grouped by class."""
    start = time.perf_counter()
    tssi.resolve_order(order)  # fail early on a bad order name
    actions = np.asarray(actions, dtype=np.int64)
    if len(sequences) == 0:
        raise ValueError(f"prepare ({source}): no sequences to prepare")
    if len(sequences) != len(actions):
        raise ValueError(f"prepare ({source}): {len(sequences)} sequences but {len(actions)} action numbers")
    present = np.unique(actions)  # (C,) sorted: class index = position in this list
    labels = np.searchsorted(present, actions).astype(np.int64)  # (N,)
    is_train = stratified_split(labels, test_fraction, np.random.default_rng(seed))

    # Resample first: every later step then works on one (N, 100, 25, 3) array.
    seqs = np.empty((len(sequences), tssi.FRAMES, 25, 3), dtype=np.float32)
    bar = tqdm(total=2 * len(sequences), desc=f"preparing {source}", unit="seq", disable=not progress)
    for s in range(0, len(sequences), CHUNK):
        chunk = tssi.resample_many(sequences[s:s + CHUNK])  # (n, 100, 25, 3)
        # Centred chunk by chunk (each sequence on its own first frame): no full-size temporary.
        seqs[s:s + CHUNK] = tssi.centre(chunk) if centre else chunk
        bar.update(len(chunk))
    _check_finite(seqs, source, "sequence")
    images = np.empty((len(seqs), tssi.SIZE, tssi.SIZE, 3), dtype=np.float32)  # (N, 64, 64, 3) metres
    for s in range(0, len(seqs), CHUNK):
        images[s:s + CHUNK] = tssi.pseudo_images(seqs[s:s + CHUNK], order)
        bar.update(len(seqs[s:s + CHUNK]))
    # Fitted on the training images themselves (after resizing), so they span exactly [-1, 1];
    # the test split never informs the scaling.
    scaler = tssi.Scaler().fit(images[is_train])
    span = scaler.data_max - scaler.data_min  # (3,)
    if not (np.all(np.isfinite(span)) and np.all(np.isfinite(scaler.data_min))):
        raise ValueError(f"prepare ({source}): the scaler's range {scaler.to_dict()} is not finite")
    images = tssi.scale_images(images, scaler)  # (N, 3, 64, 64)
    _check_finite(images, source, "pseudo-image")  # a cache is never written with a NaN in it
    bar.close()

    meta = {
        "source": source, "seed": int(seed), "test_fraction": float(test_fraction),
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "seconds": round(time.perf_counter() - start, 3),
        **(extra_meta or {}),
    }
    ds = PseudoImageDataset(
        images=images, labels=labels, actions=present, class_names=[action_name(a) for a in present],
        is_train=is_train, scaler=scaler, order=tssi.order_name(order), centre=bool(centre), meta=meta,
        names=list(names or []),
    ).sorted_by_class()
    ds.meta["counts"] = ds.counts().tolist()
    return ds


def _check_actions(actions, path):
    unknown = sorted(set(actions.tolist()) - set(ACTION_NAMES))
    if unknown:
        raise ValueError(f"{path}: action number(s) {unknown[:5]} are not among the 60 actions of NTU-60")


def _check_finite(array, source, what):
    """A ValueError naming the first sample of `(N, ...)` `array` with a NaN or infinite value."""
    bad = ~np.isfinite(array).reshape(len(array), -1).all(axis=1)  # (N,)
    if bad.any():
        raise ValueError(f"prepare ({source}): {int(bad.sum())} {what}(s) with NaN or infinite values, "
                         f"the first is sample {int(np.flatnonzero(bad)[0])}")


def prepare_synthetic(n_per_class=200, seed=0, test_fraction=0.2, order="tssi", centre=True, progress=True,
                      actions=None, noise=1.0):
    """The embedded synthetic motions (`minigan.data.synthetic`), `n_per_class` of each action;
    `noise` scales their Kinect noise (`synthetic.generate_dataset`)."""
    if n_per_class < 1:
        raise ValueError(f"prepare_synthetic: n_per_class must be at least 1, got {n_per_class}")
    sequences, acts, names = synthetic.generate_dataset(n_per_class, actions=actions, seed=seed,
                                                        progress=progress, names=True, noise=noise)
    meta = {"n_per_class": int(n_per_class), **({"noise": float(noise)} if noise != 1 else {})}
    return prepare_sequences(sequences, acts, "synthetic", seed, test_fraction, order, centre, progress,
                             meta, names)


def prepare_ntu(directory, missing_list=None, seed=0, test_fraction=0.2, order="tssi", centre=True,
                progress=True, actions=None, strict=False):
    """A folder of raw NTU `.skeleton` files; the load report is kept in `meta["skipped"]`."""
    sequences, acts, names, report = ntu.load_directory(directory, missing_list=missing_list, strict=strict,
                                                        progress=progress, actions=actions)
    skipped = [[str(n), str(r)] for n, r in report.skipped]
    known = [a in ACTION_NAMES for a in acts.tolist()]  # NTU-120's A061-A120 have no class here
    skipped += [[n, f"action {a} is not one of the 60 actions of NTU-60"]
                for n, a, ok in zip(names, acts.tolist(), known) if not ok]
    sequences, acts = [s for s, ok in zip(sequences, known) if ok], acts[np.asarray(known, dtype=bool)]
    if not sequences:
        raise ValueError(f"prepare_ntu: no usable sequence in {directory} ({len(skipped)} file(s) skipped)")
    return prepare_sequences(sequences, acts, "ntu", seed, test_fraction, order, centre, progress,
                             {"input": str(directory), "read": int(report.read), "skipped": skipped}, names)


def prepare_ctrgcn(path, seed=0, test_fraction=0.2, order="tssi", centre=True, progress=True):
    """A CTR-GCN `NTU60_*.npz`: its own train and test splits are merged, then split again by `seed`."""
    bad_train, bad_test = [], []  # samples with non-finite or far-off values: skipped and reported
    train, train_acts = preprocessed.load_ctrgcn_npz(path, "train", skipped=bad_train)
    test, test_acts = preprocessed.load_ctrgcn_npz(path, "test", skipped=bad_test)
    acts = np.concatenate([train_acts, test_acts])
    _check_actions(acts, path)
    skipped = [[f"x_{split} sample {i}", reason] for split, bad in (("train", bad_train), ("test", bad_test))
               for i, reason in bad]
    if not len(acts):
        raise ValueError(f"prepare_ctrgcn: no usable sample in {path} ({len(skipped)} skipped)")
    return prepare_sequences(list(train) + list(test), acts, "ctrgcn", seed, test_fraction, order, centre,
                             progress, {"input": str(path), "read": len(acts), "skipped": skipped})


def prepare_stgcn(data_path, label_path, seed=0, test_fraction=0.2, order="tssi", centre=True, progress=True):
    """An st-gcn / 2s-AGCN `*_data_joint.npy` with its label pickle."""
    bad = []  # (name, reason) of samples with non-finite or far-off values: skipped and reported
    sequences, acts, _ = preprocessed.load_stgcn_npy(data_path, label_path, skipped=bad)
    _check_actions(acts, label_path)
    skipped = [[str(n), str(r)] for n, r in bad]
    if not sequences:
        raise ValueError(f"prepare_stgcn: no usable sample in {data_path} ({len(skipped)} skipped)")
    return prepare_sequences(sequences, acts, "stgcn", seed, test_fraction, order, centre, progress,
                             {"input": str(data_path), "labels": str(label_path), "read": len(acts),
                              "skipped": skipped})
