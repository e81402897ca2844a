"""The models, data and trained generator of a `TrainConfig`: what a run builds before it trains."""
import numpy as np

from minigan.data.codec import codec_from_info
from minigan.data.dataset import PseudoImageDataset
from minigan.data.prepare import prepare_synthetic
from minigan.models import ConvTransposeGenerator, Discriminator, Generator
from minigan.models.labelled_generator import LabelledGenerator
from minigan.train import checkpoint as ckpt_io
from minigan.train.presets import TrainConfig


def build_generator(config, num_classes, rng=None):
    """The generator of `config` (upsample + conv, or the conv-transpose baseline), drawn from `rng`."""
    dtype = np.dtype(config.dtype)
    if config.g_labels:
        return LabelledGenerator(dim_z=config.dim_z, num_classes=num_classes, width=config.width,
                                 upsample=config.upsample, rng=rng, dtype=dtype)
    if config.generator == "upsample":
        return Generator(dim_z=config.dim_z, num_classes=num_classes, width=config.width,
                         upsample=config.upsample, rng=rng, dtype=dtype)
    return ConvTransposeGenerator(dim_z=config.dim_z, num_classes=num_classes, width=config.width, rng=rng,
                                  dtype=dtype)


def build_models(config, num_classes, rng):
    """The generator and discriminator of `config`, initialised from `rng` (G first, then D)."""
    G = build_generator(config, num_classes, rng)
    D = Discriminator(num_classes=num_classes, width=config.d_width, projection=config.d_projection,
                      minibatch_std=config.d_mbstd, rng=rng,
                      dtype=np.dtype(config.dtype))
    return G, D


def load_training_data(config, progress=True):
    """The dataset of `config`: its prepared `.npz`, or the embedded synthetic motions made in memory."""
    if config.data:
        return PseudoImageDataset.load(config.data)
    return prepare_synthetic(n_per_class=config.n_per_class, seed=config.data_seed, progress=progress)


def load_generator(run, averaged=True):
    """The trained generator of a run folder (or checkpoint file), with its decoding codec attached:
    the averaged one when the run keeps an average (unless `averaged=False`), else G itself."""
    ck = ckpt_io.load_checkpoint(run)
    G = build_generator(TrainConfig.from_dict(ck.config), len(ck.data["actions"]))
    use_average = averaged and ck.generator_avg is not None
    try:
        G.load_state_dict(ck.generator_avg if use_average else ck.generator)
    except (KeyError, ValueError) as exc:  # a file edited by hand, or one of another model
        raise ValueError(f"{ckpt_io.checkpoint_path(run)}: its generator weights do not fit its own "
                         f"configuration: {exc.args[0] if exc.args else exc}") from None
    G.codec = codec_from_info(ck.data)  # a `Codec`: scaler, joint order, class names
    return G
