"""Adversarial training of the conditional DC-GAN (paper section 3.5): the epochs of a run folder.

One step (`train_step`) and the run's state (`GANTrainer`) are in `trainer.py`, the models and data
a config builds in `build.py`, the Ctrl-C handling in `interrupt.py`. This file runs the epochs:

    open the run (fresh, or resumed from its checkpoint) -> for each epoch: its steps, then the
    sample grid, the curves, the evaluation and the checkpoint, written last.

Every random draw of a run (initial weights, the shuffle of each epoch, every z) comes from one
`np.random.Generator` seeded with `config.seed`; its state is saved in each checkpoint, so a run that
is stopped and resumed ends with bit-identical weights to one that never stopped.
"""
import pathlib
import time

import numpy as np
from tqdm import tqdm

from minigan import logs, viz
from minigan.data.codec import Codec
from minigan.files import remove_stale_temp_files
from minigan.train import checkpoint as ckpt_io
from minigan.train.blas_threads import set_blas_spin, training_spin
from minigan.train.build import build_generator, build_models, load_generator, load_training_data
from minigan.train.divergence import DivergenceGuard
from minigan.train.interrupt import deferred_interrupt
from minigan.train.resume import check_same_data, resumed_config
from minigan.train.snapshots import keep_snapshot
from minigan.train.trainer import GANTrainer, reuse_large_buffers, train_step

# The names this module has always offered (benchmarks import build_models and train_step from here).
__all__ = ["RunResult", "TrainingDiverged", "no_evaluation", "train", "GANTrainer", "train_step",
           "build_generator", "build_models", "load_generator", "load_training_data"]


class TrainingDiverged(RuntimeError):
    """A loss or an output became NaN or infinite, the losses stayed pinned at the BCE clamp, or the
    weights exploded (`divergence.py`); the last good checkpoint is kept."""


class RunResult(dict):
    """{"out", "epoch", "iteration", "interrupted", "checkpoint", "seconds", "trainer"}, as attributes too."""

    __getattr__ = dict.__getitem__


def no_evaluation(generator, epoch):
    """The default evaluator: nothing to report."""
    return {}


def train(config, dataset, out, *, resume=False, evaluator=None, on_step=None, progress=True):
    """Train (or, with `resume`, continue) the run in folder `out` on `dataset`'s training split.

    Writes `out/checkpoint.npz` at the end of every epoch and on Ctrl-C (a copy in `out/snapshots/`
    every `config.keep_every` epochs), `out/losses.csv` every step,
    `out/samples/epoch_NNN.png` and `out/loss_curves.png` every epoch, and `out/eval.jsonl` every
    `config.evaluate_every` epochs from `evaluator(generator, epoch) -> {name: float}`.
    `on_step(trainer, stats)`, if given, runs after each step (tests use it to corrupt weights).
    With `resume`, `config` may be None (the checkpoint's) or a config whose `epochs`, `sample_every`,
    `evaluate_every` and (when set) `data` are used and recorded (`resume.py`); the dataset must
    encode like the checkpoint's. Raises TrainingDiverged on a NaN or infinite loss, on losses
    pinned at the BCE clamp or on exploding weights (`divergence.py`), leaving the last checkpoint.
    """
    out = pathlib.Path(out)
    path = ckpt_io.checkpoint_path(out)
    codec = Codec.of(dataset)
    reuse_large_buffers()  # every step frees and allocates the same large arrays: keep them mapped
    remove_stale_temp_files(path)  # left by a checkpoint write that was killed
    trainer = _open_run(config, dataset, out, path, codec, resume)
    guard = DivergenceGuard()
    config = trainer.config
    # The paper's model: OpenBLAS's idle threads sleep soon, leaving the cores to the element-wise passes.
    set_blas_spin(training_spin(config.preset))
    images, labels = _training_arrays(dataset, config)
    n_batches = len(images) // config.batch_size  # drop_last: BatchNorm needs more than one sample

    (out / "samples").mkdir(exist_ok=True)
    log = logs.LossLog(out / "losses.csv", keep_until=trainer.iteration if resume else None)
    logs.truncate_eval_log(out / "eval.jsonl", trainer.epoch if resume else None)
    evaluator = evaluator or no_evaluation
    total = config.epochs * n_batches
    bar = tqdm(total=total, initial=min(trainer.iteration, total), desc="training", unit="step",
               disable=not progress, dynamic_ncols=True)
    start = time.perf_counter()
    interrupted = False
    try:
        with deferred_interrupt() as stop:
            while trainer.epoch < config.epochs and not interrupted:
                interrupted = _run_epoch(trainer, images, labels, n_batches, stop, log, bar, path, on_step,
                                         guard)
                if interrupted:  # a Ctrl-C between two steps
                    ckpt_io.save_checkpoint(path, trainer.to_checkpoint(codec.to_info()))
                    break
                trainer.epoch += 1
                trainer.epoch_order, trainer.epoch_batch = None, 0
                _end_of_epoch(trainer, codec, out, evaluator)
                # The checkpoint is written last; none in the middle of a failing (pinned) stretch.
                if not guard.pinned or trainer.epoch == config.epochs:
                    last = trainer.epoch == config.epochs  # the one sampled from: statistics measured
                    ckpt_io.save_checkpoint(path, trainer.to_checkpoint(codec.to_info(), measure=last))
                    keep_snapshot(path, trainer.epoch, config.keep_every)  # a copy of what was just written
    finally:
        bar.close()
        log.close()
    return RunResult(out=out, epoch=trainer.epoch, iteration=trainer.iteration, interrupted=interrupted,
                     checkpoint=path, seconds=time.perf_counter() - start, trainer=trainer)


def _open_run(config, dataset, out, path, codec, resume):
    """A fresh trainer for `config`, or the one of the checkpoint at `path`; G carries the data's codec."""
    if resume:
        ck = ckpt_io.load_checkpoint(path)
        check_same_data(ck.data, codec.to_info(), f"resume {out}")
        try:
            trainer = GANTrainer.from_checkpoint(ck)
        except (KeyError, ValueError) as exc:  # weights that do not fit the config stored beside them
            raise ValueError(f"{path}: cannot resume: {exc.args[0] if exc.args else exc}") from None
        trainer.config = resumed_config(ck.config, config)
    else:
        out.mkdir(parents=True, exist_ok=True)
        trainer = GANTrainer(config, dataset.num_classes)
    trainer.G.codec = codec  # sampling decodes with the data's scaler and joint order
    return trainer


def _training_arrays(dataset, config):
    """The training split's images (in the run's dtype) and labels; all of it when there is no split."""
    train_set = dataset.split("train") if np.any(~dataset.is_train) else dataset
    images, labels = train_set.images.astype(config.dtype, copy=False), train_set.labels
    if len(images) < config.batch_size:
        raise ValueError(f"train: batch size {config.batch_size} is larger than the {len(images)} "
                         "training samples")
    return images, labels


def _run_epoch(trainer, images, labels, n_batches, stop, log, bar, path, on_step, guard):
    """The remaining steps of the current epoch (from `trainer.epoch_batch`). Returns True when a
    Ctrl-C stopped it between two steps, False when the epoch is complete."""
    config = trainer.config
    if trainer.epoch_order is None:
        trainer.epoch_order = trainer.rng.permutation(len(images))  # (n_train,)
        trainer.epoch_batch = 0
    epoch = trainer.epoch + 1  # 1-based, as printed and logged
    while trainer.epoch_batch < n_batches:
        if stop["set"]:
            return True
        first = trainer.epoch_batch * config.batch_size
        idx = trainer.epoch_order[first:first + config.batch_size]  # (batch_size,)
        t0 = time.perf_counter()
        try:
            stats = trainer.step(images[idx], labels[idx])
            guard.check(trainer, stats, trainer.iteration + 1)
        except FloatingPointError as exc:
            raise TrainingDiverged(
                f"training diverged at epoch {epoch}, iteration {trainer.iteration + 1}: {exc}; "
                f"the last good checkpoint ({path}, {_checkpoint_note(path)}) is unchanged"
            ) from None
        trainer.iteration += 1
        trainer.epoch_batch += 1
        log.write(epoch=epoch, iteration=trainer.iteration, seconds=time.perf_counter() - t0, **stats)
        bar.update(1)
        bar.set_postfix_str(f"ep {epoch}/{config.epochs} D {stats['loss_d']:.3f} G {stats['loss_g']:.3f} "
                            f"D(x) {stats['d_real']:.2f} D(G(z)) {stats['d_fake']:.2f}", refresh=False)
        if on_step is not None:
            on_step(trainer, stats)
    return False


def _end_of_epoch(trainer, codec, out, evaluator):
    """Sample grid, loss curves and evaluation; they come before the checkpoint, which is written last."""
    config, epoch = trainer.config, trainer.epoch
    last = epoch == config.epochs
    grid = config.sample_every and (epoch % config.sample_every == 0 or last)
    if grid:
        viz.save_sample_grid(trainer.sampler(), codec, out / "samples" / f"epoch_{epoch:03d}.png",
                             seed=config.seed, title=f"epoch {epoch}")
    if grid or last or not config.sample_every and epoch % 10 == 0:
        # With the grids, not every epoch: a redraw costs ~0.3 s, ~5% of a demo's epoch.
        viz.plot_loss_curves(out / "losses.csv", out / "loss_curves.png")
    if config.evaluate_every and epoch % config.evaluate_every == 0:
        logs.append_eval(out / "eval.jsonl", epoch, trainer.iteration, evaluator(trainer.sampler(), epoch))
        if evaluator is not no_evaluation:
            viz.plot_fid_curves(logs.read_eval_log(out / "eval.jsonl"), out / "fid_curves.png")  # Figure 5


def _checkpoint_note(path):
    """'epoch E, iteration I' of the checkpoint on disk, or 'none written yet'."""
    try:
        ck = ckpt_io.load_checkpoint(path)
    except (FileNotFoundError, ValueError):
        return "none written yet"
    return f"epoch {ck.epoch}, iteration {ck.iteration}"
