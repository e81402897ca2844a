"""What every study measures on a generator's samples, against one real reference dataset.

FID per class, class average and whole dataset (on the classifier's features, against the real
training split), recognition accuracy, checkerboard energy of the pseudo-images, and the motion
quality of the decoded skeletons (bone-length consistency, joint speeds), as one flat dict of
floats: the row of `RUN/eval.jsonl`.

With `reencode=True` the images are first decoded to skeletons with their own codec (the dataset a
run was trained on, in its own joint order and scaling) and encoded again as the reference does
(its order and scaler) before the classifier sees them. That is how the order study compares a
generator of plain-order images with one of TSSI images on the same features; the real column
goes through the same round trip, so both sides lose the same little to decoding.
"""

import numpy as np

from minigan.data import tssi
from minigan.metrics import accuracy, checkerboard_energy, feature_statistics, fid, motion_quality
from minigan.sampling import generate_images


class Measure:
    """The real side computed once (training-split statistics, the test split's own numbers), then
    `generator(G, codec)` or `images(images, labels, codec)` for the generated side."""

    def __init__(self, reference, classifier, n_per_class, reencode=False, seed=0):
        # Restricted to the reference's actions, in its class order: `predict` then returns the
        # reference's class indices (the shipped classifier knows 21 actions, a dataset may have 10).
        classifier = classifier.for_dataset(reference)
        self.reference, self.classifier = reference, classifier
        self.n_per_class, self.reencode, self.seed = int(n_per_class), bool(reencode), int(seed)
        self.classes = np.arange(reference.num_classes)
        train = reference.split("train") if np.any(~reference.is_train) else reference
        feats = self._features(train.images, reference)  # (n_train, F)
        for c in self.classes:
            if np.sum(train.labels == c) < 2:
                raise ValueError(
                    f"study: class {c} of the data has fewer than 2 training samples; FID needs a covariance"
                )
        self.stats = [feature_statistics(feats[train.labels == c]) for c in self.classes]
        self.total = feature_statistics(feats)
        test = reference.split("test")
        counts = np.bincount(test.labels, minlength=reference.num_classes)
        self.real = self.images(test.images, test.labels, reference) if counts.min() >= 2 else None

    def _seen(self, images, codec):
        """The images as the classifier sees them: re-encoded if asked, in its own scaling."""
        images = np.asarray(images, dtype=self.classifier.dtype)
        if self.reencode:
            seqs = codec.decode(images)  # (N, 100, 25, 3) metres
            images = tssi.encode(seqs, self.reference.scaler, self.reference.order)  # (N, 3, 64, 64)
            images = images.astype(self.classifier.dtype, copy=False)
        return self.classifier.adapt(images, self.reference.scaler)

    def _features(self, images, codec):
        return self.classifier.features(self._seen(images, codec))  # (N, F)

    def images(self, images, labels, codec):
        """Shapes: images (N, 3, 64, 64) in the codec's order and scaling, labels (N,) -> {name: float}."""
        seen = self._seen(images, codec)
        feats = self.classifier.features(seen)  # (N, F)
        predicted = self.classifier.predict(seen)  # (N,)
        out = {}
        per_class = []
        for c in self.classes:
            value = fid(*feature_statistics(feats[labels == c]), *self.stats[c])
            out[f"fid_A{int(self.reference.actions[c]):03d}"] = value
            per_class.append(value)
        out["fid_average"] = float(np.mean(per_class))
        out["fid_total"] = fid(*feature_statistics(feats), *self.total)
        out["accuracy"] = accuracy(predicted, labels, self.reference.num_classes)[0]
        out["checkerboard"] = float(checkerboard_energy(images).mean())
        out.update(motion_quality(codec.decode(np.asarray(images, dtype=np.float32))))
        return out

    def generator(self, generator, codec, seed=0):
        """`n_per_class` samples of every class from `generator` (latents drawn with `seed`), measured."""
        labels = np.repeat(self.classes, self.n_per_class)  # (C * n,)
        images = generate_images(generator, labels, seed=self.seed + 1000 * int(seed))  # (C * n, 3, 64, 64)
        return self.images(images, labels, codec)
