"""The averaged generator: an exponential moving average of G's weights, to sample from.

    G_avg <- decay * G_avg + (1 - decay) * G            after every training step (parameters only)

GAN training does not settle on a point: G keeps circling as D moves, and which classes come out
right changes from one epoch to the next. The average over the last ~1 / (1 - decay) steps sits
nearer the middle of that circle (Yazici et al., "The Unusual Effectiveness of Averaging in GAN
Training", ICLR 2019; BigGAN and StyleGAN sample from such an average). The paper does not average.

BatchNorm's running statistics are not averaged: the statistics of averaged weights are not the
average of the statistics (early in training, when the weights move fast, they are far from it, and
samples with averaged statistics come out flat). They are measured afresh instead, "standing
statistics" as BigGAN calls them: a plain average of batch statistics over a few batches of z and
labels from a generator seeded with the run's seed, so the result is the same on every call.
"""
import numpy as np

from minigan.nn import BatchNorm2d

STANDING_BATCHES = 16
STANDING_BATCH_SIZE = 64


def update_average(average, model, decay):
    """In place: every parameter of `average` moves (1 - decay) of the way to `model`'s."""
    for pa, p in zip(average.parameters(), model.parameters()):
        pa.data += (1.0 - decay) * (p.data - pa.data)  # the same dtype as the weights


def standing_statistics(generator, seed, n_batches=STANDING_BATCHES, batch_size=STANDING_BATCH_SIZE):
    """Reset the running statistics of every BatchNorm2d of `generator` to the average of the batch
    statistics of `n_batches` forward passes in training mode; modes and momenta come back as they were.

    The labels cycle through the classes, so every class weighs the same. Returns `generator`.
    """
    rng = np.random.default_rng(seed)
    norms = [m for m in generator.modules() if isinstance(m, BatchNorm2d)]
    momenta = [m.momentum for m in norms]
    labels = np.arange(batch_size) % generator.num_classes  # (B,)
    with generator.modes_kept():
        try:
            for m in norms:
                m.reset_running_stats()
                m.momentum = None  # torch's cumulative average: each batch counts 1 / n_batches
            generator.train()
            # The layers after the last batch norm change no statistic: the forward stops there.
            forward = getattr(generator, "through_last_norm", generator)
            for _ in range(n_batches):
                z = rng.standard_normal((batch_size, generator.dim_z)).astype(generator.dtype)  # (B, dim_z)
                forward(z, labels)
                labels = np.roll(labels, 1)
        finally:
            for m, momentum in zip(norms, momenta):
                m.momentum = momentum
            generator.clear_cache()  # no backward follows these passes
    return generator
