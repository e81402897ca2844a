"""Checks shared by the tests that compare a minigan model with its torch twin."""
import numpy as np

from minigan.nn import BatchNorm2d


def random_affine(model, rng):
    """Random BatchNorm scales and shifts: the default ones and zeros would hide a wrong affine gradient."""
    for m in model.modules():
        if isinstance(m, BatchNorm2d):
            m.weight.data = rng.uniform(0.5, 1.5, m.weight.shape)
            m.bias.data = rng.uniform(-0.5, 0.5, m.bias.shape)


def assert_parameter_grads_match(model, twin):
    """The twin has exactly the model's parameters, and each one's gradient equals minigan's (1e-8)."""
    tparams = dict(twin.named_parameters())
    assert set(tparams) == {n for n, _ in model.named_parameters()}
    for name, p in model.named_parameters():
        t = tparams[name].grad.numpy()
        np.testing.assert_allclose(p.grad, t, rtol=1e-8, atol=1e-8 * np.abs(t).max(), err_msg=name)
