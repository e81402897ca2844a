"""Activation layers: `ReLU`, `LeakyReLU`, `Tanh`, `Sigmoid` (math in `functional.activation`).

They accept float32 or float64 arrays of any shape and keep the dtype.

Shapes:
    x: any shape -> out: the same shape
"""
import numpy as np

from .functional import activation as F
from .kernel_module import KernelModule


class ReLU(KernelModule):
    """out = max(x, 0)."""

    _forward_kernel, _backward_kernel = staticmethod(F.relu_forward), staticmethod(F.relu_backward)


class LeakyReLU(KernelModule):
    """out = x if x > 0 else negative_slope * x (torch's default slope 0.01; the discriminator uses 0.2)."""

    _forward_kernel = staticmethod(F.leaky_relu_forward)
    _backward_kernel = staticmethod(F.leaky_relu_backward)

    def __init__(self, negative_slope=0.01):
        super().__init__()
        self.negative_slope = float(negative_slope)
        self._held = None  # the input whose slopes `hold_slopes` keeps; None: the plain layer

    def _args(self):
        return (self.negative_slope,)

    def hold_slopes(self):
        """Keep the slopes (1 or negative_slope) of the last forward's input for the next passes,
        until `release_slopes()`: the layer becomes the linear map it was at that input. The R1
        penalty's finite differences (`train/r1.py`) use it so that their small displacements do not
        cross kinks, whose jumps the exact second derivative (zero almost everywhere) never sees."""
        if self._cache is None:
            raise RuntimeError("LeakyReLU.hold_slopes: no forward pass to take the slopes from")
        (x, _), _ = self._cache
        self._held = x

    def release_slopes(self):
        self._held = None

    def forward(self, x):
        if self._held is None:
            return super().forward(x)
        if not isinstance(x, np.ndarray) or x.shape != self._held.shape:
            raise ValueError(f"LeakyReLU: held slopes of shape {self._held.shape}, got input of shape "
                             f"{np.shape(x)}")
        cache = (self._held, x.dtype.type(self.negative_slope))
        out = F.leaky_relu_backward(x, cache)  # slope(held) * x: the backward kernel is that product
        self._keep_cache((cache, out.shape))
        return out

    def extra_repr(self):
        return f"negative_slope={self.negative_slope}"


class Tanh(KernelModule):
    """out = tanh(x)."""

    _forward_kernel, _backward_kernel = staticmethod(F.tanh_forward), staticmethod(F.tanh_backward)


class Sigmoid(KernelModule):
    """out = 1 / (1 + exp(-x)), stable for large |x|."""

    _forward_kernel, _backward_kernel = staticmethod(F.sigmoid_forward), staticmethod(F.sigmoid_backward)
