"""The generator with the label in every block (the paper's further work): torch twin, gradcheck."""
import numpy as np

from minigan.models import Generator
from minigan.models.labelled_generator import LabelledGenerator
from minigan.models.torch_twin import twin_of
from minigan.nn import BatchNorm2d, gradcheck


def _random_affine(G, rng):
    for m in G.modules():  # BatchNorm's default ones and zeros would hide a wrong affine gradient
        if isinstance(m, BatchNorm2d):
            m.weight.data = rng.uniform(0.5, 1.5, m.weight.shape)
            m.bias.data = rng.uniform(-0.5, 0.5, m.bias.shape)


def test_state_dict_has_the_generators_keys_with_label_channels():
    plain = Generator(dim_z=4, num_classes=3, width=16, rng=np.random.default_rng(0)).state_dict()
    labelled = LabelledGenerator(dim_z=4, num_classes=3, width=16, rng=np.random.default_rng(0)).state_dict()
    assert list(plain) == list(labelled)
    assert labelled["blocks.0.2.weight"].shape == (8, 16 + 3, 3, 3)
    assert labelled["blocks.3.2.weight"].shape == (3, 2 + 3, 3, 3)


def test_labelled_generator_matches_torch(torch, rng):
    G = LabelledGenerator(dim_z=5, num_classes=3, width=16, rng=np.random.default_rng(2)).double()
    _random_affine(G, rng)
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
    tparams = dict(twin.named_parameters())
    assert set(tparams) == {n for n, _ in G.named_parameters()}
    for name, p in G.named_parameters():
        t = tparams[name].grad.numpy()
        np.testing.assert_allclose(p.grad, t, rtol=1e-8, atol=1e-8 * np.abs(t).max(), err_msg=name)


def test_labelled_generator_gradcheck(rng):
    G = LabelledGenerator(dim_z=3, num_classes=2, width=8, rng=np.random.default_rng(1)).double()
    _random_affine(G, rng)
    errors = gradcheck(G, rng.standard_normal((4, 3)), np.array([1, 0, 1, 1]), max_elements=4, seed=1)
    assert max(errors.values()) < 1e-6, errors
