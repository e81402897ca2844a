"""The paper's conditional generator (Xi et al. 2020, Appendix A) and its deconvolution baseline.

    z (N, dim_z) ++ one_hot(label) (N, C)  ->  1x1 conv to 16*width channels  ->  (N, width, 4, 4)
    -> four blocks that double the resolution  ->  tanh image (N, 3, 64, 64)

`Generator` doubles with `Upsample(x2) -> ReflectionPad2d(1) -> Conv2d(3x3)` (the paper's
"UpscalingTwo", which avoids the checkerboard artefacts of strided deconvolution);
`ConvTransposeGenerator` doubles with `ConvTranspose2d(4, stride 2, padding 1)`, the original
DC-GAN layer that the paper compares against (section 4.3). Blocks 1-3 end in BatchNorm2d + ReLU
and halve the channels (width -> width/2 -> width/4 -> width/8); block 4 maps to 3 channels + Tanh.
`channels=(c0, c1, c2, c3)` replaces that halving by any four widths (an option, not the paper's:
e.g. (160, 80, 16, 8), wide where the maps are small and narrow where they are large).

State-dict keys: `project.weight`, then `blocks.<b>.<layer>.<name>` (b = 0..3), the same tree as
a torch module with children `project` (nn.Conv2d), `reshape` and `blocks` (nn.Sequential of
nn.Sequential), so `torch_model.load_state_dict({k: torch.from_numpy(v) ...})` works unchanged.
"""
import functools

import numpy as np

from minigan.rng import rng_or_default

from ..nn import (
    BatchNorm2d,
    Conv2d,
    ConvTranspose2d,
    Module,
    ReflectionPad2d,
    ReLU,
    Reshape,
    Sequential,
    Tanh,
    Upsample,
    check_input,
)
from ..nn.functional.resample import UPSAMPLE_MODES
from .init import dcgan_init
from .joint_noise import JointNoise
from .kinematic import KinematicOutput

IMAGE_CHANNELS = 3
IMAGE_SIZE = 64


def check_labels(model, labels, num_classes, n):
    """Integer class indices (n,) in [0, num_classes), returned as intp; else a ValueError naming `model`."""
    name = type(model).__name__
    labels = np.asarray(labels)
    if labels.ndim != 1 or labels.shape[0] != n:
        raise ValueError(f"{name}: expected labels of shape ({n},) (one class index per sample), "
                         f"got shape {labels.shape}")
    if not np.issubdtype(labels.dtype, np.integer):
        raise ValueError(f"{name}: labels must be integer class indices, got dtype {labels.dtype}")
    if n and (labels.min() < 0 or labels.max() >= num_classes):
        raise ValueError(
            f"{name}: labels must lie in [0, {num_classes}), got values in [{labels.min()}, {labels.max()}]"
        )
    return labels.astype(np.intp)


def _check_sizes(name, dim_z, num_classes, width):
    for arg, value, low in (("dim_z", dim_z, 1), ("num_classes", num_classes, 1), ("width", width, 8)):
        if not isinstance(value, (int, np.integer)) or value < low:
            raise ValueError(f"{name}: {arg} must be an integer >= {low}, got {value!r}")
    if width % 8:
        raise ValueError(f"{name}: width must be a multiple of 8 (it is halved three times), got {width}")


def block_channels(name, width, channels=None):
    """The input channels of the four blocks: (width, width/2, width/4, width/8), or `channels`."""
    if channels is None:
        return (width, width // 2, width // 4, width // 8)
    channels = tuple(channels)
    if len(channels) != 4 or not all(isinstance(c, (int, np.integer)) and not isinstance(c, bool) and c >= 1
                                     for c in channels):
        raise ValueError(f"{name}: channels must be four positive integers (the input channels of the "
                         f"four blocks, e.g. (160, 80, 16, 8)), got {channels!r}")
    if channels[0] != width:
        raise ValueError(f"{name}: channels must start at the width ({width}), got {channels!r}")
    return tuple(int(c) for c in channels)


def upsample_block(in_channels, out_channels, last, *, mode, rng, dtype):
    """Upsample(x2) -> ReflectionPad2d(1) -> Conv2d(3x3, no bias) -> BatchNorm2d + ReLU (Tanh when `last`)."""
    layers = [
        Upsample(scale_factor=2, mode=mode),  # (N, c, 2s, 2s)
        ReflectionPad2d(1),  # (N, c, 2s + 2, 2s + 2)
        Conv2d(in_channels, out_channels, 3, bias=False, rng=rng, dtype=dtype),  # (N, c', 2s, 2s)
    ]
    layers += [Tanh()] if last else [BatchNorm2d(out_channels, dtype=dtype), ReLU()]
    return Sequential(*layers)


def deconv_block(in_channels, out_channels, last, *, rng, dtype):
    """ConvTranspose2d(4, stride 2, padding 1, no bias) -> BatchNorm2d + ReLU, or Tanh when `last`."""
    # (N, c, s, s) -> (N, c', 2s, 2s)
    layers = [ConvTranspose2d(in_channels, out_channels, 4, 2, 1, bias=False, rng=rng, dtype=dtype)]
    layers += [Tanh()] if last else [BatchNorm2d(out_channels, dtype=dtype), ReLU()]
    return Sequential(*layers)


class _ConditionalGenerator(Module):
    """Shared input handling of both generators: one-hot, concat, 1x1 projection, reshape, blocks.

    Shapes:
        z (N, dim_z), labels (N,) int in [0, num_classes) -> images (N, 3, 64, 64) in (-1, 1)
        (a kinematic output re-encodes the tanh image: a little beyond it is possible)
        resolution 4 -> 8 -> 16 -> 32 -> 64, channels width -> width/2 -> width/4 -> width/8 -> 3
        (or channels[0] -> ... -> channels[3] -> 3)
    """

    def __init__(self, dim_z, num_classes, width, make_block, rng, dtype, kinematic=None, channels=None,
                 joint_noise=False, noise_cap=0.0):
        super().__init__()
        _check_sizes(type(self).__name__, dim_z, num_classes, width)
        rng = rng_or_default(rng)
        self.dim_z, self.num_classes, self.width = int(dim_z), int(num_classes), int(width)
        self.channels = block_channels(type(self).__name__, self.width, channels)  # (4,)
        # A 1x1 conv on a 1x1 map is a linear layer; a conv keeps torch's weight shape (16w, dim_z + C, 1, 1).
        self.project = Conv2d(self.dim_z + self.num_classes, 16 * self.width, 1, bias=False, rng=rng,
                              dtype=dtype)
        self.reshape = Reshape(self.width, 4, 4)
        channels = list(self.channels) + [IMAGE_CHANNELS]
        self.blocks = Sequential(
            *[make_block(channels[i], channels[i + 1], i == 3, rng=rng, dtype=dtype) for i in range(4)]
        )
        # Decoding images to skeletons (an object with `decode(images)`); set by the training code.
        self.codec = None
        dcgan_init(self, rng)
        # Bones that keep their length over time, after the tanh (`kinematic.py`; an option, "own" or
        # "data"): no parameters, so the state dict is the paper's.
        self.kinematic = KinematicOutput(kinematic) if kinematic else None
        # Sensor-like noise on the joints at a learned level, last (`joint_noise.py`; an option): its
        # scales start at zero and draw nothing, so the other weights are the same with it or without;
        # `noise_cap` k > 0 bounds them at k times the data's tremble of each joint (no parameter more).
        if noise_cap and not joint_noise:
            raise ValueError(f"{type(self).__name__}: noise_cap={noise_cap} bounds a joint noise this "
                             "generator does not have (joint_noise=False)")
        self.joint_noise = JointNoise(dtype, cap=noise_cap) if joint_noise else None

    @property
    def _custom_channels(self):
        """Whether the channels differ from the paper's halving; four widths equal to it are the
        paper's model, with its config and repr unchanged."""
        return self.channels != block_channels(type(self).__name__, self.width)

    @property
    def dtype(self):
        return self.project.weight.data.dtype

    @property
    def config(self):
        """The constructor arguments, to rebuild the model from a checkpoint."""
        config = {"dim_z": self.dim_z, "num_classes": self.num_classes, "width": self.width}
        if self._custom_channels:  # only then: a checkpoint of the paper's halving keeps its config
            config["channels"] = list(self.channels)
        if self.kinematic is not None:
            config["kinematic"] = self.kinematic.lengths
        if self.joint_noise is not None:
            config["joint_noise"] = True
            if self.joint_noise.cap:  # only then: an uncapped generator keeps its config
                config["noise_cap"] = self.joint_noise.cap
        return config

    def noise_draws(self, n, rng=None):
        """The draws the joint noise of n samples needs, (n, 3, 64, 25), from `rng` (default: the
        layer's, i.e. `minigan.manual_seed`'s generator); None without joint noise."""
        return None if self.joint_noise is None else self.joint_noise.draws(n, IMAGE_SIZE, rng)

    def one_hot(self, labels):
        """(N,) class indices -> (N, num_classes) one-hot rows in the parameters' dtype."""
        out = np.zeros((len(labels), self.num_classes), dtype=self.dtype)
        out[np.arange(len(labels)), labels] = 1
        return out

    def _projected(self, z, labels):
        """Checked inputs through the projection: (h (N, width, 4, 4), labels (N,) intp)."""
        check_input(self, z, ndim=2, dtype=self.dtype, name="z")
        if z.shape[1] != self.dim_z:
            raise ValueError(f"{type(self).__name__}: expected z of shape (N, {self.dim_z}), "
                             f"got shape {z.shape}")
        N = z.shape[0]
        labels = check_labels(self, labels, self.num_classes, N)
        h = np.concatenate([z, self.one_hot(labels)], axis=1)  # (N, dim_z + C)
        h = self.project(h.reshape(N, -1, 1, 1))  # (N, 16 * width, 1, 1)
        return self.reshape(h), labels  # (N, width, 4, 4)

    def forward(self, z, labels, noise=None):
        """`noise`: the joint noise's draws (N, 3, 64, 25) (`noise_draws`); None: the layer draws them."""
        if noise is not None and self.joint_noise is None:
            raise ValueError(f"{type(self).__name__}: got noise draws, but this generator has no joint "
                             f"noise (joint_noise=False)")
        h, labels = self._projected(z, labels)  # (N, width, 4, 4)
        out = self._run_blocks(h, labels)  # (N, 3, 64, 64)
        if self.kinematic is not None:
            out = self.kinematic(out, self.codec)  # (N, 3, 64, 64), no longer bounded by the tanh
        if self.joint_noise is not None:
            out = self.joint_noise(out, self.codec, noise)  # (N, 3, 64, 64)
        self._keep_cache(out.shape)
        return out

    def through_last_norm(self, z, labels):
        """The forward pass up to the output of the last block with a BatchNorm2d, in the current mode.

        What a batch norm sees depends on the layers before it only: measuring the statistics
        (`train.average.standing_statistics`) needs no more, and the last block, at 64x64, and the
        kinematic output are over a third of the forward's time at the tiny preset's widths. No
        backward follows (the caller clears the caches).

        Shapes: z (N, dim_z), labels (N,) -> (N, c, s, s), the output of that block (s = 32 here).
        """
        h, labels = self._projected(z, labels)  # (N, width, 4, 4)
        last = max((i for i, block in enumerate(self.blocks)
                    if any(isinstance(m, BatchNorm2d) for m in block.modules())), default=-1)
        return self._run_blocks(h, labels, stop=last + 1)  # (N, c, s, s)

    def _run_blocks(self, h, labels, stop=None):
        if stop is None:
            return self.blocks(h)  # the labels enter at the projection only (the paper)
        for block in list(self.blocks)[:stop]:
            h = block(h)
        return h

    def backward(self, dout):
        """dL/d(images) (N, 3, 64, 64) -> dL/dz (N, dim_z); parameter gradients accumulate."""
        out_shape = self._take_cache()
        if not isinstance(dout, np.ndarray) or dout.shape != out_shape:
            raise ValueError(
                f"{type(self).__name__}.backward: expected dout of shape {out_shape}, got {np.shape(dout)}"
            )
        if self.joint_noise is not None:
            dout = self.joint_noise.backward(dout)  # (N, 3, 64, 64), the same array
        if self.kinematic is not None:
            dout = self.kinematic.backward(dout)  # (N, 3, 64, 64)
        dh = self.blocks.backward(dout)  # (N, width, 4, 4)
        dh = self.reshape.backward(dh)  # (N, 16 * width, 1, 1)
        dh = self.project.backward(dh)  # (N, dim_z + C, 1, 1)
        # The one-hot part is a constant input: its gradient is dropped.
        return np.ascontiguousarray(dh[:, : self.dim_z, 0, 0])  # (N, dim_z)

    def extra_repr(self):
        channels = f", channels={self.channels}" if self._custom_channels else ""
        return f"dim_z={self.dim_z}, num_classes={self.num_classes}, width={self.width}{channels}"


class Generator(_ConditionalGenerator):
    """The paper's generator: each block is Upsample(x2) -> ReflectionPad2d(1) -> Conv2d(3x3, no bias).

    `upsample` is the Upsample mode, "bilinear" (the paper) or "nearest". With the defaults
    (dim_z=100, num_classes=60, width=512) it has 2,861,632 parameters. Weights are DC-GAN's
    initialisation (`dcgan_init`) drawn from `rng` (default: `minigan.manual_seed`'s generator).

    Shapes:
        z (N, dim_z), labels (N,) -> images (N, 3, 64, 64); block b: (N, c, s, s) -> (N, c', 2s, 2s)
    """

    def __init__(self, dim_z=100, num_classes=60, width=512, upsample="bilinear", *, rng=None,
                 dtype=np.float32, kinematic=None, channels=None, joint_noise=False, noise_cap=0.0):
        if upsample not in UPSAMPLE_MODES:
            raise ValueError(f"Generator: upsample must be one of {UPSAMPLE_MODES}, got {upsample!r}")
        block = functools.partial(upsample_block, mode=upsample)
        super().__init__(dim_z, num_classes, width, block, rng, dtype, kinematic, channels, joint_noise,
                         noise_cap)
        self.upsample = upsample

    @property
    def config(self):
        return {**super().config, "upsample": self.upsample}


class ConvTransposeGenerator(_ConditionalGenerator):
    """The DC-GAN baseline of section 4.3: each block is ConvTranspose2d(4, stride 2, padding 1, no bias).

    Same interface, projection and BatchNorm/ReLU/Tanh as `Generator`; only the upsampling differs
    (a strided deconvolution, which produces checkerboard artefacts).

    Shapes:
        z (N, dim_z), labels (N,) -> images (N, 3, 64, 64); H' = (H - 1) * 2 - 2 * 1 + 4 = 2H
    """

    def __init__(self, dim_z=100, num_classes=60, width=512, *, rng=None, dtype=np.float32, kinematic=None,
                 channels=None, joint_noise=False, noise_cap=0.0):
        super().__init__(dim_z, num_classes, width, deconv_block, rng, dtype, kinematic, channels,
                         joint_noise, noise_cap)
