"""Shared fixtures.

`torch` is the reference implementation. A user without it gets the torch comparisons skipped;
CI sets MINIGAN_REQUIRE_TORCH=1, and there a missing torch is an error, so it can never pass green.
"""
import os

import numpy as np
import pytest

import minigan


def _import_torch():
    try:
        import torch
    except ImportError as exc:  # pragma: no cover - depends on the machine
        if os.environ.get("MINIGAN_REQUIRE_TORCH") == "1":
            pytest.fail(f"torch is required here (MINIGAN_REQUIRE_TORCH=1) but cannot be imported: {exc}")
        pytest.skip("torch is not installed: install the test extra to compare against it")
    torch.set_num_threads(max(1, min(2, os.cpu_count() or 1)))
    return torch


@pytest.fixture(scope="session")
def torch():
    return _import_torch()


@pytest.fixture(autouse=True)
def _default_seed():
    """Every test starts from the same default generator, whatever ran before it (like a fresh process)."""
    minigan.manual_seed(0)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture
def codec():
    """A small made-up codec (a scaler of unequal axes, bone lengths of 2-40 cm, a tremble of 1-10 mm
    per axis and joint) for the generator's output layers (`test_kinematic.py`, `test_joint_noise.py`)."""
    from minigan.data import tssi
    from minigan.data.codec import Codec

    scaler = tssi.Scaler(data_min=[-0.9, -1.1, -0.5], data_max=[0.8, 0.9, 0.7])
    lengths = np.random.default_rng(7).uniform(0.02, 0.4, 24)  # metres
    tremble = np.random.default_rng(8).uniform(0.001, 0.01, (3, 25))  # metres
    return Codec(actions=[1, 2], class_names=["a", "b"], scaler=scaler, bone_lengths=lengths, tremble=tremble)
