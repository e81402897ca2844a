"""`NoiseInjection`: a noise image added with a learned scale per channel (`functional/noise.py`)."""
import numpy as np

from .functional.noise import noise_injection_backward, noise_injection_forward
from .kernel_module import KernelModule
from .module import Parameter, check_input


class NoiseInjection(KernelModule):
    """out = x + weight[c] * noise, StyleGAN's noise inputs; `weight` (C,) starts at zero, as theirs.

    The noise is the caller's (drawn from its own seeded generator), so the layer draws nothing.

    Shapes:
        x (N, C, H, W), noise (N, C, H, W) -> out (N, C, H, W); weight (C,)
    """

    def __init__(self, channels, *, dtype=np.float32):
        super().__init__()
        if int(channels) < 1:
            raise ValueError(f"NoiseInjection: channels must be at least 1, got {channels}")
        self.channels = int(channels)
        self.weight = Parameter(np.zeros(self.channels, dtype=np.dtype(dtype)))

    def forward(self, x, noise):
        check_input(self, noise, ndim=4, channels=self.channels, dtype=self.weight.dtype, name="noise")
        return self._forward(noise_injection_forward, x, self.weight.data, noise, ndim=4,
                             channels=self.channels, dtype=self.weight.dtype)

    def backward(self, dout):
        dx, dweight = self._backward(noise_injection_backward, dout)
        if self.parameter_grads:
            self.weight.grad += dweight
        return dx

    def extra_repr(self):
        return f"{self.channels}"
