"""The generator's joint noise: loops, finite differences, torch, what it does to a skeleton, and the
models, runs, samples and torch route that carry it."""
import numpy as np
import pytest

from minigan.data.codec import Codec
from minigan.data.prepare import prepare_synthetic
from minigan.metrics.motion import joint_speed_stats
from minigan.models import Generator, LabelledGenerator
from minigan.models.joint_noise import (
    JointNoise,
    joint_noise_backward,
    joint_noise_forward,
    joint_noise_naive,
)
from minigan.models.kinematic import encoder_matrix
from minigan.models.torch_twin import torch_joint_noise, twin_of, twins_of_config
from minigan.sampling import generate_images
from minigan.train import GANTrainer, get_preset, load_generator, train
from minigan.train.mode_seeking import ModeSeeking, paired_labels


def _parts(codec, width, rng, shape):
    N, _, H, _ = shape
    x = rng.uniform(-1, 1, shape)
    noise = rng.standard_normal((N, 3, H, 25))
    scale = rng.uniform(-0.02, 0.03, (3, 25))  # metres; a negative scale is the same noise mirrored
    return x, noise, scale, encoder_matrix(codec.order, width), codec.scaler._range()[1] / 2.0


@pytest.mark.parametrize("shape", [(2, 3, 64, 64), (3, 3, 7, 40)])
def test_forward_equals_the_loops(codec, rng, shape):
    x, noise, scale, E, half_span = _parts(codec, shape[3], rng, shape)
    np.testing.assert_allclose(joint_noise_forward(x, noise, scale, E, half_span),
                               joint_noise_naive(x, noise, scale, codec.scaler, codec.order),
                               rtol=1e-12, atol=1e-12)


def test_scale_gradient_matches_finite_differences(codec, rng):
    x, noise, scale, E, half_span = _parts(codec, 40, rng, (3, 3, 9, 40))
    dout = rng.standard_normal(x.shape)
    grad = joint_noise_backward(dout, noise, E, half_span)  # (3, 25)
    numeric = np.zeros_like(scale)
    h = 1e-6
    for idx in np.ndindex(scale.shape):
        up, down = scale.copy(), scale.copy()
        up[idx] += h
        down[idx] -= h
        diff = joint_noise_forward(x, noise, up, E, half_span) - joint_noise_forward(x, noise, down, E,
                                                                                      half_span)
        numeric[idx] = (diff * dout).sum() / (2 * h)
    np.testing.assert_allclose(grad, numeric, rtol=1e-7, atol=1e-9 * np.abs(grad).max())


def test_forward_and_backward_match_torch(torch, codec, rng):
    x, noise, scale, E, half_span = _parts(codec, 64, rng, (3, 3, 11, 64))
    out = joint_noise_forward(x, noise, scale, E, half_span)
    dout = rng.standard_normal(out.shape)
    dscale = joint_noise_backward(dout, noise, E, half_span)
    tx = torch.from_numpy(x).requires_grad_(True)
    ts = torch.from_numpy(scale).requires_grad_(True)
    tout = torch_joint_noise(torch, tx, torch.from_numpy(noise), ts, torch.from_numpy(E),
                             torch.from_numpy(half_span))
    tout.backward(torch.from_numpy(dout))
    np.testing.assert_allclose(out, tout.detach().numpy(), rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(dscale, ts.grad.numpy(), rtol=1e-10, atol=1e-12 * np.abs(dscale).max())
    np.testing.assert_array_equal(dout, tx.grad.numpy())  # the input's gradient passes through


def test_float32_stays_float32(codec, rng):
    layer = JointNoise(np.float32)
    layer.scale.data[:] = 0.01
    x = rng.uniform(-1, 1, (2, 3, 64, 64)).astype(np.float32)
    out = layer(x, codec, layer.draws(2, 64, rng))
    assert out.dtype == np.float32 and layer.backward(out).dtype == np.float32
    assert layer.scale.grad.dtype == np.float32


def test_a_real_skeleton_gets_the_noise_of_each_joint_and_moves_faster(rng):
    ds = prepare_synthetic(n_per_class=4, progress=False, actions=[23, 26], noise=0.0)
    codec = Codec.of(ds)
    images = ds.images.astype(np.float64)
    layer = JointNoise(np.float64)
    layer.scale.data[:] = 0.0
    layer.scale.data[:, 23] = [0.01, 0.0, 0.0]  # 1 cm along x, at the left hand's tip only (joint 24)
    out = layer(images, codec, layer.draws(len(images), 64, rng))
    before, after = codec.decode(images.astype(np.float32)), codec.decode(out.astype(np.float32))
    moved = np.linalg.norm(after - before, axis=-1).mean(axis=(0, 1))  # (25,) metres per joint
    # The hand tip moves most; the decoding's column resize lends a part of it to the joints beside it
    # in the traversal (as it blurs any joint), and no other joint moves at all.
    assert moved[23] > 0.004 and np.delete(moved, 23).max() < 0.5 * moved[23]
    assert np.count_nonzero(moved > 1e-7) <= 3
    assert np.abs((after - before)[..., 23, 1:]).max() < 1e-6  # along x only
    assert joint_speed_stats(after)["mean_mps"] > joint_speed_stats(before)["mean_mps"]


def test_module_checks_codec_and_shapes(codec, rng):
    layer = JointNoise(np.float64)
    x = rng.uniform(-1, 1, (2, 3, 8, 64))
    with pytest.raises(ValueError, match="no codec"):
        layer(x, None)
    with pytest.raises(ValueError, match=r"JointNoise: expected images of shape \(N, 3, H, W\)"):
        layer(x[:, :2], codec)
    with pytest.raises(ValueError, match=r"JointNoise: expected noise of shape \(2, 3, 8, 25\) .*8, 24\)"):
        layer(x, codec, np.zeros((2, 3, 8, 24)))
    out = layer(x, codec)
    with pytest.raises(ValueError, match="expected dout of shape"):
        layer.backward(out[:, :, :4])


@pytest.mark.parametrize("cls,kinematic", [(Generator, None), (LabelledGenerator, "data")])
def test_generator_with_it_starts_as_without_and_matches_its_torch_twin(torch, codec, rng, cls, kinematic):
    plain = cls(dim_z=6, num_classes=2, width=16, rng=np.random.default_rng(3), dtype=np.float64,
                kinematic=kinematic)
    G = cls(dim_z=6, num_classes=2, width=16, rng=np.random.default_rng(3), dtype=np.float64,
            kinematic=kinematic, joint_noise=True)
    assert list(G.state_dict()) == list(plain.state_dict()) + ["joint_noise.scale"]
    assert G.config["joint_noise"] is True and "joint_noise" not in plain.config
    G.codec = plain.codec = codec
    z, y = rng.standard_normal((3, 6)), np.array([0, 1, 1])
    noise = G.noise_draws(3, rng)
    assert noise.shape == (3, 3, 64, 25) and plain.noise_draws(3, rng) is None
    np.testing.assert_array_equal(G(z, y, noise=noise), plain(z, y))  # the scales start at zero
    with pytest.raises(ValueError, match="has no joint noise"):
        plain(z, y, noise=noise)
    G.joint_noise.scale.data[:] = rng.uniform(0, 0.02, (3, 25))
    out = G(z, y, noise=noise)
    dout = rng.standard_normal(out.shape)
    dz = G.backward(dout)
    assert np.abs(G.joint_noise.scale.grad).max() > 0
    tG = twin_of(torch, G)
    assert list(tG.state_dict()) == list(G.state_dict())
    tz = torch.from_numpy(z).requires_grad_(True)
    tout = tG(tz, torch.from_numpy(y), torch.from_numpy(noise))
    tout.backward(torch.from_numpy(dout))
    np.testing.assert_allclose(out, tout.detach().numpy(), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(dz, tz.grad.numpy(), rtol=1e-8, atol=1e-10 * np.abs(dz).max())
    for name, p in G.named_parameters():
        np.testing.assert_allclose(p.grad, dict(tG.named_parameters())[name].grad.numpy(), rtol=1e-8,
                                   atol=1e-10 * np.abs(p.grad).max(), err_msg=name)


def test_config_twins_need_the_runs_data(torch, codec):
    config = get_preset("paper", g_noise=True, width=16, d_width=4, dim_z=6)
    with pytest.raises(ValueError, match="joint noise needs the run's data"):
        twins_of_config(torch, config, 2)
    tG, _ = twins_of_config(torch, config, 2, codec.to_info())
    assert "joint_noise.scale" in tG.state_dict() and "noise_E" not in tG.state_dict()


def test_the_paper_preset_keeps_it_off():
    assert get_preset("paper").g_noise is False


@pytest.fixture(scope="module")
def data():
    return prepare_synthetic(n_per_class=4, actions=(8, 23, 24, 43), progress=False)


def _config(**changes):
    """The tiny preset, small, with its joint noise drawn from the first step (the preset holds it off
    until step 1200)."""
    base = dict(dim_z=8, width=8, d_width=2, batch_size=4, epochs=2, seed=3, sample_every=0, g_noise=True,
                g_noise_from=0, dtype="float64")
    return get_preset("tiny", **{**base, **changes})


def test_the_trainer_draws_it_from_the_run_generator_and_pairs_share_their_draws(data, monkeypatch):
    t = GANTrainer(_config(), data.num_classes, Codec.of(data))
    seen = []
    original = t.G.forward
    monkeypatch.setattr(t.G, "forward", lambda z, y, noise=None: seen.append(noise) or original(z, y, noise))
    draw = np.random.default_rng()
    draw.bit_generator.state = t.rng.bit_generator.state
    draw.standard_normal((4, 8))  # z, then the wrong labels, then the noise
    draw.integers(1, data.num_classes, size=4)
    expected = draw.standard_normal((4, 3, 64, 25))
    expected[2:4] = expected[:2]  # sample i + 2 has sample i's label and draws
    t.step(data.images[:4].astype(np.float64), data.labels[:4])
    np.testing.assert_array_equal(seen[0], expected)
    assert t.rng.bit_generator.state == draw.bit_generator.state


def test_the_mode_seeking_term_gives_the_scales_no_gradient(data, rng):
    config = _config()
    t = GANTrainer(config, data.num_classes, Codec.of(data))
    G = t.G
    G.joint_noise.scale.data[:] = 0.01
    z = rng.standard_normal((4, 8))
    y = paired_labels(data.labels[:4])
    noise = G.noise_draws(4, rng)
    noise[2:] = noise[:2]
    images = G(z, y, noise=noise)
    _, dimages = ModeSeeking()(images, z)
    G.backward(dimages)
    assert np.abs(G.joint_noise.scale.grad).max() < 1e-12 * np.abs(dimages).max()
    assert np.abs(G.project.weight.grad).max() > 0  # ... while G's weights hear it


def test_a_step_moves_the_scales_by_the_gan_loss(data):
    t = GANTrainer(_config(), data.num_classes, Codec.of(data))
    x, y = data.images[:4].astype(np.float64), data.labels[:4]
    t.step(x, y)
    assert np.abs(t.G.joint_noise.scale.data).max() > 0  # from zero: Adam's first step is the learning rate
    assert np.abs(t.G.joint_noise.scale.data).max() <= 1.01 * t.config.lr


def test_a_resumed_run_equals_an_uninterrupted_one(data, tmp_path):
    full = train(_config(epochs=2), data, tmp_path / "full", progress=False)
    train(_config(epochs=1), data, tmp_path / "split", progress=False)
    resumed = train(_config(epochs=2), data, tmp_path / "split", resume=True, progress=False)
    a, b = full.trainer.G.state_dict(), resumed.trainer.G.state_dict()
    assert np.abs(a["joint_noise.scale"]).max() > 0
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    G = load_generator(tmp_path / "full")  # the averaged G, as sample and evaluate load it
    np.testing.assert_array_equal(G.joint_noise.scale.data, full.trainer.G_avg.joint_noise.scale.data)


def test_held_off_it_is_the_run_without_it_until_its_step_and_resumes_across_it(data, tmp_path):
    steps_per_epoch = int(data.is_train.sum()) // 4
    held = _config(epochs=1, g_noise_from=steps_per_epoch)
    plain = train(_config(epochs=1, g_noise=False), data, tmp_path / "plain", progress=False).trainer
    before = train(held, data, tmp_path / "held", progress=False).trainer
    # Until its step: the run without the option, bit for bit (G, D, the averaged G, the stream).
    assert before.iteration == steps_per_epoch and not before.G.joint_noise.scale.data.any()
    for name, model in (("G", "G"), ("D", "D"), ("G_avg", "G_avg")):
        a, b = getattr(plain, model).state_dict(), getattr(before, model).state_dict()
        assert set(b) - set(a) <= {"joint_noise.scale"}, name
        for k in a:
            np.testing.assert_array_equal(a[k], b[k], err_msg=f"{name}.{k}")
    assert plain.rng.bit_generator.state == before.rng.bit_generator.state
    # From it on the noise is drawn and learned; a run resumed at the step equals one run through it.
    full = train(_config(epochs=2, g_noise_from=steps_per_epoch), data, tmp_path / "full", progress=False)
    resumed = train(_config(epochs=2, g_noise_from=steps_per_epoch), data, tmp_path / "held", resume=True,
                    progress=False)
    a, b = full.trainer.G.state_dict(), resumed.trainer.G.state_dict()
    assert np.abs(a["joint_noise.scale"]).max() > 0
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    assert full.trainer.rng.bit_generator.state == resumed.trainer.rng.bit_generator.state
    assert full.trainer.rng.bit_generator.state != plain.rng.bit_generator.state


@pytest.mark.parametrize("changes, message", [
    (dict(g_noise_from=-1), "g_noise_from must be a step number"),
    (dict(g_noise_from=2.5), "g_noise_from must be a step number"),
    (dict(g_noise=False, g_noise_from=10), "holds off a joint noise this run does not have"),
])
def test_a_hold_off_without_noise_or_a_step_is_refused(changes, message):
    with pytest.raises(ValueError, match=message):
        _config(**changes)


def test_turning_the_noise_off_turns_its_hold_off_off():
    """On a configuration that holds its noise off until a step, g_noise=False alone (`--no-g-noise`)
    gives the run without noise; with an explicit g_noise_from it is still refused."""
    held = _config(g_noise_from=10)
    assert held.replace(g_noise=False).g_noise_from == 0 and not held.replace(g_noise=False).g_noise
    assert held.replace(g_noise=None).g_noise_from == 10  # an unset option changes nothing
    assert held.replace(g_noise=True).g_noise_from == 10
    with pytest.raises(ValueError, match="holds off a joint noise this run does not have"):
        held.replace(g_noise=False, g_noise_from=10)


def test_samples_do_not_depend_on_the_batch_size_and_follow_the_seed(codec):
    G = LabelledGenerator(dim_z=6, num_classes=2, width=16, rng=np.random.default_rng(3), joint_noise=True,
                          dtype=np.float64)
    G.codec = codec
    G.joint_noise.scale.data[:] = 0.02
    labels = np.array([0, 1, 1, 0, 1])
    a = generate_images(G, labels, seed=4, batch_size=2)
    # The same draws (a product's rounding may differ with the batch, nothing more).
    np.testing.assert_allclose(a, generate_images(G, labels, seed=4, batch_size=256), rtol=0, atol=1e-12)
    assert np.abs(a - generate_images(G, labels, seed=5)).max() > 1e-3
