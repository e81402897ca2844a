"""The generator with the label in every block: the paper's own proposal for further work (an option).

Section 5 of the paper proposes "adding a conditional label in every hidden layer in the network"
after Giuffrida et al.'s ARIGAN (its ref. [27]). Here each block's 3x3 convolution reads the one-hot
label planes beside its input channels, as D's first layer does (`LabelConv2d`, which never builds
the planes). After reflection padding a label plane is constant, so its taps add a learned
per-class, per-channel offset before the block's batch norm: every block is told the class again
instead of carrying it from the 1x1 projection at the input.

State-dict keys are `Generator`'s; each block's conv weight has C more input channels,
(c', c + C, 3, 3), torch's shape for a conv over `[h ++ label planes]`.
"""
import functools

import numpy as np

from ..nn import BatchNorm2d, ReflectionPad2d, ReLU, Sequential, Tanh, Upsample
from ..nn.functional.resample import UPSAMPLE_MODES
from .discriminator import LabelConv2d
from .generator import Generator, _ConditionalGenerator


class LabelledBlock(Sequential):
    """Upsample -> ReflectionPad2d(1) -> LabelConv2d(3x3 over [h ++ labels]) -> BatchNorm2d + ReLU (or Tanh).

    Shapes: x (N, c, s, s), labels (N,) -> (N, c', 2s, 2s)
    """

    def forward(self, x, labels):
        for layer in self:
            x = layer(x, labels) if isinstance(layer, LabelConv2d) else layer(x)
        return x


def labelled_block(in_channels, out_channels, last, *, mode, num_classes, rng, dtype):
    layers = [
        Upsample(scale_factor=2, mode=mode),  # (N, c, 2s, 2s)
        ReflectionPad2d(1),  # (N, c, 2s + 2, 2s + 2)
        LabelConv2d(in_channels, num_classes, out_channels, 3, 1, 0, rng=rng, dtype=dtype),  # (N, c', 2s, 2s)
    ]
    layers += [Tanh()] if last else [BatchNorm2d(out_channels, dtype=dtype), ReLU()]
    return LabelledBlock(*layers)


class LabelledGenerator(Generator):
    """`Generator` whose every block also reads the label planes (see the module docstring)."""

    def __init__(self, dim_z=100, num_classes=60, width=512, upsample="bilinear", *, rng=None,
                 dtype=np.float32, kinematic=None, channels=None, joint_noise=False, noise_cap=0.0):
        if upsample not in UPSAMPLE_MODES:
            raise ValueError(f"LabelledGenerator: upsample must be one of {UPSAMPLE_MODES}, got {upsample!r}")
        block = functools.partial(labelled_block, mode=upsample, num_classes=int(num_classes))
        # Generator's own __init__ would build the paper's blocks: go one level up with these instead.
        _ConditionalGenerator.__init__(self, dim_z, num_classes, width, block, rng, dtype, kinematic,
                                       channels, joint_noise, noise_cap)
        self.upsample = upsample

    def _run_blocks(self, h, labels, stop=None):
        for block in list(self.blocks)[:stop]:
            h = block(h, labels)  # (N, c', 2s, 2s)
        return h

    @property
    def config(self):
        return {**super().config, "labels_every_block": True}
