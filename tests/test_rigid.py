"""Rigid decoding: every bone at a given length along its raw direction, the root kept; the codec's
mean bone lengths in checkpoints old and new; `sample --rigid` and `evaluate --rigid` end to end."""
import json

import numpy as np
import pytest

from minigan.cli import main
from minigan.data.codec import Codec, codec_from_info, codec_info
from minigan.data.prepare import prepare_synthetic
from minigan.data.rigid import mean_bone_lengths, rigid, rigid_naive
from minigan.metrics import motion_quality
from minigan.sampling import generate_images, sample
from minigan.skeleton import BONES, PARENTS, bone_lengths
from minigan.train import load_checkpoint, load_generator, save_checkpoint

# Without the kinematic output: the older checkpoints below, without stored lengths, predate it.
SMALL = ["--preset", "tiny", "--epochs", "1", "--n-per-class", "4", "--batch-size", "8", "--width", "8",
         "--d-width", "2", "--dim-z", "8", "--g-kinematic", "off", "--no-progress"]


@pytest.fixture
def seqs(rng):
    """Stretching skeletons: a random pose plus noise, so every bone changes length over time."""
    pose = rng.normal(scale=0.3, size=(1, 1, 25, 3))
    return pose + rng.normal(scale=0.05, size=(3, 7, 25, 3))  # (3, 7, 25, 3) float64


@pytest.fixture
def lengths(rng):
    return rng.uniform(0.05, 0.5, size=len(BONES))  # (24,)


def _directions(x):
    offsets = x[..., BONES[:, 0], :] - x[..., BONES[:, 1], :]  # (N, T, 24, 3)
    return offsets / np.linalg.norm(offsets, axis=-1, keepdims=True)


def test_every_bone_gets_its_length_and_keeps_its_direction(seqs, lengths):
    out = rigid(seqs, lengths)
    assert out.shape == seqs.shape and out.dtype == np.float64
    assert np.ptp(bone_lengths(seqs), axis=1).min() > 1e-3  # the input really stretches
    np.testing.assert_allclose(bone_lengths(out), np.broadcast_to(lengths, (3, 7, 24)), rtol=0, atol=1e-6)
    np.testing.assert_allclose(_directions(out), _directions(seqs), rtol=0, atol=1e-9)
    np.testing.assert_array_equal(out[:, :, 0], seqs[:, :, 0])  # the root stays where it was
    np.testing.assert_allclose(rigid(out, lengths), out, rtol=0, atol=1e-12)  # idempotent


def test_rigid_equals_its_loop_reference(seqs, lengths):
    np.testing.assert_allclose(rigid(seqs, lengths), rigid_naive(seqs, lengths), rtol=0, atol=1e-12)
    as32 = seqs.astype(np.float32)
    assert rigid(as32, lengths).dtype == rigid_naive(as32, lengths).dtype == np.float32


def test_the_lengths_of_a_rigid_body_are_its_own(seqs, lengths):
    body = rigid(seqs[:1, :1], lengths)  # (1, 1, 25, 3)
    moving = body + np.linspace(0, 1, 5)[None, :, None, None]  # (1, 5, 25, 3), a rigid translation
    np.testing.assert_allclose(mean_bone_lengths(moving), lengths, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rigid(moving, lengths), moving, rtol=0, atol=1e-12)


def test_a_zero_length_bone_keeps_its_raw_offset_and_carries_its_children(seqs, lengths):
    seqs = seqs.copy()
    hand, wrist = 7, 6  # joint 8 (left hand) on joint 7 (left wrist), 0-based
    assert PARENTS[hand] == wrist
    seqs[1, 2, hand] = seqs[1, 2, wrist]  # no direction for this bone in this frame
    out = rigid(seqs, lengths)
    assert np.all(np.isfinite(out))
    np.testing.assert_array_equal(out[1, 2, hand], out[1, 2, wrist])  # its raw (zero) offset
    np.testing.assert_allclose(out, rigid_naive(seqs, lengths), rtol=0, atol=1e-12)
    got = bone_lengths(out)  # (3, 7, 24)
    zero = np.flatnonzero(BONES[:, 0] == hand)[0]
    assert got[1, 2, zero] == 0
    mask = np.ones(got.shape, dtype=bool)
    mask[1, 2, zero] = False
    np.testing.assert_allclose(got[mask], np.broadcast_to(lengths, got.shape)[mask], rtol=0, atol=1e-6)


def test_bad_shapes_are_one_line_errors(seqs, lengths):
    with pytest.raises(ValueError, match=r"rigid: expected sequences of shape \(N, T, 25, 3\)"):
        rigid(seqs[0], lengths)
    with pytest.raises(ValueError, match="rigid: bone lengths must be 24 finite values"):
        rigid(seqs, lengths[:5])


@pytest.fixture(scope="module")
def data():
    return prepare_synthetic(n_per_class=3, actions=(9, 27), progress=False)


def test_the_codec_holds_the_training_splits_mean_lengths_and_survives_json(data):
    codec = Codec.of(data)
    train = data.images[data.is_train]
    np.testing.assert_allclose(codec.bone_lengths, mean_bone_lengths(data.decode(train)), rtol=1e-12)
    again = codec_from_info(json.loads(json.dumps(codec_info(data))))  # as a checkpoint stores it
    np.testing.assert_array_equal(again.bone_lengths, codec.bone_lengths)
    assert again.to_info() == codec.to_info() and len(codec.to_info()["bone_lengths"]) == 24
    out = again.decode(data.images[:2], rigid=True)  # (2, 100, 25, 3)
    np.testing.assert_allclose(bone_lengths(out), np.broadcast_to(codec.bone_lengths, (2, 100, 24)),
                               rtol=0, atol=1e-5)  # float32 output
    np.testing.assert_array_equal(data.decode(data.images[:2], rigid=True), out)
    np.testing.assert_array_equal(again.decode(data.images[:2]), data.decode(data.images[:2]))  # raw


def test_an_info_without_lengths_loads_and_refuses_rigid_decoding(data):
    old = {k: v for k, v in codec_info(data).items() if k != "bone_lengths"}
    codec = codec_from_info(old)
    assert codec.bone_lengths is None and "bone_lengths" not in codec.to_info()
    assert codec.to_info() == old
    codec.decode(data.images[:1])  # raw decoding is unaffected
    with pytest.raises(ValueError, match=r"^Codec.decode\(rigid=True\): no bone lengths in this codec"):
        codec.decode(data.images[:1], rigid=True)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    run = tmp_path_factory.mktemp("rigid") / "run"
    assert main(["train", *SMALL, "--out", str(run)]) == 0
    return run


def _drop_lengths(src, dst):
    ck = load_checkpoint(src)
    ck.data = {k: v for k, v in ck.data.items() if k != "bone_lengths"}
    save_checkpoint(dst, ck)
    return ck


def test_sample_rigid_writes_sequences_of_constant_bone_lengths(run, tmp_path, capsys):
    capsys.readouterr()
    assert main(["sample", "--checkpoint", str(run), "--action", "23", "--n", "2", "--rigid",
                 "--out", str(tmp_path / "s")]) == 0
    assert "decoded rigidly" in capsys.readouterr().out
    seqs = np.load(tmp_path / "s" / "A023_sequences.npy")  # (2, 100, 25, 3)
    assert (tmp_path / "s" / "A023_poses.png").stat().st_size > 0
    assert (tmp_path / "s" / "A023_sample0.gif").read_bytes()[:6] == b"GIF89a"
    # The same draws decoded raw (what `sample` without --rigid writes) stretch.
    G = load_generator(run)
    raw = sample(G, np.full(2, G.codec.class_of_action(23)), seed=0)  # (2, 100, 25, 3)
    assert np.ptp(bone_lengths(raw), axis=1).max() > 1e-3
    lengths = load_checkpoint(run).data["bone_lengths"]
    np.testing.assert_allclose(seqs, rigid(raw, lengths), rtol=0, atol=1e-5)
    # A one-epoch generator puts some joints exactly on their parent: those bones have no direction
    # and stay at length 0; every other bone has the training data's mean length in every frame.
    defined = bone_lengths(raw) > 0  # (2, 100, 24)
    assert defined.mean() > 0.5
    want = np.broadcast_to(lengths, (2, 100, 24))
    np.testing.assert_allclose(bone_lengths(seqs)[defined], want[defined], rtol=0, atol=1e-5)
    np.testing.assert_array_equal(bone_lengths(seqs)[~defined], 0)


def test_an_older_checkpoint_gets_its_lengths_from_its_training_data(run, tmp_path, capsys):
    stored = load_checkpoint(run).data["bone_lengths"]
    _drop_lengths(run, tmp_path / "old")
    assert load_generator(tmp_path / "old").codec.bone_lengths is None  # only when asked for
    G = load_generator(tmp_path / "old", for_rigid=True)
    np.testing.assert_allclose(G.codec.bone_lengths, stored, rtol=1e-12)  # the data remade alike
    labels = np.zeros(2, dtype=np.int64)
    np.testing.assert_allclose(sample(G, labels, rigid=True), rigid(sample(G, labels), stored),
                               rtol=0, atol=1e-5)
    with pytest.raises(ValueError, match=r"no bone lengths in this codec"):
        sample(load_generator(tmp_path / "old"), np.zeros(1, dtype=np.int64), rigid=True)
    # Training data that cannot be loaded: one line naming the checkpoint.
    ck = _drop_lengths(run, tmp_path / "lost")
    ck.config = {**ck.config, "data": str(tmp_path / "gone.npz")}
    save_checkpoint(tmp_path / "lost", ck)
    capsys.readouterr()
    assert main(["sample", "--checkpoint", str(tmp_path / "lost"), "--action", "23", "--rigid",
                 "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert str(tmp_path / "lost" / "checkpoint.npz") in err and "no bone lengths stored" in err, err


def test_evaluate_rigid_adds_a_separate_entry_and_leaves_the_raw_metrics(run, tmp_path, capsys):
    common = ["evaluate", "--checkpoint", str(run), "--n-per-class", "4", "--no-progress"]
    assert main([*common, "--json", str(tmp_path / "raw.json")]) == 0
    assert main([*common, "--json", str(tmp_path / "rigid.json"), "--rigid"]) == 0
    table = capsys.readouterr().out
    assert "rigid decoding (not in the paper)" in table
    raw, both = (json.loads((tmp_path / name).read_text()) for name in ("raw.json", "rigid.json"))
    assert "generated_rigid" not in raw
    assert both["generated"] == raw["generated"] and both["real"] == raw["real"]
    # The same samples as the raw column, decoded rigidly, measured by the same function.
    G = load_generator(run)
    labels = np.repeat(np.arange(G.codec.num_classes), 4)
    lengths = load_checkpoint(run).data["bone_lengths"]
    want = motion_quality(rigid(G.codec.decode(generate_images(G, labels, seed=0)), lengths))
    motion = both["generated_rigid"]["motion"]
    assert set(motion) == set(raw["generated"]["motion"]) == set(want)
    for key in want:
        np.testing.assert_allclose(motion[key], want[key], rtol=1e-6, atol=1e-9, err_msg=key)
    assert both["generated_rigid"]["bone_lengths_m"] == load_checkpoint(run).data["bone_lengths"]
    assert main([*common, "--json", str(tmp_path / "md.json"), "--rigid", "--markdown"]) == 0
    md = capsys.readouterr().out
    assert "| metric, rigid decoding (post-processing, not in the paper) | generated, rigid |" in md
    assert "| joint speed, mean (m/s) |" in md
