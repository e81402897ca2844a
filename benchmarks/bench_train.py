"""One training step (D step then G step) of the `paper` and `tiny` presets, minigan beside torch.

The torch side is the twin of the same models (minigan.models.torch_twin) with the same weights,
the same batch and the same update order: D on real, D on fake, Adam; then G through the updated
D, Adam. Both in float32 with the same thread count. The step is the paper's on both sides: a
preset's extra loss terms (`d_mismatch`, `g_mode_seeking`) are not in it; its models are (the tiny
G's kinematic output too, decoding with a codec of unit range and 10 cm bones).
"""
import time

import numpy as np
from bench_layers import SETTLE_S
from common import median_ms


def _torch_step(torch, tG, tD, opt_g, opt_d, x, y, z):
    bce = torch.nn.functional.binary_cross_entropy
    ones, zeros = torch.ones(len(y)), torch.zeros(len(y))
    opt_d.zero_grad()
    loss_real = bce(tD(x, y), ones)
    loss_real.backward()
    fake = tG(z, y)
    loss_fake = bce(tD(fake.detach(), y), zeros)
    loss_fake.backward()
    opt_d.step()
    opt_g.zero_grad()
    bce(tD(fake, y), ones).backward()
    opt_g.step()


def preset_classes(preset):
    """The classes of the data a preset trains on: the demo's 10 actions for `tiny`, NTU's 60 else."""
    return 10 if preset == "tiny" else 60


def _codec(num_classes):
    """A codec of the scale of the data: coordinates in [-1, 1] m, every bone 10 cm, every joint's tremble
    5 mm (the bound of tiny's capped joint noise)."""
    from minigan.data.codec import Codec
    from minigan.data.tssi import Scaler

    return Codec(actions=np.arange(1, num_classes + 1), class_names=[f"A{a}" for a in range(num_classes)],
                 scaler=Scaler([-1.0] * 3, [1.0] * 3), bone_lengths=np.full(24, 0.1),
                 tremble=np.full((3, 25), 0.005))


def bench_preset(torch, name, repeats, batch=64, num_classes=60, settle_s=SETTLE_S, **overrides):
    """Median ms of one step of preset `name` (with `overrides`, e.g. width=128), minigan and torch."""
    from minigan.models.torch_twin import twin_of
    from minigan.nn import BCELoss
    from minigan.optim import Adam
    from minigan.train.blas_threads import set_blas_spin, training_spin
    from minigan.train.loop import build_models, reuse_large_buffers, train_step
    from minigan.train.presets import get_preset

    reuse_large_buffers()  # as `minigan train` does; the allocator setting serves torch alike
    set_blas_spin(training_spin(name))  # as `minigan train` does (torch's products do not run on OpenBLAS)
    config = get_preset(name, **overrides)
    rng = np.random.default_rng(0)
    G, D = build_models(config, num_classes, rng)
    G.codec = _codec(num_classes)  # a kinematic output decodes with it; the others ignore it
    betas = (config.beta1, config.beta2)
    opt_g = Adam(G.parameters(), lr=config.lr, betas=betas)
    opt_d = Adam(D.parameters(), lr=config.lr, betas=betas)
    tG, tD = twin_of(torch, G), twin_of(torch, D)
    topt_g = torch.optim.Adam(tG.parameters(), lr=config.lr, betas=betas)
    topt_d = torch.optim.Adam(tD.parameters(), lr=config.lr, betas=betas)

    x = rng.uniform(-1, 1, (batch, 3, 64, 64)).astype(np.float32)
    y = rng.integers(0, num_classes, batch)
    z = rng.standard_normal((batch, config.dim_z)).astype(np.float32)
    tx, ty, tz = torch.from_numpy(x), torch.from_numpy(y), torch.from_numpy(z)
    criterion = BCELoss()
    ours, theirs = [], []
    for r in range(repeats + 1):  # alternating, so that load on the machine hits both alike
        # Each step after a pause: the other side's idle threads stop spinning on the cores first
        # (`bench_layers.SETTLE_S`; back to back, torch's `tiny` step took 1.5x its time).
        time.sleep(settle_s)
        t_ours = median_ms(lambda: train_step(G, D, opt_g, opt_d, criterion, x, y, z),
                           repeats=1, warmup=0)
        time.sleep(settle_s)
        t_theirs = median_ms(lambda: _torch_step(torch, tG, tD, topt_g, topt_d, tx, ty, tz),
                             repeats=1, warmup=0)
        if r:  # the first round warms up
            ours.append(t_ours)
            theirs.append(t_theirs)
    return float(np.median(ours)), float(np.median(theirs))


def run(torch, repeats=7, progress=print):
    """(preset, minigan ms, torch ms, batch) of one step of each preset at its own batch size."""
    from minigan.train.presets import get_preset

    rows = []
    for name in ("paper", "tiny"):
        progress(f"  {name}")
        batch = get_preset(name).batch_size  # the step each preset trains: tiny's batch 32, paper's 64
        ours, theirs = bench_preset(torch, name, repeats, batch=batch, num_classes=preset_classes(name))
        rows.append((name, ours, theirs, batch))
    return rows


def step_memory(preset="paper", batch=64, num_classes=60):
    """Peak extra resident memory (MB) of one training step, minigan and torch, each in a fresh process."""
    from common import THREADS, peak_rss_mb

    setup = (
        "import sys, numpy as np\n"
        f"sys.path.insert(0, {str(__import__('pathlib').Path(__file__).resolve().parent)!r})\n"
        "def setup():\n"
        "    global run\n"
        "    from minigan.nn import BCELoss\n"
        "    from minigan.optim import Adam\n"
        "    from minigan.train.loop import build_models, reuse_large_buffers, train_step\n"
        "    from minigan.train.presets import get_preset\n"
        f"    config = get_preset({preset!r})\n"
        "    rng = np.random.default_rng(0)\n"
        f"    G, D = build_models(config, {num_classes}, rng)\n"
        "    x = rng.uniform(-1, 1, (%d, 3, 64, 64)).astype(np.float32)\n" % batch +
        f"    y = rng.integers(0, {num_classes}, {batch})\n"
        f"    z = rng.standard_normal(({batch}, config.dim_z)).astype(np.float32)\n"
    )
    ours = setup + (
        "    reuse_large_buffers()  # as minigan train does\n"
        "    from minigan.train.blas_threads import set_blas_spin, training_spin\n"
        f"    set_blas_spin(training_spin({preset!r}))  # as minigan train does\n"
        "    og, od = Adam(G.parameters()), Adam(D.parameters())\n"
        "    run = lambda: train_step(G, D, og, od, BCELoss(), x, y, z)\n"
        "def work():\n"
        "    run()\n"
    )
    theirs = setup + (
        f"    import torch; torch.set_num_threads({THREADS})\n"
        "    from bench_train import _torch_step\n"
        "    from minigan.models.torch_twin import twin_of\n"
        "    tG, tD = twin_of(torch, G), twin_of(torch, D)\n"
        "    og, od = torch.optim.Adam(tG.parameters()), torch.optim.Adam(tD.parameters())\n"
        "    tx, ty, tz = torch.from_numpy(x), torch.from_numpy(y), torch.from_numpy(z)\n"
        "    run = lambda: _torch_step(torch, tG, tD, og, od, tx, ty, tz)\n"
        "def work():\n"
        "    run()\n"
    )
    return peak_rss_mb(ours), peak_rss_mb(theirs)


# minigan's training of the paper's model has OpenBLAS's idle threads sleep after 2^22 cycles
# (`minigan/train/blas_threads.py`), and a value in the environment wins: run.py times the `paper`
# step once more in a child process started with OpenBLAS's own value.
# `blas_threads.OPENBLAS_EXPONENT`, as a number: profile_step.py imports this module on older code
# too (`run.py --before-code`), which has no blas_threads.
THREAD_TIMEOUT = 28


if __name__ == "__main__":
    # `python benchmarks/bench_train.py paper --json`: one preset's step, minigan beside torch, in this
    # process (run.py starts it with OPENBLAS_THREAD_TIMEOUT set, which then wins over minigan's).
    import argparse
    import json

    from common import THREADS

    parser = argparse.ArgumentParser(description="one training step of a preset, minigan beside torch")
    parser.add_argument("preset", choices=("paper", "tiny"))
    parser.add_argument("--repeats", type=int, default=7, help="rounds of turns (default 7)")
    parser.add_argument("--json", action="store_true", help="print {minigan_ms, torch_ms} as JSON")
    args = parser.parse_args()
    import torch

    from minigan.train.presets import get_preset

    torch.set_num_threads(THREADS)
    ours, theirs = bench_preset(torch, args.preset, args.repeats, batch=get_preset(args.preset).batch_size,
                                num_classes=preset_classes(args.preset))
    print(json.dumps({"minigan_ms": ours, "torch_ms": theirs}) if args.json
          else f"{args.preset}: minigan {ours:.0f} ms, torch {theirs:.0f} ms ({ours / theirs:.2f}x)")
