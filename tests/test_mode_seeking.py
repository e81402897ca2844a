"""The mode-seeking term of G's loss: loops, finite differences, torch, and how the trainer asks for pairs."""
import numpy as np
import pytest
from step_checks import Frozen, check_parameter_grads

from minigan.data.codec import Codec
from minigan.data.prepare import prepare_synthetic
from minigan.nn import BCELoss, numerical_gradient
from minigan.train import GANTrainer, get_preset
from minigan.train.build import build_models
from minigan.train.mode_seeking import (
    ModeSeeking,
    mode_seeking_backward,
    mode_seeking_forward,
    mode_seeking_naive,
    paired_labels,
)
from minigan.train.trainer import train_step


@pytest.mark.parametrize("n", [4, 5])
def test_value_equals_the_loops(rng, n):
    images, z = rng.uniform(-1, 1, (n, 3, 5, 6)), rng.standard_normal((n, 7))
    value, _ = mode_seeking_forward(images, z)
    assert value == pytest.approx(mode_seeking_naive(images, z), rel=1e-12)


def test_a_collapsed_pair_costs_more_than_a_varied_one(rng):
    z = rng.standard_normal((4, 8))
    varied = rng.uniform(-1, 1, (4, 3, 8, 8))
    collapsed = varied.copy()
    collapsed[2] = collapsed[0] + 1e-3  # pair (0, 2) nearly one image
    assert mode_seeking_forward(collapsed, z)[0] > 100 * mode_seeking_forward(varied, z)[0]
    same = np.repeat(varied[:1], 4, axis=0)
    assert mode_seeking_forward(same, z)[0] == pytest.approx(1e5)  # 1 / eps: finite


@pytest.mark.parametrize("n", [4, 5])
def test_gradient_matches_finite_differences(rng, n):
    images, z = rng.uniform(-1, 1, (n, 3, 5, 6)), rng.standard_normal((n, 7))
    value, grad = ModeSeeking()(images, z)
    numeric = numerical_gradient(lambda: np.array(mode_seeking_forward(images, z)[0]), images, np.array(1.0))
    np.testing.assert_allclose(grad, numeric, rtol=1e-6, atol=1e-9 * np.abs(grad).max())
    if n % 2:
        assert not np.any(grad[-1])  # the unpaired sample
    assert np.abs(grad[:2]).min() > 0


def test_gradient_matches_torch(torch, rng):
    images, z = rng.uniform(-1, 1, (6, 3, 8, 8)), rng.standard_normal((6, 5))
    dloss = 0.37
    value, cache = mode_seeking_forward(images, z)
    grad = mode_seeking_backward(cache, 6, dloss)
    t = torch.from_numpy(images).requires_grad_(True)
    tz = torch.from_numpy(z)
    a = (t[:3] - t[3:]).abs().flatten(1).mean(1)
    b = (tz[:3] - tz[3:]).abs().mean(1)
    tvalue = (1 / (a / b + 1e-5)).mean()
    (dloss * tvalue).backward()
    assert value == pytest.approx(tvalue.item(), rel=1e-12)
    np.testing.assert_allclose(grad, t.grad.numpy(), rtol=1e-10, atol=1e-14)


def test_paired_labels():
    np.testing.assert_array_equal(paired_labels([3, 1, 4, 1, 5]), [3, 1, 3, 1, 5])
    np.testing.assert_array_equal(paired_labels(np.arange(6)), [0, 1, 2, 0, 1, 2])


@pytest.fixture(scope="module")
def data():
    return prepare_synthetic(n_per_class=3, actions=(9, 24, 27, 35), progress=False)


def g_gradients(data, weight):
    """G's parameter gradients after one train_step on paired labels, D frozen; and what it used."""
    # Without the joint noise: G called outside a trainer would draw it afresh at every call.
    config = get_preset("tiny", dim_z=6, width=8, d_width=2, batch_size=6, dtype="float64",
                        g_mode_seeking=0.0, g_noise=False)
    G, D = build_models(config, data.num_classes, np.random.default_rng(0))
    G.codec = Codec.of(data)  # the kinematic output decodes with it
    rng = np.random.default_rng(1)
    x, y = data.images[:6].astype(np.float64), data.labels[:6]
    z = rng.standard_normal((6, 6))
    y_fake = paired_labels(y)
    train_step(G, D, Frozen(G.parameters()), Frozen(D.parameters()), BCELoss(), x, y, z, y_fake=y_fake,
               seeking=ModeSeeking(), seeking_weight=weight)
    return {k: p.grad.copy() for k, p in G.named_parameters()}, (G, D, z, y_fake)


def test_g_step_scores_the_fakes_under_the_paired_labels(data):
    grads, (G, D, z, y_fake) = g_gradients(data, 0.0)
    bce = BCELoss()

    def loss():  # the G step's loss (D does not move)
        value = bce(D(G(z, y_fake), y_fake), np.ones(6))
        G.clear_cache()
        D.clear_cache()
        return float(value)

    checked = check_parameter_grads(G, grads, loss, np.random.default_rng(2))
    assert checked >= 9


def test_g_gradient_adds_the_weighted_term_through_g(data):
    # Finite differences of the whole G loss cross the kinks of |.| (at init the paired images are
    # nearly equal, so many differences lie within eps of 0): the term's own gradient is checked
    # above element by element, and here it reaches G's parameters by G's backward, with its weight.
    with_term, (G, _, z, y_fake) = g_gradients(data, 0.3)
    without, _ = g_gradients(data, 0.0)
    for p in G.parameters():
        p.grad[...] = 0
    fake = G(z, y_fake)  # the same fakes: D was frozen, G has not moved
    G.backward(ModeSeeking()(fake, z)[1])
    scale = max(np.abs(g).max() for g in with_term.values())
    for name, p in G.named_parameters():  # equal up to the round-off of sums of that size
        np.testing.assert_allclose(with_term[name], without[name] + 0.3 * p.grad, rtol=1e-10,
                                   atol=1e-13 * scale, err_msg=name)
    assert any(np.abs(p.grad).max() > 1e-3 for p in G.parameters())


def test_the_trainer_pairs_labels_and_draws_nothing_more(data):
    x, y = data.images[:12], data.labels[:12]
    small = dict(dim_z=6, width=8, d_width=2, batch_size=12, seed=3)
    on = GANTrainer(get_preset("tiny", g_mode_seeking=1.0, **small), data.num_classes, Codec.of(data))
    off = GANTrainer(get_preset("tiny", g_mode_seeking=0.0, **small), data.num_classes, Codec.of(data))
    on.step(x, y)
    off.step(x, y)
    assert on.rng.bit_generator.state == off.rng.bit_generator.state
    assert not np.allclose(on.G.state_dict()["project.weight"], off.G.state_dict()["project.weight"])


def test_a_negative_weight_is_refused():
    with pytest.raises(ValueError, match="g_mode_seeking must be 0"):
        get_preset("tiny", g_mode_seeking=-1.0)
