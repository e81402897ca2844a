"""A prepared dataset of TSSI pseudo-images, saved as one `.npz` file grouped by class.

The cache holds everything needed to train and to turn generated images back into skeletons: the
images, class labels and their NTU action numbers, the train/test split, the fitted scaler, the joint
order and whether sequences were centred.
"""
import dataclasses
import json
import pathlib

import numpy as np

from minigan.data import tssi
from minigan.data.codec import Codec, class_of_action
from minigan.files import read_npz, write_npz_atomic

FORMAT = "minigan-pseudo-image-dataset/1"


@dataclasses.dataclass
class PseudoImageDataset:
    """Pseudo-images with labels.

    Shapes: images `(N, 3, 64, 64)` float32 in [-1, 1]; labels `(N,)` int64 class index in 0..C-1;
    actions `(C,)` int64, the NTU action number of each class index; is_train `(N,)` bool;
    names: N sample names `SsssCcccPpppRrrrAaaa` (setup, camera, performer, replication, action),
    or empty when the source has none (caches written before names were kept).
    """

    images: np.ndarray
    labels: np.ndarray
    actions: np.ndarray
    class_names: list
    is_train: np.ndarray
    scaler: tssi.Scaler
    order: str = "tssi"
    centre: bool = True
    meta: dict = dataclasses.field(default_factory=dict)
    names: list = dataclasses.field(default_factory=list)

    def __post_init__(self):
        self.images = np.asarray(self.images, dtype=np.float32)
        self.labels = np.asarray(self.labels, dtype=np.int64)
        self.actions = np.asarray(self.actions, dtype=np.int64)
        self.is_train = np.asarray(self.is_train, dtype=bool)
        self.class_names = [str(n) for n in self.class_names]
        self.names = [str(n) for n in self.names]
        if self.images.ndim != 4 or self.images.shape[1] != 3:
            raise ValueError(f"PseudoImageDataset: images must be (N, 3, H, W), got {self.images.shape}")
        n = len(self.images)
        if self.labels.shape != (n,) or self.is_train.shape != (n,):
            raise ValueError(
                f"PseudoImageDataset: labels and is_train must be ({n},),"
                f" got {self.labels.shape} and {self.is_train.shape}"
            )
        if self.names and len(self.names) != n:
            raise ValueError(f"PseudoImageDataset: {len(self.names)} sample names for {n} images")
        if self.actions.ndim != 1 or len(self.class_names) != len(self.actions):
            raise ValueError(
                f"PseudoImageDataset: {len(self.actions)} actions but {len(self.class_names)} class names"
            )
        if n and (self.labels.min() < 0 or self.labels.max() >= len(self.actions)):
            raise ValueError(f"PseudoImageDataset: labels must lie in 0..{len(self.actions) - 1}")
        if self.order not in ("tssi", "plain"):
            raise ValueError(f"PseudoImageDataset: order must be 'tssi' or 'plain', got {self.order!r}")

    def __len__(self):
        return len(self.images)

    @property
    def num_classes(self):
        return len(self.actions)

    def counts(self):
        """Samples per class index: `(C,)` int64."""
        return np.bincount(self.labels, minlength=self.num_classes).astype(np.int64)

    def split(self, which):
        """The `"train"` or `"test"` part, as a dataset with the same classes, scaler and order."""
        if which not in ("train", "test"):
            raise ValueError(f"split: expected 'train' or 'test', got {which!r}")
        mask = self.is_train if which == "train" else ~self.is_train
        part = self.subset(np.flatnonzero(mask))
        part.meta = {**self.meta, "split": which}
        return part

    def subset(self, idx):
        """The samples at integer indices `idx` (any order, repeats allowed), every per-sample field alike."""
        idx = np.asarray(idx, dtype=np.int64)  # (n,)
        return dataclasses.replace(
            self, images=self.images[idx], labels=self.labels[idx], is_train=self.is_train[idx],
            names=[self.names[i] for i in idx] if self.names else [],
        )

    def by_class(self, c):
        """The images of class index `c`: `(n_c, 3, H, W)`."""
        if not 0 <= int(c) < self.num_classes:
            raise ValueError(f"by_class: class index must be in 0..{self.num_classes - 1}, got {c}")
        return self.images[self.labels == int(c)]

    def class_of_action(self, action):
        """The class index of NTU action number `action`."""
        return class_of_action(self.actions, self.class_names, action)

    def decode(self, images, rigid=False):
        """Pseudo-images `(N, 3, H, W)` in [-1, 1] -> skeletons `(N, 100, 25, 3)` in (centred) metres.

        `rigid=True` sets every bone to the training split's mean length (`Codec.decode`); those
        lengths are computed on each call, from up to `codec.MAX_LENGTH_SAMPLES` images.
        """
        if rigid:
            return Codec.of(self).decode(images, rigid=True)
        return tssi.decode(images, self.scaler, self.order)

    def sorted_by_class(self):
        """The same samples grouped by class index (a stable sort, so order within a class is kept)."""
        return self.subset(np.argsort(self.labels, kind="stable"))

    def save(self, path):
        """Write the dataset to `path` (`.npz`), grouped by class, atomically.

        The file is written to a temporary name in the same folder and then renamed, so a reader never
        sees a half-written cache and an interrupted run leaves the previous one intact.
        """
        path = pathlib.Path(path)
        check_finite(self.images, self.scaler, f"PseudoImageDataset.save({path})")
        path.parent.mkdir(parents=True, exist_ok=True)
        ds = self.sorted_by_class()
        meta = {**ds.meta, "counts": ds.counts().tolist()}
        arrays = {
            "format": np.array(FORMAT),
            "images": ds.images,
            "labels": ds.labels,
            "actions": ds.actions,
            "class_names": np.array(ds.class_names, dtype=str),
            "is_train": ds.is_train,
            "scaler": np.array(json.dumps(ds.scaler.to_dict())),
            "order": np.array(ds.order),
            "centre": np.array(bool(ds.centre)),
            "meta": np.array(json.dumps(meta, default=_json_default)),
            "names": np.array(ds.names, dtype=str),
        }
        write_npz_atomic(path, arrays)
        self.meta = meta
        return path

    @classmethod
    def load(cls, path):
        """Read a dataset written by `save`."""
        arrays = read_npz(path, FORMAT, "prepared dataset", ": run `minigan prepare` first")
        try:
            ds = cls(
                images=arrays["images"], labels=arrays["labels"], actions=arrays["actions"],
                class_names=arrays["class_names"].tolist(), is_train=arrays["is_train"],
                scaler=tssi.Scaler.from_dict(json.loads(str(arrays["scaler"]))),
                order=str(arrays["order"]), centre=bool(arrays["centre"]),
                meta=json.loads(str(arrays["meta"])),
                names=arrays["names"].tolist() if "names" in arrays else [],
            )
        except (ValueError, TypeError, KeyError) as exc:
            if str(path) in str(exc):  # a missing key: already one line naming the file
                raise
            raise ValueError(f"{path}: a damaged prepared dataset ({exc})") from None
        check_finite(ds.images, ds.scaler, str(path))
        return ds

    def summary(self):
        """A few lines: samples per class with names, train/test sizes."""
        counts = self.counts()
        n_train = int(self.is_train.sum())
        lines = [f"{len(self)} samples in {self.num_classes} classes"
                 f" ({n_train} train, {len(self) - n_train} test), "
                 f"order {self.order}, centred {self.centre}"]
        for c, (a, name) in enumerate(zip(self.actions, self.class_names)):
            lines.append(f"  class {c:2d}  A{a:03d}  {name:<40s} {counts[c]:6d}")
        return "\n".join(lines)


def check_finite(images, scaler, where):
    """A ValueError unless every pixel and the scaler's range are finite: a NaN would reach training."""
    bad = ~np.isfinite(images).reshape(len(images), -1).all(axis=1)  # (N,)
    if bad.any():
        raise ValueError(f"{where}: {int(bad.sum())} image(s) with NaN or infinite values, "
                         f"the first is sample {int(np.flatnonzero(bad)[0])}")
    if scaler.data_min is not None and not (np.all(np.isfinite(scaler.data_min))
                                            and np.all(np.isfinite(scaler.data_max))):
        raise ValueError(f"{where}: the scaler's range {scaler.to_dict()} is not finite")


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (pathlib.Path, set, tuple)):
        return str(obj) if isinstance(obj, pathlib.Path) else list(obj)
    return str(obj)
