"""The options the `tiny` preset turns on beyond the paper, for the tests of where they are documented."""
import dataclasses

from minigan.train.presets import TrainConfig, get_preset

# What makes the tiny preset other than the paper's model without being an option: its sizes.
SIZES = {"preset", "dim_z", "width", "d_width", "batch_size", "lr", "epochs", "n_per_class", "sample_every"}
BEYOND_THE_PAPER = {"d_projection", "ema", "g_labels", "d_mismatch", "g_mode_seeking", "g_kinematic", "d_r1",
                    "upsample", "g_noise", "g_noise_from", "g_noise_cap"}


def tiny_options():
    """{field: the tiny preset's value} of every field in which it differs from the paper preset, sizes
    aside; checked to be `BEYOND_THE_PAPER`, so a new option of the preset must be named here."""
    paper, tiny = get_preset("paper"), get_preset("tiny")
    assert paper == TrainConfig(preset="paper")  # the paper preset is the defaults: every option off
    options = {f.name: getattr(tiny, f.name) for f in dataclasses.fields(TrainConfig)
               if getattr(tiny, f.name) != getattr(paper, f.name) and f.name not in SIZES}
    assert set(options) == BEYOND_THE_PAPER, set(options) ^ BEYOND_THE_PAPER
    return options
