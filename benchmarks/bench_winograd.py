"""G's first two convolutions by Winograd's F(2x2, 3x3) or by the paths they took before, in turns.

    python benchmarks/bench_winograd.py paper --rounds 9 --steps 1   # the preset's training step
    python benchmarks/bench_winograd.py layers --rounds 9            # G's Conv2d(512, 256, 3), (256, 128, 3)

One process: every round times the step (or each layer's forward and backward at batch 64) with
Winograd's path on and off (`minigan/nn/functional/_conv_winograd.py`, `ENABLED`), in a rotated
order each round, each after a 0.3 s pause. The ratios are on / off in the same round, so the
machine's drift between rounds cancels; their median over the rounds is the number to quote.
"""
import argparse
import time

import numpy as np
from bench_layers import SETTLE_S  # the pause the other benchmarks take between turns
from bench_spin import warm_trainer

SETTINGS = (True, False)  # Winograd's path on, then off


def _turns(rounds, work, settle_s):
    """{setting: [work()'s result per round]}, the settings in a rotated order each round."""
    from minigan.nn.functional import _conv_winograd as winograd

    enabled = winograd.ENABLED
    times = {s: [] for s in SETTINGS}
    try:
        for r in range(rounds):
            for setting in SETTINGS[r % 2:] + SETTINGS[:r % 2]:
                winograd.ENABLED = setting
                time.sleep(settle_s)
                times[setting].append(work())
    finally:
        winograd.ENABLED = enabled
    return times


def step_turns(preset, rounds, steps, settle_s=SETTLE_S):
    """{setting: [median ms of `steps` training steps, one per round]}."""
    from minigan.train.blas_threads import set_blas_spin, training_spin

    set_blas_spin(training_spin(preset))  # as `minigan train` does
    trainer, x, y = warm_trainer(preset)

    def work():
        step_ms = []
        for _ in range(steps):
            t0 = time.perf_counter()
            trainer.step(x, y)
            step_ms.append((time.perf_counter() - t0) * 1e3)
        return float(np.median(step_ms))

    return _turns(rounds, work, settle_s)


# G's 3x3 convolutions that take Winograd's path at the paper's size: (in, out, padded input side).
LAYERS = [(512, 256, 10), (256, 128, 18)]


def layer_turns(rounds, batch=64, layers=LAYERS, settle_s=SETTLE_S):
    """{(in, out, side): {setting: [(forward ms, backward ms), one per round]}}."""
    from minigan import nn
    from minigan.train.blas_threads import set_blas_spin

    set_blas_spin(22)  # as the paper's training and the layer table
    rng = np.random.default_rng(0)
    out = {}
    for c_in, c_out, side in layers:
        layer = nn.Conv2d(c_in, c_out, 3, bias=False, rng=rng)
        x = rng.standard_normal((batch, c_in, side, side)).astype(np.float32)
        dout = rng.standard_normal(layer(x).shape).astype(np.float32)
        layer.backward(dout)

        def work():
            t0 = time.perf_counter()
            layer(x)
            t1 = time.perf_counter()
            layer.backward(dout)
            return (t1 - t0) * 1e3, (time.perf_counter() - t1) * 1e3

        out[(c_in, c_out, side)] = _turns(rounds, work, settle_s)
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("what", choices=("paper", "tiny", "layers"),
                        help="a preset's training step, or G's two layers that take the path")
    parser.add_argument("--rounds", type=int, default=9, help="rounds of turns (default 9)")
    parser.add_argument("--steps", type=int, default=1, help="training steps a turn (default 1)")
    args = parser.parse_args(argv)
    if args.what == "layers":
        for (c_in, c_out, side), times in layer_turns(args.rounds).items():
            on, off = np.array(times[True]), np.array(times[False])  # (rounds, 2)
            ratio = np.median(on.sum(axis=1) / off.sum(axis=1))
            print(f"Conv2d({c_in}, {c_out}, 3) on {side}x{side}: Winograd forward / backward "
                  f"{np.median(on[:, 0]):.1f} / {np.median(on[:, 1]):.1f} ms, without "
                  f"{np.median(off[:, 0]):.1f} / {np.median(off[:, 1]):.1f} ms, {ratio:.3f}x")
        return
    times = step_turns(args.what, args.rounds, args.steps)
    on, off = np.array(times[True]), np.array(times[False])
    ratios = on / off
    print(f"{args.what} step: median {np.median(on):.0f} ms with Winograd's path, {np.median(off):.0f} "
          f"without, {np.median(ratios):.3f}x (rounds: {' '.join(f'{q:.2f}' for q in ratios)})")


if __name__ == "__main__":
    main()
