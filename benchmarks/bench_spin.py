"""A training step's time against how long OpenBLAS's idle threads spin after a product.

    python benchmarks/bench_spin.py paper --rounds 8 --steps 2 --exponents 28,22,19
    python benchmarks/bench_spin.py tiny --rounds 10 --steps 6 --exponents 28,22,20,18,16

One process, one trainer (the preset's own step, `GANTrainer.step`, at its batch): every round
times `--steps` steps at each exponent (`minigan/train/blas_threads.py`: the threads sleep after
2^exponent cycles), the exponents in a rotated order each round, each after a 0.3 s pause. The
ratios are to the first exponent's time in the same round, so the machine's drift between rounds
cancels; their median over the rounds is the number to quote. minigan trains the paper's model at 2^22.
"""
import argparse
import time

import numpy as np
from bench_layers import SETTLE_S  # the pause the other benchmarks take between turns
from bench_train import _codec, preset_classes  # the benchmarks' codec: a kinematic output decodes with it


def warm_trainer(preset):
    """(trainer, x, y): the preset's `GANTrainer` and a batch at its size, after one warm-up step."""
    from minigan.train.loop import GANTrainer, reuse_large_buffers
    from minigan.train.presets import get_preset

    reuse_large_buffers()  # as `minigan train` does
    config = get_preset(preset)
    num_classes = preset_classes(preset)
    trainer = GANTrainer(config, num_classes, codec=_codec(num_classes))
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (config.batch_size, 3, 64, 64)).astype(np.float32)
    y = rng.integers(0, num_classes, config.batch_size)
    trainer.step(x, y)  # warms up the allocator and the thread pools
    return trainer, x, y


def rounds_of_turns(preset, rounds, steps, exponents, settle_s=SETTLE_S):
    """{exponent: [median ms of its `steps` steps, one per round]}, the exponents taking turns."""
    from minigan.train.blas_threads import set_blas_spin, training_spin

    trainer, x, y = warm_trainer(preset)
    times = {e: [] for e in exponents}
    for r in range(rounds):
        for e in exponents[r % len(exponents):] + exponents[:r % len(exponents)]:
            if not set_blas_spin(e):
                raise SystemExit("bench_spin: OPENBLAS_THREAD_TIMEOUT is set in the environment, or numpy "
                                 "has no OpenBLAS of its own here: nothing to compare")
            time.sleep(settle_s)
            step_ms = []
            for _ in range(steps):
                t0 = time.perf_counter()
                trainer.step(x, y)
                step_ms.append((time.perf_counter() - t0) * 1e3)
            times[e].append(float(np.median(step_ms)))
    set_blas_spin(training_spin(preset))  # back to what training sets
    return times


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("preset", choices=("paper", "tiny"))
    parser.add_argument("--rounds", type=int, default=8, help="rounds of turns (default 8)")
    parser.add_argument("--steps", type=int, default=2, help="steps a turn (default 2)")
    parser.add_argument("--exponents", default="28,22", help="comma-separated, the first the reference "
                        "(default 28,22: OpenBLAS's own, then minigan's)")
    args = parser.parse_args(argv)
    exponents = [int(e) for e in args.exponents.split(",")]
    times = rounds_of_turns(args.preset, args.rounds, args.steps, exponents)
    first = np.array(times[exponents[0]])
    for e, ms in times.items():
        ratios = np.array(ms) / first
        print(f"{args.preset} 2^{e}: median {np.median(ms):.0f} ms, "
              f"{np.median(ratios):.3f}x 2^{exponents[0]}'s (rounds: {' '.join(f'{q:.2f}' for q in ratios)})")


if __name__ == "__main__":
    main()
