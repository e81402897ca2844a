"""The joint noise's optional cap (`--g-noise-cap`): the bounded scale against loops, finite differences
and torch, what it bounds, and the generators, configurations and runs that carry it."""
import dataclasses

import numpy as np
import pytest

from minigan.data.codec import Codec
from minigan.data.prepare import prepare_synthetic
from minigan.models import Generator, LabelledGenerator
from minigan.models.joint_noise import (
    JointNoise,
    bounded_scale,
    bounded_scale_backward,
    joint_noise_backward,
    joint_noise_forward,
    joint_noise_naive,
)
from minigan.models.kinematic import encoder_matrix
from minigan.models.torch_twin import torch_joint_noise, twin_of, twins_of_config
from minigan.train import get_preset, load_checkpoint, load_generator, train


@pytest.fixture
def trembling(codec):
    """The made-up codec with a tremble of 1-30 mm, one joint and axis at zero."""
    tremble = np.random.default_rng(11).uniform(0.001, 0.03, (3, 25))
    tremble[1, 4] = 0.0
    return dataclasses.replace(codec, tremble=tremble)


def _parts(codec, width, rng, shape, cap=1.5):
    N, _, H, _ = shape
    x = rng.uniform(-1, 1, shape)
    noise = rng.standard_normal((N, 3, H, 25))
    scale = rng.uniform(-0.06, 0.06, (3, 25))  # metres: many beyond their bound, some far inside it
    bound = cap * codec.tremble
    return x, noise, scale, encoder_matrix(codec.order, width), codec.scaler._range()[1] / 2.0, bound


def test_forward_equals_the_loops(trembling, rng):
    x, noise, scale, E, half_span, bound = _parts(trembling, 64, rng, (2, 3, 16, 64))
    np.testing.assert_allclose(joint_noise_forward(x, noise, scale, E, half_span, bound),
                               joint_noise_naive(x, noise, scale, trembling.scaler, trembling.order, bound),
                               rtol=1e-12, atol=1e-12)


def test_the_scale_used_never_exceeds_its_bound_and_is_the_scale_when_small(trembling, rng):
    bound = 2.0 * trembling.tremble
    big = rng.choice([-1, 1], (3, 25)) * rng.uniform(1, 100, (3, 25))  # metres: far beyond any bound
    used = bounded_scale(big, bound)
    assert np.all(np.abs(used) <= bound) and np.all(np.sign(used[bound > 0]) == np.sign(big[bound > 0]))
    small = 1e-4 * bound * rng.uniform(-1, 1, (3, 25))
    np.testing.assert_allclose(bounded_scale(small, bound), small, rtol=1e-8)
    assert used[1, 4] == 0 and bounded_scale_backward(np.ones((3, 25)), big, bound)[1, 4] == 0
    np.testing.assert_array_equal(bounded_scale(big, None), big)


def test_scale_gradient_matches_finite_differences(trembling, rng):
    x, noise, scale, E, half_span, bound = _parts(trembling, 40, rng, (3, 3, 9, 40))
    dout = rng.standard_normal(x.shape)
    grad = bounded_scale_backward(joint_noise_backward(dout, noise, E, half_span), scale, bound)  # (3, 25)
    numeric = np.zeros_like(scale)
    h = 1e-7
    for idx in np.ndindex(scale.shape):
        up, down = scale.copy(), scale.copy()
        up[idx] += h
        down[idx] -= h
        diff = (joint_noise_forward(x, noise, up, E, half_span, bound)
                - joint_noise_forward(x, noise, down, E, half_span, bound))
        numeric[idx] = (diff * dout).sum() / (2 * h)
    np.testing.assert_allclose(grad, numeric, rtol=1e-6, atol=1e-9 * np.abs(grad).max())
    assert grad[1, 4] == 0  # no tremble: no noise, no gradient
    curved = np.abs(scale) / np.where(bound > 0, bound, np.inf)  # how far along the tanh each scale is
    assert np.count_nonzero((curved > 0.5) & (curved < 3)) >= 10  # the bend is checked, not its ends only


def test_forward_and_backward_match_torch(torch, trembling, rng):
    x, noise, scale, E, half_span, bound = _parts(trembling, 64, rng, (3, 3, 11, 64))
    out = joint_noise_forward(x, noise, scale, E, half_span, bound)
    dout = rng.standard_normal(out.shape)
    dscale = bounded_scale_backward(joint_noise_backward(dout, noise, E, half_span), scale, bound)
    tx = torch.from_numpy(x).requires_grad_(True)
    ts = torch.from_numpy(scale).requires_grad_(True)
    tout = torch_joint_noise(torch, tx, torch.from_numpy(noise), ts, torch.from_numpy(E),
                             torch.from_numpy(half_span), torch.from_numpy(bound))
    tout.backward(torch.from_numpy(dout))
    np.testing.assert_allclose(out, tout.detach().numpy(), rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(dscale, ts.grad.numpy(), rtol=1e-10, atol=1e-12 * np.abs(dscale).max())


def test_the_module_bounds_its_scale_and_needs_the_datas_tremble(trembling, codec, rng):
    layer = JointNoise(np.float64, cap=2.0)
    layer.scale.data[:] = 1.0  # a metre on every joint and axis: far beyond every bound
    x = rng.uniform(-1, 1, (2, 3, 64, 64))
    out = layer(x, trembling, layer.draws(2, 64, rng))
    layer.backward(rng.standard_normal(out.shape))
    np.testing.assert_allclose(layer.used_scale(trembling), 2.0 * trembling.tremble, rtol=1e-12)
    plain = JointNoise(np.float64)
    plain.scale.data[:] = layer.used_scale(trembling)  # the same noise, unbounded
    noise = layer.draws(2, 64, np.random.default_rng(5))
    np.testing.assert_allclose(layer(x, trembling, noise), plain(x, trembling, noise), rtol=1e-12, atol=1e-12)
    assert "cap=2" in repr(layer) and "cap" not in repr(plain)
    with pytest.raises(ValueError, match=r"a cap of 2.0 needs the data's tremble \(codec.tremble\)"):
        layer(x, dataclasses.replace(codec, tremble=None))  # a codec without one, as older checkpoints
    with pytest.raises(ValueError, match="cap must be 0 .no bound. or a positive multiple"):
        JointNoise(np.float64, cap=-1.0)


def test_float32_stays_float32(trembling, rng):
    layer = JointNoise(np.float32, cap=1.0)
    layer.scale.data[:] = 0.05
    x = rng.uniform(-1, 1, (2, 3, 64, 64)).astype(np.float32)
    out = layer(x, trembling, layer.draws(2, 64, rng))
    assert out.dtype == np.float32 and layer.backward(out).dtype == np.float32
    assert layer.scale.grad.dtype == np.float32


@pytest.mark.parametrize("cls", [Generator, LabelledGenerator])
def test_a_capped_generator_matches_its_torch_twin(torch, trembling, rng, cls):
    G = cls(dim_z=6, num_classes=2, width=16, rng=np.random.default_rng(3), dtype=np.float64,
            joint_noise=True, noise_cap=1.5)
    assert G.config["noise_cap"] == 1.5
    assert "noise_cap" not in cls(dim_z=6, num_classes=2, width=16, joint_noise=True).config
    G.codec = trembling
    G.joint_noise.scale.data[:] = rng.uniform(-0.05, 0.05, (3, 25))
    z, y = rng.standard_normal((3, 6)), np.array([0, 1, 1])
    noise = G.noise_draws(3, rng)
    out = G(z, y, noise=noise)
    dout = rng.standard_normal(out.shape)
    dz = G.backward(dout)
    tG = twin_of(torch, G)
    assert list(tG.state_dict()) == list(G.state_dict())  # the bound is a buffer outside it
    tz = torch.from_numpy(z).requires_grad_(True)
    tout = tG(tz, torch.from_numpy(y), torch.from_numpy(noise))
    tout.backward(torch.from_numpy(dout))
    np.testing.assert_allclose(out, tout.detach().numpy(), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(dz, tz.grad.numpy(), rtol=1e-8, atol=1e-10 * np.abs(dz).max())
    grad, tgrad = G.joint_noise.scale.grad, tG.joint_noise.scale.grad.numpy()
    np.testing.assert_allclose(grad, tgrad, rtol=1e-8, atol=1e-10 * np.abs(grad).max())
    with pytest.raises(ValueError, match="bounds a joint noise this generator does not have"):
        cls(dim_z=6, num_classes=2, width=16, noise_cap=1.0)


def test_config_twins_take_the_bound_from_the_runs_data(torch, trembling):
    config = get_preset("paper", g_noise=True, g_noise_cap=2.0, width=16, d_width=4, dim_z=6)
    tG, _ = twins_of_config(torch, config, 2, trembling.to_info())
    np.testing.assert_allclose(tG.noise_bound.numpy(), 2.0 * trembling.tremble, rtol=1e-6)
    assert "noise_bound" not in tG.state_dict()
    uncapped, _ = twins_of_config(torch, get_preset("paper", g_noise=True, width=16, d_width=4, dim_z=6), 2,
                                  trembling.to_info())
    assert uncapped.noise_bound is None


@pytest.mark.parametrize("changes, message", [
    (dict(g_noise_cap=-1.0), "g_noise_cap must be 0 .no bound. or positive"),
    (dict(g_noise_cap=float("nan")), "g_noise_cap must be 0 .no bound. or positive"),
    (dict(g_noise=False, g_noise_cap=1.0), "bounds a joint noise this run does not have"),
])
def test_a_cap_without_noise_or_below_zero_is_refused(changes, message):
    with pytest.raises(ValueError, match=message):
        get_preset("paper", **{"g_noise": True, **changes})


def test_the_paper_leaves_it_off_tiny_bounds_at_2_and_turning_the_noise_off_turns_it_off():
    assert get_preset("paper").g_noise_cap == 0 and get_preset("tiny").g_noise_cap == 2.0
    capped = get_preset("tiny")
    assert capped.replace(g_noise=False).g_noise_cap == 0 and capped.replace(g_noise=None).g_noise_cap == 2.0
    uncapped = capped.replace(g_noise_cap=0)
    assert uncapped.g_noise_cap == 0 and uncapped.g_noise  # the bound off, the noise still on


@pytest.fixture(scope="module")
def data():
    return prepare_synthetic(n_per_class=4, actions=(8, 23, 24, 43), progress=False)


def _config(**changes):
    base = dict(dim_z=8, width=8, d_width=2, batch_size=4, epochs=2, seed=3, sample_every=0, g_noise=True,
                g_noise_from=0, g_noise_cap=0.5, dtype="float64", lr=0.05)
    return get_preset("tiny", **{**base, **changes})


def test_a_capped_run_keeps_its_bound_resumes_exactly_and_loads_back_capped(data, tmp_path):
    """A large learning rate drives the scales beyond the bound; the checkpoint carries the data's
    tremble, `load_generator` rebuilds the bounded layer, and a resumed run equals an uninterrupted one."""
    full = train(_config(), data, tmp_path / "full", progress=False)
    train(_config(epochs=1), data, tmp_path / "split", progress=False)
    resumed = train(_config(), data, tmp_path / "split", resume=True, progress=False)
    a, b = full.trainer.G.state_dict(), resumed.trainer.G.state_dict()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    ck = load_checkpoint(tmp_path / "full")
    np.testing.assert_allclose(ck.data["tremble"], Codec.of(data).tremble, rtol=1e-12)
    G = load_generator(tmp_path / "full")
    assert G.joint_noise.cap == 0.5
    bound = 0.5 * G.codec.tremble
    assert np.any(np.abs(G.joint_noise.scale.data) > bound)  # the raw scales went beyond it ...
    assert np.all(np.abs(G.joint_noise.used_scale(G.codec)) <= bound)  # ... the noise did not
