"""G's output noise (`--g-noise`): the layer against finite differences and torch, each code's noise,
and the generator with it against its torch twin."""
import numpy as np
import pytest
from twin_checks import assert_parameter_grads_match, random_affine

from minigan.data.codec import Codec
from minigan.data.tssi import Scaler
from minigan.models import Generator, LabelledGenerator
from minigan.models.code_noise import code_noise
from minigan.models.torch_twin import twin_of
from minigan.nn import numerical_gradient
from minigan.nn.functional.noise import noise_injection_backward, noise_injection_forward
from minigan.nn.noise import NoiseInjection
from minigan.train import GANTrainer, get_preset

CODEC = Codec(actions=[1, 2, 3], class_names=list("abc"), scaler=Scaler([-1.0, -0.5, 2.0], [1.0, 1.5, 4.0]),
              bone_lengths=np.linspace(0.05, 0.4, 24))


def test_forward_is_the_sum_and_backward_matches_finite_differences(rng):
    x, noise = rng.standard_normal((4, 3, 5, 6)), rng.standard_normal((4, 3, 5, 6))
    weight = rng.standard_normal(3)
    dout = rng.standard_normal((4, 3, 5, 6))
    out, cache = noise_injection_forward(x, weight, noise)
    np.testing.assert_allclose(out, x + weight.reshape(1, 3, 1, 1) * noise, rtol=1e-15)
    dx, dweight = noise_injection_backward(dout, cache)
    numeric_x = numerical_gradient(lambda: noise_injection_forward(x, weight, noise)[0], x, dout)
    numeric_w = numerical_gradient(lambda: noise_injection_forward(x, weight, noise)[0], weight, dout)
    np.testing.assert_allclose(dx, numeric_x, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(dweight, numeric_w, rtol=1e-7, atol=1e-9)


def test_layer_matches_torch(torch, rng):
    m = NoiseInjection(3, dtype=np.float64)
    m.weight.data[:] = rng.standard_normal(3)  # zero at the start: a wrong scale would not show
    x, noise = rng.standard_normal((4, 3, 5, 6)), rng.standard_normal((4, 3, 5, 6))
    dout = rng.standard_normal((4, 3, 5, 6))
    out = m(x, noise)
    dx = m.backward(dout)
    tx = torch.from_numpy(x).requires_grad_(True)
    tw = torch.from_numpy(m.weight.data.copy()).requires_grad_(True)
    tout = tx + tw[None, :, None, None] * torch.from_numpy(noise)
    tout.backward(torch.from_numpy(dout))
    np.testing.assert_allclose(out, tout.detach().numpy(), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(dx, tx.grad.numpy(), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(m.weight.grad, tw.grad.numpy(), rtol=1e-12, atol=1e-12)


def test_layer_starts_at_zero_keeps_float32_and_names_bad_input(rng):
    m = NoiseInjection(3)
    assert m.weight.data.dtype == np.float32 and not m.weight.data.any()
    x = rng.standard_normal((2, 3, 4, 4)).astype(np.float32)
    assert m(x, x).dtype == np.float32
    with pytest.raises(ValueError, match=r"NoiseInjection: expected noise with 3 channels"):
        m(x, x[:, :2])
    with pytest.raises(ValueError, match=r"NoiseInjection: .*noise of x's shape"):
        m(x, x[:1])
    with pytest.raises(ValueError, match="NoiseInjection: noise dtype float64 does not match"):
        m(x, x.astype(np.float64))
    with pytest.raises(ValueError, match="NoiseInjection: channels must be at least 1"):
        NoiseInjection(0)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_each_code_has_its_own_noise_whatever_the_batch(rng, dtype):
    z = rng.standard_normal((6, 5)).astype(dtype)
    noise = code_noise(z, (3, 8, 8), dtype)  # (6, 3, 8, 8)
    assert noise.shape == (6, 3, 8, 8) and noise.dtype == dtype
    np.testing.assert_array_equal(code_noise(z[[4, 1]], (3, 8, 8), dtype), noise[[4, 1]])
    assert not np.array_equal(noise[0], noise[1])  # two codes, two noises
    big = code_noise(rng.standard_normal((4, 5)).astype(dtype), (3, 64, 64), dtype)
    assert abs(float(big.mean())) < 0.01 and abs(float(big.std()) - 1) < 0.01  # standard normal
    with pytest.raises(ValueError, match="code_noise: expected float32 or float64 codes"):
        code_noise(z[0], (3, 8, 8), dtype)


@pytest.mark.parametrize("labelled", [False, True])
def test_generator_with_output_noise_matches_its_torch_twin(torch, rng, labelled):
    kind = LabelledGenerator if labelled else Generator
    G = kind(dim_z=6, num_classes=3, width=16, rng=np.random.default_rng(3), dtype=np.float64,
             kinematic="data" if labelled else None, noise=True)
    G.codec = CODEC
    random_affine(G, rng)
    G.noise.weight.data[:] = [0.3, -0.2, 0.5]
    twin = twin_of(torch, G)
    z, labels = rng.standard_normal((4, 6)), np.array([2, 0, 1, 2])
    dout = rng.standard_normal((4, 3, 64, 64))
    out = G(z, labels)
    dz = G.backward(dout)
    tz = torch.from_numpy(z).requires_grad_(True)
    tout = twin(tz, torch.from_numpy(labels))
    tout.backward(torch.from_numpy(dout))
    np.testing.assert_allclose(out, tout.detach().numpy(), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(dz, tz.grad.numpy(), rtol=1e-8, atol=1e-10)
    assert_parameter_grads_match(G, twin)
    # The noise is the code's: in eval mode (no batch statistics) a code alone gives its image in the batch.
    G.eval()
    np.testing.assert_allclose(G(z[[3]], labels[[3]]), G(z, labels)[[3]], rtol=1e-12, atol=1e-14)


def test_the_option_adds_one_weight_and_changes_no_other(rng):
    plain = LabelledGenerator(dim_z=6, num_classes=3, width=16, rng=np.random.default_rng(3))
    noisy = LabelledGenerator(dim_z=6, num_classes=3, width=16, rng=np.random.default_rng(3), noise=True)
    ours, theirs = plain.state_dict(), noisy.state_dict()
    assert list(theirs) == list(ours) + ["noise.weight"]
    assert all(np.array_equal(ours[k], theirs[k]) for k in ours)
    assert noisy.config["noise"] is True and "noise" not in plain.config
    z, labels = rng.standard_normal((2, 6)).astype(np.float32), np.array([0, 2])
    np.testing.assert_array_equal(noisy(z, labels), plain(z, labels))  # a zero scale adds nothing


def test_training_learns_the_scale_and_the_paper_keeps_it_off(rng):
    assert not get_preset("paper").g_noise and not get_preset("tiny").g_noise
    config = get_preset("tiny", dim_z=8, width=16, d_width=4, batch_size=6, seed=1, g_kinematic="off",
                        g_noise=True)
    t = GANTrainer(config, 3)
    images = rng.uniform(-1, 1, (6, 3, 64, 64)).astype(np.float32)
    t.step(images, np.array([0, 1, 2, 0, 1, 2]))
    assert np.all(t.G.noise.weight.data != 0)  # every channel's scale moved off zero in one step
