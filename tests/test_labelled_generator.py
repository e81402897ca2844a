"""The generator with the label in every block (the paper's further work): torch twin, gradcheck."""
import numpy as np
import pytest
from twin_checks import assert_parameter_grads_match, random_affine

from minigan.models import Generator
from minigan.models.labelled_generator import LabelledGenerator
from minigan.models.torch_twin import twin_of
from minigan.nn import gradcheck


def test_state_dict_has_the_generators_keys_with_label_channels():
    plain = Generator(dim_z=4, num_classes=3, width=16, rng=np.random.default_rng(0)).state_dict()
    labelled = LabelledGenerator(dim_z=4, num_classes=3, width=16, rng=np.random.default_rng(0)).state_dict()
    assert list(plain) == list(labelled)
    assert labelled["blocks.0.2.weight"].shape == (8, 16 + 3, 3, 3)
    assert labelled["blocks.3.2.weight"].shape == (3, 2 + 3, 3, 3)


@pytest.mark.parametrize("channels", [None, (16, 12, 2, 4)])
def test_labelled_generator_matches_torch(torch, rng, channels):
    G = LabelledGenerator(dim_z=5, num_classes=3, width=16, channels=channels,
                          rng=np.random.default_rng(2)).double()
    random_affine(G, rng)
    twin = twin_of(torch, G)
    z = rng.standard_normal((6, 5))
    labels = np.array([2, 0, 1, 2, 2, 0])
    dout = rng.standard_normal((6, 3, 64, 64))
    out = G(z, labels)
    dz = G.backward(dout)
    tz = torch.from_numpy(z).requires_grad_(True)
    tout = twin(tz, torch.from_numpy(labels))
    tout.backward(torch.from_numpy(dout))
    np.testing.assert_allclose(out, tout.detach().numpy(), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(dz, tz.grad.numpy(), rtol=1e-8, atol=1e-8 * np.abs(dz).max())
    assert_parameter_grads_match(G, twin)


def test_labelled_generator_gradcheck(rng):
    G = LabelledGenerator(dim_z=3, num_classes=2, width=8, rng=np.random.default_rng(1)).double()
    random_affine(G, rng)
    errors = gradcheck(G, rng.standard_normal((4, 3)), np.array([1, 0, 1, 1]), max_elements=4, seed=1)
    assert max(errors.values()) < 1e-6, errors
