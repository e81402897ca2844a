"""One training step of the conditional DC-GAN and the object that holds a run's state.

Each step trains D, then G, on one batch of real pseudo-images `x` with their labels `y`:

    Loss_D = BCE(D(x, y), 1) + BCE(D(G(z, y), y), 0)        = -log D(x) - log(1 - D(G(z)))
    Loss_G = BCE(D(G(z, y), y), 1)                          = -log D(G(z))

`z ~ N(0, I)` is drawn fresh for every batch; the fake images are asked for the real batch's labels,
so D sees real and fake images of the same classes (with `config.g_mode_seeking`, for the first
half of them twice: `mode_seeking.paired_labels`). G runs forward once; D runs three times (real,
fake, and fake again after its own update), each forward followed by its backward, because a module
keeps the cache of one forward pass only.

With `config.ema` the trainer also keeps an average of G's weights (`average.py`), and sample grids,
evaluations and the generator a checkpoint is sampled from are that average: `trainer.sampler()`.
"""
import copy
import ctypes
import ctypes.util

import numpy as np

from minigan.data.codec import codec_from_info
from minigan.models.generator import IMAGE_SIZE
from minigan.nn import BCELoss
from minigan.optim import Adam
from minigan.skeleton import NUM_JOINTS
from minigan.train import checkpoint as ckpt_io
from minigan.train.average import standing_statistics, update_average
from minigan.train.bone_penalty import BonePenalty
from minigan.train.build import build_models
from minigan.train.mode_seeking import ModeSeeking, paired_labels, share_pairs
from minigan.train.presets import TrainConfig
from minigan.train.r1 import r1_gradient


def _check_finite(name, value):
    if not np.all(np.isfinite(value)):
        raise FloatingPointError(f"{name} is not finite")


_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters (malloc.h)


def reuse_large_buffers():
    """Let glibc's malloc keep freed large blocks for the next step (Linux; elsewhere a no-op).

    A `paper` step allocates and frees the same ~70 MB activations every step. Above glibc's mmap
    threshold (at most 32 MB) each is a fresh mapping whose ~17,000 pages fault in, zeroed, on first
    touch; with the thresholds raised they are heap blocks that the next step reuses. Saves those
    page faults (~10% of a paper step measured on a loaded 2-core machine) for ~90 MB more peak memory.
    Returns whether the setting took effect.
    """
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc
        return False
    return bool(mallopt(_M_MMAP_THRESHOLD, 1 << 30) and mallopt(_M_TRIM_THRESHOLD, 1 << 31))


def train_step(G, D, opt_g, opt_d, criterion, x, y, z, penalty=None, penalty_weight=0.0, y_wrong=None,
               mismatch_weight=0.0, y_fake=None, seeking=None, seeking_weight=0.0, r1_gamma=0.0, noise=None):
    """One D update then one G update. Shapes: x (N, 3, 64, 64), y (N,) int, z (N, dim_z).

    `penalty` (images -> (value, dimages)), optional: added to G's loss with `penalty_weight`.
    `y_wrong` (N,) int, optional: labels unlike `y`; D then also learns to call the real images
    with these labels fake, with weight `mismatch_weight` (a matching-aware discriminator, Reed et
    al., "Generative Adversarial Text to Image Synthesis", ICML 2016). Not in the paper.
    `y_fake` (N,) int, optional: the labels G is asked for (default: `y`, the real batch's).
    `seeking` ((images, z) -> (value, dimages)), optional: added to G's loss with `seeking_weight`
    (the mode-seeking term, `mode_seeking.py`).
    `r1_gamma` > 0: D's step also takes the gradient of the R1 penalty with this gamma (`r1.py`).
    `noise` (N, 3, 64, 25), optional: the draws of G's joint noise (`models/joint_noise.py`).

    Returns {"loss_d", "loss_g", "d_real", "d_fake"} as floats (d_*: mean D output before D's update).
    Raises FloatingPointError as soon as an output or a loss is NaN or infinite.
    """
    ones = np.ones(len(y), dtype=x.dtype)  # (N,)
    zeros = np.zeros(len(y), dtype=x.dtype)  # (N,)

    # -- D step: real batch labelled 1, fake batch labelled 0 -------------------------------------
    opt_d.zero_grad()  # the previous D step's gradients (the G step adds none to D's)
    p_real = D(x, y)  # (N,)
    _check_finite("D(x)", p_real)
    loss_real = criterion(p_real, ones)
    D.backward(criterion.backward(1.0), input_grad=False)  # D's step needs no gradient of its input
    loss_wrong = 0.0
    if y_wrong is not None:
        # A realistic motion under another class's label is fake too: without this D may accept
        # any realistic motion for a class (a still body for "kicking"), and G may produce one.
        p_wrong = D(x, y_wrong)  # (N,)
        _check_finite("D(x) with wrong labels", p_wrong)
        loss_wrong = mismatch_weight * float(criterion(p_wrong, zeros))
        D.backward(criterion.backward(mismatch_weight), input_grad=False)
    if y_fake is None:
        y_fake = y
    fake = G(z, y_fake, noise=noise)  # (N, 3, 64, 64); G's cache is kept for its own backward below
    _check_finite("G(z)", fake)
    p_fake = D(fake, y_fake)  # (N,)
    _check_finite("D(G(z))", p_fake)
    loss_fake = criterion(p_fake, zeros)
    D.backward(criterion.backward(1.0), input_grad=False)  # D's step ignores G: no input gradient
    loss_d = float(loss_real) + float(loss_fake) + loss_wrong
    _check_finite("Loss_D", loss_d)
    if r1_gamma:
        _check_finite("the R1 penalty", r1_gradient(D, x, y, r1_gamma))  # adds to D's gradients
    opt_d.step()

    # -- G step: the same fakes, scored by the updated D, labelled 1 ------------------------------
    opt_g.zero_grad()
    p_fake_g = D(fake, y_fake)  # (N,)
    _check_finite("D(G(z)) in the G step", p_fake_g)
    loss_g = float(criterion(p_fake_g, ones))
    _check_finite("Loss_G", loss_g)
    with D.parameter_grads_off():  # G's step needs dL/d(fake) only: D's weight-gradient products are skipped
        dfake = D.backward(criterion.backward(1.0))  # (N, 3, 64, 64)
    if penalty is not None:
        _, dpenalty = penalty(fake)  # (N, 3, 64, 64)
        dfake = dfake + penalty_weight * dpenalty
    if seeking is not None:
        _, dseeking = seeking(fake, z)  # (N, 3, 64, 64)
        dfake = dfake + seeking_weight * dseeking
    G.backward(dfake)
    opt_g.step()
    return {"loss_d": loss_d, "loss_g": loss_g, "d_real": float(p_real.mean()),
            "d_fake": float(p_fake.mean())}


class GANTrainer:
    """The two models, their Adam states, the run's generator and the counters: all a checkpoint holds."""

    def __init__(self, config, num_classes, codec=None):
        """`codec`: the data's (`Codec.of(dataset)`), which G decodes with: its kinematic output and
        the bone penalty need it; `train()` sets `G.codec` itself."""
        self.config = config
        self.num_classes = int(num_classes)
        self.rng = np.random.default_rng(config.seed)
        self.G, self.D = build_models(config, self.num_classes, self.rng)
        self.G.codec = codec
        # The average starts at G's initial weights; copying draws nothing from the run's generator.
        self.G_avg = copy.deepcopy(self.G) if config.ema else None
        self._avg_statistics_stale = True
        self._bone_penalty = None  # made from G's codec at the first step that needs it
        betas = (config.beta1, config.beta2)
        self.opt_g = Adam(self.G.parameters(), lr=config.lr, betas=betas)
        self.opt_d = Adam(self.D.parameters(), lr=config.lr, betas=betas)
        self.criterion = BCELoss()
        self.epoch = 0  # completed epochs
        self.iteration = 0  # completed steps
        self.epoch_order = None  # the shuffle of the epoch in progress (None at an epoch boundary)
        self.epoch_batch = 0  # the next batch of that epoch

    def step(self, x, y):
        z = self.rng.standard_normal((len(y), self.config.dim_z)).astype(self.config.dtype)  # (N, dim_z)
        penalty = None
        if self.config.bone_weight:
            if self._bone_penalty is None:
                if self.G.codec is None:
                    raise ValueError("GANTrainer: bone_weight needs the data's codec to decode bones: set "
                                     "trainer.G.codec = Codec.of(dataset) (train() does)")
                self._bone_penalty = BonePenalty(self.G.codec, np.dtype(self.config.dtype))
            penalty = self._bone_penalty
        y_wrong = None
        if self.config.d_mismatch:
            # Drawn after z, only when the option is on: runs without it keep their random stream.
            shift = self.rng.integers(1, self.num_classes, size=len(y))  # (N,) never 0: always another class
            y_wrong = (np.asarray(y) + shift) % self.num_classes  # (N,)
        y_fake, seeking = None, None
        if self.config.g_mode_seeking:  # each label twice, with two codes: draws nothing
            y_fake, seeking = paired_labels(y), ModeSeeking()
        noise = None
        if self.config.g_noise and self.iteration < self.config.g_noise_from:
            # Held off: zero draws give the scales a zero gradient, so they stay at zero and G is the
            # one without noise; nothing is drawn, so until then the run is the run without the option.
            # Adam's bias correction has mostly worn off by the step they start, so their first updates are
            # ~13x the learning rate at step 1200 (beta1 0.5, beta2 0.999): 0.7 cm at the tiny preset's.
            noise = np.zeros((len(y), 3, IMAGE_SIZE, NUM_JOINTS), dtype=self.config.dtype)  # (N, 3, 64, 25)
        elif self.config.g_noise:  # drawn last, only with the option: runs without it keep their stream
            noise = self.G.noise_draws(len(y), self.rng)  # (N, 3, 64, 25)
            if seeking is not None:  # a pair shares its draws: the noise cannot set the pair apart
                share_pairs(noise)
        stats = train_step(self.G, self.D, self.opt_g, self.opt_d, self.criterion, x, y, z, penalty,
                           self.config.bone_weight, y_wrong, self.config.d_mismatch, y_fake, seeking,
                           self.config.g_mode_seeking, self.config.r1_gamma_at(self.iteration), noise)
        if self.G_avg is not None:
            update_average(self.G_avg, self.G, self.config.ema)
            self._avg_statistics_stale = True
        return stats

    def sampler(self):
        """The generator to sample and evaluate: the average of G's weights when the run keeps one
        (its BatchNorm statistics measured for the current weights), otherwise G."""
        if self.G_avg is None:
            return self.G
        self.G_avg.codec = self.G.codec  # before the statistics: a kinematic output needs it
        if self._avg_statistics_stale:
            standing_statistics(self.G_avg, seed=self.config.seed)
            self._avg_statistics_stale = False
        return self.G_avg

    def to_checkpoint(self, data_info, measure=False):
        """The run as a `Checkpoint`. The averaged generator's BatchNorm statistics are measured first
        only with `measure` (or when they already are): otherwise they are saved as stale, and whoever
        samples from the checkpoint measures them, with the same result."""
        if measure:
            self.sampler()
        return ckpt_io.Checkpoint(
            generator=self.G.state_dict(), discriminator=self.D.state_dict(),
            opt_g=self.opt_g.state_dict(), opt_d=self.opt_d.state_dict(),
            rng_state=self.rng.bit_generator.state, epoch=self.epoch, iteration=self.iteration,
            config=self.config.to_dict(), data=data_info, epoch_order=self.epoch_order,
            epoch_batch=self.epoch_batch,
            generator_avg=None if self.G_avg is None else self.G_avg.state_dict(),
            generator_avg_measured=not self._avg_statistics_stale,
        )

    def load_checkpoint(self, ck):
        if (ck.generator_avg is None) != (self.G_avg is None):
            has = "has no" if ck.generator_avg is None else "has an"
            raise ValueError(f"the checkpoint {has} averaged generator but its config says "
                             f"ema={self.config.ema}")
        self.G.load_state_dict(ck.generator)
        if self.G_avg is not None:
            self.G_avg.load_state_dict(ck.generator_avg)
            self._avg_statistics_stale = not ck.generator_avg_measured
        self.D.load_state_dict(ck.discriminator)
        self.opt_g.load_state_dict(ck.opt_g)
        self.opt_d.load_state_dict(ck.opt_d)
        self.rng.bit_generator.state = ck.rng_state
        self.epoch, self.iteration = ck.epoch, ck.iteration
        self.epoch_order, self.epoch_batch = ck.epoch_order, ck.epoch_batch
        return self

    @classmethod
    def from_checkpoint(cls, ck, epochs=None):
        """Rebuild the run of `ck`; `epochs` may extend (or shorten) its planned length."""
        config = TrainConfig.from_dict(ck.config).replace(epochs=epochs)
        return cls(config, len(ck.data["actions"]), codec_from_info(ck.data)).load_checkpoint(ck)
