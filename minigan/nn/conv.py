"""Conv2d and ConvTranspose2d modules: parameters, cache and checks around `functional.conv`."""
import numpy as np

from .functional.conv import (
    conv2d_backward,
    conv2d_forward,
    conv_transpose2d_backward,
    conv_transpose2d_forward,
)
from .module import Module, Parameter, check_dout, check_input


def _pair(v):
    return (int(v), int(v)) if np.isscalar(v) else tuple(int(t) for t in v)


class _ConvNd(Module):
    """Shared bookkeeping; subclasses set `_weight_shape`, `_fan_in` and the two kernels."""

    _forward_kernel = None
    _backward_kernel = None

    def __init__(self, in_channels, out_channels, kernel_size, stride, padding, bias, rng, dtype, weight_shape):
        super().__init__()
        self.in_channels = int(in_channels)
        self.out_channels = int(out_channels)
        self.kernel_size = _pair(kernel_size)
        self.stride = _pair(stride)
        self.padding = _pair(padding)
        if min(self.stride) < 1 or min(self.padding) < 0 or min(self.kernel_size) < 1:
            raise ValueError(
                f"{type(self).__name__}: kernel_size and stride must be >= 1 and padding >= 0, got "
                f"kernel_size={self.kernel_size}, stride={self.stride}, padding={self.padding}"
            )
        rng = np.random.default_rng(0) if rng is None else rng
        # torch's reset_parameters: kaiming_uniform_(a=sqrt(5)) is U(-1/sqrt(fan_in), 1/sqrt(fan_in)),
        # and the bias uses the same bound. fan_in is weight.shape[1] * kH * kW for both layers
        # (for ConvTranspose2d that is out_channels * kH * kW, because its weight is (in, out, kH, kW)).
        fan_in = weight_shape[1] * self.kernel_size[0] * self.kernel_size[1]
        bound = 1.0 / np.sqrt(fan_in)
        self.weight = Parameter(rng.uniform(-bound, bound, size=weight_shape).astype(dtype))
        if bias:
            self.bias = Parameter(rng.uniform(-bound, bound, size=(self.out_channels,)).astype(dtype))
        else:
            self.register_parameter("bias", None)

    def forward(self, x):
        check_input(self, x, ndim=4, channels=self.in_channels, dtype=self.weight.dtype)
        bias = None if self.bias is None else self.bias.data
        out, cache = type(self)._forward_kernel(x, self.weight.data, bias, self.stride, self.padding)
        self._keep_cache((cache, out.shape))
        return out

    def backward(self, dout):
        cache, out_shape = self._take_cache()
        check_dout(self, dout, out_shape)
        dout = dout.astype(self.weight.dtype, copy=False)
        dx, dweight, dbias = type(self)._backward_kernel(dout, cache)
        self.weight.grad += dweight
        if self.bias is not None:
            self.bias.grad += dbias
        return dx

    def extra_repr(self):
        s = f"{self.in_channels}, {self.out_channels}, kernel_size={self.kernel_size}, stride={self.stride}"
        if self.padding != (0, 0):
            s += f", padding={self.padding}"
        if self.bias is None:
            s += ", bias=False"
        return s


class Conv2d(_ConvNd):
    """2-D convolution (cross-correlation) with zero padding, like `torch.nn.Conv2d` (groups=1, dilation=1).

    Shapes:
        input (N, in_channels, H, W) -> output (N, out_channels, H', W')
        H' = 1 + (H + 2*padding[0] - kernel_size[0]) // stride[0], and the same for W'.
        weight (out_channels, in_channels, kH, kW), bias (out_channels,)
    """

    _forward_kernel = staticmethod(conv2d_forward)
    _backward_kernel = staticmethod(conv2d_backward)

    def __init__(self, in_channels, out_channels, kernel_size, stride=1, padding=0, bias=True, *,
                 rng=None, dtype=np.float32):
        k = _pair(kernel_size)
        super().__init__(in_channels, out_channels, k, stride, padding, bias, rng, dtype,
                         (int(out_channels), int(in_channels), k[0], k[1]))


class ConvTranspose2d(_ConvNd):
    """Transposed convolution, like `torch.nn.ConvTranspose2d` (output_padding=0, groups=1, dilation=1).

    Shapes:
        input (N, in_channels, H, W) -> output (N, out_channels, H', W')
        H' = (H - 1) * stride[0] - 2*padding[0] + kernel_size[0], and the same for W'.
        weight (in_channels, out_channels, kH, kW) as in torch, bias (out_channels,)
    """

    _forward_kernel = staticmethod(conv_transpose2d_forward)
    _backward_kernel = staticmethod(conv_transpose2d_backward)

    def __init__(self, in_channels, out_channels, kernel_size, stride=1, padding=0, bias=True, *,
                 rng=None, dtype=np.float32):
        k = _pair(kernel_size)
        super().__init__(in_channels, out_channels, k, stride, padding, bias, rng, dtype,
                         (int(in_channels), int(out_channels), k[0], k[1]))
