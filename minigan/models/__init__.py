"""The paper's conditional DC-GAN: `Generator` (upsample + conv), its `ConvTransposeGenerator`
baseline and the `Discriminator`, with DC-GAN's initialisation `dcgan_init`."""
from .discriminator import Discriminator, LabelConv2d, label_conv2d_backward, label_conv2d_forward, label_maps
from .generator import ConvTransposeGenerator, Generator, check_labels
from .init import dcgan_init

__all__ = [
    "Generator", "ConvTransposeGenerator", "Discriminator", "LabelConv2d", "dcgan_init", "check_labels",
    "label_conv2d_forward", "label_conv2d_backward", "label_maps",
]
