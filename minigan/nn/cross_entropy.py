"""`CrossEntropyLoss`: softmax cross-entropy of logits and class indices (math in `functional.cross_entropy`).

Shapes:
    input: (N, C) logits, target: (N,) int64 -> loss: () of input's dtype; backward -> dinput (N, C)
"""
import numpy as np

from .functional.cross_entropy import cross_entropy_backward, cross_entropy_forward
from .module import Module, check_input


class CrossEntropyLoss(Module):
    """`loss = crit(logits, target)`; `dlogits = crit.backward(dloss=1.0)`. torch's `nn.CrossEntropyLoss()`."""

    def __init__(self, reduction="mean"):
        super().__init__()
        if reduction != "mean":
            raise ValueError(f"CrossEntropyLoss: only reduction='mean' is supported, got {reduction!r}")
        self.reduction = reduction

    def forward(self, input, target):
        check_input(self, input, ndim=2)
        target = np.asarray(target)
        if target.shape != (input.shape[0],):
            raise ValueError(f"CrossEntropyLoss: expected target of shape ({input.shape[0]},), got {target.shape}")
        try:
            loss, cache = cross_entropy_forward(input, target)
        except ValueError as exc:
            raise ValueError(f"CrossEntropyLoss: {exc}") from None
        self._keep_cache(cache)
        return loss

    def backward(self, dloss=1.0):
        cache = self._take_cache()
        if np.ndim(dloss) != 0:
            raise ValueError(f"CrossEntropyLoss.backward: dloss must be a scalar, got shape {np.shape(dloss)}")
        return cross_entropy_backward(float(dloss), cache)

    def extra_repr(self):
        return f"reduction={self.reduction!r}"
