"""TSSI pseudo-images: skeleton sequences to `(3, 64, 64)` images and back (paper sections 3.2, 3.3, 3.6).

Encoding: resample every sequence to 100 frames -> reorder the 25 joints into the 49 columns of the
depth-first traversal (TSSI) -> bilinear resize to 64 x 64 -> channels first -> min-max scale each of
x, y, z to [-1, 1]. Decoding runs the same steps backwards and averages the repeated columns of each
joint. Every step is a small matrix applied with einsum, so a whole batch goes through at once.
"""
import numpy as np

from minigan.nn.functional.resample import bilinear_matrix  # one definition, shared with Upsample
from minigan.skeleton import BONES, NUM_JOINTS, PLAIN_ORDER, TSSI_ORDER

FRAMES = 100  # the paper resamples every sequence to 100 time steps
SIZE = 64  # the DC-GAN's input is 64 x 64


def resolve_order(order):
    """`"tssi"`, `"plain"` or an explicit array of 0-based joint indices -> `(J',)` int64 array."""
    if isinstance(order, str):
        if order == "tssi":
            return TSSI_ORDER
        if order == "plain":
            return PLAIN_ORDER
        raise ValueError(f"unknown joint order {order!r}: expected 'tssi' or 'plain'")
    order = np.asarray(order, dtype=np.int64)
    if order.ndim != 1 or order.size == 0 or order.min() < 0 or order.max() >= NUM_JOINTS:
        raise ValueError(f"joint order must be a 1-D array of indices in 0..{NUM_JOINTS - 1}, got {order}")
    if np.unique(order).size != NUM_JOINTS:
        raise ValueError("joint order must visit every one of the 25 joints at least once")
    return order


def order_name(order):
    """The name of a joint order: `"tssi"`, `"plain"` or `"custom"`."""
    order = resolve_order(order)
    if np.array_equal(order, TSSI_ORDER):
        return "tssi"
    if np.array_equal(order, PLAIN_ORDER):
        return "plain"
    return "custom"


def _check_sequence(seq, name):
    seq = np.asarray(seq)
    if seq.ndim < 3 or seq.shape[-2:] != (NUM_JOINTS, 3) or seq.shape[-3] < 1:
        raise ValueError(f"{name}: expected a sequence of shape (T, 25, 3) or (N, T, 25, 3), got {seq.shape}")
    if not np.issubdtype(seq.dtype, np.floating):
        seq = seq.astype(np.float32)
    return seq


def linear_matrix(n_in, n_out, dtype=np.float32):
    """`(n_out, n_in)` linear interpolation with both endpoints kept (align_corners=True semantics)."""
    if n_in == 1:
        return np.ones((n_out, 1), dtype=dtype)
    src = np.linspace(0.0, n_in - 1, n_out)  # (n_out,) source positions
    i0 = np.minimum(np.floor(src).astype(np.int64), n_in - 2)
    frac = src - i0
    m = np.zeros((n_out, n_in), dtype=np.float64)
    rows = np.arange(n_out)
    m[rows, i0] += 1.0 - frac
    m[rows, i0 + 1] += frac
    return m.astype(dtype)


def resample_time(seq, length=FRAMES):
    """Linear resampling in time to `length` frames; first and last frames are kept exactly.

    Shapes: `(T, 25, 3)` -> `(length, 25, 3)`, or `(N, T, 25, 3)` -> `(N, length, 25, 3)`.
    """
    seq = _check_sequence(seq, "resample_time")
    m = linear_matrix(seq.shape[-3], length, seq.dtype)  # (length, T)
    lead, (T, J, C) = seq.shape[:-3], seq.shape[-3:]
    return (m @ seq.reshape(*lead, T, J * C)).reshape(*lead, length, J, C)  # (..., length, 25, 3)


def resample_many(sequences, length=FRAMES):
    """A list of `(T_i, 25, 3)` sequences of any lengths -> `(N, length, 25, 3)` float32.

    Sequences of equal length are resampled together, one matrix product per distinct length.
    """
    sequences = [_check_sequence(s, "resample_many") for s in sequences]
    for i, s in enumerate(sequences):
        if s.ndim != 3:
            raise ValueError(f"resample_many: sequence {i} has shape {s.shape}, expected (T, 25, 3)")
    out = np.empty((len(sequences), length, NUM_JOINTS, 3), dtype=np.float32)
    lengths = np.array([len(s) for s in sequences], dtype=np.int64)
    for t in np.unique(lengths):
        idx = np.flatnonzero(lengths == t)
        batch = np.stack([sequences[i] for i in idx]).astype(np.float32, copy=False)  # (n, T, 25, 3)
        out[idx] = resample_time(batch, length)
    return out


def centre(seq):
    """Translate each sequence so that the base of the spine (joint 1) at its first frame is the origin.

    Shapes: `(T, 25, 3)` or `(N, T, 25, 3)`, unchanged. Where the actor stood in the room is not part
    of the motion; without this the min-max scaling would spend most of [-1, 1] on the spread of
    standing positions across the dataset and leave little resolution for the motion itself.
    """
    seq = _check_sequence(seq, "centre")
    root = seq[..., :1, 0, :]  # (..., 1, 3): joint 1 (index 0) at frame 0
    root = np.tile(root, (1,) * (root.ndim - 1) + (NUM_JOINTS,))  # (..., 1, 25 * 3)
    # The same subtraction on rows of 25 * 3 values: broadcasting a (..., 1, 1, 3) root instead runs
    # numpy's inner loop over 3 values at a time, 10x slower on the demo's (2000, 100, 25, 3).
    flat = seq.reshape(*seq.shape[:-2], NUM_JOINTS * 3)  # (..., T, 25 * 3)
    return (flat - root).reshape(seq.shape)


def to_pseudo_image(seq, order=TSSI_ORDER):
    """Columns in traversal order: `(..., T, 25, 3)` -> `(..., T, J', 3)`, `J' = 49` for TSSI, 25 plain."""
    seq = _check_sequence(seq, "to_pseudo_image")
    return seq[..., resolve_order(order), :]


def resize_bilinear(img, size):
    """Bilinear resize with half-pixel centres (torch's `interpolate(..., align_corners=False)`).

    Shapes: `(..., H, W, C)` -> `(..., h, w, C)` with `(h, w) = size`; computed as `Ry @ img @ Rx^T`
    with `Ry (h, H)` and `Rx (w, W)` from `bilinear_matrix`.
    """
    img = np.asarray(img)
    if img.ndim < 3:
        raise ValueError(f"resize_bilinear: expected an image of shape (..., H, W, C), got {img.shape}")
    h, w = (size, size) if np.isscalar(size) else size
    dtype = img.dtype if np.issubdtype(img.dtype, np.floating) else np.float32
    ry = bilinear_matrix(img.shape[-3], int(h), dtype)  # (h, H)
    rx = bilinear_matrix(img.shape[-2], int(w), dtype)  # (w, W)
    img = img.astype(dtype, copy=False)
    lead, (H, W, C) = img.shape[:-3], img.shape[-3:]
    rows = ry @ img.reshape(*lead, H, W * C)  # (..., h, W * C): one BLAS product over all columns
    rows = rows.reshape(*lead, int(h), W, C).swapaxes(-1, -2)  # (..., h, C, W)
    return (rows @ rx.T).swapaxes(-1, -2)  # (..., h, w, C)


def averaging_matrix(order=TSSI_ORDER, dtype=np.float32):
    """`(J', 25)`: column k of the pseudo-image contributes `1 / repeats(joint)` to its joint."""
    order = resolve_order(order)
    m = np.zeros((order.size, NUM_JOINTS), dtype=np.float64)
    m[np.arange(order.size), order] = 1.0
    return (m / m.sum(axis=0, keepdims=True)).astype(dtype)


def column_decoder(order, width):
    """`(W, 25)` float64: one image row's W columns -> its 25 joints, as `decode` maps them (the
    column resize W -> J', then the mean over repeated joints); scaling aside, decoding is linear."""
    order = resolve_order(order)
    return bilinear_matrix(width, order.size, np.float64).T @ averaging_matrix(order, np.float64)


def bone_matrix(order, width, dtype=np.float64):
    """P `(W, 24)`: one image row's columns -> its 24 bone vectors (child minus parent, `BONES`)."""
    diff = np.zeros((NUM_JOINTS, len(BONES)))  # (25, 24)
    diff[BONES[:, 0], np.arange(len(BONES))] = 1.0
    diff[BONES[:, 1], np.arange(len(BONES))] = -1.0
    return (column_decoder(order, width) @ diff).astype(dtype)  # (W, 24)


class Scaler:
    """Min-max scaling of each of x, y, z to [-1, 1], fitted on the training split only."""

    def __init__(self, data_min=None, data_max=None):
        self.data_min = None if data_min is None else np.asarray(data_min, dtype=np.float64).reshape(3)
        self.data_max = None if data_max is None else np.asarray(data_max, dtype=np.float64).reshape(3)

    def fit(self, x):
        """Learn the range of each channel from `(..., 3)` positions (channels last)."""
        x = np.asarray(x)
        if x.ndim < 1 or x.shape[-1] != 3 or x.size == 0:
            raise ValueError(f"Scaler.fit: expected positions of shape (..., 3), got {x.shape}")
        # Rows of up to 64 positions, reduced along the rows first, then the positions in a row: the
        # same minimum and maximum, but numpy's inner loop runs over 192 values instead of 3 (10x).
        per_row = 64 if x.size % (64 * 3) == 0 else 1
        flat = x.reshape(-1, per_row, 3)  # (rows, per_row, 3)
        self.data_min = flat.min(axis=0).min(axis=0).astype(np.float64)
        self.data_max = flat.max(axis=0).max(axis=0).astype(np.float64)
        return self

    def _range(self):
        if self.data_min is None:
            raise ValueError("Scaler: not fitted; call fit() first")
        # A channel that never moves would divide by zero; give it a unit range instead.
        span = self.data_max - self.data_min
        return self.data_min, np.where(span > 0, span, 1.0)

    def transform(self, x):
        """Metres -> [-1, 1] on the fitted range; `(..., 3)`, dtype kept."""
        lo, span = self._range()
        x = np.asarray(x)
        dtype = x.dtype if np.issubdtype(x.dtype, np.floating) else np.float32
        return (2.0 * (x - lo.astype(dtype)) / span.astype(dtype) - 1.0).astype(dtype, copy=False)

    def inverse(self, x):
        """[-1, 1] -> metres; `(..., 3)`, dtype kept."""
        lo, span = self._range()
        x = np.asarray(x)
        dtype = x.dtype if np.issubdtype(x.dtype, np.floating) else np.float32
        return ((x + 1.0) * 0.5 * span.astype(dtype) + lo.astype(dtype)).astype(dtype, copy=False)

    def to_dict(self):
        lo, _ = self._range()
        return {"data_min": lo.tolist(), "data_max": self.data_max.tolist()}

    @classmethod
    def from_dict(cls, d):
        return cls(d["data_min"], d["data_max"])

    def matches(self, other, rtol=1e-6):
        """The same range as `other` up to float32 rounding: the same data prepared with another number
        of BLAS threads differs in the last bit of its float32 products, another dataset by far more."""
        (lo, _), (olo, _) = self._range(), other._range()
        return bool(np.allclose(lo, olo, rtol=rtol, atol=0)
                    and np.allclose(self.data_max, other.data_max, rtol=rtol, atol=0))

    def __repr__(self):
        if self.data_min is None:
            return "Scaler(unfitted)"
        return (f"Scaler(data_min={np.round(self.data_min, 4).tolist()},"
                f" data_max={np.round(self.data_max, 4).tolist()})")


def _as_batch(sequences, frames):
    """A list of variable-length sequences or an `(N, T, 25, 3)` array -> `(N, frames, 25, 3)`."""
    if isinstance(sequences, np.ndarray):
        if sequences.ndim != 4:
            raise ValueError(f"expected sequences of shape (N, T, 25, 3), got {sequences.shape}")
        return resample_time(sequences, frames).astype(np.float32, copy=False)
    return resample_many(sequences, frames)


def pseudo_images(sequences, order=TSSI_ORDER, frames=FRAMES, size=SIZE):
    """Skeleton sequences -> unscaled pseudo-images, channels last, still in metres.

    Shapes: list of `(T_i, 25, 3)` or `(N, T, 25, 3)` -> `(N, size, size, 3)` float32, through
    `(N, frames, 25, 3)` -> `(N, frames, J', 3)`.
    """
    seq = _as_batch(sequences, frames)  # (N, frames, 25, 3)
    img = to_pseudo_image(seq, order)  # (N, frames, J', 3)
    return resize_bilinear(img, (size, size)).astype(np.float32, copy=False)  # (N, size, size, 3)


def scale_images(img, scaler):
    """`(N, H, W, 3)` metres -> `(N, 3, H, W)` float32 in [-1, 1], channels first.

    Values outside the scaler's range (test samples beyond the training range) are clipped, so real
    images live in the same [-1, 1] as the generator's tanh output.
    """
    N, H, W, _ = img.shape
    out = np.empty((N, 3, H, W), dtype=np.float32)
    # A few images at a time: the same values as on the whole batch at once, without its three
    # full-size temporaries (5x faster on the demo's 2000 images, which page-faulted them in).
    for s in range(0, N, 64):
        scaled = np.clip(scaler.transform(img[s:s + 64]), -1.0, 1.0)  # (n, H, W, 3)
        out[s:s + 64] = scaled.transpose(0, 3, 1, 2)  # (n, 3, H, W)
    return out


def encode(sequences, scaler, order=TSSI_ORDER, frames=FRAMES, size=SIZE):
    """Skeleton sequences (metres) -> pseudo-images in [-1, 1]: `pseudo_images` then `scale_images`.

    Shapes: list of `(T_i, 25, 3)` or `(N, T, 25, 3)` -> `(N, 3, size, size)` float32.
    """
    return scale_images(pseudo_images(sequences, order, frames, size), scaler)


_DECODE_BLOCK = 64  # images per step of `decode`: about 3 MB of float32 temporaries


def decode(images, scaler, order=TSSI_ORDER, frames=FRAMES):
    """Pseudo-images in [-1, 1] -> skeleton sequences in metres (paper section 3.6).

    Shapes: `(N, 3, H, W)` -> `(N, frames, 25, 3)` float32, through `(N, frames, J', 3)`; a joint
    that appears in several columns takes the mean of those columns.
    """
    images = np.asarray(images)
    if images.ndim != 4 or images.shape[1] != 3:
        raise ValueError(f"decode: expected images of shape (N, 3, H, W), got {images.shape}")
    order = resolve_order(order)
    avg = averaging_matrix(order, np.float32)  # (J', 25)
    out = np.empty((len(images), frames, NUM_JOINTS, 3), dtype=np.float32)  # (N, frames, 25, 3)
    # A block of images at a time: every step is per image, and an evaluation's 2500 images would
    # otherwise make several image-sized temporaries (the time then goes to fresh memory).
    for i in range(0, len(images), _DECODE_BLOCK):
        block = images[i:i + _DECODE_BLOCK].astype(np.float32, copy=False)  # (n, 3, H, W)
        img = scaler.inverse(block.transpose(0, 2, 3, 1))  # (n, H, W, 3)
        img = resize_bilinear(img, (frames, order.size))  # (n, frames, J', 3)
        out[i:i + _DECODE_BLOCK] = (img.swapaxes(-1, -2) @ avg).swapaxes(-1, -2)  # (n, frames, 25, 3)
    return out


def round_trip_error_mm(sequences, scaler, order=TSSI_ORDER, frames=FRAMES, size=SIZE):
    """Mean per-joint position error (mm) of `decode(encode(x))` against `x` resampled to `frames`."""
    reference = _as_batch(sequences, frames)  # (N, frames, 25, 3)
    restored = decode(encode(reference, scaler, order, frames, size), scaler, order, frames)
    return float(np.linalg.norm(restored - reference, axis=-1).mean() * 1000.0)
