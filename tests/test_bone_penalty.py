"""The bone-stretch penalty of G's loss: loops, finite differences, torch, and what it measures."""
import numpy as np
import pytest

from minigan.data import tssi
from minigan.data.codec import Codec
from minigan.metrics.motion import bone_length_consistency
from minigan.nn import numerical_gradient
from minigan.skeleton import BONES
from minigan.train.bone_penalty import (
    BonePenalty,
    bone_matrix,
    bone_penalty_backward,
    bone_penalty_forward,
    bone_penalty_naive,
)


@pytest.fixture
def codec():
    scaler = tssi.Scaler(data_min=[-0.9, -1.1, -0.5], data_max=[0.8, 0.9, 0.7])
    return Codec(actions=[1, 2], class_names=["a", "b"], scaler=scaler)


def test_bone_matrix_gives_the_decoded_bone_vectors(codec, rng):
    images = rng.uniform(-1, 1, (2, 3, 64, 64))
    seqs = tssi.decode(images, codec.scaler, codec.order, frames=64).astype(np.float64)  # (N, 64, 25, 3)
    bones = seqs[:, :, BONES[:, 0]] - seqs[:, :, BONES[:, 1]]  # (N, 64, 24, 3)
    P = bone_matrix(codec.order, 64)  # (64, 24)
    half_span = 0.5 * codec.scaler._range()[1]
    direct = (images @ P) * half_span[None, :, None, None]  # (N, 3, 64, 24)
    np.testing.assert_allclose(direct.transpose(0, 2, 3, 1), bones, rtol=1e-5, atol=1e-6)


def test_value_equals_the_loops_and_the_metric(codec, rng):
    images = rng.uniform(-1, 1, (3, 3, 64, 64))
    pen = BonePenalty(codec, np.float64)
    value, _ = bone_penalty_forward(images, pen.P, pen.half_span)
    assert value == pytest.approx(bone_penalty_naive(images, pen.P, pen.half_span), rel=1e-12)
    # The evaluation's bone-length std over time, measured on the image's 64 rows, squared per bone.
    seqs = tssi.decode(images, codec.scaler, codec.order, frames=64).astype(np.float64)
    bones = seqs[:, :, BONES[:, 0]] - seqs[:, :, BONES[:, 1]]  # (N, T, 24, 3) metres
    lengths = np.linalg.norm(bones, axis=-1) * 100  # (N, T, 24) cm
    assert value == pytest.approx((lengths.std(axis=1) ** 2).mean(), rel=1e-5)
    assert np.sqrt(value) >= bone_length_consistency(seqs)["std_cm"] - 1e-9  # RMS >= mean


def test_rigid_bodies_cost_nothing(codec):
    # The same pose in every row: no bone changes length.
    row = np.random.default_rng(0).uniform(-1, 1, (1, 3, 1, 64))
    images = np.repeat(row, 64, axis=2)
    value, grad = BonePenalty(codec, np.float64)(images)
    assert value < 1e-20 and np.abs(grad).max() < 1e-9


def test_gradient_matches_finite_differences(codec, rng):
    images = rng.uniform(-1, 1, (2, 3, 64, 64))
    pen = BonePenalty(codec, np.float64)
    _, grad = pen(images)
    idx = rng.choice(images.size, 40, replace=False)
    numeric = numerical_gradient(lambda: np.array(bone_penalty_forward(images, pen.P, pen.half_span)[0]),
                                 images, np.array(1.0), indices=idx)
    # The penalty of random images is ~1e3 cm^2, so centred differences carry ~1e-16 * 1e3 / 1e-6 of
    # round-off: the absolute tolerance is relative to the largest gradient entry.
    np.testing.assert_allclose(grad.reshape(-1)[idx], numeric.reshape(-1)[idx], rtol=1e-6,
                               atol=1e-7 * np.abs(grad).max())


def test_gradient_matches_torch(torch, codec, rng):
    images = rng.uniform(-1, 1, (2, 3, 64, 64))
    pen = BonePenalty(codec, np.float64)
    value, grad = pen(images)
    t = torch.from_numpy(images).requires_grad_(True)
    b = (t @ torch.from_numpy(pen.P)) * torch.from_numpy(pen.half_span)[None, :, None, None]
    L = 100 * torch.sqrt((b**2).sum(1) + 1e-12)  # (N, H, 24) cm
    tvalue = ((L - L.mean(1, keepdim=True)) ** 2).mean()
    tvalue.backward()
    assert value == pytest.approx(tvalue.item(), rel=1e-12)
    np.testing.assert_allclose(grad, t.grad.numpy(), rtol=1e-9, atol=1e-12 * np.abs(grad).max())
    _, cache = bone_penalty_forward(images, pen.P, pen.half_span)
    np.testing.assert_allclose(bone_penalty_backward(cache, pen.P, pen.half_span, dloss=2.0), 2 * grad)


def test_float32_in_float32_out(codec, rng):
    images = rng.uniform(-1, 1, (2, 3, 64, 64)).astype(np.float32)
    _, grad = BonePenalty(codec)(images)
    assert grad.dtype == np.float32 and grad.shape == images.shape
