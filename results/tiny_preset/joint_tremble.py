"""Which joint of a generator moves fastest against the data: per-joint mean speed, over the real one.

    python results/tiny_preset/joint_tremble.py RUN [RUN ...]   # rewrites joint_tremble.json beside this file
    python results/tiny_preset/joint_tremble.py --out NAME.json RUN [RUN ...]   # another group of runs

The issue's speed target is a mean over all 25 joints; a learned joint noise (`--g-noise`) whose
scale runs away on one joint leaves that mean in its target and makes the joint tremble. Each RUN
(a run folder or checkpoint) is measured on the samples `minigan evaluate` measures (250 per class,
seed 0, decoded raw), so a run's 25 values average to its evaluation's mean joint speed; beside them
the real test split's. `summarize.py` writes the table.
"""
import json
import pathlib
import sys

import numpy as np

from minigan.metrics.motion import joint_speeds
from minigan.sampling import generate_images
from minigan.skeleton import JOINT_NAMES
from minigan.train import TrainConfig, load_checkpoint, load_generator, load_training_data

HERE = pathlib.Path(__file__).resolve().parent
N_PER_CLASS = 250  # as `minigan evaluate`


def per_joint_speed(seqs):
    """Mean speed (m/s) of each joint over sequences and frames: (N, T, 25, 3) metres -> (25,)."""
    return joint_speeds(seqs).mean(axis=(0, 1), dtype=np.float64)  # (25,)


def generated_per_joint(run, data, n_per_class=N_PER_CLASS):
    """(25,) mean speed per joint of the samples `minigan evaluate --n-per-class N` measures for `run`."""
    labels = np.repeat(np.arange(data.num_classes), n_per_class)  # (C * n,)
    images = generate_images(load_generator(run), labels, seed=0)  # (C * n, 3, 64, 64)
    return per_joint_speed(data.decode(images))


def measure(runs):
    configs = [TrainConfig.from_dict(load_checkpoint(run).config) for run in runs]
    if len({(c.n_per_class, c.data_seed, c.data) for c in configs}) != 1 or configs[0].data:
        sys.exit("joint_tremble.py: every RUN must train on the same embedded synthetic data")
    data = load_training_data(configs[0], progress=False)
    real = per_joint_speed(data.decode(data.images[~data.is_train]))  # (25,)
    out = {"joints": list(JOINT_NAMES), "real": real.tolist(), "runs": []}
    for run, c in zip(runs, configs):
        out["runs"].append({"run": str(run), "seed": c.seed, "g_mode_seeking": c.g_mode_seeking,
                            "g_noise_cap": c.g_noise_cap, "joint": generated_per_joint(run, data).tolist()})
    return out


def main(args):
    name = "joint_tremble.json"
    if args[:1] == ["--out"] and len(args) > 1:
        name, args = args[1], args[2:]
    if not args or args[0].startswith("-") or not name.endswith(".json") or "/" in name:
        sys.exit(__doc__)
    result = measure(args)
    (HERE / name).write_text(json.dumps(result, indent=1) + "\n")
    from summarize import tremble_table  # beside this file
    print(tremble_table(result))
    print(f"wrote {HERE / name}")


if __name__ == "__main__":
    main(sys.argv[1:])
