"""Pooling layers `AvgPool2d`, `MaxPool2d`, `AdaptiveAvgPool2d`, torch's arguments (math in `functional.pool`)."""
from .functional import pool as F
from .module import Module, check_input, check_dout


class _Pool(Module):
    """Shared bookkeeping: run the kernel on a 4-D input, keep its cache and the output shape."""

    def _forward(self, x, kernel, *args):
        check_input(self, x, ndim=4)
        try:
            out, cache = kernel(x, *args)
        except ValueError as exc:
            raise ValueError(f"{type(self).__name__}: {exc}") from None
        self._keep_cache((cache, out.shape))
        return out

    def _backward(self, dout, kernel):
        cache, shape = self._take_cache()
        check_dout(self, dout, shape)
        return kernel(dout, cache)


class _WindowPool(_Pool):
    """kH x kW windows with torch's `(kernel_size, stride=None, padding=0)`; the kernels set the reduction."""

    _forward_kernel = _backward_kernel = None  # set by each subclass

    def __init__(self, kernel_size, stride=None, padding=0):
        super().__init__()
        self.kernel_size, self.stride, self.padding = kernel_size, stride if stride is not None else kernel_size, padding

    def forward(self, x):
        return self._forward(x, type(self)._forward_kernel, self.kernel_size, self.stride, self.padding)

    def backward(self, dout):
        return self._backward(dout, type(self)._backward_kernel)

    def extra_repr(self):
        return f"kernel_size={self.kernel_size}, stride={self.stride}, padding={self.padding}"


class AvgPool2d(_WindowPool):
    """Mean over kH x kW windows, torch's `nn.AvgPool2d(kernel_size, stride=None, padding=0)`
    (count_include_pad=True, ceil_mode=False).

    Shapes:
        x: (N, C, H, W) -> out: (N, C, H', W'),  H' = 1 + (H + 2*padding - kH) // stride
    """

    _forward_kernel, _backward_kernel = F.avg_pool2d_forward, F.avg_pool2d_backward


class MaxPool2d(_WindowPool):
    """Maximum over kH x kW windows, torch's `nn.MaxPool2d(kernel_size, stride=None, padding=0)`.

    Shapes:
        x: (N, C, H, W) -> out: (N, C, H', W'),  H' = 1 + (H + 2*padding - kH) // stride
    """

    _forward_kernel, _backward_kernel = F.max_pool2d_forward, F.max_pool2d_backward


class AdaptiveAvgPool2d(_Pool):
    """Average over torch's adaptive bins to a fixed output size; `AdaptiveAvgPool2d(1)` is global
    average pooling. torch's `nn.AdaptiveAvgPool2d(output_size)`.

    Shapes:
        x: (N, C, H, W) -> out: (N, C, H', W'), (H', W') = output_size
    """

    def __init__(self, output_size):
        super().__init__()
        self.output_size = output_size

    def forward(self, x):
        return self._forward(x, F.adaptive_avg_pool2d_forward, self.output_size)

    def backward(self, dout):
        return self._backward(dout, F.adaptive_avg_pool2d_backward)

    def extra_repr(self):
        return f"output_size={self.output_size}"
