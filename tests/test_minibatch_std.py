"""D's minibatch standard-deviation option: kernel, loop reference, finite differences, torch twin."""
import numpy as np
import pytest
from twin_checks import assert_parameter_grads_match, random_affine

from minigan.models import Discriminator
from minigan.models.torch_twin import torch_minibatch_std, twin_of
from minigan.nn import BCELoss, MinibatchStd, gradcheck, numerical_gradient, rel_error
from minigan.nn.functional.minibatch_std import (
    group_size,
    minibatch_std_backward,
    minibatch_std_forward,
    minibatch_std_naive,
)


@pytest.mark.parametrize("n, group", [(8, 4), (6, 4), (5, 4), (4, 8)])
def test_kernel_equals_the_loop_reference(n, group, rng):
    x = rng.standard_normal((n, 3, 2, 3))
    dout = rng.standard_normal((n, 4, 2, 3))
    out, cache = minibatch_std_forward(x, group)
    ref_out, ref_dx = minibatch_std_naive(x, dout, group)
    assert rel_error(out, ref_out) < 1e-12
    assert rel_error(minibatch_std_backward(dout, cache), ref_dx) < 1e-12


def test_groups_divide_the_batch():
    # 5 has no divisor between 2 and 4: its groups are single samples.
    assert [group_size(n, 4) for n in (64, 8, 6, 5, 3, 1)] == [4, 4, 3, 1, 3, 1]


@pytest.mark.parametrize("n", [8, 6])
def test_backward_matches_finite_differences(n, rng):
    x = rng.standard_normal((n, 3, 2, 2))
    dout = rng.standard_normal((n, 4, 2, 2))
    _, cache = minibatch_std_forward(x, 4)
    numeric = numerical_gradient(lambda: minibatch_std_forward(x, 4)[0], x, dout)
    np.testing.assert_allclose(minibatch_std_backward(dout, cache), numeric, rtol=1e-7, atol=1e-9)
    _, ref_dx = minibatch_std_naive(x, dout, 4)
    np.testing.assert_allclose(ref_dx, numeric, rtol=1e-7, atol=1e-9)


def test_layer_matches_torch(torch, rng):
    x = rng.standard_normal((8, 5, 4, 4))
    dout = rng.standard_normal((8, 6, 4, 4))
    m = MinibatchStd(4)
    out = m(x)
    dx = m.backward(dout)
    tx = torch.from_numpy(x).requires_grad_(True)
    tout = torch_minibatch_std(torch, tx, 4)
    tout.backward(torch.from_numpy(dout))
    np.testing.assert_allclose(out, tout.detach().numpy(), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(dx, tx.grad.numpy(), rtol=1e-10, atol=1e-12)


def test_module_gradcheck_and_errors(rng):
    errors = gradcheck(MinibatchStd(4), rng.standard_normal((8, 3, 2, 2)), seed=2)
    assert errors["input"] < 1e-7
    with pytest.raises(ValueError, match="MinibatchStd: group must be at least 2"):
        MinibatchStd(1)
    with pytest.raises(ValueError, match=r"MinibatchStd: expected input of shape \(N, C, H, W\)"):
        MinibatchStd(4)(rng.standard_normal((8, 3)))


def test_discriminator_with_minibatch_std_matches_torch(torch, rng):
    D = Discriminator(num_classes=3, width=8, projection=True, minibatch_std=4,
                      rng=np.random.default_rng(5)).double()
    random_affine(D, rng)
    # The head weight of the extra channel as large as the others, so a wrong gradient shows.
    D.head[0].weight.data[:, -1] = rng.normal(0, 0.5, D.head[0].weight.shape[2:])
    assert D.head[0].weight.shape == (1, 8 * 8 + 1, 4, 4)
    twin = twin_of(torch, D)
    x = rng.uniform(-1, 1, (8, 3, 64, 64))
    labels = np.array([2, 0, 1, 2, 2, 0, 1, 1])
    target = np.array([1.0, 0.0] * 4)
    bce, tbce = BCELoss(), torch.nn.BCELoss()
    loss = bce(D(x, labels), target)
    dx = D.backward(bce.backward())
    tx = torch.from_numpy(x).requires_grad_(True)
    tloss = tbce(twin(tx, torch.from_numpy(labels)), torch.from_numpy(target))
    tloss.backward()
    np.testing.assert_allclose(loss, tloss.item(), rtol=1e-10)
    np.testing.assert_allclose(dx, tx.grad.numpy(), rtol=1e-8, atol=1e-8 * np.abs(dx).max())
    assert_parameter_grads_match(D, twin)


def test_discriminator_without_it_is_unchanged():
    plain = Discriminator(num_classes=3, width=8, rng=np.random.default_rng(1))
    assert plain.head[0].weight.shape == (1, 64, 4, 4) and plain.config["minibatch_std"] == 0
