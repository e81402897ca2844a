"""`BCELoss`: binary cross-entropy on probabilities, mean reduction (math in `functional.loss`).

Shapes:
    input: any shape, target: the same shape -> loss: () of input's dtype; backward -> dinput like input
"""
import numpy as np

from .functional.loss import bce_backward, bce_forward
from .module import Module, check_input


class BCELoss(Module):
    """`loss = crit(input, target)`; `dinput = crit.backward(dloss=1.0)`. Like torch's `nn.BCELoss()`.

    Each log is clamped at -100, so an input of exactly 0 or 1 gives a finite loss and gradient.
    """

    def __init__(self, reduction="mean"):
        super().__init__()
        if reduction != "mean":
            raise ValueError(f"BCELoss: only reduction='mean' is supported, got {reduction!r}")
        self.reduction = reduction

    def forward(self, input, target):
        check_input(self, input)
        check_input(self, target, name="target")
        if target.dtype != input.dtype:
            raise ValueError(f"BCELoss: target dtype {target.dtype} does not match input dtype {input.dtype}")
        if target.shape != input.shape:
            raise ValueError(f"BCELoss: target shape {target.shape} differs from input shape {input.shape}")
        try:
            loss, cache = bce_forward(input, target)
        except ValueError as exc:
            raise ValueError(f"BCELoss: {exc}") from None
        self._keep_cache(cache)
        return loss

    def backward(self, dloss=1.0):
        cache = self._take_cache()
        if np.ndim(dloss) != 0:
            raise ValueError(f"BCELoss.backward: dloss must be a scalar (the loss has shape ()), got shape {np.shape(dloss)}")
        return bce_backward(float(dloss), cache)

    def extra_repr(self):
        return f"reduction={self.reduction!r}"
