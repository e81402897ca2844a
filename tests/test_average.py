"""The averaged generator: the moving average itself, its standing BatchNorm statistics, the trainer's use."""
import copy

import numpy as np
import pytest

from minigan.data.codec import Codec
from minigan.data.prepare import prepare_synthetic
from minigan.models import ConvTransposeGenerator, Generator, LabelledGenerator
from minigan.nn import BatchNorm2d
from minigan.train import GANTrainer, get_preset
from minigan.train.average import standing_statistics, update_average


def test_update_is_the_exponential_moving_average(rng):
    avg = Generator(dim_z=4, num_classes=3, width=8, rng=np.random.default_rng(1)).double()
    model = Generator(dim_z=4, num_classes=3, width=8, rng=np.random.default_rng(2)).double()
    start = {n: p.data.copy() for n, p in avg.named_parameters()}
    targets = []
    for _ in range(3):  # three steps towards a model that moves each time
        for p in model.parameters():
            p.data = p.data + rng.standard_normal(p.shape)
        targets.append({n: p.data.copy() for n, p in model.named_parameters()})
        update_average(avg, model, 0.9)
    for name, p in avg.named_parameters():
        expected = 0.9**3 * start[name] + sum(0.1 * 0.9 ** (2 - i) * t[name] for i, t in enumerate(targets))
        np.testing.assert_allclose(p.data, expected, rtol=1e-12, atol=1e-12, err_msg=name)
    assert avg.project.weight.data.dtype == np.float64


def test_standing_statistics_average_the_batch_statistics():
    G = Generator(dim_z=5, num_classes=3, width=16, rng=np.random.default_rng(3)).double()
    norms = [m for m in G.modules() if isinstance(m, BatchNorm2d)]
    G.eval()  # a caller in eval mode gets eval mode back, and the momenta are kept
    # The reference: record each layer's batch mean and (unbiased) variance in 4 passes.
    ref = copy.deepcopy(G)
    ref_norms = [m for m in ref.modules() if isinstance(m, BatchNorm2d)]
    rng = np.random.default_rng(7)
    labels = np.arange(6) % 3
    sums = [[0.0, 0.0] for _ in norms]
    for _ in range(4):
        z = rng.standard_normal((6, 5))
        for m in ref_norms:
            m.reset_running_stats()
            m.momentum = 1.0  # running statistics = this batch's statistics
        ref.train()
        ref(z, labels)
        for s, m in zip(sums, ref_norms):
            s[0] = s[0] + m.running_mean / 4
            s[1] = s[1] + m.running_var / 4
        labels = np.roll(labels, 1)
    standing_statistics(G, seed=7, n_batches=4, batch_size=6)
    assert not G.training and all(m.momentum == 0.1 for m in norms)
    assert all(m._cache is None for m in G.modules())  # the passes' caches are not kept
    for (mean, var), m in zip(sums, norms):
        np.testing.assert_allclose(m.running_mean, mean, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(m.running_var, var, rtol=1e-12)
        assert int(m.num_batches_tracked) == 4


@pytest.mark.parametrize("make", [
    lambda rng: Generator(dim_z=5, num_classes=3, width=16, rng=rng),
    lambda rng: LabelledGenerator(dim_z=5, num_classes=3, width=16, rng=rng),
    lambda rng: ConvTransposeGenerator(dim_z=5, num_classes=3, width=16, rng=rng),
])
def test_standing_statistics_stop_after_the_last_norm_with_the_same_bits(make):
    # The passes end at the last block with a batch norm: the statistics are those of whole
    # forward passes, to the last bit, and the partial pass is the full one's intermediate.
    G = make(np.random.default_rng(3))
    full = copy.deepcopy(G)
    object.__setattr__(full, "through_last_norm", full.forward)  # the whole forward, as before
    standing_statistics(G, seed=7, n_batches=3, batch_size=6)
    standing_statistics(full, seed=7, n_batches=3, batch_size=6)
    buffers = dict(G.named_buffers())
    assert any(name.endswith("running_var") for name in buffers)
    for name, value in full.named_buffers():
        np.testing.assert_array_equal(buffers[name], value, err_msg=name)
    z, labels = np.random.default_rng(1).standard_normal((4, 5)).astype(np.float32), np.arange(4) % 3
    G.eval()
    h = G.through_last_norm(z, labels)  # (4, 2, 32, 32): the output of block 2, before the last block
    assert h.shape == (4, G.channels[3], 32, 32)
    last = G.blocks[3]
    image = last(h, labels) if isinstance(G, LabelledGenerator) else last(h)
    np.testing.assert_array_equal(image, G(z, labels))
    G.clear_cache()


@pytest.fixture(scope="module")
def data():
    return prepare_synthetic(n_per_class=3, actions=(9, 27), progress=False)


def test_the_trainer_averages_after_each_step_and_samples_from_the_average(data):
    config = get_preset("tiny", dim_z=8, width=8, d_width=2, batch_size=4, seed=5, ema=0.5)
    t = GANTrainer(config, data.num_classes, Codec.of(data))
    before = t.G_avg.project.weight.data.copy()
    np.testing.assert_array_equal(before, t.G.project.weight.data)  # it starts at G's initial weights
    t.step(data.images[:4], data.labels[:4])
    expected = 0.5 * before + 0.5 * t.G.project.weight.data
    np.testing.assert_allclose(t.G_avg.project.weight.data, expected, rtol=1e-6)
    G = t.sampler()
    assert G is t.G_avg
    measured = G.blocks[0][3].running_mean.copy()
    assert t.sampler().blocks[0][3].running_mean is G.blocks[0][3].running_mean  # not measured again
    t.step(data.images[:4], data.labels[:4])
    assert not np.array_equal(t.sampler().blocks[0][3].running_mean, measured)  # new weights, new statistics
