"""BatchNorm2d: finite differences (train and eval), torch (outputs, gradients, running statistics),
state dicts both ways, bad input."""
from collections import OrderedDict

import numpy as np
import pytest

from minigan.nn.batchnorm import BatchNorm2d
from minigan.nn.functional.batchnorm import batchnorm2d_backward, batchnorm2d_forward
from minigan.nn.gradcheck import gradcheck


def random_bn(rng, C, dtype=np.float64, **kwargs):
    bn = BatchNorm2d(C, dtype=dtype, **kwargs)
    if bn.affine:
        bn.weight.data = (rng.uniform(0.5, 2.0, C) * rng.choice([-1, 1], C)).astype(dtype)
        bn.bias.data = rng.standard_normal(C).astype(dtype)
    return bn


def to_torch_bn(torch, bn):
    ref = torch.nn.BatchNorm2d(bn.num_features, eps=bn.eps, momentum=bn.momentum, affine=bn.affine,
                               track_running_stats=bn.track_running_stats)
    ref = ref.double() if bn._dtype() == np.float64 else ref
    ref.load_state_dict({k: torch.from_numpy(np.array(v)) for k, v in bn.state_dict().items()})
    return ref


@pytest.mark.parametrize("shape", [(3, 4, 5, 7), (1, 3, 3, 8), (3, 2, 1, 1)])
def test_gradcheck_train(rng, shape):
    bn = random_bn(rng, shape[1])
    x = 2.0 * rng.standard_normal(shape) + 0.5
    errors = gradcheck(bn, x, seed=1)
    assert set(errors) == {"input", "weight", "bias"}


@pytest.mark.parametrize("shape", [(3, 4, 5, 7), (1, 3, 3, 8), (1, 2, 1, 1)])
def test_gradcheck_eval_with_random_running_stats(rng, shape):
    bn = random_bn(rng, shape[1])
    bn._set_buffer("running_mean", rng.standard_normal(shape[1]))
    bn._set_buffer("running_var", rng.uniform(0.2, 3.0, shape[1]))
    bn.eval()
    gradcheck(bn, rng.standard_normal(shape), seed=2)


def test_gradcheck_without_affine(rng):
    bn = BatchNorm2d(3, affine=False, dtype=np.float64)
    assert list(bn.named_parameters()) == []
    gradcheck(bn, rng.standard_normal((3, 3, 5, 7)), seed=4)


def test_train_backward_is_not_the_affine_one(rng):
    # Through the batch statistics dx is orthogonal to constants and (with eps = 0) to xhat per channel.
    x = rng.standard_normal((3, 2, 5, 7))
    out, _, _, cache = batchnorm2d_forward(x, np.ones(2), np.zeros(2), None, None, True, eps=0.0)
    dx, _, _ = batchnorm2d_backward(rng.standard_normal(x.shape), cache)
    np.testing.assert_allclose(dx.sum(axis=(0, 2, 3)), 0, atol=1e-12)
    np.testing.assert_allclose((dx * out).sum(axis=(0, 2, 3)), 0, atol=1e-12)


@pytest.mark.parametrize("dtype, tol", [(np.float64, 1e-8), (np.float32, 1e-4)])
@pytest.mark.parametrize("shape", [(3, 4, 5, 7), (1, 3, 3, 8)])
def test_matches_torch_over_train_steps_then_eval(torch, rng, dtype, tol, shape):
    C = shape[1]
    bn = random_bn(rng, C, dtype=dtype)
    ref = to_torch_bn(torch, bn)
    for step in range(1, 5):
        training = step <= 3  # three train steps, then one eval step
        bn.train(training)
        ref.train(training)
        x = (3.0 * rng.standard_normal(shape) + rng.standard_normal((1, C, 1, 1))).astype(dtype)
        dout = rng.standard_normal(shape).astype(dtype)
        bn.zero_grad()
        out = bn(x)
        dx = bn.backward(dout)
        xt = torch.from_numpy(x).requires_grad_()
        ref.zero_grad()
        ref_out = ref(xt)
        ref_out.backward(torch.from_numpy(dout))
        assert out.dtype == dtype and dx.dtype == dtype and bn.running_var.dtype == dtype
        np.testing.assert_allclose(out, ref_out.detach().numpy(), rtol=tol, atol=tol)
        np.testing.assert_allclose(dx, xt.grad.numpy(), rtol=tol, atol=tol)
        np.testing.assert_allclose(bn.weight.grad, ref.weight.grad.numpy(), rtol=tol, atol=tol)
        np.testing.assert_allclose(bn.bias.grad, ref.bias.grad.numpy(), rtol=tol, atol=tol)
        np.testing.assert_allclose(bn.running_mean, ref.running_mean.numpy(), rtol=tol, atol=tol)
        np.testing.assert_allclose(bn.running_var, ref.running_var.numpy(), rtol=tol, atol=tol)
        assert int(bn.num_batches_tracked) == int(ref.num_batches_tracked) == min(step, 3)


@pytest.mark.parametrize("shape", [(3, 4, 2, 5), (3, 4, 9, 8)])
def test_both_per_channel_sum_paths_match_torch(torch, rng, shape):
    # The kernel sums per channel one way below 64 pixels per image and another way above.
    bn = random_bn(rng, shape[1])
    ref = to_torch_bn(torch, bn)
    x = 2.0 * rng.standard_normal(shape) + rng.standard_normal((1, shape[1], 1, 1))
    dout = rng.standard_normal(shape)
    bn.zero_grad()
    out = bn(x)
    dx = bn.backward(dout)
    xt = torch.from_numpy(x).requires_grad_()
    ref_out = ref(xt)
    ref_out.backward(torch.from_numpy(dout))
    np.testing.assert_allclose(out, ref_out.detach().numpy(), rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(dx, xt.grad.numpy(), rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(bn.weight.grad, ref.weight.grad.numpy(), rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(bn.bias.grad, ref.bias.grad.numpy(), rtol=1e-8, atol=1e-8)


def test_cumulative_average_with_momentum_none(torch, rng):
    bn = random_bn(rng, 2, momentum=None)
    ref = to_torch_bn(torch, bn)
    for _ in range(3):
        x = rng.standard_normal((3, 2, 5, 7)) + rng.standard_normal()
        bn(x)
        ref(torch.from_numpy(x))
    np.testing.assert_allclose(bn.running_mean, ref.running_mean.numpy(), rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(bn.running_var, ref.running_var.numpy(), rtol=1e-8, atol=1e-8)


def test_no_running_stats_uses_batch_statistics_in_eval(torch, rng):
    bn = random_bn(rng, 3, track_running_stats=False).eval()
    ref = to_torch_bn(torch, bn).eval()
    assert list(bn.state_dict()) == list(ref.state_dict()) == ["weight", "bias"]
    x = rng.standard_normal((3, 3, 5, 7))
    np.testing.assert_allclose(bn(x), ref(torch.from_numpy(x)).detach().numpy(), rtol=1e-8, atol=1e-8)


def test_state_dict_round_trip_with_torch(torch, rng):
    bn = random_bn(rng, 5, dtype=np.float32)
    bn(rng.standard_normal((3, 5, 4, 6)).astype(np.float32))  # non-trivial running statistics
    sd = bn.state_dict()
    ref = torch.nn.BatchNorm2d(5)
    ref_sd = ref.state_dict()
    names = ["weight", "bias", "running_mean", "running_var", "num_batches_tracked"]
    assert list(sd) == list(ref_sd) == names
    for key in sd:
        assert sd[key].shape == tuple(ref_sd[key].shape), key
        assert sd[key].dtype == ref_sd[key].numpy().dtype, key
    ref.load_state_dict(OrderedDict((k, torch.from_numpy(v)) for k, v in sd.items()))
    ref.running_mean += 1.0  # change it on the torch side, then bring it back
    back = BatchNorm2d(5).load_state_dict({k: v.numpy() for k, v in ref.state_dict().items()})
    for key, value in back.state_dict().items():
        np.testing.assert_array_equal(value, ref.state_dict()[key].numpy())
    np.testing.assert_array_equal(back.running_mean, sd["running_mean"] + 1.0)
    assert int(back.num_batches_tracked) == 1


def test_buffers_are_replaced_not_mutated(rng):
    bn = BatchNorm2d(2, dtype=np.float64)
    before = bn.running_mean
    bn(rng.standard_normal((3, 2, 5, 7)) + 3.0)
    assert np.all(before == 0) and not np.allclose(bn.running_mean, 0)
    assert bn.state_dict()["running_mean"] is not bn.running_mean
    np.testing.assert_array_equal(bn.state_dict()["running_mean"], bn.running_mean)


def test_bad_input(rng):
    bn = BatchNorm2d(3)
    with pytest.raises(ValueError, match=r"BatchNorm2d.*\(N, C, H, W\).*\(2, 3, 5\)"):
        bn(rng.standard_normal((2, 3, 5)).astype(np.float32))
    with pytest.raises(ValueError, match=r"BatchNorm2d.*3 channels.*\(2, 4, 5, 7\)"):
        bn(rng.standard_normal((2, 4, 5, 7)).astype(np.float32))
    with pytest.raises(ValueError, match=r"BatchNorm2d.*float64.*float32"):
        bn(rng.standard_normal((2, 3, 5, 7)))
    with pytest.raises(ValueError, match=r"BatchNorm2d.*more than 1 value per channel.*\(1, 3, 1, 1\)"):
        bn(np.ones((1, 3, 1, 1), dtype=np.float32))
    assert int(bn.num_batches_tracked) == 0  # the rejected batch did not count
    bn.eval()(np.ones((1, 3, 1, 1), dtype=np.float32))  # one value per channel is fine in eval mode
    with pytest.raises(RuntimeError, match="before forward"):
        BatchNorm2d(3).backward(np.zeros((2, 3, 5, 7), dtype=np.float32))
    bn.train()(rng.standard_normal((2, 3, 5, 7)).astype(np.float32))
    with pytest.raises(ValueError, match=r"BatchNorm2d.*\(2, 3, 5, 7\).*\(2, 3, 7, 5\)"):
        bn.backward(np.zeros((2, 3, 7, 5), dtype=np.float32))
