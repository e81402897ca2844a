"""Sensor-like noise on the generator's joints, at a learned level (an option; not in the paper).

Kinect re-estimates every joint in every frame, so a real skeleton trembles by a few millimetres
(more at the hands and feet, more in depth). Upsampling and 3x3 convolutions make smooth images: a
generator without a source of frame-to-frame randomness draws motion without that tremble, and its
joints move slower than the data's. StyleGAN (Karras et al., "A Style-Based Generator Architecture
for Generative Adversarial Networks", CVPR 2019) gives its generator per-pixel noise inputs scaled by
learned weights that start at zero; here the noise is added to the joints, after G's last layer
(and after a kinematic output), with one learned scale per axis and joint:

    e[n, c, h, j] ~ N(0, 1)                              a fresh draw per sample, axis, image row, joint
    y[n, c, h, :] = x[n, c, h, :] + ((scale[c, j] / s_c) * e[n, c, h, :]) @ E
    dL/dscale[c, j] = sum_{n, h} (dL/dy[n, c, h, :] @ E.T)[j] * e[n, c, h, j] / s_c,   dL/dx = dL/dy

with scale (3, 25) in metres, s = half the data's span per axis (an image unit in metres), and
E (25, W) the encoder's joints -> columns (the traversal order, then the bilinear resize: the
matrix `kinematic.encoder_matrix` gives the kinematic output too). A joint's noise thus moves every
column that shows it, as a joint moved by the sensor would. The scales are learned by the GAN loss
only: the trainer gives the two samples of a mode-seeking pair the same draws, so that term cannot
reward noise for making a pair differ.

Nothing bounds a learned scale: on some seeds one joint's runs away (a head at 11 cm, trembling at
6.7x the data's speed of that joint). With a cap k > 0 (`--g-noise-cap`, off by default) the layer
uses a bounded scale instead, b = k * (the data's row-to-row tremble of that joint and axis,
`minigan.data.tremble`, carried by the codec):

    scale_eff[c, j] = b[c, j] * tanh(scale[c, j] / b[c, j])        (0 where b = 0)
    dL/dscale[c, j] = dL/dscale_eff[c, j] * (1 - tanh(scale[c, j] / b[c, j])**2)

which is the scale itself while it is small against b, and never more than b: a smooth bound, so
the gradient never vanishes at once as a clip's would.
"""
import math

import numpy as np

from minigan.data import tssi
from minigan.data.tssi import resolve_order
from minigan.nn.module import Module, Parameter
from minigan.rng import rng_or_default
from minigan.skeleton import NUM_JOINTS

from .kinematic import encoder_matrix


def bounded_scale(scale, bound):
    """scale_eff = bound * tanh(scale / bound), 0 where bound is 0; bound None: the scale itself.
    Shapes: (3, 25), (3, 25) or None -> (3, 25)."""
    if bound is None:
        return scale
    safe = np.where(bound > 0, bound, 1.0)  # (3, 25): a joint with no tremble gets no noise
    return np.where(bound > 0, safe * np.tanh(scale / safe), 0.0).astype(scale.dtype)


def bounded_scale_backward(dscale_eff, scale, bound):
    """dL/dscale_eff (3, 25) -> dL/dscale (3, 25): times 1 - tanh(scale / bound)^2, 0 where bound is 0."""
    if bound is None:
        return dscale_eff
    safe = np.where(bound > 0, bound, 1.0)
    slope = np.where(bound > 0, 1.0 - np.tanh(scale / safe) ** 2, 0.0)  # (3, 25)
    return (dscale_eff * slope).astype(dscale_eff.dtype)


def joint_noise_forward(x, noise, scale, E, half_span, bound=None):
    """Shapes: x (N, 3, H, W), noise (N, 3, H, 25), scale (3, 25) metres, E (25, W), half_span (3,),
    bound (3, 25) metres or None (unbounded) -> out (N, 3, H, W), x's dtype."""
    scale = bounded_scale(scale, bound)  # (3, 25) metres
    coef = (scale / half_span[:, None]).astype(x.dtype)  # (3, 25) image units per unit draw
    return x + (noise * coef[None, :, None, :]) @ E  # (N, 3, H, 25) @ (25, W) -> (N, 3, H, W)


def joint_noise_backward(dout, noise, E, half_span):
    """dL/dout (N, 3, H, W) -> dL/dscale (3, 25) of the scale used (`bounded_scale_backward` takes it
    through a bound); dL/dx is dout itself."""
    dj = dout @ E.T  # (N, 3, H, 25): the gradient on each joint's displacement, in image units
    return np.einsum("nchj,nchj->cj", dj, noise) / half_span[:, None].astype(dout.dtype)  # (3, 25)


def joint_noise_naive(x, noise, scale, scaler, order, bound=None):
    """The layer with the codec's own steps, in float64: the displacements in metres, frame by frame
    (one per image row) and joint by joint, laid out in the traversal's columns, resized to the image
    width (`tssi.resize_bilinear`, as `tssi.pseudo_images` does) and divided by the metres of an image
    unit; a bound scalar by scalar. Shapes: (N, 3, H, W), noise (N, 3, H, 25), scale (3, 25),
    bound (3, 25) or None -> (N, 3, H, W) float64."""
    N, _, H, W = x.shape
    order = resolve_order(order)
    scale = np.array(scale, np.float64)  # (3, 25) metres
    if bound is not None:
        for c, j in np.ndindex(scale.shape):
            b = float(bound[c, j])
            scale[c, j] = b * math.tanh(scale[c, j] / b) if b > 0 else 0.0
    disp = np.zeros((N, H, NUM_JOINTS, 3))  # (N, H, 25, 3) metres
    for n in range(N):
        for h in range(H):
            for j in range(NUM_JOINTS):
                disp[n, h, j] = scale[:, j] * noise[n, :, h, j]  # (3,) this joint's error in this frame
    cols = tssi.resize_bilinear(disp[:, :, order], (H, W))  # (N, H, W, 3) metres
    _, span = scaler._range()
    return np.asarray(x, np.float64) + (cols / (span / 2.0)).transpose(0, 3, 1, 2)  # (N, 3, H, W)


def joint_noise_matrices(codec, width, dtype, cap=0.0):
    """The layer's constants for a codec (the data's scaler, joint order and tremble), an image width
    and a cap k: {"E": (25, W) joints -> columns, "half_span": (3,) metres of an image unit,
    "bound": (3, 25) metres, k times the codec's tremble, or None when k = 0}."""
    _, span = codec.scaler._range()
    bound = None
    if cap:
        if getattr(codec, "tremble", None) is None:
            raise ValueError(f"JointNoise: a cap of {cap} needs the data's tremble (codec.tremble), "
                             "which this codec lacks: make it with Codec.of(dataset) (a checkpoint "
                             "from before tremble was stored has none)")
        bound = (float(cap) * codec.tremble).astype(dtype)  # (3, 25) metres
    return {"E": encoder_matrix(codec.order, width).astype(dtype), "half_span": (span / 2.0).astype(dtype),
            "bound": bound}


class JointNoise(Module):
    """The layer above as a module with one parameter, `scale` (3, 25) metres, zero at the start;
    `cap` k > 0 bounds the scale used at k times the data's tremble (the codec's), 0 leaves it free.

    Its matrix comes from the generator's codec (passed at each call and rebuilt when it changes).
    `noise` (the draws e) is passed in by the trainer, which draws it from the run's generator; without
    it the layer draws from `rng` (an `np.random.Generator`; None: `minigan.manual_seed`'s generator).

    Shapes: forward(x (N, 3, H, W), codec, noise (N, 3, H, 25) or None) -> (N, 3, H, W);
    backward(dout) -> dx, the same shape (and dL/dscale accumulates into `scale.grad`).
    """

    def __init__(self, dtype=np.float32, rng=None, cap=0.0):
        super().__init__()
        if not (np.isfinite(cap) and cap >= 0):
            raise ValueError(f"JointNoise: cap must be 0 (no bound) or a positive multiple of the data's "
                             f"tremble, got {cap!r}")
        self.scale = Parameter(np.zeros((3, NUM_JOINTS), dtype=dtype))
        self.rng = rng
        self.cap = float(cap)
        object.__setattr__(self, "_built", (None, None))  # (key, matrices): not part of the state

    def _matrices(self, codec, width, dtype):
        _, span = codec.scaler._range()
        tremble = getattr(codec, "tremble", None) if self.cap else None
        key = (str(codec.order), tuple(span.tolist()), int(width), np.dtype(dtype).str, self.cap,
               None if tremble is None else tremble.tobytes())
        if self._built[0] != key:
            object.__setattr__(self, "_built", (key, joint_noise_matrices(codec, width, dtype, self.cap)))
        return self._built[1]

    def draws(self, n, height, rng=None):
        """n samples' draws e: (n, 3, height, 25) standard normals in the parameter's dtype, from
        `rng` (default: this layer's)."""
        rng = rng_or_default(self.rng if rng is None else rng)
        return rng.standard_normal((n, 3, height, NUM_JOINTS)).astype(self.scale.dtype)

    def forward(self, x, codec, noise=None):
        if codec is None:
            raise ValueError("JointNoise: the generator has no codec (the data's scaler and joint order), "
                             "which its joint noise needs: set G.codec = Codec.of(dataset)")
        if x.ndim != 4 or x.shape[1] != 3:
            raise ValueError(f"JointNoise: expected images of shape (N, 3, H, W), got {x.shape}")
        N, _, H, W = x.shape
        if noise is None:
            noise = self.draws(N, H)
        elif not isinstance(noise, np.ndarray) or noise.shape != (N, 3, H, NUM_JOINTS):
            raise ValueError(f"JointNoise: expected noise of shape {(N, 3, H, NUM_JOINTS)} for images of "
                             f"shape {x.shape}, got {np.shape(noise)}")
        noise = noise.astype(x.dtype, copy=False)
        mats = self._matrices(codec, W, x.dtype)
        self._keep_cache((noise, mats, x.shape))
        return joint_noise_forward(x, noise, self.scale.data, mats["E"], mats["half_span"],
                                   mats["bound"])  # (N, 3, H, W)

    def backward(self, dout):
        noise, mats, shape = self._take_cache()
        if dout.shape != shape:
            raise ValueError(f"JointNoise.backward: expected dout of shape {shape}, got {dout.shape}")
        if self.parameter_grads:
            dused = joint_noise_backward(dout, noise, mats["E"], mats["half_span"])  # (3, 25)
            self.scale.grad += bounded_scale_backward(dused, self.scale.data, mats["bound"])  # (3, 25)
        return dout

    def used_scale(self, codec):
        """The scales (3, 25) metres the layer adds with this codec: bounded with a cap, else `scale`."""
        bound = joint_noise_matrices(codec, codec.size, np.float64, self.cap)["bound"]
        return bounded_scale(np.asarray(self.scale.data, np.float64), bound)

    def extra_repr(self):
        return f"scale={tuple(self.scale.shape)}" + (f", cap={self.cap:g}" if self.cap else "")
