"""The data's row-to-row tremble (`minigan.data.tremble`): loops, what it measures, and the codec that
carries it into checkpoints."""
import numpy as np
import pytest

from minigan.data import tssi
from minigan.data.codec import Codec
from minigan.data.prepare import prepare_synthetic
from minigan.data.tremble import image_tremble, row_tremble, tremble_naive


def test_it_equals_the_loops(rng):
    seqs = rng.standard_normal((3, 9, 25, 3)) * rng.uniform(0.001, 0.05, (25, 3))
    np.testing.assert_allclose(row_tremble(seqs), tremble_naive(seqs), rtol=1e-12, atol=0)


def test_it_is_the_std_of_white_noise_on_a_smooth_motion(rng):
    """A joint moving along a straight line and a parabola, with white noise of a known std per axis
    and joint on every row: the measure gives that std back (the motion's second difference is
    constant and nearly zero), to the sampling error of 40,000 rows."""
    t = np.linspace(0, 1, 64)[None, :, None, None]  # (1, 64, 1, 1)
    motion = 0.3 * t + 0.2 * t ** 2 + rng.uniform(-1, 1, (1, 1, 25, 3))  # (1, 64, 25, 3)
    std = rng.uniform(0.002, 0.03, (25, 3))  # metres
    seqs = motion + std * rng.standard_normal((640, 64, 25, 3))  # (640, 64, 25, 3)
    np.testing.assert_allclose(row_tremble(seqs), std.T, rtol=0.03)
    still = np.broadcast_to(motion, (2, 64, 25, 3))
    assert row_tremble(still).max() < 1e-4 * std.min()


def test_it_refuses_what_is_not_sequences_of_rows():
    with pytest.raises(ValueError, match=r"row_tremble: expected sequences of shape \(N, H, 25, 3\)"):
        row_tremble(np.zeros((2, 64, 24, 3)))
    with pytest.raises(ValueError, match="H >= 3"):
        row_tremble(np.zeros((2, 2, 25, 3)))


def test_the_embedded_data_trembles_more_at_the_hands_than_at_the_trunk():
    """The synthetic Kinect noise is ten times larger at the hands than at the trunk
    (`synthetic_views.NOISE_CM`); the measure, taken on the decoded images, says so."""
    ds = prepare_synthetic(n_per_class=6, actions=(8, 23), progress=False)
    tremble = image_tremble(ds.images, ds.scaler, ds.order)  # (3, 25) metres
    trunk, hands = [0, 1, 20, 2, 3], [7, 11, 21, 23]
    assert tremble.shape == (3, 25)
    assert tremble[:, hands].mean() > 3 * tremble[:, trunk].mean()
    assert 0.0005 < tremble[:, trunk].mean() < 0.01  # a few millimetres, as the noise model's


def test_the_codec_carries_it_into_a_checkpoint_and_back():
    ds = prepare_synthetic(n_per_class=4, actions=(8, 23), progress=False)
    codec = Codec.of(ds)
    train = ds.images[ds.is_train]
    np.testing.assert_allclose(codec.tremble, image_tremble(train, ds.scaler, ds.order), rtol=1e-12)
    back = Codec.from_info(codec.to_info())
    np.testing.assert_array_equal(back.tremble, codec.tremble)
    old = codec.to_info()
    del old["tremble"]  # a checkpoint from before the tremble was stored
    assert Codec.from_info(old).tremble is None
    with pytest.raises(ValueError, match=r"expected a tremble of shape \(3, 25\)"):
        Codec.from_info({**codec.to_info(), "tremble": [[0.0] * 25] * 2})


def test_each_image_row_is_one_frame():
    """The measure decodes one frame per image row: the rows the joint noise draws on."""
    ds = prepare_synthetic(n_per_class=2, actions=(8,), progress=False)
    seqs = tssi.decode(ds.images, ds.scaler, ds.order, frames=ds.images.shape[2])
    np.testing.assert_array_equal(image_tremble(ds.images, ds.scaler, ds.order), row_tremble(seqs))
