"""What may change when a run is resumed, and the check that new data is the data it was trained on.

A resumed run is the same run: the models, optimiser and random stream continue from the checkpoint.
Only settings that do not change what one step computes may differ, and they are recorded in the
run's configuration so that the next resume sees them: `epochs` (the new total), `sample_every`,
`evaluate_every`, `keep_every` (which snapshots are kept), and `data` (the path of the same dataset,
e.g. after it was moved).
"""
import dataclasses

from minigan.data.tssi import Scaler
from minigan.train.presets import TrainConfig

RESUMABLE = ("epochs", "sample_every", "evaluate_every", "keep_every", "data")


def resumed_config(saved, config=None):
    """The checkpoint's config `saved` (a dict) with the `RESUMABLE` fields of `config` applied.

    `config` None keeps the checkpoint's; an empty `config.data` keeps the checkpoint's path.
    """
    base = TrainConfig.from_dict(saved)
    if config is None:
        return base
    changes = {name: getattr(config, name) for name in RESUMABLE}
    if not changes["data"]:
        changes["data"] = base.data
    return dataclasses.replace(base, **changes)


def contradictions(saved, given):
    """`given` {field: value} of options the user set, against the checkpoint's config `saved`:
    the list of "field value (the run's: old)" for those that differ and may not change."""
    base = TrainConfig.from_dict(saved).to_dict()
    out = []
    for name, value in given.items():
        if name in RESUMABLE or value is None:
            continue
        value = list(value) if isinstance(value, tuple) else value  # as the saved JSON holds it
        if name in base and value != base[name]:
            out.append((name, value, base[name]))
    return out


def check_same_data(saved, info, where="resume"):
    """A ValueError unless the decoding information `info` of new data equals the checkpoint's `saved`.

    Both are `checkpoint.codec_info` dicts. Another joint order, centring, scaler or set of actions
    would train the same networks on differently encoded images without any error. The scalers are
    compared up to float32 rounding (`Scaler.matches`): the embedded data prepared again on another
    number of BLAS threads differs in the last bit of a scaler value, and is the same data.
    """
    saved = {"centre": True, **saved}  # checkpoints from before centring was optional
    differ = [key for key in ("actions", "order", "centre") if saved.get(key) != info.get(key)]
    if not _same_scaler(saved.get("scaler"), info.get("scaler")):
        differ.append("scaler")
    if differ:
        details = "; ".join(f"{k}: the run's {saved.get(k)!r}, the data's {info.get(k)!r}" for k in differ)
        raise ValueError(f"{where}: the data is not the run's ({details}); "
                         f"pass the dataset it was trained on")


def _same_scaler(a, b):
    """Two scaler dicts (`Scaler.to_dict`) equal up to float32 rounding; None only equals None."""
    if a is None or b is None:
        return a is b
    return Scaler.from_dict(a).matches(Scaler.from_dict(b))
