"""`Upsample` (nearest, bilinear, bilinear-h; integer scale) and `ReflectionPad2d` (math in
`functional.resample`)."""
from .functional.resample import (
    UPSAMPLE_MODES,
    _check_padding,
    _check_scale,
    reflection_pad2d_backward,
    reflection_pad2d_forward,
    upsample_backward,
    upsample_forward,
)
from .kernel_module import KernelModule


class Upsample(KernelModule):
    """Upsample by an integer `scale_factor`, like torch's `nn.Upsample(scale_factor=s, mode=mode)`.

    torch's first positional argument is `size`, so pass `scale_factor` by keyword in shared code.
    Bilinear uses torch's `align_corners=False` (the default); `align_corners=True` is not supported.
    `mode="bilinear-h"` (not torch's) is bilinear along H and nearest along W (`functional.resample`).

    Shapes:
        x: (N, C, H, W) -> out: (N, C, H * scale_factor, W * scale_factor)
    """

    def __init__(self, scale_factor=2, mode="nearest", align_corners=None):
        super().__init__()
        self.scale_factor = _check_scale("Upsample", scale_factor)
        if mode not in UPSAMPLE_MODES:
            raise ValueError(f"Upsample: mode must be one of {UPSAMPLE_MODES}, got {mode!r}")
        if align_corners:
            raise ValueError("Upsample: align_corners=True is not supported "
                             "(only torch's default align_corners=False)")
        if align_corners is not None and mode != "bilinear":
            raise ValueError("Upsample: align_corners only applies to mode='bilinear' "
                             "(torch raises here too)")
        self.mode = mode
        self.align_corners = align_corners

    _forward_kernel, _backward_kernel = staticmethod(upsample_forward), staticmethod(upsample_backward)
    _ndim = 4

    def _args(self):
        return self.scale_factor, self.mode

    def extra_repr(self):
        return f"scale_factor={self.scale_factor}, mode={self.mode!r}"


class ReflectionPad2d(KernelModule):
    """Pad H and W by reflection, like torch's `nn.ReflectionPad2d(padding)`.

    `padding`: an int, or (left, right, top, bottom); each side must be smaller than its dimension.

    Shapes:
        x: (N, C, H, W) -> out: (N, C, H + top + bottom, W + left + right)
    """

    def __init__(self, padding):
        super().__init__()
        self.padding = _check_padding("ReflectionPad2d", padding)

    _forward_kernel = staticmethod(reflection_pad2d_forward)
    _backward_kernel = staticmethod(reflection_pad2d_backward)
    _ndim = 4

    def _args(self):
        return (self.padding,)

    def extra_repr(self):
        return str(self.padding)
