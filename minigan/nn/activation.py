"""Activation layers: `ReLU`, `LeakyReLU`, `Tanh`, `Sigmoid` (math in `functional.activation`).

They accept float32 or float64 arrays of any shape and keep the dtype.

Shapes:
    x: any shape -> out: the same shape
"""
from .functional import activation as F
from .module import Module, check_input, check_dout


class _Elementwise(Module):
    """Shared bookkeeping: run the kernel, keep its cache and the output shape for backward."""

    def _forward(self, x, kernel, *args):
        check_input(self, x)
        out, cache = kernel(x, *args)
        self._keep_cache((cache, out.shape))
        return out

    def _backward(self, dout, kernel):
        cache, shape = self._take_cache()
        check_dout(self, dout, shape)
        return kernel(dout, cache)


class ReLU(_Elementwise):
    """out = max(x, 0)."""

    def forward(self, x):
        return self._forward(x, F.relu_forward)

    def backward(self, dout):
        return self._backward(dout, F.relu_backward)


class LeakyReLU(_Elementwise):
    """out = x if x > 0 else negative_slope * x (torch's default slope 0.01; the discriminator uses 0.2)."""

    def __init__(self, negative_slope=0.01):
        super().__init__()
        self.negative_slope = float(negative_slope)

    def forward(self, x):
        return self._forward(x, F.leaky_relu_forward, self.negative_slope)

    def backward(self, dout):
        return self._backward(dout, F.leaky_relu_backward)

    def extra_repr(self):
        return f"negative_slope={self.negative_slope}"


class Tanh(_Elementwise):
    """out = tanh(x)."""

    def forward(self, x):
        return self._forward(x, F.tanh_forward)

    def backward(self, dout):
        return self._backward(dout, F.tanh_backward)


class Sigmoid(_Elementwise):
    """out = 1 / (1 + exp(-x)), stable for large |x|."""

    def forward(self, x):
        return self._forward(x, F.sigmoid_forward)

    def backward(self, dout):
        return self._backward(dout, F.sigmoid_backward)
