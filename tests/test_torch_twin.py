"""The twins built from a `TrainConfig` have minigan's state dict: the same keys, order, shapes, dtypes."""
import numpy as np
import pytest

from minigan.data.codec import Codec
from minigan.data.tssi import Scaler
from minigan.models.torch_twin import require_torch, twins_of_config
from minigan.train import build_models, get_preset

CODEC = Codec(actions=[1, 2, 3, 4, 5], class_names=list("abcde"), scaler=Scaler([-1] * 3, [1] * 3),
              bone_lengths=np.full(24, 0.1), tremble=np.full((3, 25), 0.005))  # tiny bounds G's noise by it

VARIANTS = {
    "tiny": dict(name="tiny", width=16, d_width=4, dim_z=8),
    "convtranspose": dict(name="paper", width=16, d_width=4, dim_z=8, generator="convtranspose"),
    "nearest-float64": dict(name="paper", width=16, d_width=4, dim_z=8, upsample="nearest", dtype="float64"),
    "tiny-channels": dict(name="tiny", d_width=4, dim_z=8, g_channels=(24, 12, 4, 2)),
    "tiny-bilinear-h-float64": dict(name="tiny", width=16, d_width=4, dim_z=8, upsample="bilinear-h",
                                    dtype="float64"),
}


@pytest.mark.parametrize("variant", VARIANTS)
def test_twins_of_a_config_hold_the_models_state_dicts(torch, variant):
    config = get_preset(**VARIANTS[variant])
    G, D = build_models(config, 5, np.random.default_rng(0))
    tG, tD = twins_of_config(torch, config, 5, CODEC.to_info())  # the data: for the tiny G's kinematic output
    for ours, twin in ((G, tG), (D, tD)):
        theirs = twin.state_dict()
        assert list(ours.state_dict()) == list(theirs)
        for key, value in ours.state_dict().items():
            assert tuple(value.shape) == tuple(theirs[key].shape), key
            assert str(value.dtype) == str(theirs[key].dtype).replace("torch.", ""), key
        assert [n for n, _ in ours.named_parameters()] == [n for n, _ in twin.named_parameters()]


def test_require_torch_returns_torch(torch):
    assert require_torch("a test") is torch
