"""`d_mismatch`: D also learns that real images under wrong labels are fake (a matching-aware D)."""
import numpy as np
import pytest
from step_checks import Frozen, check_parameter_grads

from minigan.data.codec import Codec
from minigan.data.prepare import prepare_synthetic
from minigan.nn import BCELoss
from minigan.train import GANTrainer, get_preset
from minigan.train.build import build_models
from minigan.train.trainer import train_step


@pytest.fixture(scope="module")
def data():
    return prepare_synthetic(n_per_class=3, actions=(9, 24, 27, 35), progress=False)


def test_d_gradient_is_that_of_the_three_term_loss(data):
    # The plain G of the earlier tiny preset: with the label planes in G's blocks this small G's fakes
    # put D's first-layer units at LeakyReLU's kink, where centred differences are off by O(eps).
    config = get_preset("tiny", dim_z=6, width=8, d_width=2, batch_size=6, dtype="float64", d_mismatch=0.7,
                        g_labels=False, g_mode_seeking=0.0)
    G, D = build_models(config, data.num_classes, np.random.default_rng(0))
    G.codec = Codec.of(data)  # the kinematic output decodes with it
    rng = np.random.default_rng(1)
    x, y = data.images[:6].astype(np.float64), data.labels[:6]
    z = rng.standard_normal((6, 6))
    y_wrong = (y + rng.integers(1, data.num_classes, size=6)) % data.num_classes
    bce = BCELoss()
    train_step(G, D, Frozen(G.parameters()), Frozen(D.parameters()), bce, x, y, z, y_wrong=y_wrong,
               mismatch_weight=0.7)

    def loss():  # the D step's loss with the same fakes (G does not move)
        fake = G(z, y)
        G.clear_cache()
        ones, zeros = np.ones(6), np.zeros(6)
        value = bce(D(x, y), ones) + bce(D(fake, y), zeros) + 0.7 * bce(D(x, y_wrong), zeros)
        D.clear_cache()
        return float(value)

    grads = {name: p.grad for name, p in D.named_parameters()}
    checked = check_parameter_grads(D, grads, loss, rng)
    assert checked >= 9 and any(np.any(p.grad) for p in D.parameters())


def test_wrong_labels_are_other_classes_and_off_draws_nothing_more(data):
    x, y = data.images[:12], data.labels[:12]
    small = dict(dim_z=6, width=8, d_width=2, batch_size=12, seed=3, g_mode_seeking=0.0)
    on = GANTrainer(get_preset("tiny", d_mismatch=1.0, **small), data.num_classes, Codec.of(data))
    off = GANTrainer(get_preset("tiny", d_mismatch=0.0, **small), data.num_classes, Codec.of(data))
    assert on.rng.bit_generator.state == off.rng.bit_generator.state  # the same models were drawn
    expected = np.random.default_rng()
    expected.bit_generator.state = off.rng.bit_generator.state
    expected.standard_normal((12, 6))  # what `off` draws in a step: z only (its stream is unchanged)
    off.step(x, y)
    assert off.rng.bit_generator.state == expected.bit_generator.state
    shift = expected.integers(1, data.num_classes, size=12)  # `on` then draws the label shifts
    assert np.all(shift % data.num_classes != 0)
    on.step(x, y)
    assert on.rng.bit_generator.state == expected.bit_generator.state
    # The term moves D: the two runs' discriminators differ after one step, their G's draws do not.
    assert not np.allclose(on.D.state_dict()["blocks.0.0.weight"], off.D.state_dict()["blocks.0.0.weight"])


def test_a_negative_weight_is_refused():
    with pytest.raises(ValueError, match="d_mismatch must be 0"):
        get_preset("tiny", d_mismatch=-0.5)
