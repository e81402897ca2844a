"""Checkpoints: one `.npz` file holding everything a run needs to continue or to be sampled from.

Keys are flat so that `np.savez` stores them without pickling:

    G/<name>, D/<name>          the two state dicts (torch's names)
    G_avg/<name>                the averaged generator's state dict, when the run averages (`ema`)
    G_avg_measured              whether G_avg's BatchNorm statistics were measured for its weights
                                (absent in older files, which always measured them)
    opt_g/<key>, opt_d/<key>    the two Adam states (moments, step, hyper-parameters)
    rng                         JSON of the run generator's `bit_generator.state`
    epoch, iteration            completed epochs and completed steps
    epoch_order, epoch_batch    the current epoch's shuffled order and next batch (mid-epoch stops)
    config                      JSON of the `TrainConfig`
    data                        JSON of the decoding information: scaler, joint order, centring,
                                the NTU action number and name of each class index

The file is written to a temporary name in the same folder and renamed with `os.replace`, which is
atomic: a crash or Ctrl-C while writing leaves the previous checkpoint as it was.
"""
import dataclasses
import json
import pathlib

import numpy as np

from minigan.data.codec import codec_from_info, codec_info  # noqa: F401 (re-exported: their old home)
from minigan.files import read_npz, write_npz_atomic

FORMAT = "minigan-checkpoint/1"
FILENAME = "checkpoint.npz"


@dataclasses.dataclass
class Checkpoint:
    generator: dict
    discriminator: dict
    opt_g: dict
    opt_d: dict
    rng_state: dict
    epoch: int
    iteration: int
    config: dict
    data: dict
    epoch_order: np.ndarray = None  # None: the checkpoint is at an epoch boundary
    epoch_batch: int = 0
    generator_avg: dict = None  # None: the run does not average G
    # False: generator_avg's BatchNorm statistics are older than its weights, and a reader measures
    # them (`average.standing_statistics`, deterministic) before sampling. Measuring costs ~16
    # forward passes, so the checkpoint written after every epoch skips it; the last one does not.
    generator_avg_measured: bool = True


def checkpoint_path(run):
    """A run folder or a checkpoint file -> the checkpoint file's path."""
    run = pathlib.Path(run)
    return run if run.suffix == ".npz" else run / FILENAME


def save_checkpoint(path, ckpt):
    """Write `ckpt` (a `Checkpoint`) to `path` atomically; returns the path."""
    arrays = {"format": np.array(FORMAT)}
    states = [("G", ckpt.generator), ("D", ckpt.discriminator), ("opt_g", ckpt.opt_g), ("opt_d", ckpt.opt_d)]
    if ckpt.generator_avg is not None:
        states.append(("G_avg", ckpt.generator_avg))
        arrays["G_avg_measured"] = np.array(bool(ckpt.generator_avg_measured))
    for prefix, state in states:
        for key, value in state.items():
            arrays[f"{prefix}/{key}"] = np.asarray(value)
    arrays["rng"] = np.array(json.dumps(ckpt.rng_state))
    arrays["epoch"] = np.array(int(ckpt.epoch))
    arrays["iteration"] = np.array(int(ckpt.iteration))
    if ckpt.epoch_order is not None:
        arrays["epoch_order"] = np.asarray(ckpt.epoch_order, np.int64)
    arrays["epoch_batch"] = np.array(int(ckpt.epoch_batch))
    arrays["config"] = np.array(json.dumps(ckpt.config))
    arrays["data"] = np.array(json.dumps(ckpt.data))
    return write_npz_atomic(checkpoint_path(path), arrays)


def _unflatten(arrays, prefix, scalars=False):
    """The entries under `prefix/`, without it; `scalars`: 0-d arrays back to Python numbers."""
    start = prefix + "/"
    out = {}
    for key, value in arrays.items():
        if key.startswith(start):
            out[key[len(start):]] = value.item() if scalars and value.ndim == 0 else value
    return out


def load_checkpoint(path):
    """Read a checkpoint written by `save_checkpoint`; `path` is the file or its run folder."""
    path = checkpoint_path(path)
    arrays = read_npz(path, FORMAT, "checkpoint")
    missing = [k for k in REQUIRED if k not in arrays]
    if missing:
        raise ValueError(f"{path}: not a complete minigan checkpoint (no {', '.join(missing)})")
    try:
        return _from_arrays(arrays)
    except (ValueError, TypeError, KeyError) as exc:
        if str(path) in str(exc):
            raise
        raise ValueError(f"{path}: a damaged checkpoint ({type(exc).__name__}: {exc})") from None


REQUIRED = ("rng", "epoch", "iteration", "epoch_batch", "config", "data")


def _from_arrays(arrays):
    return Checkpoint(
        generator=_unflatten(arrays, "G"), discriminator=_unflatten(arrays, "D"),
        opt_g=_unflatten(arrays, "opt_g", True), opt_d=_unflatten(arrays, "opt_d", True),
        rng_state=json.loads(str(arrays["rng"])), epoch=int(arrays["epoch"]),
        iteration=int(arrays["iteration"]),
        config=json.loads(str(arrays["config"])), data=json.loads(str(arrays["data"])),
        epoch_order=arrays.get("epoch_order"), epoch_batch=int(arrays["epoch_batch"]),
        generator_avg=_unflatten(arrays, "G_avg") or None,
        generator_avg_measured=bool(arrays["G_avg_measured"]) if "G_avg_measured" in arrays else True,
    )
