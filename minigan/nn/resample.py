"""`Upsample` (nearest / bilinear, integer scale) and `ReflectionPad2d` (math in `functional.resample`)."""
from .functional.resample import (
    _check_padding,
    _check_scale,
    reflection_pad2d_backward,
    reflection_pad2d_forward,
    upsample_backward,
    upsample_forward,
)
from .module import Module, check_input, check_dout


class Upsample(Module):
    """Upsample by an integer `scale_factor`, like torch's `nn.Upsample(scale_factor=s, mode=mode)`.

    torch's first positional argument is `size`, so pass `scale_factor` by keyword in shared code.
    Bilinear uses torch's `align_corners=False` (the default); `align_corners=True` is not supported.

    Shapes:
        x: (N, C, H, W) -> out: (N, C, H * scale_factor, W * scale_factor)
    """

    def __init__(self, scale_factor=2, mode="nearest", align_corners=None):
        super().__init__()
        self.scale_factor = _check_scale("Upsample", scale_factor)
        if mode not in ("nearest", "bilinear"):
            raise ValueError(f"Upsample: mode must be 'nearest' or 'bilinear', got {mode!r}")
        if align_corners:
            raise ValueError("Upsample: align_corners=True is not supported (only torch's default align_corners=False)")
        if align_corners is not None and mode == "nearest":
            raise ValueError("Upsample: align_corners only applies to mode='bilinear' (torch raises here too)")
        self.mode = mode
        self.align_corners = align_corners

    def forward(self, x):
        check_input(self, x, ndim=4)
        out, cache = upsample_forward(x, self.scale_factor, self.mode)
        self._keep_cache((cache, out.shape))
        return out

    def backward(self, dout):
        cache, shape = self._take_cache()
        check_dout(self, dout, shape)
        return upsample_backward(dout, cache)

    def extra_repr(self):
        return f"scale_factor={self.scale_factor}, mode={self.mode!r}"


class ReflectionPad2d(Module):
    """Pad H and W by reflection, like torch's `nn.ReflectionPad2d(padding)`.

    `padding`: an int, or (left, right, top, bottom); each side must be smaller than its dimension.

    Shapes:
        x: (N, C, H, W) -> out: (N, C, H + top + bottom, W + left + right)
    """

    def __init__(self, padding):
        super().__init__()
        self.padding = _check_padding("ReflectionPad2d", padding)

    def forward(self, x):
        check_input(self, x, ndim=4)
        left, right, top, bottom = self.padding
        H, W = x.shape[2:]
        if max(left, right) >= W or max(top, bottom) >= H:
            raise ValueError(
                f"ReflectionPad2d: padding (left, right, top, bottom)={self.padding} must be smaller than the "
                f"input's (H, W); got input shape {x.shape}"
            )
        out, cache = reflection_pad2d_forward(x, self.padding)
        self._keep_cache((cache, out.shape))
        return out

    def backward(self, dout):
        cache, shape = self._take_cache()
        check_dout(self, dout, shape)
        return reflection_pad2d_backward(dout, cache)

    def extra_repr(self):
        return str(self.padding)
