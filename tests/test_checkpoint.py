"""Checkpoints: a lossless round trip, atomic writes, clear errors, and sampling from the file alone."""
import numpy as np
import pytest

from minigan import sampling
from minigan.data.codec import Codec
from minigan.data.prepare import prepare_synthetic
from minigan.train import (
    GANTrainer,
    codec_from_info,
    codec_info,
    get_preset,
    load_checkpoint,
    load_generator,
    save_checkpoint,
)
from minigan.train import checkpoint as ckpt_io


@pytest.fixture(scope="module")
def data():
    return prepare_synthetic(n_per_class=3, actions=(9, 27), progress=False)


@pytest.fixture
def trainer(data):
    config = get_preset("tiny", dim_z=8, width=8, d_width=2, batch_size=4, seed=5)
    t = GANTrainer(config, data.num_classes, Codec.of(data))
    t.step(data.images[:4], data.labels[:4])  # non-zero Adam moments and running statistics
    t.epoch, t.iteration = 1, 1
    return t


def test_round_trip_restores_every_array_and_counter(trainer, data, tmp_path):
    trainer.epoch_order, trainer.epoch_batch = np.array([3, 1, 2, 0]), 2
    path = save_checkpoint(tmp_path / "run", trainer.to_checkpoint(codec_info(data)))
    assert path == tmp_path / "run" / "checkpoint.npz"
    ck = load_checkpoint(tmp_path / "run")
    restored = GANTrainer.from_checkpoint(ck)
    assert trainer.config.ema and ck.generator_avg is not None
    for a, b in ((trainer.G, restored.G), (trainer.D, restored.D), (trainer.G_avg, restored.G_avg)):
        sa, sb = a.state_dict(), b.state_dict()
        assert sa.keys() == sb.keys()
        for k in sa:
            assert np.array_equal(sa[k], sb[k]) and sa[k].dtype == sb[k].dtype, k
    for a, b in ((trainer.opt_g, restored.opt_g), (trainer.opt_d, restored.opt_d)):
        sa, sb = a.state_dict(), b.state_dict()
        assert sa.keys() == sb.keys()
        for k in sa:
            assert np.array_equal(sa[k], sb[k]), k
    assert restored.rng.bit_generator.state == trainer.rng.bit_generator.state
    assert restored.rng.standard_normal() == trainer.rng.standard_normal()
    assert (restored.epoch, restored.iteration, restored.epoch_batch) == (1, 1, 2)
    assert restored.epoch_order.tolist() == [3, 1, 2, 0]
    assert restored.config == trainer.config


def test_decoding_info_decodes_like_the_dataset(data):
    codec = codec_from_info(codec_info(data))
    assert codec.actions.tolist() == [9, 27] and codec.class_names == data.class_names
    np.testing.assert_array_equal(codec.decode(data.images[:2]), data.decode(data.images[:2]))


def test_generator_from_the_file_alone_samples_the_same(trainer, data, tmp_path):
    save_checkpoint(tmp_path / "run", trainer.to_checkpoint(codec_info(data)))
    labels = np.array([0, 1, 1])
    # By default the averaged generator, the one the run's sample grids and evaluations use.
    G = load_generator(tmp_path / "run" / "checkpoint.npz")
    expected = sampling.sample(trainer.sampler(), labels, seed=2, codec=data)
    np.testing.assert_array_equal(sampling.sample(G, labels, seed=2), expected)
    G = load_generator(tmp_path / "run" / "checkpoint.npz", averaged=False)
    expected = sampling.sample(trainer.G, labels, seed=2, codec=data)
    np.testing.assert_array_equal(sampling.sample(G, labels, seed=2), expected)
    assert not np.array_equal(trainer.G.project.weight.data, trainer.G_avg.project.weight.data)


def test_weights_that_do_not_fit_their_config_name_the_file(trainer, data, tmp_path):
    ck = trainer.to_checkpoint(codec_info(data))
    ck.generator = {k: v for k, v in ck.generator.items() if k != "project.weight"}
    ck.generator_avg = {k: v[:1] if k == "project.weight" else v for k, v in ck.generator_avg.items()}
    path = save_checkpoint(tmp_path / "run", ck)
    for averaged in (True, False):
        with pytest.raises(ValueError, match=r"checkpoint\.npz: its generator weights do not fit"):
            load_generator(path, averaged=averaged)


def test_a_run_without_average_has_none_in_its_checkpoint(data, tmp_path):
    config = get_preset("tiny", dim_z=8, width=8, d_width=2, batch_size=4, ema=0.0)
    t = GANTrainer(config, data.num_classes)
    assert t.G_avg is None and t.sampler() is t.G
    save_checkpoint(tmp_path / "run", t.to_checkpoint(codec_info(data)))
    ck = load_checkpoint(tmp_path / "run")
    assert ck.generator_avg is None
    assert not any(k.startswith("G_avg/") for k in np.load(tmp_path / "run" / "checkpoint.npz").files)
    ck.config["ema"] = 0.9  # a config that averages cannot continue from a checkpoint without an average
    with pytest.raises(ValueError, match="has no averaged generator but its config says ema=0.9"):
        GANTrainer.from_checkpoint(ck)


def test_a_failed_write_keeps_the_previous_file_and_leaves_no_temporary(trainer, data, tmp_path, monkeypatch):
    run = tmp_path / "run"
    save_checkpoint(run, trainer.to_checkpoint(codec_info(data)))
    before = (run / "checkpoint.npz").read_bytes()

    def broken_savez(f, **arrays):
        f.write(b"PK\x03\x04 half a zip")  # some bytes reach the disk, then the write fails
        raise OSError("disk full")

    monkeypatch.setattr(ckpt_io.np, "savez", broken_savez)
    trainer.epoch = 2
    with pytest.raises(OSError, match="disk full"):
        save_checkpoint(run, trainer.to_checkpoint(codec_info(data)))
    assert sorted(p.name for p in run.iterdir()) == ["checkpoint.npz"]
    assert (run / "checkpoint.npz").read_bytes() == before
    monkeypatch.undo()
    assert load_checkpoint(run).epoch == 1


def test_interrupt_during_write_is_atomic_too(trainer, data, tmp_path, monkeypatch):
    def interrupted_savez(f, **arrays):
        raise KeyboardInterrupt

    monkeypatch.setattr(ckpt_io.np, "savez", interrupted_savez)
    with pytest.raises(KeyboardInterrupt):
        save_checkpoint(tmp_path / "run", trainer.to_checkpoint(codec_info(data)))
    assert list((tmp_path / "run").iterdir()) == []


def test_missing_and_foreign_files_are_clear_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no checkpoint at"):
        load_checkpoint(tmp_path / "nowhere")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="is not a minigan checkpoint"):
        load_checkpoint(tmp_path / "junk.npz")
    np.savez(tmp_path / "other.npz", x=np.zeros(2))
    with pytest.raises(ValueError, match="no 'minigan-checkpoint/1' marker"):
        load_checkpoint(tmp_path / "other.npz")


def test_a_checkpoint_saved_mid_run_leaves_measuring_to_its_readers(trainer, data, tmp_path):
    # A step since the last measurement: the averaged generator's statistics are stale, and the
    # checkpoint written after every epoch saves them as such instead of spending 16 forward passes.
    ck = trainer.to_checkpoint(codec_info(data))
    assert not ck.generator_avg_measured
    save_checkpoint(tmp_path / "mid", ck)
    loaded = load_checkpoint(tmp_path / "mid")
    assert not loaded.generator_avg_measured
    restored = GANTrainer.from_checkpoint(loaded)
    bn = [m for m in restored.sampler().modules() if hasattr(m, "running_var")]
    expected = [m for m in trainer.sampler().modules() if hasattr(m, "running_var")]
    assert bn and all(np.array_equal(a.running_var, b.running_var) for a, b in zip(bn, expected))
    # The last checkpoint of a run measures: what a reader gets without measuring.
    final = trainer.to_checkpoint(codec_info(data), measure=True)
    assert final.generator_avg_measured
    for key, value in trainer.G_avg.state_dict().items():
        np.testing.assert_array_equal(final.generator_avg[key], value)
    # A file from before the flag existed always held measured statistics.
    arrays = dict(np.load(save_checkpoint(tmp_path / "old", final)))
    del arrays["G_avg_measured"]
    np.savez(tmp_path / "old" / "checkpoint.npz", **arrays)
    assert load_checkpoint(tmp_path / "old").generator_avg_measured
