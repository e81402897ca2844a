"""The paper's conditional DC-GAN: `Generator` (upsample + conv), its `ConvTransposeGenerator`
baseline and the `Discriminator`, with DC-GAN's initialisation `dcgan_init`; `LabelledGenerator`
(the label in every block, the paper's further work) is an option."""
from .discriminator import Discriminator, LabelConv2d, label_conv2d_backward, label_conv2d_forward, label_maps
from .generator import ConvTransposeGenerator, Generator, check_labels
from .init import dcgan_init
from .labelled_generator import LabelledGenerator

__all__ = [
    "Generator", "ConvTransposeGenerator", "LabelledGenerator", "Discriminator", "LabelConv2d", "dcgan_init",
    "check_labels",
    "label_conv2d_forward", "label_conv2d_backward", "label_maps",
]
