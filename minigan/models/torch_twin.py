"""torch twins of minigan's models: the same module tree in torch.nn, to check against and to train on GPUs.

A twin's `state_dict()` has exactly the keys, shapes and order of the minigan model's, so a state
dict moves between the two with `torch.from_numpy` / `.numpy()` and nothing else, and outputs and
gradients can be compared number for number.

    >>> import torch
    >>> from minigan.models.torch_twin import twin_of, twins_of_config
    >>> tG = twin_of(torch, G)                          # a copy of minigan's G, same weights
    >>> tG, tD = twins_of_config(torch, config, 60)     # empty twins of a TrainConfig's models

`minigan export` writes a run's state dicts for these twins and `minigan import` reads them back
(`minigan/train/torch_checkpoint.py`); `examples/train_torch.py` trains them.

torch is an optional dependency (`pip install "minigan[torch]"`): it is passed in, never imported
at the top, so `import minigan` works without it; `require_torch` imports it with a one-line error.
"""
import numpy as np

from minigan.data.codec import codec_from_info

from .discriminator import Discriminator
from .generator import ConvTransposeGenerator, block_channels
from .joint_noise import joint_noise_matrices
from .kinematic import EPS as KINEMATIC_EPS
from .kinematic import codec_matrices
from .labelled_generator import LabelledGenerator


def torch_kinematic(torch, x, a, P, AE, half_span, lengths=None):
    """`kinematic.kinematic_forward` in torch (autograd makes its backward); `lengths` (24,) or None
    (each sequence's own). Shapes: (N, 3, H, W) -> the same."""
    s = half_span[None, :, None, None]  # (1, 3, 1, 1)
    b = (x @ P) * s  # (N, 3, H, 24)
    r = torch.sqrt((b * b).sum(dim=1, keepdim=True) + KINEMATIC_EPS**2)  # (N, 1, H, 24)
    u = (r.mean(dim=2, keepdim=True) if lengths is None else lengths) * (b / r)  # (N, 3, H, 24)
    return (x @ a)[..., None] + (u / s) @ AE  # (N, 3, H, W)


def torch_joint_noise(torch, x, noise, scale, E, half_span, bound=None):
    """`joint_noise.joint_noise_forward` in torch (autograd makes its backward). Shapes: x (N, 3, H, W),
    noise (N, 3, H, 25), scale (3, 25), E (25, W), half_span (3,), bound (3, 25) or None -> (N, 3, H, W)."""
    if bound is not None:  # bound * tanh(scale / bound), 0 where the bound is 0
        safe = torch.where(bound > 0, bound, torch.ones_like(bound))
        scale = torch.where(bound > 0, safe * torch.tanh(scale / safe), torch.zeros_like(scale))
    coef = scale / half_span[:, None]  # (3, 25)
    return x + (noise * coef[None, :, None, :]) @ E  # (N, 3, H, W)


def torch_upsample(torch, mode, scale=2):
    """The twin of minigan's `Upsample(scale_factor=scale, mode=mode)`: torch's own for "nearest" and
    "bilinear"; for "bilinear-h" (bilinear along H, nearest along W, not torch's) bilinear by
    (scale, 1), whose unit step along W is the identity, then nearest by (1, scale). A module
    without parameters either way, so the Sequential's indices and the state dict's keys are the same."""
    nn = torch.nn
    if mode != "bilinear-h":
        return nn.Upsample(scale_factor=scale, mode=mode)

    class BilinearH(nn.Module):
        def forward(self, x):
            x = nn.functional.interpolate(x, scale_factor=(scale, 1), mode="bilinear")  # (N, C, sH, W)
            return nn.functional.interpolate(x, scale_factor=(1, scale), mode="nearest")  # (N, C, sH, sW)

    return BilinearH()


def torch_generator(torch, dim_z, num_classes, width, upsample="bilinear", deconv=False, labelled=False,
                    kinematic=None, channels=None, joint_noise=None):
    """The twin of `Generator` (`deconv=True`: of `ConvTransposeGenerator`; `labelled=True`: of
    `LabelledGenerator`, whose block convolutions also read the one-hot label planes). `channels`: the
    four blocks' input channels when they are not the paper's halving of `width`. `kinematic`:
    the matrices of `kinematic.kinematic_matrices` for a generator with a kinematic output (they are
    buffers outside the state dict, as minigan keeps them outside its own). `joint_noise`: the
    matrices of `joint_noise.joint_noise_matrices` for a generator with joint noise; its parameter is
    `joint_noise.scale` (bounded by the buffer `noise_bound` when it has a cap), and forward takes the
    draws as `noise` (drawn with `torch.randn` if None).

    Shapes: forward(z (N, dim_z), labels (N,) int64, noise (N, 3, 64, 25) or None) -> (N, 3, 64, 64)
    in [-1, 1] (a little beyond with a kinematic output or joint noise).
    """
    nn = torch.nn

    class TorchGenerator(nn.Module):
        def __init__(self):
            super().__init__()
            self.project = nn.Conv2d(dim_z + num_classes, 16 * width, 1, bias=False)
            self.reshape = nn.Unflatten(1, (width, 4, 4))
            ch = list(block_channels("torch_generator", width, channels)) + [3]
            blocks = []
            for i in range(4):
                if deconv:
                    layers = [nn.ConvTranspose2d(ch[i], ch[i + 1], 4, 2, 1, bias=False)]
                else:
                    extra = num_classes if labelled else 0  # the label planes beside the block's input
                    layers = [torch_upsample(torch, upsample), nn.ReflectionPad2d(1),
                              nn.Conv2d(ch[i] + extra, ch[i + 1], 3, bias=False)]
                layers += [nn.Tanh()] if i == 3 else [nn.BatchNorm2d(ch[i + 1]), nn.ReLU()]
                blocks.append(nn.Sequential(*layers))
            self.blocks = nn.Sequential(*blocks)
            self.kinematic = kinematic is not None
            for name in ("a", "P", "AE", "half_span", "lengths") if self.kinematic else ():
                value = kinematic[name]
                self.register_buffer(f"kinematic_{name}",
                                     None if value is None else torch.from_numpy(np.array(value)),
                                     persistent=False)
            if joint_noise is not None:  # after the blocks: the state dict's order is minigan's
                self.joint_noise = nn.Module()
                self.joint_noise.scale = nn.Parameter(torch.zeros(3, 25))
                for name in ("E", "half_span", "bound"):
                    value = joint_noise.get(name)
                    self.register_buffer(f"noise_{name}",
                                         None if value is None else torch.from_numpy(np.array(value)),
                                         persistent=False)
            else:
                self.joint_noise = None

        def forward(self, z, labels, noise=None):
            h = self._images(z, labels)  # (N, 3, 64, 64)
            if self.kinematic:
                h = torch_kinematic(torch, h, self.kinematic_a, self.kinematic_P, self.kinematic_AE,
                                    self.kinematic_half_span, self.kinematic_lengths)
            if self.joint_noise is None:
                return h
            if noise is None:
                noise = torch.randn(h.shape[0], 3, h.shape[2], 25, dtype=h.dtype, device=h.device)
            return torch_joint_noise(torch, h, noise, self.joint_noise.scale, self.noise_E,
                                     self.noise_half_span, self.noise_bound)

        def _images(self, z, labels):
            y = nn.functional.one_hot(labels, num_classes).to(z.dtype)
            h = self.project(torch.cat([z, y], dim=1)[:, :, None, None])
            h = self.reshape(h.flatten(1))
            if not labelled:
                return self.blocks(h)
            for block in self.blocks:
                h = block[1](block[0](h))  # upsample, reflection pad
                planes = y[:, :, None, None].expand(-1, -1, h.shape[2], h.shape[3])
                h = block[2](torch.cat([h, planes], dim=1))
                for layer in block[3:]:
                    h = layer(h)
            return h

    return TorchGenerator()


def torch_minibatch_std(torch, h, group, eps=1e-8):
    """`MinibatchStd` in torch: (N, C, H, W) -> (N, C + 1, H, W), sample n in group member n // M."""
    N = h.shape[0]
    G = max(1, min(group, N))
    while N % G:  # the largest group size that divides the batch, as minigan's
        G -= 1
    y = h.reshape(G, N // G, -1)  # (G, M, F)
    s = (y.var(dim=0, unbiased=False) + eps).sqrt().mean(dim=1)  # (M,)
    plane = s.repeat(G)[:, None, None, None].expand(N, 1, h.shape[2], h.shape[3])  # (N, 1, H, W)
    return torch.cat([h, plane], dim=1)


def torch_discriminator(torch, num_classes, width, projection=False, minibatch_std=0):
    """The twin of `Discriminator` (`projection=True`: with the class projection term;
    `minibatch_std`: with the minibatch standard-deviation channel over groups of that size).

    Shapes: forward(x (N, 3, 64, 64), labels (N,) int64) -> (N,) probabilities of "real" (with
    `logits=True` the logits before the sigmoid, as `Discriminator`'s).
    """
    nn = torch.nn

    class TorchDiscriminator(nn.Module):
        def __init__(self):
            super().__init__()
            w = width
            self.stem = nn.Conv2d(3 + num_classes, w, 4, 2, 1, bias=False)
            self.stem_act = nn.LeakyReLU(0.2)
            self.blocks = nn.Sequential(*[
                nn.Sequential(nn.Conv2d(w * 2**b, w * 2 ** (b + 1), 4, 2, 1, bias=False),
                              nn.BatchNorm2d(w * 2 ** (b + 1)), nn.LeakyReLU(0.2))
                for b in range(3)
            ])
            head_in = 8 * w + (1 if minibatch_std else 0)
            self.head = nn.Sequential(nn.Conv2d(head_in, 1, 4, 1, 0, bias=False), nn.Sigmoid())
            if projection:
                self.embed = nn.Embedding(num_classes, 8 * w * 4 * 4)

        def forward(self, x, labels, logits=False):
            maps = nn.functional.one_hot(labels, num_classes).to(x.dtype)[:, :, None, None]
            h = torch.cat([x, maps.expand(-1, -1, x.shape[2], x.shape[3])], dim=1)
            h = self.blocks(self.stem_act(self.stem(h)))
            seen = torch_minibatch_std(torch, h, minibatch_std) if minibatch_std else h  # (N, 8w [+ 1], 4, 4)
            logit = self.head[0](seen).view(-1)
            if projection:
                logit = logit + (self.embed(labels) * h.flatten(1)).sum(1)
            return logit if logits else self.head[1](logit)

    return TorchDiscriminator()


def require_torch(what):
    """`import torch`, or an ImportError of one line saying that `what` needs it and how to get it."""
    try:
        import torch  # optional: only the torch route needs it
    except ImportError:
        raise ImportError(f"torch is needed for {what}: pip install \"minigan[torch]\"") from None
    return torch


def twins_of_config(torch, config, num_classes, data=None):
    """Freshly built twins `(G, D)` of the models a `TrainConfig` describes, in its dtype. `data` is
    the run's codec information (a checkpoint's `data`), which a kinematic output needs.

    Their weights are torch's defaults, not DC-GAN's: load a state dict (or use `twin_of` on the
    models `minigan.train.build_models` draws) to start from what minigan trains.
    """
    kinematic = noise = None
    needs = [what for what, on in (("a kinematic output", config.g_kinematic != "off"),
                                   ("joint noise", config.g_noise)) if on]
    if needs:  # both are built from the run's codec
        if data is None:
            raise ValueError(f"twins_of_config: a generator with {' and '.join(needs)} needs the run's "
                             "data information (data=checkpoint.data) for its scaler and joint order")
        codec = codec_from_info(data)
        dtype = np.dtype(config.dtype)
        if config.g_kinematic != "off":
            kinematic = codec_matrices(codec, config.g_kinematic, codec.size, dtype)
        if config.g_noise:
            noise = joint_noise_matrices(codec, codec.size, dtype, config.g_noise_cap)
    G = torch_generator(torch, config.dim_z, num_classes, config.width, upsample=config.upsample,
                        deconv=config.generator == "convtranspose", labelled=config.g_labels,
                        kinematic=kinematic, channels=config.g_channels or None, joint_noise=noise)
    D = torch_discriminator(torch, num_classes, config.d_width, projection=config.d_projection,
                            minibatch_std=config.d_mbstd)
    dtype = getattr(torch, config.dtype)
    return G.to(dtype), D.to(dtype)


def twin_of(torch, model):
    """A torch twin of `model` holding the same weights and buffers, in the model's dtype."""
    if isinstance(model, Discriminator):
        twin = torch_discriminator(torch, model.num_classes, model.width, projection=model.projection,
                                   minibatch_std=model.minibatch_std)
    else:
        kinematic = None
        if model.kinematic is not None:
            if model.codec is None:
                raise ValueError("twin_of: the generator's kinematic output needs its codec: set G.codec")
            kinematic = codec_matrices(model.codec, model.kinematic.lengths, model.codec.size, model.dtype)
        noise = None
        if model.joint_noise is not None:
            if model.codec is None:
                raise ValueError("twin_of: the generator's joint noise needs its codec: set G.codec")
            noise = joint_noise_matrices(model.codec, model.codec.size, model.dtype, model.joint_noise.cap)
        twin = torch_generator(torch, model.dim_z, model.num_classes, model.width,
                               upsample=getattr(model, "upsample", "bilinear"),
                               deconv=isinstance(model, ConvTransposeGenerator),
                               labelled=isinstance(model, LabelledGenerator), kinematic=kinematic,
                               channels=model.channels, joint_noise=noise)
    twin = twin.to(torch.float64 if model.dtype == np.float64 else torch.float32)
    twin.load_state_dict({k: torch.from_numpy(v) for k, v in model.state_dict().items()})
    return twin
