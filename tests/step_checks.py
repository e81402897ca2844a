"""Helpers for tests of a training step: an optimiser that moves nothing, and a parameter gradient check."""
import numpy as np


class Frozen:
    """`zero_grad()` zeroes the gradients, `step()` leaves the parameters where they are."""

    def __init__(self, params):
        self.params = list(params)

    def zero_grad(self):
        for p in self.params:
            p.grad[...] = 0

    def step(self):
        pass


def check_parameter_grads(model, grads, loss, rng, per_parameter=3, eps=1e-6):
    """Centred differences of `loss()` at `per_parameter` random entries of each of `model`'s
    parameters against `grads` ({name: array}); returns how many entries were checked."""
    checked = 0
    for name, p in model.named_parameters():
        flat, grad = p.data.reshape(-1), grads[name].reshape(-1)
        for i in rng.choice(flat.size, size=min(per_parameter, flat.size), replace=False):
            old = flat[i]
            flat[i] = old + eps
            up = loss()
            flat[i] = old - eps
            down = loss()
            flat[i] = old
            np.testing.assert_allclose(grad[i], (up - down) / (2 * eps), rtol=1e-5, atol=1e-9, err_msg=name)
            checked += 1
    return checked
