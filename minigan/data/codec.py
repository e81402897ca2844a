"""What turning generated pseudo-images back into skeletons needs, and nothing else.

A trained generator carries a `Codec` as `G.codec` (set by the trainer and by `load_generator`): the
fitted scaler, the joint order, whether sequences were centred, the image size and frame count, the
NTU action number and name of each class index, the training data's mean bone lengths (for the
optional rigid decoding, `minigan.data.rigid`) and its row-to-row tremble per joint (the bound of an
optional capped joint noise, `minigan.data.tremble`). A checkpoint stores it as the JSON of
`Codec.to_info()`; `PseudoImageDataset` has the same fields, so `Codec.of(dataset)` is one line.

    images (N, 3, 64, 64) in [-1, 1] -> codec.decode(images) -> (N, 100, 25, 3) metres
                                     -> codec.decode(images, rigid=True): every bone at its mean length
"""
import dataclasses

import numpy as np

from minigan.data import rigid as rigid_decoding
from minigan.data import tssi
from minigan.data.tremble import image_tremble
from minigan.skeleton import BONES

# The mean bone lengths come from at most this many training images, evenly spaced: the mean of a
# few hundred sequences is already steady, and decoding all of NTU would take minutes.
MAX_LENGTH_SAMPLES = 512


@dataclasses.dataclass
class Codec:
    """Decoding information of a trained model. Shapes: actions `(C,)` int64, class_names C strings."""

    actions: np.ndarray
    class_names: list
    scaler: tssi.Scaler
    order: str = "tssi"
    centre: bool = True
    size: int = tssi.SIZE  # pseudo-images are (3, size, size)
    frames: int = tssi.FRAMES  # decoded sequences have this many time steps
    bone_lengths: np.ndarray = None  # (24,) metres, the training data's mean; None in older checkpoints
    tremble: np.ndarray = None  # (3, 25) metres, the training data's row-to-row tremble; None in older ones

    def __post_init__(self):
        self.actions = np.asarray(self.actions, dtype=np.int64).reshape(-1)
        self.class_names = [str(n) for n in self.class_names]
        if len(self.class_names) != len(self.actions):
            raise ValueError(f"Codec: {len(self.actions)} actions but {len(self.class_names)} class names")
        if self.bone_lengths is not None:
            self.bone_lengths = np.asarray(self.bone_lengths, dtype=np.float64).reshape(-1)  # (24,)
            if self.bone_lengths.shape != (len(BONES),):
                raise ValueError(f"Codec: expected {len(BONES)} bone lengths, got {self.bone_lengths.size}")
        if self.tremble is not None:
            self.tremble = np.asarray(self.tremble, dtype=np.float64)  # (3, 25)
            if self.tremble.shape != (3, 25):
                raise ValueError(f"Codec: expected a tremble of shape (3, 25), got {self.tremble.shape}")

    @classmethod
    def of(cls, dataset):
        """The codec of a `PseudoImageDataset` (or anything with the same fields; a Codec is itself)."""
        if isinstance(dataset, Codec):
            return dataset
        images = getattr(dataset, "images", None)
        size = images.shape[-1] if images is not None and images.ndim == 4 else tssi.SIZE
        codec = cls(actions=dataset.actions, class_names=dataset.class_names, scaler=dataset.scaler,
                    order=str(dataset.order), centre=bool(getattr(dataset, "centre", True)), size=int(size))
        if images is not None and images.ndim == 4 and len(images):
            train = _training_images(dataset)  # (n, 3, H, W)
            codec.bone_lengths = codec.mean_bone_lengths(train)
            codec.tremble = image_tremble(train, codec.scaler, codec.order)  # (3, 25)
        return codec

    @property
    def num_classes(self):
        return len(self.actions)

    def decode(self, images, rigid=False):
        """Pseudo-images `(N, 3, size, size)` in [-1, 1] -> skeletons `(N, frames, 25, 3)` in metres.

        With `rigid=True`, every bone is then set to `bone_lengths` along its decoded direction
        (`minigan.data.rigid.rigid`): post-processing, not the generator's raw output.
        """
        if rigid and self.bone_lengths is None:  # before the decode: a caller may have waited for G
            raise ValueError("Codec.decode(rigid=True): no bone lengths in this codec (a checkpoint from "
                             "before they were stored: load it with load_generator(run, for_rigid=True))")
        seqs = tssi.decode(images, self.scaler, self.order, self.frames)  # (N, frames, 25, 3)
        return rigid_decoding.rigid(seqs, self.bone_lengths) if rigid else seqs

    def mean_bone_lengths(self, images):
        """The mean bone lengths `(24,)` float64 metres of `images` `(N, 3, size, size)` decoded."""
        return rigid_decoding.mean_bone_lengths(self.decode(images))  # (N, frames, 25, 3) -> (24,)

    def class_of_action(self, action):
        """The class index of NTU action number `action`, or a one-line error listing the known ones."""
        return class_of_action(self.actions, self.class_names, action)

    def to_info(self):
        """JSON-ready values, as a checkpoint's `data` entry stores them."""
        return {
            "scaler": self.scaler.to_dict(),
            "order": self.order,
            "centre": self.centre,
            "actions": [int(a) for a in self.actions],
            "class_names": list(self.class_names),
            "size": int(self.size),
            "frames": int(self.frames),
            **({} if self.bone_lengths is None else {"bone_lengths": [float(x) for x in self.bone_lengths]}),
            **({} if self.tremble is None else {"tremble": self.tremble.tolist()}),
        }

    @classmethod
    def from_info(cls, info):
        """The inverse of `to_info`; checkpoints written before `size` and `frames` get the defaults,
        those written before `bone_lengths` or `tremble` get None."""
        return cls(actions=info["actions"], class_names=info["class_names"],
                   scaler=tssi.Scaler.from_dict(info["scaler"]), order=info["order"],
                   centre=bool(info.get("centre", True)), size=int(info.get("size", tssi.SIZE)),
                   frames=int(info.get("frames", tssi.FRAMES)), bone_lengths=info.get("bone_lengths"),
                   tremble=info.get("tremble"))


def class_of_action(actions, class_names, action):
    """The class index of NTU action number `action` among `actions` `(C,)`, or a one-line error."""
    hits = np.flatnonzero(np.asarray(actions) == int(action))
    if hits.size == 0:
        available = ", ".join(f"{a} ({n})" for a, n in zip(np.asarray(actions).tolist(), class_names))
        raise ValueError(f"action {action} is not one of the trained classes; "
                         f"available actions: {available}")
    return int(hits[0])


def _training_images(dataset):
    """What the model learns from: the training split when the dataset has one, else all its images,
    at most `MAX_LENGTH_SAMPLES` of them, evenly spaced (the dataset is grouped by class)."""
    images = dataset.images
    is_train = getattr(dataset, "is_train", None)
    if is_train is not None and np.any(is_train):
        images = images[np.asarray(is_train, dtype=bool)]  # (n_train, 3, H, W)
    if len(images) > MAX_LENGTH_SAMPLES:
        images = images[np.linspace(0, len(images) - 1, MAX_LENGTH_SAMPLES).round().astype(np.int64)]
    return images


def codec_info(dataset):
    """What `decode` needs, as JSON-ready values: scaler, joint order, centring, actions, class names."""
    return Codec.of(dataset).to_info()


def codec_from_info(info):
    """The `Codec` of a checkpoint's `data` entry: `.decode`, `.actions`, `.class_names`, ..."""
    return Codec.from_info(info)
