"""Drawing motions from a trained generator: images, decoded skeletons and latent interpolation.

    z ~ N(0, I) (N, dim_z), labels (N,) -> G(z, labels) (N, 3, 64, 64)
                                         -> codec.decode -> (N, 100, 25, 3) metres

The generator runs in eval mode (BatchNorm uses its running statistics, so a sample does not
depend on the rest of its batch) and every module gets its previous mode back afterwards.
`codec` is anything with `decode(images) -> (N, 100, 25, 3)`: by default `generator.codec`, the
`minigan.data.codec.Codec` that training and `minigan.train.load_generator` attach; a
`PseudoImageDataset` decodes the same way. The picture of a latent sweep is
`minigan.viz.plot_latent_interpolation`.

`truncation=t` (not in the paper) draws the codes nearer the centre of N(0, I): every entry is
redrawn until |z_i| < t, Brock et al.'s truncation trick ("Large Scale GAN Training for High Fidelity
Natural Image Synthesis", ICLR 2019). Typical codes are the ones G saw most in training, so samples
get more recognisable and less varied; `results/tiny_preset` measures both sides of that trade.
"""
import numpy as np

DEFAULT_BATCH_SIZE = 256
# Below this bound nearly every entry is redrawn many times over (1 in 12 lands inside at 0.1), and
# the codes are all near 0: one motion per class. A bound that small is a mistake, not a setting.
MIN_TRUNCATION = 0.1


def check_truncation(truncation, func="truncation"):
    """`truncation` as a float, or None for none (None or inf); a ValueError below MIN_TRUNCATION."""
    if truncation is None:
        return None
    t = float(truncation)
    if not t >= MIN_TRUNCATION:  # NaN fails too
        raise ValueError(f"{func}: truncation must be at least {MIN_TRUNCATION} (codes redrawn until "
                         f"|z_i| < truncation; inf or None for none), got {truncation!r}")
    return None if t == np.inf else t


def latent_codes(n, dim, seed=0, truncation=None):
    """(n, dim) float64 codes from N(0, I) with `np.random.default_rng(seed)`; with `truncation` t,
    every entry is redrawn from the same generator until its magnitude is below t.

    Without truncation (or t = inf) these are the plain draws, the same numbers as ever.
    """
    truncation = check_truncation(truncation, "latent_codes")
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((n, dim))  # (n, dim)
    if truncation is None:
        return z
    outside = np.abs(z) >= truncation  # (n, dim)
    while outside.any():  # each round redraws the entries still outside, in row-major order
        z[outside] = rng.standard_normal(int(outside.sum()))
        outside = np.abs(z) >= truncation
    return z


def _latent(generator, n, z, seed, func, truncation=None):
    """z as given (checked against dim_z), or n codes `latent_codes(n, dim_z, seed, truncation)`."""
    if z is None:
        z = latent_codes(n, generator.dim_z, seed, truncation)  # (N, dim_z)
    elif truncation is not None:
        raise ValueError(f"{func}: truncation applies to the codes drawn here; pass z or truncation, "
                         f"not both")
    z = np.asarray(z, dtype=generator.dtype)
    if z.shape != (n, generator.dim_z):
        raise ValueError(f"{func}: expected z of shape ({n}, {generator.dim_z}) (one row per label), "
                         f"got {z.shape}")
    return z


def generate_images(generator, labels, z=None, seed=0, batch_size=DEFAULT_BATCH_SIZE, truncation=None):
    """Generated pseudo-images for `labels`, in eval mode, `batch_size` samples per forward pass.

    Without `z`, the codes are `latent_codes(N, dim_z, seed, truncation)`. A generator with joint
    noise (`minigan.models.joint_noise`) takes its draws from `np.random.default_rng((seed, 1))`, a
    stream apart from the codes', one batch after the other: the same samples at any `batch_size`.

    Shapes:
        labels (N,) int, z (N, dim_z) or None -> images (N, 3, 64, 64) in (-1, 1) (a little beyond
        with a kinematic output)
    """
    labels = np.asarray(labels)
    if labels.ndim != 1:
        raise ValueError(f"generate_images: expected labels of shape (N,), got shape {labels.shape}")
    z = _latent(generator, len(labels), z, seed, "generate_images", truncation)
    noise_rng = np.random.default_rng((seed, 1)) if getattr(generator, "joint_noise", None) else None
    with generator.modes_kept():
        generator.eval()
        chunks = []
        for i in range(0, len(labels), batch_size):
            zb, yb = z[i : i + batch_size], labels[i : i + batch_size]  # (B, dim_z), (B,)
            kw = {} if noise_rng is None else {"noise": generator.noise_draws(len(zb), noise_rng)}
            chunks.append(generator(zb, yb, **kw))  # (B, 3, 64, 64)
    if not chunks:
        return np.zeros((0, 3, 64, 64), dtype=generator.dtype)
    return np.concatenate(chunks, axis=0)  # (N, 3, 64, 64)


def _codec(generator, codec, func):
    codec = getattr(generator, "codec", None) if codec is None else codec
    if codec is None or not hasattr(codec, "decode"):
        raise ValueError(
            f"{func}: no codec to decode images into skeletons: pass codec= (an object with "
            f"decode(images), e.g. the Codec or PseudoImageDataset of the training data) "
            f"or set generator.codec"
        )
    return codec


def sample(generator, labels, z=None, seed=0, codec=None, batch_size=DEFAULT_BATCH_SIZE, rigid=False,
           truncation=None):
    """Generated skeleton sequences for `labels` (0-based class indices), decoded by `codec`.

    `truncation` t: codes redrawn until |z_i| < t (see the module's docstring; None: plain draws).

    `rigid=True` asks the codec for its rigid decoding (`Codec.decode(images, rigid=True)`: every
    bone at the training data's mean length), post-processing that is not the generator's raw output.

    Shapes:
        labels (N,), z (N, dim_z) or None -> (N, 100, 25, 3) float32, metres (frames, joints, xyz)
    """
    codec = _codec(generator, codec, "sample")  # fail before the forward pass, not after
    images = generate_images(generator, labels, z=z, seed=seed, batch_size=batch_size,
                             truncation=truncation)  # (N, 3, 64, 64)
    # Only a rigid request passes the keyword, so any object with decode(images) still works.
    seqs = codec.decode(images, rigid=True) if rigid else codec.decode(images)  # (N, 100, 25, 3)
    return np.asarray(seqs, dtype=np.float32)


def interpolation_latents(generator, dim, values, base_z=None, seed=0):
    """`base_z` repeated once per value, with coordinate `dim` set to each value (paper section 4.6).

    Shapes:
        base_z (dim_z,) or None (drawn from N(0, 1) with `seed`), values (V,) -> z (V, dim_z)
    """
    if not 0 <= int(dim) < generator.dim_z:
        raise ValueError(f"interpolation_latents: dim must lie in [0, {generator.dim_z}), got {dim}")
    values = np.asarray(values, dtype=np.float64).reshape(-1)  # (V,)
    if base_z is None:
        base_z = np.random.default_rng(seed).standard_normal(generator.dim_z)
    base_z = np.asarray(base_z, dtype=np.float64)
    if base_z.shape != (generator.dim_z,):
        raise ValueError(f"interpolation_latents: expected base_z of shape ({generator.dim_z},), "
                         f"got {base_z.shape}")
    z = np.tile(base_z, (len(values), 1))  # (V, dim_z)
    z[:, int(dim)] = values
    return z


def interpolate_latent(generator, label, dim, values=np.linspace(-1, 1, 5), base_z=None, seed=0, codec=None):
    """One class, one latent coordinate swept over `values`, all other coordinates fixed (Figure 13).

    Shapes:
        label int, values (V,) -> (V, 100, 25, 3) float32 metres, one sequence per value
    """
    z = interpolation_latents(generator, dim, values, base_z=base_z, seed=seed)  # (V, dim_z)
    labels = np.full(len(z), int(label), dtype=np.int64)  # (V,)
    return sample(generator, labels, z=z, codec=codec)


def __getattr__(name):
    if name == "plot_latent_interpolation":  # plotting lives in minigan.viz, which imports this module
        raise AttributeError("minigan.sampling.plot_latent_interpolation moved to "
                             "minigan.viz.plot_latent_interpolation")
    raise AttributeError(f"module 'minigan.sampling' has no attribute {name!r}")
