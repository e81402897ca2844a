"""Where a generator's joints are too slow: mean joint speed per class and per joint group.

    python results/tiny_preset/speed_by_class.py RUN [RUN ...]   # rewrites speed_by_class.json here
    python results/tiny_preset/speed_by_class.py runs/tiny_s0 runs/tiny_s6 runs/tiny_s14

Each RUN is a run folder or checkpoint. Its samples are the ones `minigan evaluate` measures (250 per
class, seed 0, decoded raw with the dataset's codec), so the mean over all classes is that run's
`mean_mps`. Beside them: the real test split as `minigan evaluate` measures it, and the same motions
prepared without their Kinect noise (`prepare_synthetic(noise=0)`, as `noise_free.py`), so that a
class's deficit can be told apart into missing motion (generated below the noise-free row) and
missing sensor noise (between the two real rows). `summarize.py` writes the tables.
"""
import json
import pathlib
import sys

import numpy as np

from minigan.data.codec import Codec
from minigan.data.prepare import prepare_synthetic
from minigan.metrics.motion import joint_speeds
from minigan.sampling import generate_images
from minigan.train import TrainConfig, load_checkpoint, load_generator, load_training_data

HERE = pathlib.Path(__file__).resolve().parent
N_PER_CLASS = 250  # as `minigan evaluate`
# Joint indices (NTU's numbering from 0) of three groups: the trunk and head, both arms with the
# hands, both legs with the feet.
GROUPS = {"trunk and head": [0, 1, 2, 3, 20], "arms": [4, 5, 6, 7, 8, 9, 10, 11, 21, 22, 23, 24],
          "legs": [12, 13, 14, 15, 16, 17, 18, 19]}


def speed_table(seqs, labels, num_classes):
    """{"samples": [C], "class": [C], "group": {name: [C]}}: each class's number of sequences and
    mean joint speed (m/s), over all joints and over each group's. seqs (N, T, 25, 3) metres,
    labels (N,)."""
    v = joint_speeds(seqs)  # (N, T-1, 25)
    per_class = [v[labels == c] for c in range(num_classes)]  # each (n_c, T-1, 25)
    return {"samples": [len(vc) for vc in per_class], "class": [float(vc.mean()) for vc in per_class],
            "group": {name: [float(vc[..., joints].mean()) for vc in per_class]
                      for name, joints in GROUPS.items()}}


def real_tables(config):
    """The real test split's tables with its Kinect noise and without (every other draw the same)."""
    out, codec = {}, None
    for name, noise in (("real", 1.0), ("real, noise removed", 0.0)):
        data = prepare_synthetic(n_per_class=config.n_per_class, seed=config.data_seed, noise=noise,
                                 progress=False)
        codec = codec or Codec.of(data)  # both decoded as the trained models' samples are
        test = ~data.is_train
        out[name] = speed_table(codec.decode(data.images[test]), data.labels[test], data.num_classes)
    return out


def generated_table(run, data, n_per_class=N_PER_CLASS):
    """The table of the samples `minigan evaluate --n-per-class N` measures for `run`."""
    labels = np.repeat(np.arange(data.num_classes), n_per_class)  # (C * n,)
    images = generate_images(load_generator(run), labels, seed=0)  # (C * n, 3, 64, 64)
    return speed_table(data.decode(images), labels, data.num_classes)


def measure(runs):
    configs = [TrainConfig.from_dict(load_checkpoint(run).config) for run in runs]
    data_keys = {(c.n_per_class, c.data_seed, c.data) for c in configs}
    if len(data_keys) != 1 or configs[0].data:
        sys.exit("speed_by_class.py: every RUN must train on the same embedded synthetic data")
    data = load_training_data(configs[0], progress=False)
    return {"classes": list(data.class_names), **real_tables(configs[0]),
            "runs": [{"run": str(run), "seed": c.seed, "upsample": c.upsample, "g_noise": bool(c.g_noise),
                      "g_noise_from": c.g_noise_from if c.g_noise else 0, "g_mode_seeking": c.g_mode_seeking,
                      **generated_table(run, data)} for run, c in zip(runs, configs)]}


def main(runs):
    if not runs:
        sys.exit(__doc__)
    result = measure(runs)
    (HERE / "speed_by_class.json").write_text(json.dumps(result, indent=1) + "\n")
    from summarize import speed_tables  # beside this file
    print(speed_tables(result))
    print(f"wrote {HERE / 'speed_by_class.json'}")


if __name__ == "__main__":
    main(sys.argv[1:])
