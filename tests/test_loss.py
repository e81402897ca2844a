"""BCELoss: finite differences (hard and soft targets), torch (including saturated inputs), bad input."""
import numpy as np
import pytest

from minigan.nn.functional.loss import bce_backward, bce_forward
from minigan.nn.gradcheck import gradcheck
from minigan.nn.loss import BCELoss


@pytest.mark.parametrize("shape", [(1,), (3, 1), (3, 2, 5, 7)])
@pytest.mark.parametrize("soft", [False, True])
def test_gradcheck(rng, shape, soft):
    x = rng.uniform(0.05, 0.95, shape)
    t = rng.uniform(0.0, 1.0, shape) if soft else rng.integers(0, 2, shape).astype(np.float64)
    errors = gradcheck(BCELoss(), x, t, seed=6)
    assert errors["input"] <= 1e-6


def run_both(torch, x, t, dloss):
    crit = BCELoss()
    loss = crit(x, t)
    dx = crit.backward(dloss)
    xt = torch.from_numpy(x).requires_grad_()
    ref = torch.nn.BCELoss()(xt, torch.from_numpy(t))
    ref.backward(torch.tensor(dloss, dtype=xt.dtype))
    return loss, dx, ref.detach().numpy(), xt.grad.numpy()


@pytest.mark.parametrize("dtype, tol", [(np.float64, 1e-8), (np.float32, 1e-4)])
def test_matches_torch(torch, rng, dtype, tol):
    x = rng.uniform(0.0, 1.0, (3, 1, 5, 7)).astype(dtype)
    t = rng.uniform(0.0, 1.0, x.shape).astype(dtype)
    t[0] = rng.integers(0, 2, t[0].shape)
    loss, dx, ref_loss, ref_dx = run_both(torch, x, t, -1.3)
    assert loss.shape == () and loss.dtype == dtype and dx.dtype == dtype
    np.testing.assert_allclose(loss, ref_loss, rtol=tol, atol=tol)
    np.testing.assert_allclose(dx, ref_dx, rtol=tol, atol=tol)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_saturated_inputs_match_torch(torch, dtype):
    # log(0) is clamped at -100 and the gradient's denominator at float32(1e-12): finite, and torch's.
    x = np.array([0.0, 1.0, 0.0, 1.0, 1e-30, 1.0 - 1e-7], dtype=dtype)
    t = np.array([1.0, 0.0, 0.0, 1.0, 1.0, 0.25], dtype=dtype)
    loss, dx, ref_loss, ref_dx = run_both(torch, x, t, 1.0)
    assert np.isfinite(loss) and np.all(np.isfinite(dx))
    np.testing.assert_allclose(loss, ref_loss, rtol=1e-12 if dtype == np.float64 else 1e-6)
    np.testing.assert_allclose(dx, ref_dx, rtol=1e-12 if dtype == np.float64 else 1e-6)
    # Completely wrong and saturated: each element's log is clamped, a loss of exactly 100.
    assert BCELoss()(np.array([0.0, 1.0], dtype=dtype), np.array([1.0, 0.0], dtype=dtype)) == 100.0


def test_kernel_level(rng):
    x = rng.uniform(0.1, 0.9, (4, 3))
    t = rng.uniform(0.0, 1.0, (4, 3))
    loss, cache = bce_forward(x, t)
    expected = -np.mean(t * np.log(x) + (1 - t) * np.log(1 - x))
    np.testing.assert_allclose(loss, expected, rtol=1e-12)
    np.testing.assert_allclose(bce_backward(2.0, cache), 2.0 * (x - t) / (x * (1 - x)) / x.size, rtol=1e-12)


def test_bad_input(rng):
    crit = BCELoss()
    x = rng.uniform(0.1, 0.9, (3, 1))
    with pytest.raises(ValueError, match=r"BCELoss.*\(3,\).*\(3, 1\)"):
        crit(x, np.ones(3))
    with pytest.raises(ValueError, match=r"BCELoss.*\[0, 1\]"):
        crit(x + 1.0, np.ones((3, 1)))
    with pytest.raises(ValueError, match=r"BCELoss.*\[0, 1\]"):
        crit(x - 1.0, np.ones((3, 1)))
    with pytest.raises(ValueError, match=r"bce_forward.*\[0, 1\]"):
        bce_forward(np.array([np.nan]), np.array([1.0]))
    with pytest.raises(ValueError, match=r"BCELoss.*float32.*float64"):
        crit(x, np.ones((3, 1), dtype=np.float32))
    with pytest.raises(ValueError, match="reduction"):
        BCELoss(reduction="sum")
    with pytest.raises(RuntimeError, match="before forward"):
        BCELoss().backward()
    crit(x, np.ones((3, 1)))
    with pytest.raises(ValueError, match=r"BCELoss.*scalar"):
        crit.backward(np.ones((3, 1)))
