"""Which class a generator's samples are recognised as: the confusion matrix behind the accuracy.

    python results/tiny_preset/confusion.py RUN [RUN ...]   # rewrites confusion.json beside this file
    python results/tiny_preset/confusion.py data_samples/generator_tiny.npz runs/tiny_s1 runs/tiny_s3

Each RUN is a run folder or checkpoint (the shipped generator-only file too). Its samples are the
ones `minigan evaluate` classifies (250 per class, seed 0, the shipped classifier), so row c's
diagonal entry over 250 is that run's per-class accuracy. `summarize.py` writes the tables.
"""
import json
import pathlib
import sys

import numpy as np
from summarize import confusion_table  # beside this file

from minigan.classifier import Classifier, shipped_classifier_path
from minigan.sampling import generate_images
from minigan.train import TrainConfig, load_checkpoint, load_generator, load_training_data

HERE = pathlib.Path(__file__).resolve().parent
N_PER_CLASS = 250  # as `minigan evaluate`


def confusion(run, n_per_class=N_PER_CLASS, data=None):
    """{"run", "seed", "classes", "counts"}: counts[c][k] of class c's samples recognised as class k.
    `data`: the run's training data when already loaded (else it is rebuilt from the checkpoint)."""
    config = TrainConfig.from_dict(load_checkpoint(run).config)
    if data is None:
        data = load_training_data(config, progress=False)
    classifier = Classifier.load(shipped_classifier_path()).for_dataset(data)
    labels = np.repeat(np.arange(data.num_classes), n_per_class)  # (C * n,)
    images = generate_images(load_generator(run), labels, seed=0)  # (C * n, 3, 64, 64)
    images = images.astype(classifier.dtype)
    predicted = classifier.predict(classifier.adapt(images, data.scaler))  # (C * n,)
    counts = np.zeros((data.num_classes, data.num_classes), dtype=np.int64)  # (C, C)
    np.add.at(counts, (labels, predicted), 1)
    return {"run": str(run), "seed": config.seed, "classes": list(data.class_names),
            "counts": counts.tolist()}


def main(runs):
    if not runs:
        sys.exit(__doc__)
    entries = [confusion(run) for run in runs]
    (HERE / "confusion.json").write_text(json.dumps(entries, indent=1) + "\n")
    for entry in entries:
        print(f"{entry['run']} (seed {entry['seed']})\n{confusion_table(entry)}\n")
    print(f"wrote {HERE / 'confusion.json'}")


if __name__ == "__main__":
    main(sys.argv[1:])
