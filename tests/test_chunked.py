"""The evaluation's per-image steps run a block of images (or frames) at a time, to keep their
temporaries small; a block boundary must change no number, to the last bit."""
import numpy as np
import pytest

from minigan import classifier, skeleton
from minigan.data import tssi
from minigan.metrics import checkerboard, motion
from minigan.skeleton import BONES


@pytest.fixture
def sequences():
    rng = np.random.default_rng(0)
    walk = np.cumsum(rng.normal(0, 0.01, (7, 30, 25, 3)), axis=1)  # (7, 30, 25, 3) metres
    return walk + rng.normal(0, 0.3, (7, 1, 25, 3))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_xyz_norm_is_numpys_norm(dtype):
    d = np.random.default_rng(3).normal(0, 1, (1000, 7, 3)).astype(dtype)
    got = skeleton.xyz_norm(d)
    assert got.dtype == dtype
    np.testing.assert_array_equal(got, np.linalg.norm(d, axis=-1))


def _norm_lengths(seq):
    return np.linalg.norm(seq[..., BONES[:, 0], :] - seq[..., BONES[:, 1], :], axis=-1)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_bone_lengths_are_the_norms_whatever_the_blocks(sequences, monkeypatch, dtype):
    seq = sequences.astype(dtype)
    expected = _norm_lengths(seq)  # (7, 30, 24)
    for rows in (1 << 14, 37, 1):  # one block, blocks cutting sequences mid-way, a frame per block
        monkeypatch.setattr(skeleton, "_BONE_ROWS", rows)
        got = skeleton.bone_lengths(seq)
        assert got.shape == expected.shape and got.dtype == expected.dtype
        np.testing.assert_array_equal(got, expected)
        # Statistics over time sum in the same order as over the norm's result (its memory layout).
        np.testing.assert_array_equal(got.std(axis=1), expected.std(axis=1))
    np.testing.assert_array_equal(skeleton.bone_lengths(seq[0, 0]), expected[0, 0])  # one skeleton (25, 3)
    with pytest.raises(ValueError, match=r"expected skeletons of shape \(..., 25, 3\)"):
        skeleton.bone_lengths(seq[..., :2])


def test_joint_speeds_and_motion_quality_whatever_the_blocks(sequences, monkeypatch):
    expected = np.linalg.norm(np.diff(sequences, axis=1), axis=-1) * motion.FPS  # (7, 29, 25)
    quality = motion.motion_quality(sequences)
    for n in (64, 3, 1):
        monkeypatch.setattr(motion, "_SPEED_SEQUENCES", n)
        np.testing.assert_array_equal(motion.joint_speeds(sequences), expected)
        assert motion.motion_quality(sequences) == quality


def test_checkerboard_energy_whatever_the_blocks(monkeypatch):
    images = np.random.default_rng(1).uniform(-1, 1, (9, 3, 8, 6)).astype(np.float32)
    images[4] = 0.25  # a constant image: share 0
    whole = checkerboard.checkerboard_energy(images)
    for block_bytes in (3 * 8 * 6 * 16 * 4, 1):  # four images per block; one per block
        monkeypatch.setattr(checkerboard, "_BLOCK_BYTES", block_bytes)
        np.testing.assert_array_equal(checkerboard.checkerboard_energy(images), whole)
    assert whole[4] == 0 and whole.shape == (9,)


def test_decode_and_rescale_whatever_the_blocks(monkeypatch):
    rng = np.random.default_rng(2)
    images = rng.uniform(-1, 1, (11, 3, 64, 64)).astype(np.float32)
    source = tssi.Scaler([-1.0, -0.5, 0.0], [1.0, 1.5, 2.0])
    target = tssi.Scaler([-1.2, -0.4, 0.1], [0.9, 1.6, 2.2])
    seqs, rescaled = tssi.decode(images, source), classifier.rescale_images(images, source, target)
    assert seqs.shape == (11, tssi.FRAMES, 25, 3) and seqs.dtype == np.float32
    assert rescaled.shape == images.shape and rescaled.dtype == np.float32
    for n in (4, 1):
        monkeypatch.setattr(tssi, "_DECODE_BLOCK", n)
        monkeypatch.setattr(classifier, "_RESCALE_BLOCK", n)
        np.testing.assert_array_equal(tssi.decode(images, source), seqs)
        np.testing.assert_array_equal(classifier.rescale_images(images, source, target), rescaled)
    # Each block is the whole computation on its images: one image alone decodes the same.
    np.testing.assert_array_equal(tssi.decode(images[5:6], source), seqs[5:6])
