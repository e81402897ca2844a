"""Where one training step's time goes: forward and backward of every layer of G and D.

Each leaf module's `forward` and `backward` are wrapped (on the instance, for this benchmark only)
with a timer; one `paper` step calls D three times (real, fake, fake again for G), so a D layer's
row adds its three calls. The optimiser steps and everything outside the layers (losses, checks)
are the remaining rows. Medians over a few steps after one warm-up step.

The step is the preset's own training step (`GANTrainer.step`): for `tiny` that includes its extra
terms (the matching-aware D's pass on mismatched labels, mode seeking, the averaged G's update), so
the rows say where `minigan demo`'s time goes; `paper` has none of them. The R1 penalty of `tiny`
comes at every 16th step only (~3% of the time on average): the warm-up step has it, the medians not.
"""
import collections
import time

import numpy as np
from bench_train import _codec, preset_classes  # the benchmarks' codec: a kinematic output decodes with it


def _leaves(prefix, model):
    """(name, module) of every module without children: the layers that do the work."""
    return [(f"{prefix}.{name}" if name else prefix, m)
            for name, m in model.named_modules() if not m._modules]


def _timed(fn, totals, key):
    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        totals[key] += time.perf_counter() - t0
        return out
    return wrapper


def _instrument(G, D, opt_g, opt_d, totals):
    names = []
    for prefix, model in (("G", G), ("D", D)):
        for name, m in _leaves(prefix, model):
            names.append(name)
            m.forward = _timed(m.forward, totals, (name, "fwd"))
            m.backward = _timed(m.backward, totals, (name, "bwd"))
    opt_g.step = _timed(opt_g.step, totals, ("Adam G", "step"))
    opt_d.step = _timed(opt_d.step, totals, ("Adam D", "step"))
    opt_g.zero_grad = _timed(opt_g.zero_grad, totals, ("zero_grad", "step"))
    opt_d.zero_grad = _timed(opt_d.zero_grad, totals, ("zero_grad", "step"))
    return names


def profile(preset="paper", steps=3, batch=None, num_classes=None):
    """Rows (layer, kind, forward ms, backward ms) and the whole step's median ms.

    `batch` defaults to the preset's (64 for `paper`, 32 for `tiny`), `num_classes` to the data the
    preset trains on: NTU's 60 for `paper`, the demo's 10 actions for `tiny`."""
    if num_classes is None:
        num_classes = preset_classes(preset)
    from minigan.train.loop import GANTrainer  # where the code before #13 (`run.py --before-code`) has it
    from minigan.train.presets import get_preset

    try:  # as `minigan train` does (the code before #13 has no such setting)
        from minigan.train.loop import reuse_large_buffers
        reuse_large_buffers()
    except ImportError:
        pass
    try:  # as `minigan train` does since the code after 5b6ba67
        from minigan.train.blas_threads import set_blas_spin, training_spin
        set_blas_spin(training_spin(preset))
    except ImportError:
        pass

    config = get_preset(preset)
    batch = config.batch_size if batch is None else batch
    try:
        trainer = GANTrainer(config, num_classes, codec=_codec(num_classes))  # a kinematic output needs one
    except (ImportError, TypeError):  # older code (`run.py --before-code`): no codec, no kinematic output
        trainer = GANTrainer(config, num_classes)
    G, D, opt_g, opt_d = trainer.G, trainer.D, trainer.opt_g, trainer.opt_d
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (batch, 3, 64, 64)).astype(np.float32)
    y = rng.integers(0, num_classes, batch)
    totals = collections.defaultdict(float)
    names = _instrument(G, D, opt_g, opt_d, totals)
    kinds = {name: type(m).__name__
             for prefix, model in (("G", G), ("D", D)) for name, m in _leaves(prefix, model)}
    runs, steps_ms = [], []
    for i in range(steps + 1):
        totals.clear()
        t0 = time.perf_counter()
        trainer.step(x, y)
        trainer.iteration += 1  # as the training loop counts: the R1 penalty comes every 16th step
        if i:  # the first step warms up
            steps_ms.append(1e3 * (time.perf_counter() - t0))
            runs.append(dict(totals))
    med = {key: 1e3 * float(np.median([r.get(key, 0.0) for r in runs])) for key in runs[0]}
    rows = [(name, kinds[name], med.get((name, "fwd"), 0.0), med.get((name, "bwd"), 0.0)) for name in names]
    rows += [(name, "optimiser", 0.0, med[(name, "step")]) for name in ("Adam G", "Adam D", "zero_grad")]
    step_ms = float(np.median(steps_ms))
    rest = step_ms - sum(r[2] + r[3] for r in rows)
    rows.append(("rest of the step", "losses, checks, average", 0.0, rest))
    return rows, step_ms


if __name__ == "__main__":
    # run.py calls it with --json, once per version of the code (PYTHONPATH), so that an old and a
    # new version take turns.
    import argparse
    import json

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("preset", nargs="?", default="paper", choices=("paper", "tiny"),
                        help="the model and batch of the step (default: paper)")
    parser.add_argument("--json", action="store_true", help="print the rows as JSON (for run.py)")
    args = parser.parse_args()
    rows, step = profile(args.preset)
    if args.json:
        print(json.dumps({"rows": rows, "step_ms": step}))
    else:
        for name, kind, f, b in sorted(rows, key=lambda r: -(r[2] + r[3])):
            print(f"{name:28s} {kind:16s} {f:8.1f} {b:8.1f}")
        print(f"step {step:.0f} ms")
