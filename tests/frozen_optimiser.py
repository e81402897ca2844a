"""An optimiser that keeps the gradients of a step for the test and moves nothing."""


class Frozen:
    """`zero_grad()` zeroes the gradients, `step()` leaves the parameters where they are."""

    def __init__(self, params):
        self.params = list(params)

    def zero_grad(self):
        for p in self.params:
            p.grad[...] = 0

    def step(self):
        pass
