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
"""
import numpy as np

from minigan.data import tssi
from minigan.data.tssi import resolve_order
from minigan.nn.module import Module, Parameter
from minigan.rng import rng_or_default
from minigan.skeleton import NUM_JOINTS

from .kinematic import encoder_matrix


def joint_noise_forward(x, noise, scale, E, half_span):
    """Shapes: x (N, 3, H, W), noise (N, 3, H, 25), scale (3, 25) metres, E (25, W), half_span (3,)
    -> out (N, 3, H, W), x's dtype."""
    coef = (scale / half_span[:, None]).astype(x.dtype)  # (3, 25) image units per unit draw
    return x + (noise * coef[None, :, None, :]) @ E  # (N, 3, H, 25) @ (25, W) -> (N, 3, H, W)


def joint_noise_backward(dout, noise, E, half_span):
    """dL/dout (N, 3, H, W) -> dL/dscale (3, 25); dL/dx is dout itself."""
    dj = dout @ E.T  # (N, 3, H, 25): the gradient on each joint's displacement, in image units
    return np.einsum("nchj,nchj->cj", dj, noise) / half_span[:, None].astype(dout.dtype)  # (3, 25)


def joint_noise_naive(x, noise, scale, scaler, order):
    """The layer with the codec's own steps, in float64: the displacements in metres, frame by frame
    (one per image row) and joint by joint, laid out in the traversal's columns, resized to the image
    width (`tssi.resize_bilinear`, as `tssi.pseudo_images` does) and divided by the metres of an image
    unit. Shapes: (N, 3, H, W), noise (N, 3, H, 25), scale (3, 25) -> (N, 3, H, W) float64."""
    N, _, H, W = x.shape
    order = resolve_order(order)
    scale = np.asarray(scale, np.float64)  # (3, 25) metres
    disp = np.zeros((N, H, NUM_JOINTS, 3))  # (N, H, 25, 3) metres
    for n in range(N):
        for h in range(H):
            for j in range(NUM_JOINTS):
                disp[n, h, j] = scale[:, j] * noise[n, :, h, j]  # (3,) this joint's error in this frame
    cols = tssi.resize_bilinear(disp[:, :, order], (H, W))  # (N, H, W, 3) metres
    _, span = scaler._range()
    return np.asarray(x, np.float64) + (cols / (span / 2.0)).transpose(0, 3, 1, 2)  # (N, 3, H, W)


def joint_noise_matrices(codec, width, dtype):
    """The layer's constants for a codec (the data's scaler and joint order) and an image width:
    {"E": (25, W) joints -> columns, "half_span": (3,) metres of an image unit}."""
    _, span = codec.scaler._range()
    return {"E": encoder_matrix(codec.order, width).astype(dtype), "half_span": (span / 2.0).astype(dtype)}


class JointNoise(Module):
    """The layer above as a module with one parameter, `scale` (3, 25) metres, zero at the start.

    Its matrix comes from the generator's codec (passed at each call and rebuilt when it changes).
    `noise` (the draws e) is passed in by the trainer, which draws it from the run's generator; without
    it the layer draws from `rng` (an `np.random.Generator`; None: `minigan.manual_seed`'s generator).

    Shapes: forward(x (N, 3, H, W), codec, noise (N, 3, H, 25) or None) -> (N, 3, H, W);
    backward(dout) -> dx, the same shape (and dL/dscale accumulates into `scale.grad`).
    """

    def __init__(self, dtype=np.float32, rng=None):
        super().__init__()
        self.scale = Parameter(np.zeros((3, NUM_JOINTS), dtype=dtype))
        self.rng = rng
        object.__setattr__(self, "_built", (None, None))  # (key, matrices): not part of the state

    def _matrices(self, codec, width, dtype):
        _, span = codec.scaler._range()
        key = (str(codec.order), tuple(span.tolist()), int(width), np.dtype(dtype).str)
        if self._built[0] != key:
            object.__setattr__(self, "_built", (key, joint_noise_matrices(codec, width, dtype)))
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
        return joint_noise_forward(x, noise, self.scale.data, mats["E"], mats["half_span"])  # (N, 3, H, W)

    def backward(self, dout):
        noise, mats, shape = self._take_cache()
        if dout.shape != shape:
            raise ValueError(f"JointNoise.backward: expected dout of shape {shape}, got {dout.shape}")
        if self.parameter_grads:
            self.scale.grad += joint_noise_backward(dout, noise, mats["E"], mats["half_span"])  # (3, 25)
        return dout

    def extra_repr(self):
        return f"scale={tuple(self.scale.shape)}"
