"""A kinematic output for the generator: bones that keep their length over time (an option; not in the paper).

A pseudo-image decodes linearly into joints (`tssi.decode`), so every bone of image row h (one frame)
is a linear map of that row; the bone-stretch penalty (`train/bone_penalty.py`) uses the same map.
This layer, after G's tanh, keeps each bone's *direction* in every row and gives it a length that
does not change over time, then walks the kinematic tree from the root and encodes the joints back
into image columns. The length is either the training data's mean (`"data"`: every body the same
size) or each sequence's own, the mean over its rows of the length G drew (`"own"`: bodies of
different sizes stay possible):

    b[n, c, h, k] = s_c * (x[n, c, h, :] @ P)[k]            bone k in metres, s = half the data's span
    r[n, h, k]    = sqrt(sum_c b^2 + eps^2)                 its length (eps: a zero bone has a gradient)
    L[n, k]       = mean_h r[n, h, k]  ("own")  or  L[k], the data's mean  ("data")
    q[n, c, h, j] = sum_k A[k, j] * L[n, k] * b / r         joints relative to the root (A: bone k is
                                                            on joint j's path to the root)
    y[n, c, h, :] = (x[n, c, h, :] @ a) + (q[n, c, h, :] / s_c) @ E

with P (W, 24) the decoder's columns -> bones, a (W,) its root column and E (25, W) the encoder's
joints -> columns (the traversal order, then the bilinear resize). The root keeps G's value; a row
of constant columns is the root's position, since E's columns sum to one. What D sees is therefore
an encoded skeleton, as real images are, and what `decode` returns is (up to the resizes between
frames, rows and columns) a rigid body. Its gradient is the chain rule through the same matrices.

Decoded, the bones come out ~5% shorter than the lengths the layer gives them: the encoder's and
the decoder's column resizes blur neighbouring joints (a real image goes through the same blur
once). The Kinect's own bones are not rigid (the real data's lengths vary ~0.9 cm over time): this
layer makes the generator's bones steadier than the data's, by design.
"""
import numpy as np

from minigan.data import tssi
from minigan.data.rigid import BONE_OF, CHILDREN_ORDER
from minigan.data.tssi import averaging_matrix, resolve_order
from minigan.nn.functional.resample import bilinear_matrix
from minigan.nn.module import Module
from minigan.skeleton import BONES, NUM_JOINTS, PARENTS

EPS = 1e-3  # metres, under the square root of a bone's length: a zero-length bone has a finite gradient


def _bones_on_path():
    """A (24, 25): A[k, j] = 1 when bone k (child BONES[k, 0]) lies on joint j's path to the root."""
    bone_of = {int(child): k for k, child in enumerate(BONES[:, 0])}
    A = np.zeros((len(BONES), NUM_JOINTS))
    for j in range(NUM_JOINTS):
        k = j
        while PARENTS[k] >= 0:  # up the tree to the root
            A[bone_of[k], j] = 1.0
            k = PARENTS[k]
    return A


def encoder_matrix(order, width):
    """E (25, W) float64: joints -> image columns of one row (the traversal order's columns, then the
    bilinear resize to `width`), so that a row of joint values v (25,) encodes as v @ E."""
    order = resolve_order(order)
    gather = np.zeros((NUM_JOINTS, order.size))  # (25, J'): joint -> its traversal columns
    gather[order, np.arange(order.size)] = 1.0
    return gather @ bilinear_matrix(order.size, width, np.float64).T  # (25, W)


def kinematic_matrices(order, width, half_span, dtype=np.float32):
    """The layer's constant matrices for a joint order, an image width and the data's half span (3,) metres.

    Returns a dict: a (W,) root column, P (W, 24) columns -> bones, AE (24, W) bones -> columns
    (A @ E), half_span (3,).
    """
    order = resolve_order(order)
    mats = {"a": tssi.column_decoder(order, width)[:, 0], "P": tssi.bone_matrix(order, width),
            "AE": _bones_on_path() @ encoder_matrix(order, width),
            "half_span": np.asarray(half_span, dtype=np.float64).reshape(3)}
    return {k: v.astype(dtype) for k, v in mats.items()}


def kinematic_forward(x, mats, lengths=None):
    """Shapes: x (N, 3, H, W) -> out (N, 3, H, W), the same dtype. Returns (out, cache).

    `lengths`: (24,) metres, every sequence's bones (`"data"`); None: each sequence's own (`"own"`).
    """
    s = mats["half_span"][None, :, None, None]  # (1, 3, 1, 1)
    b = (x @ mats["P"]) * s  # (N, 3, H, 24) metres
    r = np.sqrt((b * b).sum(axis=1, keepdims=True) + x.dtype.type(EPS**2))  # (N, 1, H, 24)
    d = b / r  # (N, 3, H, 24) unit directions
    own = lengths is None
    L = r.mean(axis=2, keepdims=True) if own else np.asarray(lengths, x.dtype)  # (N, 1, 1, 24) or (24,)
    u = L * d  # (N, 3, H, 24) the rigid bones
    out = (x @ mats["a"])[..., None] + (u / s) @ mats["AE"]  # (N, 3, H, 1) + (N, 3, H, W)
    return out, (d, r, L, own)


def kinematic_backward(dout, cache, mats):
    """dL/dout (N, 3, H, W) -> dL/dx (N, 3, H, W)."""
    d, r, L, own = cache
    s = mats["half_span"][None, :, None, None]
    dx = dout.sum(axis=-1, keepdims=True) * mats["a"]  # (N, 3, H, W): the root's column, broadcast
    du = (dout @ mats["AE"].T) / s  # (N, 3, H, 24)
    dd = L * du  # (N, 3, H, 24)
    # d = b / r: the direction's gradient minus its radial part, over r.
    db = (dd - d * (d * dd).sum(axis=1, keepdims=True)) / r  # (N, 3, H, 24)
    if own:  # each row's r has a 1/H share of its sequence's length, and r's gradient points along d
        dL = (du * d).sum(axis=(1, 2), keepdims=True)  # (N, 1, 1, 24)
        db += (dL / d.shape[2]) * d
    dx += (db * s) @ mats["P"].T  # (N, 3, H, W)
    return dx


def kinematic_naive(x, scaler, order, lengths=None):
    """The layer written out with the codec's own steps, frame by frame and bone by bone, in float64:
    decode (`Scaler.inverse`, the column resize, the mean over repeated joints; one frame per image
    row), the tree walked parents first, then `tssi.pseudo_images` and the scaling (without the clip
    to [-1, 1] that `tssi.encode` applies). Shapes: (N, 3, H, W) -> (N, 3, H, W) float64."""
    N, _, H, W = x.shape
    order = resolve_order(order)
    img = scaler.inverse(np.asarray(x, dtype=np.float64).transpose(0, 2, 3, 1))  # (N, H, W, 3) metres
    cols = tssi.resize_bilinear(img, (H, order.size))  # (N, H, J', 3)
    seqs = np.einsum("nhkc,kj->nhjc", cols, averaging_matrix(order, np.float64))  # (N, H, 25, 3)
    out = seqs.copy()  # the root keeps its position
    for n in range(N):
        for child in CHILDREN_ORDER:
            parent = PARENTS[child]
            offsets = seqs[n, :, child] - seqs[n, :, parent]  # (H, 3)
            row_lengths = np.sqrt((offsets**2).sum(axis=1) + EPS**2)  # (H,)
            length = row_lengths.mean() if lengths is None else lengths[BONE_OF[child]]
            for h in range(H):
                out[n, h, child] = out[n, h, parent] + length * offsets[h] / row_lengths[h]
    lo, span = scaler._range()
    cols = out[:, :, order]  # (N, H, J', 3)
    img = tssi.resize_bilinear(cols, (H, W))  # (N, H, W, 3) metres
    return (2.0 * (img - lo) / span - 1.0).transpose(0, 3, 1, 2)  # (N, 3, H, W)


LENGTHS = ("own", "data")  # where a bone's length comes from: the sequence's own mean, the data's mean


def codec_matrices(codec, lengths, width, dtype=np.float32):
    """`kinematic_matrices` for a codec (the data's scaler and joint order), plus "lengths": None for
    `lengths="own"`, the codec's mean bone lengths (24,) for "data"."""
    if lengths not in LENGTHS:
        raise ValueError(f"KinematicOutput: lengths must be one of {LENGTHS}, got {lengths!r}")
    if lengths == "data" and codec.bone_lengths is None:
        raise ValueError("KinematicOutput: lengths='data' needs the codec's bone_lengths (the "
                         "training data's mean), which this codec lacks")
    _, span = codec.scaler._range()
    mats = kinematic_matrices(codec.order, width, span / 2.0, dtype)
    mats["lengths"] = None if lengths == "own" else np.asarray(codec.bone_lengths, dtype)
    return mats


class KinematicOutput(Module):
    """The layer above as a module, `lengths` "own" or "data". It has no parameters: its matrices
    (and the data's mean bone lengths) come from the generator's codec, passed at each call and
    rebuilt when it changes.

    Shapes: forward(x (N, 3, H, W), codec) -> (N, 3, H, W); backward(dout) -> dx, the same shape.
    """

    def __init__(self, lengths="own"):
        super().__init__()
        if lengths not in LENGTHS:
            raise ValueError(f"KinematicOutput: lengths must be one of {LENGTHS}, got {lengths!r}")
        self.lengths = lengths
        object.__setattr__(self, "_built", (None, None))  # (key, matrices): not part of the state

    def _matrices(self, codec, width, dtype):
        _, span = codec.scaler._range()
        # The matrices depend on these values only (not on which codec object carries them).
        lengths = () if self.lengths == "own" or codec.bone_lengths is None else tuple(
            np.asarray(codec.bone_lengths).tolist())
        key = (str(codec.order), tuple(span.tolist()), lengths, int(width), np.dtype(dtype).str)
        if self._built[0] != key:
            object.__setattr__(self, "_built", (key, codec_matrices(codec, self.lengths, width, dtype)))
        return self._built[1]

    def forward(self, x, codec):
        if codec is None:
            raise ValueError("KinematicOutput: the generator has no codec (the data's scaler and joint "
                             "order), which its kinematic output needs: set G.codec = Codec.of(dataset)")
        if x.ndim != 4 or x.shape[1] != 3:
            raise ValueError(f"KinematicOutput: expected images of shape (N, 3, H, W), got {x.shape}")
        mats = self._matrices(codec, x.shape[3], x.dtype)
        out, cache = kinematic_forward(x, mats, mats["lengths"])  # (N, 3, H, W)
        self._keep_cache((cache, mats, x.shape))
        return out

    def backward(self, dout):
        cache, mats, shape = self._take_cache()
        if dout.shape != shape:
            raise ValueError(f"KinematicOutput.backward: expected dout of shape {shape}, got {dout.shape}")
        return kinematic_backward(dout, cache, mats)  # (N, 3, H, W)

    def extra_repr(self):
        return f"lengths={self.lengths!r}"
