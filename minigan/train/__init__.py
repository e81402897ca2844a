"""Training the conditional DC-GAN: the loop, checkpoints, presets and the run folder's logs."""
from .checkpoint import Checkpoint, codec_from_info, codec_info, load_checkpoint, save_checkpoint
from .loop import (GANTrainer, TrainingDiverged, build_generator, build_models, load_generator,
                   load_training_data, no_evaluation, train, train_step)
from .presets import PRESETS, TrainConfig, get_preset

__all__ = [
    "Checkpoint", "codec_from_info", "codec_info", "load_checkpoint", "save_checkpoint",
    "GANTrainer", "TrainingDiverged", "build_generator", "build_models", "load_generator",
    "load_training_data", "no_evaluation", "train", "train_step",
    "PRESETS", "TrainConfig", "get_preset",
]
