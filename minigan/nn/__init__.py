"""Layers with hand-written backward passes, NCHW, torch's names and conventions.

`y = m(x)`; `dx = m.backward(dy)` returns the input gradient and accumulates parameter gradients
into `p.grad` until `m.zero_grad()`. The math of each layer is in `minigan.nn.functional`.
"""
from .activation import LeakyReLU, ReLU, Sigmoid, Tanh
from .batchnorm import BatchNorm2d
from .conv import Conv2d, ConvTranspose2d
from .cross_entropy import CrossEntropyLoss
from .dropout import Dropout
from .gradcheck import gradcheck, numerical_gradient, rel_error
from .linear import Linear
from .loss import BCELoss
from .minibatch_std import MinibatchStd
from .module import Module, Parameter, Sequential, check_input
from .pool import AdaptiveAvgPool2d, AvgPool2d, MaxPool2d
from .resample import ReflectionPad2d, Upsample
from .shape import Flatten, Reshape

__all__ = [
    "Module", "Parameter", "Sequential", "check_input", "gradcheck", "numerical_gradient", "rel_error",
    "Conv2d", "ConvTranspose2d", "Upsample", "ReflectionPad2d", "BatchNorm2d",
    "ReLU", "LeakyReLU", "Tanh", "Sigmoid", "Reshape", "Flatten", "BCELoss",
    "Linear", "AvgPool2d", "MaxPool2d", "AdaptiveAvgPool2d", "Dropout", "CrossEntropyLoss",
    "MinibatchStd",
]
