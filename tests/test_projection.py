"""The projection discriminator option: the kernel against loops, D against its torch twin, gradcheck."""
import numpy as np
import pytest
from twin_checks import assert_parameter_grads_match, random_affine

from minigan.models import Discriminator
from minigan.models.projection import (
    ClassProjection,
    projection_backward,
    projection_backward_naive,
    projection_forward,
    projection_forward_naive,
    projection_naive,
)
from minigan.models.torch_twin import twin_of
from minigan.nn import BCELoss, gradcheck, numerical_gradient, rel_error


def test_kernel_matches_the_loops(rng):
    h = rng.standard_normal((7, 11))
    labels = np.array([2, 0, 2, 4, 1, 2, 0])  # class 3 absent: its row gets no gradient
    weight = rng.standard_normal((5, 11))
    dout = rng.standard_normal(7)
    out, cache = projection_forward(h, labels, weight)
    dh, dweight = projection_backward(dout, cache)
    ref_out, ref_dh, ref_dweight = projection_naive(h, labels, weight, dout)
    assert rel_error(out, ref_out) < 1e-12
    assert rel_error(dh, ref_dh) < 1e-12
    assert rel_error(dweight, ref_dweight) < 1e-12
    assert np.all(dweight[3] == 0)
    # The loop references have the kernels' signatures: (out, cache), then (dh, dweight).
    ref_out2, ref_cache = projection_forward_naive(h, labels, weight)
    ref_dh2, ref_dweight2 = projection_backward_naive(dout, ref_cache)
    np.testing.assert_allclose(out, ref_out2, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dh, ref_dh2, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dweight, ref_dweight2, rtol=1e-12, atol=1e-12)


def test_loop_reference_matches_finite_differences(rng):
    h = rng.standard_normal((5, 4))
    labels = np.array([1, 0, 1, 2, 1])
    weight = rng.standard_normal((3, 4))
    dout = rng.standard_normal(5)
    out, cache = projection_forward_naive(h, labels, weight)
    dh, dweight = projection_backward_naive(dout, cache)
    f = lambda: projection_forward_naive(h, labels, weight)[0]  # noqa: E731 - reads the perturbed arrays
    np.testing.assert_allclose(dh, numerical_gradient(f, h, dout), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(dweight, numerical_gradient(f, weight, dout), rtol=1e-7, atol=1e-9)


def test_module_gradcheck_and_shape_errors(rng):
    m = ClassProjection(4, 6, std=1.0, rng=rng).double()
    labels = np.array([3, 1, 3])
    errors = gradcheck(m, rng.standard_normal((3, 6)), labels, seed=3)
    assert errors["input"] < 1e-7 and errors["weight"] < 1e-7
    message = r"ClassProjection: expected features of shape \(N, 6\), got \(3, 5\)"
    with pytest.raises(ValueError, match=message):
        m(rng.standard_normal((3, 5)), labels)


def test_other_weights_are_the_same_with_and_without_projection():
    plain = Discriminator(num_classes=5, width=8, rng=np.random.default_rng(3)).state_dict()
    proj = Discriminator(num_classes=5, width=8, projection=True, rng=np.random.default_rng(3)).state_dict()
    assert set(proj) - set(plain) == {"embed.weight"} and proj["embed.weight"].shape == (5, 8 * 8 * 16)
    for k, v in plain.items():
        np.testing.assert_array_equal(proj[k], v)


def _random_weights(D, rng):
    random_affine(D, rng)
    # A class vector as large as the head's weights, so the projection term moves the output.
    D.embed.weight.data = rng.normal(0, 0.05, D.embed.weight.shape)


def test_projection_discriminator_matches_torch(torch, rng):
    D = Discriminator(num_classes=5, width=8, projection=True, rng=np.random.default_rng(4)).double()
    _random_weights(D, rng)
    twin = twin_of(torch, D)
    x = rng.uniform(-1, 1, (4, 3, 64, 64))
    labels = np.array([4, 0, 4, 2])
    tx = torch.from_numpy(x).requires_grad_(True)
    bce, tbce = BCELoss(), torch.nn.BCELoss()
    target = np.array([1.0, 0.0, 1.0, 0.0])
    loss = bce(D(x, labels), target)
    dx = D.backward(bce.backward())
    tloss = tbce(twin(tx, torch.from_numpy(labels)), torch.from_numpy(target))
    tloss.backward()
    np.testing.assert_allclose(loss, tloss.item(), rtol=1e-10)
    np.testing.assert_allclose(dx, tx.grad.numpy(), rtol=1e-8, atol=1e-8 * np.abs(dx).max())
    assert_parameter_grads_match(D, twin)


def test_projection_discriminator_gradcheck(rng):
    # Two classes, both in the batch, so every probed entry of the class vectors has a gradient.
    D = Discriminator(num_classes=2, width=8, projection=True, rng=np.random.default_rng(4)).double()
    _random_weights(D, rng)
    x = rng.uniform(-1, 1, (3, 3, 64, 64))
    errors = gradcheck(D, x, np.array([1, 0, 1]), max_elements=4, seed=1)
    assert errors["input"] < 1e-6 and errors["embed.weight"] < 1e-6 and errors["stem.weight"] < 1e-6
