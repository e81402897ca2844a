"""A run's checkpoint as torch objects, and back: what `minigan export` writes and `minigan import` reads.

The torch file (`torch.save` of one dict, readable with `torch.load(path, weights_only=True)`):

    format                      "minigan-torch/1"
    config                      the `TrainConfig` as a dict: `twins_of_config` rebuilds the twins from it
    data                        the decoding information of the run (scaler, joint order, actions, names)
    num_classes                 number of classes (len(data["actions"]))
    G, D                        state dicts of the twin modules (`minigan.models.torch_twin`)
    G_avg                       the averaged generator's state dict, or None when the run does not average
    opt_g, opt_d                `torch.optim.Adam(twin.parameters(), ...).state_dict()` of each network
    epoch, iteration            completed epochs and steps
    epoch_order, epoch_batch    the epoch in progress: its shuffle (int64 tensor, or None) and next batch
    rng                         JSON of minigan's run generator, or None (import then seeds a fresh one)

A state dict moves unchanged (the twins have minigan's names and shapes). The optimiser states are
renumbered: minigan's Adam keeps `exp_avg.<i>` for the i-th of `model.parameters()`, torch's keeps
`state[i]` for the i-th parameter it was given, matched here by parameter name, so any order works.
torch is passed in, never imported here.
"""
import json

import numpy as np

from minigan.data.codec import codec_from_info
from minigan.models.torch_twin import twins_of_config
from minigan.train.average import standing_statistics
from minigan.train.build import build_generator, build_models
from minigan.train.checkpoint import Checkpoint
from minigan.train.presets import TrainConfig

FORMAT = "minigan-torch/1"
KEYS = ("format", "config", "data", "num_classes", "G", "D", "G_avg", "opt_g", "opt_d", "epoch", "iteration",
        "epoch_order", "epoch_batch", "rng")


def _models(config, num_classes):
    """minigan's G and D of `config` (to check state dicts against) and their parameter names, in the
    order their Adam states number them."""
    G, D = build_models(config, num_classes, np.random.default_rng(0))  # the weights are not used
    return G, D, [n for n, _ in G.named_parameters()], [n for n, _ in D.named_parameters()]


def _adam_to_torch(torch, twin, names, state):
    """minigan's Adam state dict (numbered in `names` order) -> torch's, for `Adam(twin.parameters())`."""
    betas = (float(state["beta1"]), float(state["beta2"]))
    opt = torch.optim.Adam(twin.parameters(), lr=float(state["lr"]), betas=betas, eps=float(state["eps"]),
                           weight_decay=float(state["weight_decay"]))
    step = int(state["step"])
    if step > 0:  # at step 0 torch keeps no state yet (it creates the moments on the first step)
        params = dict(twin.named_parameters())
        for i, name in enumerate(names):
            opt.state[params[name]] = {
                "step": torch.tensor(float(step)),
                "exp_avg": torch.from_numpy(np.array(state[f"exp_avg.{i}"])),
                "exp_avg_sq": torch.from_numpy(np.array(state[f"exp_avg_sq.{i}"])),
            }
    return opt.state_dict()


def _adam_from_torch(twin, names, torch_state, dtype, what):
    """torch's Adam state dict over `twin.parameters()` -> minigan's, numbered in `names` order."""
    groups = torch_state["param_groups"]
    if len(groups) != 1:
        raise ValueError(f"{what}: expected one parameter group, got {len(groups)}")
    group = groups[0]
    for flag in ("amsgrad", "maximize"):
        if group.get(flag):
            raise ValueError(f"{what}: Adam with {flag}=True has no minigan counterpart")
    twin_names = [n for n, _ in twin.named_parameters()]
    if len(group["params"]) != len(twin_names):
        raise ValueError(f"{what}: the optimiser holds {len(group['params'])} parameters, "
                         f"the model has {len(twin_names)}")
    by_name = {name: torch_state["state"].get(pid) for name, pid in zip(twin_names, group["params"])}
    steps = {int(s["step"]) for s in by_name.values() if s is not None}
    if len(steps) > 1 or (steps and any(s is None for s in by_name.values())):
        raise ValueError(f"{what}: the parameters are at different Adam steps {sorted(steps)}; "
                         "minigan keeps one step")
    step = steps.pop() if steps else 0
    shapes = dict((n, tuple(p.shape)) for n, p in twin.named_parameters())
    out = {"lr": float(group["lr"]), "beta1": float(group["betas"][0]), "beta2": float(group["betas"][1]),
           "eps": float(group["eps"]), "weight_decay": float(group["weight_decay"]), "step": step}
    for i, name in enumerate(names):
        s = by_name[name]
        for key in ("exp_avg", "exp_avg_sq"):
            if s is None:  # never stepped: torch has not made its moments yet
                out[f"{key}.{i}"] = np.zeros(shapes[name], dtype)
            else:
                out[f"{key}.{i}"] = s[key].detach().cpu().numpy().astype(dtype)
    return out


def _to_numpy(state, dtype):
    """A torch state dict -> minigan's: float tensors in the run's dtype, integer buffers as they are."""
    out = {}
    for key, value in state.items():
        key = key[len("module."):] if key.startswith("module.") else key  # saved from a DDP wrapper
        array = value.detach().cpu().numpy()
        out[key] = array.astype(dtype) if np.issubdtype(array.dtype, np.floating) else array.copy()
    return out


def measured_average(ck):
    """The averaged generator's state dict of `ck` with BatchNorm statistics that fit its weights
    (measured here when the checkpoint was saved mid-run without them)."""
    if ck.generator_avg_measured:
        return ck.generator_avg
    config = TrainConfig.from_dict(ck.config)
    G = build_generator(config, len(ck.data["actions"]))
    G.load_state_dict(ck.generator_avg)
    G.codec = codec_from_info(ck.data)  # a kinematic output decodes with it
    return standing_statistics(G, seed=config.seed).state_dict()


def export_checkpoint(torch, ck):
    """A `Checkpoint` -> the dict `minigan export` saves (see the module docstring); tensors on the CPU."""
    config = TrainConfig.from_dict(ck.config)
    num_classes = len(ck.data["actions"])
    _, _, g_names, d_names = _models(config, num_classes)
    tG, tD = twins_of_config(torch, config, num_classes, ck.data)
    # Loading into the twins checks every key and shape against the config before anything is written.
    tG.load_state_dict({k: torch.from_numpy(np.array(v)) for k, v in ck.generator.items()})
    tD.load_state_dict({k: torch.from_numpy(np.array(v)) for k, v in ck.discriminator.items()})
    G_avg = None
    if ck.generator_avg is not None:
        tG_avg, _ = twins_of_config(torch, config, num_classes, ck.data)
        tG_avg.load_state_dict({k: torch.from_numpy(np.array(v)) for k, v in measured_average(ck).items()})
        G_avg = tG_avg.state_dict()
    order = ck.epoch_order
    return {
        "format": FORMAT, "config": config.to_dict(), "data": ck.data, "num_classes": num_classes,
        "G": tG.state_dict(), "D": tD.state_dict(), "G_avg": G_avg,
        "opt_g": _adam_to_torch(torch, tG, g_names, ck.opt_g),
        "opt_d": _adam_to_torch(torch, tD, d_names, ck.opt_d),
        "epoch": int(ck.epoch), "iteration": int(ck.iteration),
        "epoch_order": None if order is None else torch.from_numpy(np.asarray(order, np.int64)),
        "epoch_batch": int(ck.epoch_batch), "rng": json.dumps(ck.rng_state),
    }


def check_torch_state(state, what="the torch file"):
    """A one-line ValueError unless `state` is a dict written by `export_checkpoint` (or in its format)."""
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise ValueError(f"{what} is not a minigan torch checkpoint (no '{FORMAT}' marker)")
    missing = [k for k in KEYS if k not in state]
    if missing:
        raise ValueError(f"{what}: missing entries {missing}")


def import_checkpoint(torch, state, what="the torch file"):
    """The dict of `export_checkpoint` (perhaps trained on in torch since) -> a `Checkpoint`.

    Every state dict is checked by loading it into minigan's models; without `rng` the run's
    generator is seeded from (config seed, iteration), so a resumed run does not replay old draws.
    """
    check_torch_state(state, what)
    config = TrainConfig.from_dict(state["config"])
    num_classes = len(state["data"]["actions"])
    if int(state["num_classes"]) != num_classes:
        raise ValueError(f"{what}: num_classes {state['num_classes']} but {num_classes} actions in its data")
    if (state["G_avg"] is None) != (not config.ema):
        has = "no" if state["G_avg"] is None else "an"
        raise ValueError(f"{what} has {has} averaged generator G_avg but its config says ema={config.ema}")
    dtype = np.dtype(config.dtype)
    G, D, g_names, d_names = _models(config, num_classes)
    # torch's parameter order, for its Adam states
    tG, tD = twins_of_config(torch, config, num_classes, state["data"])
    states = {"G": _to_numpy(state["G"], dtype), "D": _to_numpy(state["D"], dtype)}
    if state["G_avg"] is not None:
        states["G_avg"] = _to_numpy(state["G_avg"], dtype)
    for name, sd in states.items():
        try:
            (D if name == "D" else G).load_state_dict(sd)
        except (KeyError, ValueError) as exc:
            raise ValueError(f"{what}: {name} does not fit the config's model: {exc.args[0]}") from None
    if state["rng"] is None:
        rng_state = np.random.default_rng([config.seed, int(state["iteration"])]).bit_generator.state
    else:
        rng_state = json.loads(state["rng"])
    order = state["epoch_order"]
    return Checkpoint(
        generator=states["G"], discriminator=states["D"], generator_avg=states.get("G_avg"),
        opt_g=_adam_from_torch(tG, g_names, state["opt_g"], dtype, f"{what}: opt_g"),
        opt_d=_adam_from_torch(tD, d_names, state["opt_d"], dtype, f"{what}: opt_d"),
        rng_state=rng_state, epoch=int(state["epoch"]), iteration=int(state["iteration"]),
        config=config.to_dict(), data=state["data"],
        epoch_order=None if order is None else np.asarray(order.cpu().numpy(), np.int64),
        epoch_batch=int(state["epoch_batch"]),
    )
