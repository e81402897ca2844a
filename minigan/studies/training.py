"""One study run: the trainer of `minigan train` driven for an exact number of steps.

`minigan train` counts epochs and writes loss and FID plots after every one; a study needs budgets
in steps, evaluations at chosen steps and no per-epoch plots (they would cost more than a small
run's training). So this loop drives the same `GANTrainer` (same initialisation, shuffling, steps
and averaged generator, all from `config.seed`) and writes the same files: `losses.csv`,
`eval.jsonl`, `checkpoint.npz` at the end, and a snapshot checkpoint `snapshots/step_NNNNNN.npz` at
each evaluation when asked. A run that diverges (a NaN loss) is a result, not a crash: it is
recorded with the step where it stopped.
"""

import json
import pathlib

import numpy as np

from minigan.data.codec import Codec
from minigan.logs import LossLog
from minigan.train import GANTrainer
from minigan.train import checkpoint as ckpt_io


def snapshot_file(run_dir, step):
    return pathlib.Path(run_dir) / "snapshots" / f"step_{int(step):06d}.npz"


def list_step_snapshots(run_dir):
    """{step: path} of the snapshots of a study run, in step order."""
    return {int(p.stem.split("_")[1]): p for p in sorted(pathlib.Path(run_dir).glob("snapshots/step_*.npz"))}


def evaluation_steps(steps, evaluations):
    """`evaluations` steps spread evenly over 1..steps, the last one always included."""
    points = np.linspace(0, steps, evaluations + 1)[1:]  # (evaluations,)
    return sorted({max(1, int(round(p))) for p in points})


def train_steps(config, dataset, run_dir, steps, evaluate, evaluations, keep_snapshots=False):
    """Train `steps` steps on `dataset`'s training split, evaluating before training and `evaluations` times.

    `evaluate(generator) -> {name: float}`. Returns (curve: [{"iteration", "epoch", **metrics}],
    diverged: None or a message).
    """
    run_dir = pathlib.Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    trainer = GANTrainer(config, dataset.num_classes)
    codec = Codec.of(dataset)
    trainer.G.codec = codec  # sampling and sample grids decode with the data's scaler and joint order
    data_info = codec.to_info()
    train_set = dataset.split("train") if np.any(~dataset.is_train) else dataset
    images, labels = train_set.images.astype(config.dtype, copy=False), train_set.labels
    n_batches = len(images) // config.batch_size
    if n_batches == 0:
        raise ValueError(
            f"study: batch size {config.batch_size} is larger than the {len(images)} training samples"
        )
    at = set(evaluation_steps(steps, evaluations))
    curve = [{"iteration": 0, "epoch": 0.0, **evaluate(trainer.sampler())}]
    diverged = None
    with LossLog(run_dir / "losses.csv") as log, open(run_dir / "eval.jsonl", "w") as eval_log:
        eval_log.write(json.dumps(curve[0]) + "\n")
        while trainer.iteration < steps:
            if trainer.epoch_order is None:
                trainer.epoch_order = trainer.rng.permutation(len(images))  # (n_train,)
                trainer.epoch_batch = 0
            b = trainer.epoch_batch
            idx = trainer.epoch_order[b * config.batch_size : (b + 1) * config.batch_size]
            try:
                stats = trainer.step(images[idx], labels[idx])
            except FloatingPointError as exc:
                diverged = f"diverged at step {trainer.iteration + 1}: {exc}"
                break
            trainer.iteration += 1
            trainer.epoch_batch += 1
            if trainer.epoch_batch == n_batches:
                trainer.epoch += 1
                trainer.epoch_order, trainer.epoch_batch = None, 0
            log.write(epoch=trainer.epoch + 1, iteration=trainer.iteration, seconds=0.0, **stats)
            if trainer.iteration in at:
                point = {
                    "iteration": trainer.iteration,
                    "epoch": trainer.iteration / n_batches,
                    **evaluate(trainer.sampler()),
                }
                curve.append(point)
                eval_log.write(json.dumps(point) + "\n")
                eval_log.flush()
                if keep_snapshots:
                    path = snapshot_file(run_dir, trainer.iteration)
                    path.parent.mkdir(exist_ok=True)
                    ckpt_io.save_checkpoint(path, trainer.to_checkpoint(data_info))
    if diverged is None:
        final = trainer.to_checkpoint(data_info, measure=True)
        ckpt_io.save_checkpoint(ckpt_io.checkpoint_path(run_dir), final)
    return curve, diverged, trainer.iteration
