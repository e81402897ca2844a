"""`d_r1`: the R1 penalty on D's logit at the real images, its gradient by a central difference."""
import numpy as np
import pytest
from step_checks import Frozen, check_parameter_grads

from minigan.data.codec import Codec
from minigan.data.prepare import prepare_synthetic
from minigan.models.discriminator import Discriminator
from minigan.models.torch_twin import twin_of
from minigan.nn import BCELoss, LeakyReLU
from minigan.train import GANTrainer, get_preset
from minigan.train.r1 import r1_gradient


def _d(rng, dtype=np.float64, **kwargs):
    return Discriminator(num_classes=5, width=4, projection=True, rng=rng, dtype=dtype, **kwargs)


def _torch_r1(torch, D, x, y, gamma):
    """R1 and its parameter gradients by torch's double backward through the twin of D."""
    twin = twin_of(torch, D).train()
    xt = torch.from_numpy(x).requires_grad_(True)
    logit = torch.logit(twin(xt, torch.from_numpy(y)))
    (g,) = torch.autograd.grad(logit.sum(), xt, create_graph=True)  # (N, 3, 64, 64)
    r1 = 0.5 * gamma * (g**2).sum() / len(x)
    r1.backward()
    return r1.item(), {name: p.grad.numpy() for name, p in twin.named_parameters()}


# The minibatch-std channel's square root makes D far more curved: its error at a step is ~1000x
# (5e-9 of the largest gradient at 1e-7, 5e-7 at the default 1e-6), O(step^2) all the same.
@pytest.mark.parametrize("mbstd, step", [(0, None), (2, 1e-7)])
def test_r1_gradient_matches_torch_double_backward(torch, rng, mbstd, step):
    D = _d(rng, minibatch_std=mbstd)
    x, y = rng.uniform(-1, 1, (6, 3, 64, 64)), rng.integers(0, 5, 6)
    value = r1_gradient(D, x, y, gamma=2.0, step=step)
    expected_value, expected = _torch_r1(torch, D, x, y, 2.0)
    assert value == pytest.approx(expected_value, rel=1e-12)
    scale = max(np.abs(g).max() for g in expected.values())
    for name, p in D.named_parameters():
        # Central differences at float64's step 1e-6: ~1e-10 of the largest gradient measured.
        np.testing.assert_allclose(p.grad, expected[name], rtol=0, atol=1e-8 * scale, err_msg=name)
    assert scale > 0


def test_r1_gradient_in_float32_is_near_the_exact_one(torch, rng):
    D64 = _d(rng)
    x, y = rng.uniform(-1, 1, (8, 3, 64, 64)), rng.integers(0, 5, 8)
    _, expected = _torch_r1(torch, D64, x, y, 1.0)
    D32 = _d(np.random.default_rng(0), dtype=np.float32)
    D32.load_state_dict({k: v.astype(np.float32) if v.dtype == np.float64 else v
                         for k, v in D64.state_dict().items()})
    r1_gradient(D32, x.astype(np.float32), y, gamma=1.0)
    scale = max(np.abs(g).max() for g in expected.values())
    for name, p in D32.named_parameters():
        # The float32 step 1e-3: O(step^2) from the difference, ~1e-4 measured
        np.testing.assert_allclose(p.grad, expected[name], rtol=0, atol=2e-3 * scale, err_msg=name)


def test_r1_gradient_is_the_derivative_of_its_value(rng):
    # Independent of torch: centred differences of the returned R1 over D's weights.
    D = _d(rng)
    x, y = rng.uniform(-1, 1, (4, 3, 64, 64)), rng.integers(0, 5, 4)
    r1_gradient(D, x, y, gamma=3.0)
    grads = {name: p.grad.copy() for name, p in D.named_parameters()}

    def value():
        for p in D.parameters():
            p.grad[...] = 0
        return r1_gradient(D, x, y, gamma=3.0)

    assert check_parameter_grads(D, grads, value, rng) >= 12


def test_without_held_slopes_the_difference_would_be_wrong(torch, rng):
    # What the held slopes are for: the same difference across D's kinks is off by O(1).
    D = _d(rng)
    x, y = rng.uniform(-1, 1, (6, 3, 64, 64)), rng.integers(0, 5, 6)
    _, expected = _torch_r1(torch, D, x, y, 1.0)
    kinks = [m for m in D.modules() if isinstance(m, LeakyReLU)]
    for m in kinks:
        m.hold_slopes = m.release_slopes = lambda: None  # instance attributes: the plain layer
    r1_gradient(D, x, y, gamma=1.0, step=1e-2)
    error = max(np.abs(p.grad - expected[name]).max() for name, p in D.named_parameters())
    assert error > 0.1 * max(np.abs(g).max() for g in expected.values())


def test_r1_leaves_running_statistics_and_slopes_as_they_were(rng):
    D = _d(rng)
    x, y = rng.uniform(-1, 1, (4, 3, 64, 64)), rng.integers(0, 5, 4)
    out_before = D(x, y)
    D.clear_cache()
    before = D.state_dict()  # with that forward's running statistics
    r1_gradient(D, x, y, gamma=1.0)
    after = D.state_dict()
    assert all(np.array_equal(before[k], after[k]) for k in before)
    np.testing.assert_array_equal(D(x, y), out_before)  # the plain layers again (training mode)
    assert all(m._held is None for m in D.modules() if isinstance(m, LeakyReLU))


def test_held_slopes_make_leaky_relu_the_linear_map_at_the_held_input(rng):
    layer = LeakyReLU(0.2)
    a, b = rng.standard_normal((2, 3, 5, 5)), rng.standard_normal((2, 3, 5, 5))
    layer(a)
    layer.hold_slopes()
    slope = np.where(a > 0, 1.0, 0.2)
    np.testing.assert_array_equal(layer(b), slope * b)
    dout = rng.standard_normal(b.shape)
    np.testing.assert_array_equal(layer.backward(dout), slope * dout)
    with pytest.raises(ValueError, match="held slopes of shape"):
        layer(b[:1])
    layer.release_slopes()
    np.testing.assert_array_equal(layer(b), np.where(b > 0, b, 0.2 * b))
    with pytest.raises(RuntimeError, match="no forward pass"):
        LeakyReLU(0.2).hold_slopes()


def test_logits_forward_and_backward_match_torch(torch, rng):
    D = _d(rng)
    x, y = rng.uniform(-1, 1, (3, 3, 64, 64)), rng.integers(0, 5, 3)
    twin = twin_of(torch, D).train()
    xt = torch.from_numpy(x).requires_grad_(True)
    logit = torch.logit(twin(xt, torch.from_numpy(y)))
    dlogit = rng.standard_normal(3)
    logit.backward(torch.from_numpy(dlogit))
    out = D(x, y, logits=True)
    np.testing.assert_allclose(out, logit.detach().numpy(), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(D.backward(dlogit), xt.grad.numpy(), rtol=1e-9, atol=1e-13)


@pytest.fixture(scope="module")
def data():
    return prepare_synthetic(n_per_class=3, actions=(9, 24, 27, 35), progress=False)


def test_the_trainer_takes_r1_every_k_steps_with_k_times_gamma(data, monkeypatch):
    import minigan.train.trainer as trainer_module

    calls = []
    real = trainer_module.r1_gradient
    monkeypatch.setattr(trainer_module, "r1_gradient",
                        lambda D, x, y, gamma: calls.append(gamma) or real(D, x, y, gamma))
    small = dict(dim_z=6, width=8, d_width=2, batch_size=6, seed=3, g_mode_seeking=0.0, d_mismatch=0.0)
    on = GANTrainer(get_preset("tiny", d_r1=0.5, d_r1_every=3, **small), data.num_classes, Codec.of(data))
    off = GANTrainer(get_preset("tiny", d_r1=0.0, **small), data.num_classes, Codec.of(data))
    x, y = data.images[:6], data.labels[:6]
    for _ in range(4):
        for t in (on, off):
            t.step(x, y)
            t.iteration += 1  # as the loop does
    assert calls == [1.5, 1.5]  # at iterations 0 and 3
    assert on.rng.bit_generator.state == off.rng.bit_generator.state  # it draws nothing
    assert not np.allclose(on.D.state_dict()["blocks.0.0.weight"], off.D.state_dict()["blocks.0.0.weight"])


def test_train_step_adds_the_r1_gradient_to_d_only(data):
    from minigan.train.build import build_models
    from minigan.train.trainer import train_step

    # Without the joint noise: G called outside a trainer would draw it afresh at every call.
    config = get_preset("tiny", dim_z=6, width=8, d_width=2, batch_size=4, dtype="float64",
                        g_mode_seeking=0.0, d_mismatch=0.0, g_noise=False)
    x, y = data.images[:4].astype(np.float64), data.labels[:4]
    z = np.random.default_rng(1).standard_normal((4, 6))
    grads = []
    for gamma in (0.0, 0.7):
        G, D = build_models(config, data.num_classes, np.random.default_rng(0))
        G.codec = Codec.of(data)
        train_step(G, D, Frozen(G.parameters()), Frozen(D.parameters()), BCELoss(), x, y, z, r1_gamma=gamma)
        grads.append(({n: p.grad.copy() for n, p in D.named_parameters()},
                      {n: p.grad.copy() for n, p in G.named_parameters()}))
    G, D = build_models(config, data.num_classes, np.random.default_rng(0))
    r1_gradient(D, x, y, 0.7)  # D's weights are those of the step's D pass (Frozen moves nothing)
    for name, p in D.named_parameters():
        np.testing.assert_allclose(grads[1][0][name] - grads[0][0][name], p.grad, rtol=1e-9, atol=1e-12,
                                   err_msg=name)
    for name in grads[0][1]:
        np.testing.assert_array_equal(grads[1][1][name], grads[0][1][name])


def test_paper_preset_has_no_r1_and_bad_values_are_refused():
    assert get_preset("paper").d_r1 == 0 and get_preset("tiny").d_r1 == 0.02
    with pytest.raises(ValueError, match="d_r1 must be 0"):
        get_preset("tiny", d_r1=-1.0)
    with pytest.raises(ValueError, match="d_r1_every must be a positive integer"):
        get_preset("tiny", d_r1_every=0)
    with pytest.raises(ValueError, match="d_r1 and d_mbstd"):
        get_preset("tiny", d_mbstd=4)  # the preset's R1 needs --d-r1 0 first
    assert get_preset("tiny", d_r1=0.0, d_mbstd=4).d_mbstd == 4
