"""The training loop: one step, logs, bit-identical resume, Ctrl-C, NaN stop, evaluation hook."""
import copy
import os
import signal

import numpy as np
import pytest

from minigan.data.codec import Codec
from minigan.data.prepare import prepare_synthetic
from minigan.train import GANTrainer, TrainingDiverged, get_preset, load_checkpoint, train, train_step
from minigan.train.logs import read_eval_log, read_loss_log

ACTIONS = (8, 23, 24, 43)


@pytest.fixture(scope="module")
def data():
    # 4 actions x 4 sequences; one of each action is held out, so 12 train: 3 steps of 4 per epoch.
    return prepare_synthetic(n_per_class=4, actions=ACTIONS, progress=False)


def tiny(**changes):
    base = dict(dim_z=8, width=8, d_width=2, batch_size=4, epochs=2, seed=3, sample_every=0)
    return get_preset("tiny", **{**base, **changes})


def states(trainer):
    out = {f"G/{k}": v for k, v in trainer.G.state_dict().items()}
    out.update({f"D/{k}": v for k, v in trainer.D.state_dict().items()})
    assert trainer.G_avg is not None  # the tiny preset averages G: its average must resume exactly too
    out.update({f"G_avg/{k}": v for k, v in trainer.sampler().state_dict().items()})
    for prefix, opt in (("opt_g", trainer.opt_g), ("opt_d", trainer.opt_d)):
        out.update({f"{prefix}/{k}": np.asarray(v) for k, v in opt.state_dict().items()})
    return out


def test_step_updates_both_models_and_reports_the_bce_losses(data):
    trainer = GANTrainer(tiny(), data.num_classes, Codec.of(data))
    x, y = data.images[:4], data.labels[:4]
    z = np.random.default_rng(0).standard_normal((4, 8)).astype(np.float32)
    G0, D0 = copy.deepcopy(trainer.G), copy.deepcopy(trainer.D)
    # The losses the step must report, computed independently from untouched copies.
    p_real = D0(x, y)
    p_fake = copy.deepcopy(D0)(copy.deepcopy(G0)(z, y), y)
    expected_d = -np.mean(np.log(p_real)) - np.mean(np.log(1 - p_fake))
    stats = train_step(trainer.G, trainer.D, trainer.opt_g, trainer.opt_d, trainer.criterion, x, y, z)
    assert all(np.isfinite(v) for v in stats.values())
    np.testing.assert_allclose(stats["loss_d"], expected_d, rtol=1e-5)
    np.testing.assert_allclose(stats["d_real"], p_real.mean(), rtol=1e-5)
    np.testing.assert_allclose(stats["d_fake"], p_fake.mean(), rtol=1e-5)
    for before, after in ((G0, trainer.G), (D0, trainer.D)):
        for (name, p0), (_, p1) in zip(before.named_parameters(), after.named_parameters()):
            assert not np.array_equal(p0.data, p1.data), f"{name} was not updated"
    assert trainer.opt_g.t == trainer.opt_d.t == 1


def test_training_logs_every_step_and_writes_a_checkpoint(data, tmp_path):
    result = train(tiny(epochs=1), data, tmp_path / "run", progress=False)
    log = read_loss_log(tmp_path / "run")
    assert result.iteration == 3 and log["iteration"].tolist() == [1, 2, 3]
    for key in ("loss_d", "loss_g", "d_real", "d_fake"):
        assert np.all(np.isfinite(log[key]))
    assert np.all((log["d_real"] > 0) & (log["d_real"] < 1))
    ck = load_checkpoint(tmp_path / "run")
    assert (ck.epoch, ck.iteration) == (1, 3)
    assert (tmp_path / "run" / "loss_curves.png").stat().st_size > 0


def _assert_same(a, b):
    assert a.keys() == b.keys()
    for key in a:
        assert np.array_equal(a[key], b[key]), f"{key} differs"


def test_resume_gives_bit_identical_weights(data, tmp_path):
    full = train(tiny(epochs=2), data, tmp_path / "full", progress=False)
    train(tiny(epochs=1), data, tmp_path / "split", progress=False)
    resumed = train(tiny(epochs=2), data, tmp_path / "split", resume=True, progress=False)
    _assert_same(states(full.trainer), states(resumed.trainer))
    assert full.trainer.rng.bit_generator.state == resumed.trainer.rng.bit_generator.state
    a, b = read_loss_log(tmp_path / "full"), read_loss_log(tmp_path / "split")
    for key in ("iteration", "loss_d", "loss_g", "d_real", "d_fake"):
        assert np.array_equal(a[key], b[key]), key


def test_ctrl_c_mid_epoch_saves_and_resumes_bit_identically(data, tmp_path):
    full = train(tiny(epochs=2), data, tmp_path / "full", progress=False)

    def interrupt(trainer, stats):
        if trainer.iteration == 4:  # the first step of epoch 2
            os.kill(os.getpid(), signal.SIGINT)

    stopped = train(tiny(epochs=2), data, tmp_path / "split", on_step=interrupt, progress=False)
    assert stopped.interrupted and stopped.iteration == 4
    ck = load_checkpoint(tmp_path / "split")
    assert (ck.epoch, ck.iteration, ck.epoch_batch) == (1, 4, 1)
    resumed = train(None, data, tmp_path / "split", resume=True, progress=False)
    assert not resumed.interrupted and resumed.iteration == 6
    _assert_same(states(full.trainer), states(resumed.trainer))


def test_nan_stops_with_epoch_and_iteration_and_keeps_the_last_checkpoint(data, tmp_path):
    run = tmp_path / "run"
    train(tiny(epochs=1), data, run, progress=False)
    good = load_checkpoint(run)
    stamp = (run / "checkpoint.npz").stat().st_mtime_ns

    def corrupt(trainer, stats):
        if trainer.iteration == 4:
            trainer.G.parameters().__next__().data[...] = np.nan

    with pytest.raises(TrainingDiverged, match=r"epoch 2, iteration 5"):
        train(tiny(epochs=3), data, run, resume=True, on_step=corrupt, progress=False)
    assert (run / "checkpoint.npz").stat().st_mtime_ns == stamp
    kept = load_checkpoint(run)
    assert kept.iteration == good.iteration == 3
    for key in good.generator:
        assert np.array_equal(kept.generator[key], good.generator[key])
    # Resuming from the good checkpoint drops the log rows written after it.
    train(tiny(epochs=2), data, run, resume=True, progress=False)
    assert read_loss_log(run)["iteration"].tolist() == [1, 2, 3, 4, 5, 6]


def test_evaluation_hook_every_n_epochs(data, tmp_path):
    calls = []

    def evaluator(generator, epoch):
        calls.append(epoch)
        return {"fid": 10.0 / epoch}

    train(tiny(epochs=4, evaluate_every=2), data, tmp_path / "run", evaluator=evaluator, progress=False)
    assert calls == [2, 4]
    records = read_eval_log(tmp_path / "run" / "eval.jsonl")
    assert [(r["epoch"], r["iteration"], r["fid"]) for r in records] == [(2, 6, 5.0), (4, 12, 2.5)]


def test_sample_grid_written_each_epoch(data, tmp_path):
    train(tiny(epochs=2, sample_every=1), data, tmp_path / "run", progress=False)
    grids = sorted(p.name for p in (tmp_path / "run" / "samples").iterdir())
    assert grids == ["epoch_001.png", "epoch_002.png"]


def test_batch_larger_than_data_is_an_error(data, tmp_path):
    with pytest.raises(ValueError, match="larger than the 12 training samples"):
        train(tiny(batch_size=64), data, tmp_path / "run", progress=False)
