"""Reshape and Flatten: torch's Unflatten / Flatten, gradients reshaped back, bad input."""
import numpy as np
import pytest

from minigan.nn.gradcheck import gradcheck
from minigan.nn.shape import Flatten, Reshape


@pytest.mark.parametrize("N", [1, 3])
def test_reshape_matches_torch_unflatten(torch, rng, N):
    x = rng.standard_normal((N, 12, 1, 1))
    layer = Reshape(3, 2, 2)
    out = layer(x)
    dout = rng.standard_normal(out.shape)
    dx = layer.backward(dout)
    xt = torch.from_numpy(x).requires_grad_()
    ref = torch.nn.Sequential(torch.nn.Flatten(), torch.nn.Unflatten(1, (3, 2, 2)))(xt)
    ref.backward(torch.from_numpy(dout))
    assert out.shape == (N, 3, 2, 2)
    np.testing.assert_array_equal(out, ref.detach().numpy())
    np.testing.assert_array_equal(dx, xt.grad.numpy())


@pytest.mark.parametrize("start_dim, end_dim", [(1, -1), (0, -1), (1, 2), (2, 3), (-2, -1), (3, 3)])
def test_flatten_matches_torch(torch, rng, start_dim, end_dim):
    x = rng.standard_normal((3, 2, 5, 7))
    layer = Flatten(start_dim, end_dim)
    out = layer(x)
    dout = rng.standard_normal(out.shape)
    dx = layer.backward(dout)
    xt = torch.from_numpy(x).requires_grad_()
    ref = torch.nn.Flatten(start_dim, end_dim)(xt)
    ref.backward(torch.from_numpy(dout))
    assert out.shape == tuple(ref.shape)
    np.testing.assert_array_equal(out, ref.detach().numpy())
    np.testing.assert_array_equal(dx, xt.grad.numpy())


def test_gradcheck(rng):
    gradcheck(Reshape(7, 5), rng.standard_normal((3, 5, 7)), seed=8)
    gradcheck(Flatten(), rng.standard_normal((1, 2, 5, 7)), seed=9)


def test_bad_input(rng):
    with pytest.raises(ValueError, match=r"Reshape.*\(3, 8192, 1, 2\).*\(N, 512, 4, 4\)"):
        Reshape(512, 4, 4)(np.zeros((3, 8192, 1, 2), dtype=np.float32))
    with pytest.raises(ValueError, match="Reshape"):
        Reshape(0, 4)
    with pytest.raises(ValueError, match=r"Flatten.*start_dim=4.*\(3, 2, 5, 7\)"):
        Flatten(4)(rng.standard_normal((3, 2, 5, 7)))
    with pytest.raises(ValueError, match=r"Flatten.*int64"):
        Flatten()(np.zeros((3, 2), dtype=np.int64))
    with pytest.raises(RuntimeError, match="before forward"):
        Reshape(4).backward(np.zeros((2, 4)))
    layer = Reshape(2, 2)
    layer(rng.standard_normal((3, 4)))
    with pytest.raises(ValueError, match=r"Reshape.*\(3, 2, 2\).*\(3, 4\)"):
        layer.backward(np.zeros((3, 4)))
