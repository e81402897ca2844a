"""The paper's conditional discriminator (Xi et al. 2020, Appendix A).

    [image (N, 3, 64, 64) ++ label map (N, C, 64, 64)] -> Conv2d(3 + C, w, 4, 2, 1) -> LeakyReLU(0.2)
    -> 3 x [Conv2d(4, 2, 1) -> BatchNorm2d -> LeakyReLU(0.2)]  (w -> 2w -> 4w -> 8w, 32 -> 16 -> 8 -> 4)
    -> Conv2d(8w, 1, 4, 1, 0) -> Sigmoid -> probability (N,) that the image is real

With `projection=True` (not in the paper; see `projection.py`) the logit before the sigmoid also
gets `< E[label], flatten(h) >` from the last (N, 8w, 4, 4) feature map, a direct class-match score.

The label map is all ones on the label's channel and zero elsewhere, so the first convolution's
label part never needs the (N, C, 64, 64) tensor: a kernel tap that reads inside the image adds
its weight, a tap that reads the zero padding adds nothing. For class c and output pixel (i, j)

    conv(map_c)[o, i, j] = sum_{p, q} W[o, 3 + c, p, q] * R_h[i, p] * R_w[j, q]

with R[i, p] = 1 when input row `i * stride - padding + p` lies inside the image. That is an
exact rewrite (`label_conv2d_forward`); at C = 60 the first layer then does ~1/20 of the multiply-adds.

State-dict keys: `stem.weight`, `blocks.<b>.<layer>.<name>` (b = 0..2), `head.0.weight`, the same
tree as a torch module with children `stem` (nn.Conv2d), `stem_act`, `blocks`, `head`, and with
the projection `embed.weight` (nn.Embedding(num_classes, 8w * 16)).
"""
import numpy as np

from minigan.rng import rng_or_default

from ..nn import BatchNorm2d, Conv2d, LeakyReLU, MinibatchStd, Module, Sequential, Sigmoid, check_input
from ..nn.functional._blocks import over_samples
from ..nn.functional.conv import conv2d_backward, conv2d_forward
from .generator import IMAGE_CHANNELS, IMAGE_SIZE, check_labels
from .init import dcgan_init
from .projection import ClassProjection

NEGATIVE_SLOPE = 0.2


def _valid_taps(size, kernel, stride, padding, dtype):
    """R (out, kernel): 1 where tap p of output position i reads inside the input, 0 in the padding."""
    out = 1 + (size + 2 * padding - kernel) // stride
    rows = np.arange(out)[:, None] * stride - padding + np.arange(kernel)[None, :]  # (out, kernel)
    return ((rows >= 0) & (rows < size)).astype(dtype)


def _pair(v):
    return (int(v), int(v)) if np.isscalar(v) else tuple(int(t) for t in v)


def _tap_matrices(size, kernel, stride, padding, dtype):
    """(R_h (H', kH), R_w (W', kW)) for input `size` (H, W), kernel (kH, kW), int or pair stride/padding."""
    (sh, sw), (ph, pw) = _pair(stride), _pair(padding)
    return (_valid_taps(size[0], kernel[0], sh, ph, dtype), _valid_taps(size[1], kernel[1], sw, pw, dtype))


def label_map_response(weight, size, stride, padding):
    """Conv2d of each class's constant label map: (K, O, H', W') from the label taps (O, K, kH, kW).

    Shapes:
        weight (O, K, kH, kW), size (H, W) -> out (K, O, H', W'),  H' = 1 + (H + 2*pad - kH) // stride
    """
    Rh, Rw = _tap_matrices(size, weight.shape[2:], stride, padding, weight.dtype)  # (H', kH), (W', kW)
    t = weight.transpose(1, 0, 2, 3) @ Rw.T  # (K, O, kH, W')
    return Rh @ t  # (K, O, H', W')


def label_conv2d_forward(x, labels, weight, stride, padding):
    """Conv2d (no bias) of `[x ++ one-hot label map]`, without building the label map.

    Shapes:
        x (N, Cx, H, W), labels (N,) int in [0, K), weight (O, Cx + K, kH, kW) -> out (N, O, H', W')
        H' = 1 + (H + 2*padding - kH) // stride, and the same for W'
    Returns (out, cache).
    """
    Cx = x.shape[1]
    w_image = np.ascontiguousarray(weight[:, :Cx])  # (O, Cx, kH, kW)
    out, conv_cache = conv2d_forward(x, w_image, None, stride, padding)  # (N, O, H', W')
    # Only the classes present in the batch are needed.
    classes, inverse = np.unique(labels, return_inverse=True)
    response = label_map_response(weight[:, Cx + classes], x.shape[2:], stride, padding)  # (K', O, H', W')
    inverse = inverse.reshape(-1)

    def add_response(i0, i1):  # in blocks of samples: no (N, O, H', W') temporary of gathered responses
        out[i0:i1] += response[inverse[i0:i1]]  # (n, O, H', W')

    over_samples(add_response, out)  # the paper's D: 7.8 -> 5.5 ms a forward (medians of 40, alternating)
    return out, (conv_cache, classes, inverse, weight.shape, x.shape, stride, padding)


def label_conv2d_backward(dout, cache, input_grad=True, weight_grad=True):
    """Gradients of `label_conv2d_forward`: (dx, dweight); the label map is constant, so no d(map).
    A gradient not asked for is None (and its products are skipped).

    Shapes:
        dout (N, O, H', W') -> dx (N, Cx, H, W), dweight (O, Cx + K, kH, kW)
    """
    conv_cache, classes, inverse, w_shape, x_shape, stride, padding = cache
    N, O, Ho, Wo = dout.shape
    Cx = x_shape[1]
    dx, dw_image, _ = conv2d_backward(dout, conv_cache, input_grad=input_grad, weight_grad=weight_grad)
    if not weight_grad:
        return dx, None
    # Sum the upstream gradient over the samples of each class: one (K', N) @ (N, O*H'*W') product.
    members = (inverse[None, :] == np.arange(len(classes))[:, None]).astype(dout.dtype)  # (K', N)
    per_class = (members @ dout.reshape(N, -1)).reshape(len(classes), O, Ho, Wo)  # (K', O, H', W')
    Rh, Rw = _tap_matrices(x_shape[2:], w_shape[2:], stride, padding, dout.dtype)  # (H', kH), (W', kW)
    dw_label = (Rh.T @ per_class) @ Rw  # (K', O, kH, kW)
    dweight = np.zeros(w_shape, dtype=dout.dtype)  # (O, Cx + K, kH, kW)
    dweight[:, :Cx] = dw_image
    dweight[:, Cx + classes] = dw_label.transpose(1, 0, 2, 3)
    return dx, dweight


def label_maps(labels, num_classes, size, dtype):
    """The explicit label map (N, C, H, W): ones on each sample's label channel (for tests and reading)."""
    maps = np.zeros((len(labels), num_classes) + tuple(size), dtype=dtype)
    maps[np.arange(len(labels)), labels] = 1
    return maps


class LabelConv2d(Conv2d):
    """Conv2d over `[image ++ label map]` (weight (O, image_channels + C, k, k), torch's shape and name).

    `y = m(x, labels)` and `dx = m.backward(dy)` use `label_conv2d_forward/backward`, which never
    build the label map; dx is the gradient for the image channels only.

    Shapes:
        x (N, image_channels, H, W), labels (N,) -> out (N, O, H', W'), H' = 1 + (H + 2*padding - k) // stride
    """

    def __init__(self, image_channels, num_classes, out_channels, kernel_size, stride, padding, *, rng=None,
                 dtype=np.float32):
        super().__init__(image_channels + num_classes, out_channels, kernel_size, stride, padding, bias=False,
                         rng=rng, dtype=dtype)
        self.image_channels = int(image_channels)
        self.num_classes = int(num_classes)

    def forward(self, x, labels):
        check_input(self, x, ndim=4, channels=self.image_channels, dtype=self.weight.data.dtype)
        labels = check_labels(self, labels, self.num_classes, x.shape[0])
        out, cache = label_conv2d_forward(x, labels, self.weight.data, self.stride, self.padding)
        self._keep_cache(cache)
        return out

    def backward(self, dout, input_grad=True):
        """dL/d(out) -> dL/dx for the image channels; None with `input_grad=False` (D's first layer:
        the D step has no use for the gradient of its input images, and skipping it saves a product)."""
        cache = self._take_cache()
        expected = (cache[4][0], self.out_channels)  # (N, O)
        if not isinstance(dout, np.ndarray) or dout.ndim != 4 or dout.shape[:2] != expected:
            raise ValueError(f"LabelConv2d.backward: expected dout of shape (N, {self.out_channels}, H', W')"
                             f", got {np.shape(dout)}")
        dx, dweight = label_conv2d_backward(dout.astype(self.weight.dtype, copy=False), cache,
                                            input_grad=input_grad, weight_grad=self.parameter_grads)
        if self.parameter_grads:
            self.weight.grad += dweight
        return dx


class Discriminator(Module):
    """The paper's conditional discriminator: D(x, labels) -> probability (N,) that x is real.

    All convolutions are without bias. With the defaults (num_classes=60, width=64) it has
    2,827,008 parameters. Weights are DC-GAN's initialisation drawn from `rng`
    (default: `minigan.manual_seed`'s generator). `projection` adds the class-projection term (drawn last
    from `rng`, so the other weights are the same with and without it).

    Shapes:
        x (N, 3, 64, 64), labels (N,) int in [0, num_classes) -> probabilities (N,)
        64 -> 32 (stem) -> 16 -> 8 -> 4 (blocks) -> 1 (head, 4x4 valid conv)
    """

    def __init__(self, num_classes=60, width=64, projection=False, minibatch_std=0, *, rng=None,
                 dtype=np.float32):
        super().__init__()
        for arg, value in (("num_classes", num_classes), ("width", width)):
            if not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"Discriminator: {arg} must be a positive integer, got {value!r}")
        rng = rng_or_default(rng)
        self.num_classes, self.width = int(num_classes), int(width)
        w = self.width
        self.stem = LabelConv2d(IMAGE_CHANNELS, self.num_classes, w, 4, 2, 1, rng=rng, dtype=dtype)
        self.stem_act = LeakyReLU(NEGATIVE_SLOPE)
        self.blocks = Sequential(
            *[
                Sequential(
                    # (N, c, s, s) -> (N, 2c, s/2, s/2)
                    Conv2d(w * 2**b, w * 2 ** (b + 1), 4, 2, 1, bias=False, rng=rng, dtype=dtype),
                    BatchNorm2d(w * 2 ** (b + 1), dtype=dtype),
                    LeakyReLU(NEGATIVE_SLOPE),
                )
                for b in range(3)
            ]
        )
        self.minibatch_std = int(minibatch_std)
        # (N, 8w, 4, 4) [-> (N, 8w + 1, 4, 4) with the minibatch-std channel] -> (N, 1, 1, 1)
        head_in = 8 * w + (1 if self.minibatch_std else 0)
        self.head = Sequential(Conv2d(head_in, 1, 4, 1, 0, bias=False, rng=rng, dtype=dtype), Sigmoid())
        self.mbstd = MinibatchStd(self.minibatch_std) if self.minibatch_std else None
        dcgan_init(self, rng)
        self.projection = bool(projection)
        if self.projection:
            self.embed = ClassProjection(self.num_classes, 8 * w * 4 * 4, rng=rng, dtype=dtype)

    @property
    def dtype(self):
        return self.stem.weight.data.dtype

    @property
    def config(self):
        """The constructor arguments, to rebuild the model from a checkpoint."""
        return {"num_classes": self.num_classes, "width": self.width, "projection": self.projection,
                "minibatch_std": self.minibatch_std}

    def forward(self, x, labels, logits=False):
        """(N,) probabilities that x is real; with `logits` the logits before the sigmoid (for the R1
        penalty, `train/r1.py`, whose gradient is the logit's); `backward` then takes dL/d(logit)."""
        check_input(self, x, ndim=4, channels=IMAGE_CHANNELS, dtype=self.dtype, name="x")
        if x.shape[2:] != (IMAGE_SIZE, IMAGE_SIZE):
            raise ValueError(
                f"Discriminator: expected x of shape (N, {IMAGE_CHANNELS}, {IMAGE_SIZE}, {IMAGE_SIZE}), "
                f"got shape {x.shape}"
            )
        labels = check_labels(self, labels, self.num_classes, x.shape[0])
        h = self.stem_act(self.stem(x, labels))  # (N, w, 32, 32)
        h = self.blocks(h)  # (N, 8w, 4, 4)
        logit = self.head[0](h if self.mbstd is None else self.mbstd(h))  # (N, 1, 1, 1)
        if self.projection:
            logit = logit + self.embed(h.reshape(len(h), -1), labels).reshape(logit.shape)  # (N, 1, 1, 1)
        self._keep_cache((logit.shape, h.shape, logits))
        if logits:
            return logit.reshape(-1)  # (N,)
        return self.head[1](logit).reshape(-1)  # (N,)

    def backward(self, dprob, input_grad=True):
        """dL/d(prob) (N,) -> dL/dx (N, 3, 64, 64); parameter gradients accumulate.

        `input_grad=False` returns None: D's own step needs only the parameter gradients, and the
        first layer then skips its input-gradient product."""
        logit_shape, h_shape, logits = self._take_cache()
        if not isinstance(dprob, np.ndarray) or dprob.shape != logit_shape[:1]:
            raise ValueError(
                f"Discriminator.backward: expected dprob of shape {logit_shape[:1]}, got {np.shape(dprob)}"
            )
        dlogit = dprob.reshape(logit_shape)  # (N, 1, 1, 1): the forward pass returned the logits
        if not logits:
            dlogit = self.head[1].backward(dlogit)  # (N, 1, 1, 1)
        dh = self.head[0].backward(dlogit)  # (N, 8w, 4, 4), or (N, 8w + 1, 4, 4) with the minibatch std
        if self.mbstd is not None:
            dh = self.mbstd.backward(dh)  # (N, 8w, 4, 4)
        if self.projection:
            dh = dh + self.embed.backward(dlogit.reshape(-1)).reshape(h_shape)  # (N, 8w, 4, 4)
        dh = self.blocks.backward(dh)  # (N, w, 32, 32)
        return self.stem.backward(self.stem_act.backward(dh), input_grad=input_grad)  # (N, 3, 64, 64)

    def extra_repr(self):
        projection = ", projection=True" if self.projection else ""
        return f"num_classes={self.num_classes}, width={self.width}{projection}"
