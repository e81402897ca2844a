"""Training configurations: the paper's setting and a tiny one that trains on two CPU cores in minutes.

A `TrainConfig` holds every number a run depends on. It is saved in each checkpoint (as JSON), so
`--resume` and `minigan sample` rebuild exactly the models that were trained.
"""
import dataclasses

import numpy as np

from minigan.models.generator import block_channels
from minigan.nn.functional.resample import UPSAMPLE_MODES

GENERATORS = ("upsample", "convtranspose")


@dataclasses.dataclass
class TrainConfig:
    """Hyper-parameters of one run (paper section 3.5 and Appendix A for the defaults).

    `width` is the generator's widest layer (512 in the paper: 512 -> 256 -> 128 -> 64 -> 3);
    `g_channels`, when not empty, the input channels of its four blocks instead of that halving
    (four numbers, the first of them the width it sets; not in the paper);
    `d_width` the discriminator's first layer (64 in the paper: 64 -> 128 -> 256 -> 512 -> 1).
    `n_per_class` and `data_seed` only matter when `data` is empty: the embedded synthetic motions
    are then generated in memory, `n_per_class` per action, and regenerated identically on resume.
    Options that are not in the paper are off in its preset: `d_projection` adds the class
    projection term to D (`models/projection.py`), `ema` > 0 samples and evaluates an average
    of G's weights with that decay per step (`train/average.py`), and those below `ema`.
    """

    preset: str = "paper"
    dim_z: int = 100
    width: int = 512
    d_width: int = 64
    generator: str = "upsample"  # "convtranspose": the DC-GAN baseline of section 4.3
    upsample: str = "bilinear"  # "nearest"; "bilinear-h": bilinear along time only (not in the paper)
    batch_size: int = 64
    lr: float = 2e-4  # the paper's
    beta1: float = 0.5  # DC-GAN's convention; the paper does not give Adam's betas
    beta2: float = 0.999
    epochs: int = 200
    seed: int = 0
    data: str = ""  # a prepared `.npz` dataset; "" for the embedded synthetic motions
    n_per_class: int = 200
    data_seed: int = 0
    evaluate_every: int = 0  # 0: no evaluation; the paper computes FID every 50 epochs
    sample_every: int = 1  # epochs between sample grids (0: none); the last epoch always gets one
    dtype: str = "float32"
    d_projection: bool = False
    ema: float = 0.0  # decay of the averaged generator; 0: sample from G itself, as the paper
    g_labels: bool = False  # the label planes in every generator block (the paper's further work); off
    d_mbstd: int = 0  # group size of D's minibatch-standard-deviation channel; 0: off
    bone_weight: float = 0.0  # weight of the bone-stretch penalty in G's loss (`bone_penalty.py`); 0: off
    d_mismatch: float = 0.0  # weight of D's real-images-with-wrong-labels term (`trainer.py`); 0: off
    g_mode_seeking: float = 0.0  # weight of the mode-seeking term in G's loss (`mode_seeking.py`); 0: off
    d_r1: float = 0.0  # gamma of the R1 penalty on D's logit at the real images (`r1.py`); 0: off
    d_r1_every: int = 16  # steps between R1 penalty passes (gamma scaled by it: StyleGAN2's lazy R1)
    g_kinematic: str = "off"  # G's output through bones that keep their length: "own" or "data" lengths
    # (`models/kinematic.py`); "off"
    g_noise: bool = False  # sensor-like noise on G's joints at a learned level (`models/joint_noise.py`)
    g_noise_from: int = 0  # the step from which G's joint noise is drawn (zero draws before it); 0: all
    g_noise_cap: float = 0.0  # G's joint noise scales bounded at this x the data's tremble; 0: no bound
    g_channels: tuple = ()  # the input channels of G's four blocks, e.g. (160, 80, 16, 8); (): the halving
    keep_every: int = 0  # epochs between kept snapshot checkpoints (`snapshots.py`); 0: keep none

    def __post_init__(self):
        if self.g_channels:  # a list from JSON, a tuple in code; the first entry is the width
            self.g_channels = block_channels("TrainConfig: g_channels", self.g_channels[0], self.g_channels)
            self.width = self.g_channels[0]
        else:
            self.g_channels = ()
        for name in ("dim_z", "width", "d_width", "batch_size", "epochs", "n_per_class"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"TrainConfig: {name} must be at least 1, got {getattr(self, name)}")
        if self.batch_size < 2:
            raise ValueError("TrainConfig: batch_size must be at least 2 (BatchNorm needs more than one "
                             f"sample), got {self.batch_size}")
        if self.width < 8:
            raise ValueError(f"TrainConfig: width must be at least 8 (it is halved three times), "
                             f"got {self.width}")
        if not self.lr > 0:
            raise ValueError(f"TrainConfig: lr must be positive, got {self.lr}")
        if self.generator not in GENERATORS:
            raise ValueError(f"TrainConfig: generator must be one of {GENERATORS}, got {self.generator!r}")
        if self.upsample not in UPSAMPLE_MODES:
            raise ValueError(f"TrainConfig: upsample must be one of {UPSAMPLE_MODES}, got {self.upsample!r}")
        if self.dtype not in ("float32", "float64"):
            raise ValueError(f"TrainConfig: dtype must be 'float32' or 'float64', got {self.dtype!r}")
        if self.sample_every < 0:
            raise ValueError(f"TrainConfig: sample_every must be 0 (off) or positive, "
                             f"got {self.sample_every}")
        if not 0 <= self.ema < 1:
            raise ValueError(f"TrainConfig: ema must lie in [0, 1) (0: off), got {self.ema}")
        if self.g_labels and self.generator != "upsample":
            raise ValueError("TrainConfig: g_labels needs the upsample generator")
        if self.d_mbstd < 0 or self.d_mbstd == 1:
            raise ValueError(f"TrainConfig: d_mbstd must be 0 (off) or a group size of 2 or more, "
                             f"got {self.d_mbstd}")
        if not self.bone_weight >= 0:
            raise ValueError(f"TrainConfig: bone_weight must be 0 (off) or positive, got {self.bone_weight}")
        if not self.d_mismatch >= 0:
            raise ValueError(f"TrainConfig: d_mismatch must be 0 (off) or positive, got {self.d_mismatch}")
        if not self.d_r1 >= 0:
            raise ValueError(f"TrainConfig: d_r1 must be 0 (off) or positive, got {self.d_r1}")
        if not (isinstance(self.d_r1_every, int) and self.d_r1_every >= 1):
            raise ValueError(f"TrainConfig: d_r1_every must be a positive integer, got {self.d_r1_every!r}")
        if self.d_r1 and self.d_mbstd:
            # The channel's square root makes D so curved that the penalty's float32 central
            # difference (`r1.py`) is off by O(1) at any step rounding allows.
            raise ValueError("TrainConfig: d_r1 and d_mbstd cannot be combined (the R1 gradient's "
                             "finite difference is not accurate through the minibatch-std channel; "
                             "with the tiny preset, give --d-r1 0 for --d-mbstd)")
        if not (isinstance(self.g_noise_from, int) and self.g_noise_from >= 0):
            raise ValueError(f"TrainConfig: g_noise_from must be a step number, 0 or more, "
                             f"got {self.g_noise_from!r}")
        if self.g_noise_from and not self.g_noise:
            raise ValueError(f"TrainConfig: g_noise_from={self.g_noise_from} holds off a joint noise this "
                             "run does not have: give g_noise=True (--g-noise) too, or g_noise_from=0")
        if not (self.g_noise_cap >= 0 and np.isfinite(self.g_noise_cap)):
            raise ValueError(f"TrainConfig: g_noise_cap must be 0 (no bound) or positive, "
                             f"got {self.g_noise_cap}")
        if self.g_noise_cap and not self.g_noise:
            raise ValueError(f"TrainConfig: g_noise_cap={self.g_noise_cap} bounds a joint noise this run "
                             "does not have: give g_noise=True (--g-noise) too, or g_noise_cap=0")
        if not self.g_mode_seeking >= 0:
            raise ValueError(f"TrainConfig: g_mode_seeking must be 0 (off) or positive, "
                             f"got {self.g_mode_seeking}")
        if self.g_kinematic not in ("off", "own", "data"):
            raise ValueError(f"TrainConfig: g_kinematic must be 'off', 'own' or 'data', "
                             f"got {self.g_kinematic!r}")
        if self.keep_every < 0:
            raise ValueError(f"TrainConfig: keep_every must be 0 (off) or positive, got {self.keep_every}")
        if self.evaluate_every < 0:
            raise ValueError(f"TrainConfig: evaluate_every must be 0 (off) or positive, "
                             f"got {self.evaluate_every}")

    def to_dict(self):
        """The fields as JSON keeps them (g_channels a list), so a saved config reads back equal."""
        return {**dataclasses.asdict(self), "g_channels": list(self.g_channels)}

    @classmethod
    def from_dict(cls, d):
        known = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in known})

    def r1_gamma_at(self, iteration):
        """The R1 penalty's gamma at the step after `iteration` completed ones: d_r1 * d_r1_every at
        every d_r1_every-th step, 0 between (StyleGAN2's lazy regularisation, the same on average)."""
        if self.d_r1 and iteration % self.d_r1_every == 0:
            return self.d_r1 * self.d_r1_every
        return 0.0

    def replace(self, **changes):
        """A copy with `changes` applied; None values are ignored (unset command-line options).
        Turning the joint noise off turns its hold-off and its cap off too (`g_noise_from` and
        `g_noise_cap` then mean nothing), so `--no-g-noise` alone works on a preset that holds its noise
        off or caps it; either given with it is an error."""
        changes = {k: v for k, v in changes.items() if v is not None}
        if changes.get("g_noise") is False and "g_noise_from" not in changes:
            changes["g_noise_from"] = 0
        if changes.get("g_noise") is False and "g_noise_cap" not in changes:
            changes["g_noise_cap"] = 0.0
        return dataclasses.replace(self, **changes)


PRESETS = {
    # Appendix A and section 3.5: batch 64, Adam 2e-4, 200 epochs. The paper's 2.86 M (G) + 2.83 M (D)
    # parameters are for NTU's 60 classes; on the 10 synthetic actions the same widths give
    # 2.45 M + 2.78 M (the label inputs of G's projection and D's first conv shrink).
    "paper": TrainConfig(preset="paper"),
    # The embedded synthetic motions on 2 CPU cores, data preparation included, in about 4 minutes.
    # lr 5e-4, one of the paper's section 4.5 settings: in an earlier preset's 1000 steps, 2e-4 lagged.
    # G's widths 96 -> 48 -> 24 -> 12 -> 3 against D's 8 -> 16 -> 32 -> 64, at batch 32 for 32 epochs
    # (1600 steps): G at width 64 and batch 64 for 40 epochs (1000 steps), the preset before, met D at
    # equal strength but recognised 0.862 +- 0.053 on seeds 0-6 against 0.910 +- 0.015 (0.900 +- 0.023
    # on seeds 0-11), in 1.08x the time (results/tiny_preset/, "Conditional batch norm, batch 32, ...").
    # A D this narrow hears the label planes of its input faintly, and G's classes swap from epoch
    # to epoch: the projection term and the averaged G (decay 0.99, ~100 steps) make them hold.
    # D also learns that real motions under a wrong label are fake (matching-aware), G hears the label
    # in every block, and a mode-seeking term keeps two codes of one label apart: measured over five
    # seeds in results/tiny_preset/ (sections "Combinations" and "Mode seeking"). G's output goes
    # through bones of the data's mean lengths (`models/kinematic.py`; section "A kinematic output").
    # Minibatch std, the bone penalty and a longer average (0.995) did not help there: they stay off.
    # D's logit is kept flat at the real images by an R1 penalty of gamma 0.02 (`r1.py`, every 16
    # steps, ~3% of the time): accuracy 0.9 or more on all sixteen seeds measured (and on seeds 16-19
    # run afterwards), where gamma 0.01 reached it on fifteen and no penalty on eight of twelve
    # (results/tiny_preset/, section "The R1 penalty"); gamma 0.005 and 0.1 were worse, 0.04 and 0.03
    # each dropped a seed below 0.9. It cannot be combined with minibatch std.
    # G upsamples bilinearly along time only, nearest across the joint columns (`upsample="bilinear-h"`),
    # so that no layer blends two neighbouring columns, which hold different joints; and G's joints get
    # a learned sensor-like tremble (`g_noise`, `models/joint_noise.py`) from step 1200 of 1600 on
    # (`g_noise_from`): the data's joint speed comes partly from its sensor's noise, which G's smooth
    # layers cannot make, and held off, the tremble is added to motions already formed. Over seeds 0-19
    # against the preset before (results/tiny_preset/, "The preset as shipped"): every target on 17
    # seeds where it met them on none (the joint speed on 18 against 0), FID 16.4 against 20.8, at
    # accuracy 0.924 against 0.930, seed 13 at 0.874. From the start the noise dropped two seeds of
    # eight below 0.9 accuracy; from step 1000, two of six.
    # The mode-seeking weight is 0.05 since the joint noise joined (0.1 before): seeds 0-19 met every
    # target on all twenty where 0.1 met them on seventeen, accuracy 0.946 +- 0.018 against 0.924 +-
    # 0.019 (higher on eighteen, the lowest 0.904 against 0.874), FID 13.7 against 16.4, for less
    # variety (multimodality 6.35 against 6.88, the real data's 5.87; results/tiny_preset/, "The
    # preset as shipped"). On the preset of batch 64 and on that of width 96 without R1, 0.05 was no
    # better than 0.1.
    # G's joint noise is bounded, for each joint and axis, at twice the data's own row-to-row tremble
    # (`g_noise_cap`, `data/tremble.py`): unbounded, one joint's learned scale ran away on many seeds
    # (seed 6's head trembling at 6x the data's speed of that joint, the shipped seed 0's foot at 2.9x).
    # Over seeds 0-19 on an Intel Xeon (results/tiny_preset/, "The preset as shipped"): every target on
    # all twenty, no joint over 1.65x the data's speed of it, accuracy 0.947 +- 0.018 (the lowest
    # 0.919); the preset before, rerun there on seven of the seeds, moved a joint at over 2x on three
    # (up to 6.0x) and missed the speed target on one, at 0.941 +- 0.024 against 0.947 +- 0.022 on
    # those seven. A bound at 1x held the joints too, but drew the mean speed to within 4% of the
    # target's floor. It costs nothing measurable (a tanh of 75 scales).
    # A sample grid every 4 epochs (and the last): each cost ~1.5 s (the averaged G's batch
    # statistics, then the drawing; the statistics' passes now stop at G's last batch norm, a third
    # less), and every 2 epochs they were a tenth of the demo's time. Grids change no result.
    "tiny": TrainConfig(preset="tiny", dim_z=32, width=96, d_width=8, batch_size=32, lr=5e-4, epochs=32,
                        n_per_class=200, sample_every=4, d_projection=True, ema=0.99, g_labels=True,
                        d_mismatch=1.0, g_mode_seeking=0.05, g_kinematic="data", d_r1=0.02,
                        upsample="bilinear-h", g_noise=True, g_noise_from=1200, g_noise_cap=2.0),
}


def get_preset(name, **overrides):
    """The named preset (`"paper"` or `"tiny"`) with `overrides` applied (None values ignored)."""
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}: choose one of {sorted(PRESETS)}")
    return PRESETS[name].replace(**overrides)
