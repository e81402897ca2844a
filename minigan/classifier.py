"""An action classifier on TSSI pseudo-images: the feature network of FID, accuracy, diversity, multimodality.

The paper measures FID with ImageNet Inception-v3 features; later work on action-conditioned motion
(Action2Motion, ACTOR, MDM) uses a recognition network trained on the real motions instead. This is
that network, small and from scratch with `minigan.nn`:

    (N, 3, 64, 64) -> 4 x [Conv2d(3x3, stride 2) -> BatchNorm2d -> LeakyReLU(0.2)]  64 -> 32 -> 16 -> 8 -> 4
                   -> AdaptiveAvgPool2d(1) -> Flatten -> Linear -> LeakyReLU(0.2)     = features (N, F)
                   -> Dropout -> Linear                                              = logits (N, C)

trained with softmax cross-entropy and Adam. The first block is a narrow (width / 2) learned
convolution at full resolution. Earlier versions started with AvgPool2d(2), which is cheaper but
sums every 2 x 2 block and so cancels any period-2 pattern exactly: the checkerboard artefact of
transposed convolutions was invisible to every metric built on these features. A stride-2 3 x 3
convolution sees a checkerboard as a constant offset of its feature maps, which later layers
carry to the features. Training images are stretched and shifted a little in time (rows of the
image), so the classifier relies on the shape of a motion, not its exact timing.
"""
import json
import pathlib
import time

import numpy as np
from tqdm import tqdm

from minigan.data.tssi import Scaler
from minigan.files import read_npz, write_npz_atomic
from minigan.metrics import accuracy
from minigan.nn import (
    AdaptiveAvgPool2d,
    BatchNorm2d,
    Conv2d,
    CrossEntropyLoss,
    Dropout,
    Flatten,
    LeakyReLU,
    Linear,
    Module,
    Sequential,
    check_input,
)
from minigan.optim import Adam
from minigan.rng import rng_or_default

FORMAT = "minigan-classifier/2"  # /1 began with AvgPool2d(2)
SHIPPED = "classifier.npz"  # in data_samples/, the network trained on the default synthetic dataset


class Classifier(Module):
    """CNN action classifier; `features(images)` are the penultimate activations used by the metrics.

    `width`: channels of the first block (doubled in blocks 2 and 3); `feature_dim`: F. The metadata
    `actions`, `class_names`, `order` and `scaler` say which data it was trained on; they travel in
    the saved file so a user cannot evaluate against the wrong classes by accident.

    Shapes:
        images: (N, 3, 64, 64) -> logits: (N, C); features: (N, F); predict: (N,) int64
    """

    def __init__(self, num_classes, width=16, feature_dim=64, dropout=0.2, *, rng=None, dtype=np.float32):
        super().__init__()
        rng = rng_or_default(rng)
        self.num_classes, self.width, self.feature_dim, self.dropout = (
            int(num_classes), int(width), int(feature_dim), float(dropout))
        channels = [3, max(1, width // 2), width, 2 * width, 4 * width]
        layers = []
        for c_in, c_out in zip(channels[:-1], channels[1:]):
            # No conv bias: BatchNorm's shift replaces it.
            layers += [Conv2d(c_in, c_out, 3, 2, 1, bias=False, rng=rng, dtype=dtype),
                       BatchNorm2d(c_out, dtype=dtype), LeakyReLU(0.2)]
        layers += [AdaptiveAvgPool2d(1), Flatten(),
                   Linear(channels[-1], feature_dim, rng=rng, dtype=dtype), LeakyReLU(0.2)]
        self.body = Sequential(*layers)
        self.head = Sequential(Dropout(dropout, rng=rng),
                               Linear(feature_dim, num_classes, rng=rng, dtype=dtype))
        self.meta = {}

    @property
    def dtype(self):
        return self.head[1].weight.data.dtype

    def forward(self, images):
        check_input(self, images, ndim=4, channels=3, dtype=self.dtype)
        return self.head(self.body(images))  # (N, C)

    def backward(self, dlogits):
        return self.body.backward(self.head.backward(dlogits))

    def _eval_batches(self, images, fn, batch_size):
        """Run `fn` on batches in eval mode (BatchNorm's running statistics, no dropout), modes restored."""
        images = np.asarray(images, dtype=self.dtype)
        check_input(self, images, ndim=4, channels=3)
        with self.modes_kept():
            self.eval()
            out = [fn(images[i:i + batch_size]) for i in range(0, len(images), batch_size)]
        return np.concatenate(out, axis=0) if out else np.zeros((0, self.feature_dim), self.dtype)

    def features(self, images, batch_size=256):
        """Penultimate activations. Shapes: (N, 3, 64, 64) -> (N, F)."""
        return self._eval_batches(images, self.body, batch_size)

    def logits(self, images, batch_size=256):
        """Class scores in eval mode. Shapes: (N, 3, 64, 64) -> (N, C)."""
        return self._eval_batches(images, lambda x: self.head(self.body(x)), batch_size)

    def predict(self, images, batch_size=256):
        """Most likely class index. Shapes: (N, 3, 64, 64) -> (N,) int64."""
        return self.logits(images, batch_size).argmax(axis=1).astype(np.int64)

    # -- files ------------------------------------------------------------------------------------
    def save(self, path):
        """Weights, architecture and metadata in one `.npz` (no pickles)."""
        config = {"num_classes": self.num_classes, "width": self.width,
                  "feature_dim": self.feature_dim, "dropout": self.dropout}
        arrays = {"format": np.array(FORMAT), "config": np.array(json.dumps(config)),
                  "meta": np.array(json.dumps(self.meta))}
        arrays.update({f"state/{k}": v for k, v in self.state_dict().items()})
        return write_npz_atomic(path, arrays)

    @classmethod
    def load(cls, path):
        arrays = read_npz(path, FORMAT, "classifier", ": train one with `minigan train-classifier`")
        model = cls(**json.loads(str(arrays["config"])))
        model.load_state_dict({k[len("state/"):]: v for k, v in arrays.items() if k.startswith("state/")})
        model.meta = json.loads(str(arrays["meta"]))
        return model.eval()

    def adapt(self, images, scaler):
        """Images min-max scaled by `scaler` (a dataset's) -> the same motions in this classifier's scaling.

        Datasets fit their own ranges, so one motion gives slightly different pixels in two datasets;
        the network has only seen its training data's scaling. Shapes: (N, 3, H, W) -> same.
        """
        own = self.meta.get("scaler")
        if own is None or scaler is None or scaler.to_dict() == own:
            return images
        return rescale_images(images, scaler, Scaler.from_dict(own))

    def check_dataset(self, dataset):
        """A ValueError when `dataset` has actions the classifier was not trained on, or another joint order.

        A dataset with a subset of the classifier's actions is fine: see `for_dataset`.
        """
        actions = self.meta.get("actions")
        have = [int(a) for a in dataset.actions]
        extra = [] if actions is None else [a for a in have if a not in actions]
        if extra:
            raise ValueError(
                f"the classifier was trained on actions {actions}, the dataset has {have}"
                f" (not {extra}): train a classifier on this dataset with `minigan train-classifier --data`"
            )
        order = self.meta.get("order")
        if order is not None and str(dataset.order) != order:
            raise ValueError(f"the classifier was trained on '{order}' images,"
                             f" the dataset has '{dataset.order}' images")
        centre = self.meta.get("centre")
        if centre is not None and bool(getattr(dataset, "centre", True)) != centre:
            raise ValueError(f"the classifier was trained on data with centre={centre},"
                             f" the dataset has centre={dataset.centre}")


    def for_dataset(self, dataset):
        """This classifier with its outputs restricted to `dataset`'s actions, in the dataset's class order.

        The features (the same body) are shared; the logits keep only the rows of the dataset's
        actions, so `predict` returns the dataset's class indices: recognition among its classes.
        The classifier itself when the actions are the same.
        """
        self.check_dataset(dataset)
        actions = self.meta.get("actions")
        wanted = [int(a) for a in dataset.actions]
        if actions is None or wanted == list(actions):
            return self
        rows = [actions.index(a) for a in wanted]
        sub = Classifier(len(rows), self.width, self.feature_dim, self.dropout, dtype=self.dtype)
        sub.body = self.body
        sub.head[1].weight.data = self.head[1].weight.data[rows].copy()  # (C', F)
        sub.head[1].bias.data = self.head[1].bias.data[rows].copy()  # (C',)
        names = self.meta.get("class_names", [str(a) for a in actions])
        sub.meta = {**self.meta, "actions": wanted, "class_names": [names[r] for r in rows],
                    "restricted_from": actions}
        return sub.eval() if not self.training else sub


_RESCALE_BLOCK = 64  # images per step of `rescale_images`


def rescale_images(images, source, target):
    """Pseudo-images scaled by the `source` Scaler -> scaled by `target` instead, channel by channel.

    Every TSSI step before the min-max scaling (time resampling, the joint traversal, the bilinear
    resize) is linear with weights summing to one, so it commutes with a per-channel affine map:
    undoing one scaling and applying the other on the pixels is exact for positions inside both
    ranges. The result is clipped to [-1, 1] like every encoded image. Shapes: (N, 3, H, W) -> same.
    """
    images = np.asarray(images)
    dtype = images.dtype if np.issubdtype(images.dtype, np.floating) else np.float32  # the Scaler's rule
    out = np.empty(images.shape, dtype=dtype)  # (N, 3, H, W)
    for i in range(0, len(images), _RESCALE_BLOCK):  # per image: small temporaries, not image-sized ones
        pixels = np.moveaxis(images[i:i + _RESCALE_BLOCK], 1, -1)  # (n, H, W, 3): channels last, as Scaler
        out[i:i + _RESCALE_BLOCK] = np.moveaxis(
            np.clip(target.transform(source.inverse(pixels)), -1.0, 1.0), -1, 1)  # (n, 3, H, W)
    return out


def augment_time(images, rng, max_shift=4.0, max_scale=0.1):
    """Stretch each image in time (rows) by a factor in 1 +- max_scale and shift it by up to max_shift rows.

    Nearest-row resampling with the first/last row repeated at the ends: a motion that starts a
    little later or runs a little faster is still the same action. Shapes: (N, C, H, W) -> same.
    """
    N, C, H, W = images.shape
    centre = (H - 1) / 2
    scale = rng.uniform(1 - max_scale, 1 + max_scale, size=(N, 1))  # (N, 1)
    shift = rng.uniform(-max_shift, max_shift, size=(N, 1))  # (N, 1)
    src = centre + (np.arange(H)[None, :] - centre) * scale + shift  # (N, H) source row of each row
    rows = np.clip(np.rint(src), 0, H - 1).astype(np.int64)  # (N, H)
    return np.take_along_axis(images, rows[:, None, :, None], axis=2)  # (N, C, H, W)


def evaluate_accuracy(classifier, dataset):
    """Accuracy and per-class accuracy of `classifier` on all of `dataset`'s images."""
    images = classifier.adapt(dataset.images, dataset.scaler)
    classifier = classifier.for_dataset(dataset)  # predictions among the dataset's classes
    return accuracy(classifier.predict(images), dataset.labels, dataset.num_classes)


def train_classifier(dataset, epochs=12, batch_size=64, lr=2e-3, width=16, feature_dim=64, dropout=0.2,
                     augment=True, seed=0, progress=True):
    """Train a `Classifier` on `dataset.split("train")`; returns it with `meta` (data, accuracy, history).

    Every random draw (initialisation, batch order, augmentation, dropout) comes from
    `np.random.default_rng(seed)`, so a run is reproducible. The learning rate decays linearly to a
    tenth over the run. `meta["history"]` holds each epoch's mean loss and, if the dataset has a
    test split, its accuracy on it.
    """
    train = dataset.split("train")
    test = dataset.split("test")
    if len(train) < 2:
        raise ValueError(f"train_classifier: the training split has {len(train)} samples; need at least 2")
    rng = np.random.default_rng(seed)
    model = Classifier(dataset.num_classes, width, feature_dim, dropout, rng=rng)
    criterion = CrossEntropyLoss()
    opt = Adam(model.parameters(), lr=lr, betas=(0.9, 0.999))
    history = []
    start = time.perf_counter()
    epoch_iter = range(epochs)
    if progress:
        epoch_iter = tqdm(epoch_iter, desc="classifier", unit="epoch")
    for epoch in epoch_iter:
        opt.lr = lr * (1 - 0.9 * epoch / max(1, epochs - 1))
        model.train()
        order = rng.permutation(len(train))
        losses = []
        for i in range(0, len(order), batch_size):
            idx = order[i:i + batch_size]
            if len(idx) < 2:  # BatchNorm needs 2 samples; the remainder joins the next epoch's shuffle
                continue
            x = train.images[idx]  # (B, 3, 64, 64)
            if augment:
                x = augment_time(x, rng)
            loss = criterion(model(x), train.labels[idx])
            opt.zero_grad()
            model.backward(criterion.backward())
            opt.step()
            losses.append(float(loss))
        row = {"epoch": epoch + 1, "loss": float(np.mean(losses))}
        if len(test):
            row["test_accuracy"] = evaluate_accuracy(model, test)[0]
        history.append(row)
        if progress:
            epoch_iter.set_postfix({k: round(v, 4) for k, v in row.items() if k != "epoch"})
    model.eval()
    model.meta = {
        "actions": [int(a) for a in dataset.actions],
        "class_names": [str(n) for n in dataset.class_names],
        "order": str(dataset.order),
        "centre": bool(getattr(dataset, "centre", True)),
        "scaler": dataset.scaler.to_dict(),
        "source": dataset.meta.get("source", "unknown"),
        "epochs": int(epochs), "seed": int(seed), "train_samples": len(train), "test_samples": len(test),
        "train_seconds": round(time.perf_counter() - start, 1),
        "history": history,
    }
    if len(test):
        model.meta["test_accuracy"] = history[-1]["test_accuracy"]
    return model


def shipped_classifier_path():
    """`data_samples/classifier.npz`, looked up beside the package and in the repository's root."""
    here = pathlib.Path(__file__).resolve().parent
    for folder in (here / "data_samples", here.parent / "data_samples"):
        if (folder / SHIPPED).is_file():
            return folder / SHIPPED
    raise FileNotFoundError(
        f"the shipped classifier data_samples/{SHIPPED} was not found next to {here}; pass --classifier PATH"
    )
