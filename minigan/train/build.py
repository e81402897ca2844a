"""The models, data and trained generator of a `TrainConfig`: what a run builds before it trains."""
import numpy as np

from minigan.data.codec import Codec, codec_from_info
from minigan.data.dataset import PseudoImageDataset
from minigan.data.prepare import prepare_synthetic
from minigan.models import ConvTransposeGenerator, Discriminator, Generator, LabelledGenerator
from minigan.train import checkpoint as ckpt_io
from minigan.train.average import standing_statistics
from minigan.train.presets import TrainConfig
from minigan.train.resume import check_same_data


def build_generator(config, num_classes, rng=None):
    """The generator of `config` (upsample + conv, or the conv-transpose baseline), drawn from `rng`."""
    kinematic = None if config.g_kinematic == "off" else config.g_kinematic
    common = dict(dim_z=config.dim_z, num_classes=num_classes, width=config.width, rng=rng,
                  dtype=np.dtype(config.dtype), kinematic=kinematic, channels=config.g_channels or None,
                  joint_noise=config.g_noise, noise_cap=config.g_noise_cap)
    if config.g_labels:
        return LabelledGenerator(upsample=config.upsample, **common)
    if config.generator == "upsample":
        return Generator(upsample=config.upsample, **common)
    return ConvTransposeGenerator(**common)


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


def load_generator(run, averaged=True, for_rigid=False):
    """The trained generator of a run folder (or checkpoint file), with its decoding codec attached:
    the averaged one when the run keeps an average (unless `averaged=False`), else G itself.

    `for_rigid=True` makes sure the codec has the bone lengths that `G.codec.decode(images, rigid=True)`
    needs: a checkpoint written before they were stored gets them from the run's own training data
    (`load_training_data`), or a one-line error naming the checkpoint.
    """
    ck = ckpt_io.load_checkpoint(run)
    G = build_generator(TrainConfig.from_dict(ck.config), len(ck.data["actions"]))
    use_average = averaged and ck.generator_avg is not None
    try:
        G.load_state_dict(ck.generator_avg if use_average else ck.generator)
    except (KeyError, ValueError) as exc:  # a file edited by hand, or one of another model
        raise ValueError(f"{ckpt_io.checkpoint_path(run)}: its generator weights do not fit its own "
                         f"configuration: {exc.args[0] if exc.args else exc}") from None
    G.codec = codec_from_info(ck.data)  # a `Codec`: scaler, joint order, class names
    if use_average and not ck.generator_avg_measured:  # saved mid-run: statistics older than the weights
        standing_statistics(G, seed=TrainConfig.from_dict(ck.config).seed)
    if for_rigid and G.codec.bone_lengths is None:
        G.codec.bone_lengths = _training_bone_lengths(ck, ckpt_io.checkpoint_path(run))
    return G


def _training_bone_lengths(ck, path):
    """The mean bone lengths `(24,)` of checkpoint `ck`'s training data, remade or loaded from its config."""
    try:
        dataset = load_training_data(TrainConfig.from_dict(ck.config), progress=False)
        codec = Codec.of(dataset)
        check_same_data(ck.data, codec.to_info(), "load_generator")  # e.g. config.data replaced
    except (OSError, ValueError, KeyError) as exc:
        raise ValueError(f"{path}: no bone lengths stored for rigid decoding, and its training data "
                         f"could not give them: {exc.args[0] if exc.args else exc}") from None
    return codec.bone_lengths
