"""Layers with hand-written backward passes, NCHW, torch's names and conventions.

`y = m(x)`; `dx = m.backward(dy)` returns the input gradient and accumulates parameter gradients
into `p.grad` until `m.zero_grad()`. The math of each layer is in `minigan.nn.functional`.
"""
from .module import Module, Parameter, Sequential, check_input
from .gradcheck import gradcheck, numerical_gradient, rel_error
from .conv import Conv2d, ConvTranspose2d
from .resample import Upsample, ReflectionPad2d
from .batchnorm import BatchNorm2d
from .activation import ReLU, LeakyReLU, Tanh, Sigmoid
from .shape import Reshape, Flatten
from .loss import BCELoss
from .linear import Linear
from .pool import AvgPool2d, MaxPool2d, AdaptiveAvgPool2d
from .dropout import Dropout
from .cross_entropy import CrossEntropyLoss

__all__ = [
    "Module", "Parameter", "Sequential", "check_input", "gradcheck", "numerical_gradient", "rel_error",
    "Conv2d", "ConvTranspose2d", "Upsample", "ReflectionPad2d", "BatchNorm2d",
    "ReLU", "LeakyReLU", "Tanh", "Sigmoid", "Reshape", "Flatten", "BCELoss",
    "Linear", "AvgPool2d", "MaxPool2d", "AdaptiveAvgPool2d", "Dropout", "CrossEntropyLoss",
]
