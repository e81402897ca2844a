"""Batch norm's backward counted in element-wise passes: minigan's, torch's, and what one pass costs.

    python benchmarks/bench_bn_passes.py --rounds 9                      # G's last BatchNorm2d(64)
    python benchmarks/bench_bn_passes.py --shape 64,128,16,16 --rounds 9

One process, in turns (each side after a 0.3 s pause, as the layer table): minigan's batch norm
backward in training mode, torch's, and one pass over the batch (dout times a per-channel row into
a second batch, in the backward's blocks on its thread pool: the whole of dx in evaluation mode).
The backwards' times are then also given in passes. torch's kernel makes two loops over the batch,
the sums and then dx, each doing all its arithmetic on a value while it is in a register; numpy
rounds and stores every operation it is asked for, so minigan's backward is seven operations on
each block of the batch (the centring subtraction and two per-channel sums, then the four updates
of dx = scale * (dout - mean(dout) - xc * slope)), each a pass over the block in cache. A backward
within 2.0x of torch's may take twice torch's passes.
"""
import argparse
import time

import numpy as np
from bench_layers import SETTLE_S, WARM_S  # the pause between turns, the untimed calls after it
from common import THREADS, median_ms


def _median_call_ms(fn, calls, warm_s=WARM_S):
    """Median of `calls` timed calls of `fn` (ms), after untimed calls for `warm_s` (at least one)."""
    t_end = time.perf_counter() + warm_s
    fn()
    while time.perf_counter() < t_end:
        fn()
    return median_ms(fn, repeats=calls, warmup=0)


def sides(torch, shape, seed=0):
    """{name: a call to time}: minigan's backward, torch's, one pass. The input, weights and upstream
    gradient are the same for both backwards; each backward's forward runs once, untimed."""
    from minigan.nn.functional import batchnorm
    from minigan.nn.functional._blocks import over_samples

    rng = np.random.default_rng(seed)
    N, C, H, W = shape
    x = rng.standard_normal(shape).astype(np.float32)
    dout = rng.standard_normal(shape).astype(np.float32)
    weight, bias = rng.standard_normal(C).astype(np.float32), rng.standard_normal(C).astype(np.float32)
    _, _, _, cache = batchnorm.batchnorm2d_forward(x, weight, bias, None, None, training=True)

    tx = torch.from_numpy(x).requires_grad_(True)
    tw, tb = (torch.from_numpy(v).requires_grad_(True) for v in (weight, bias))
    ty = torch.nn.functional.batch_norm(tx, None, None, tw, tb, training=True)
    tdout = torch.from_numpy(dout)

    def torch_backward():  # the three gradients the layer table's torch backward computes
        return torch.autograd.grad(ty, (tx, tw, tb), tdout, retain_graph=True)

    dout2, out2 = dout.reshape(N, -1), np.empty_like(dout).reshape(N, -1)  # (N, C*H*W)
    row = np.repeat(weight, H * W)  # (C*H*W,) a per-channel row, as the backward's

    def one_pass():  # dx = dout * scale: the backward's last kind of pass, all of dx in eval mode
        def block(i0, i1):
            np.multiply(dout2[i0:i1], row, out=out2[i0:i1])
        over_samples(block, dout)

    return {
        "minigan": lambda: batchnorm.batchnorm2d_backward(dout, cache),
        "torch": torch_backward,
        "one pass": one_pass,
    }


def turns(torch, shape, rounds, calls=5, settle_s=SETTLE_S, warm_s=WARM_S):
    """{name: [median ms of `calls` calls, one per round]}, the three in a rotated order each round."""
    from minigan.train.trainer import reuse_large_buffers

    reuse_large_buffers()  # as training and the layer table: without it each fresh 16 MB faults in
    calls_of = sides(torch, shape)
    names = list(calls_of)
    times = {name: [] for name in names}
    for r in range(rounds):
        for name in names[r % len(names):] + names[:r % len(names)]:
            time.sleep(settle_s)
            times[name].append(_median_call_ms(calls_of[name], calls, warm_s))
    return times


def summary(times):
    """Medians (ms) and each in passes: {name: (ms, passes)}, plus minigan's ratio to torch."""
    med = {name: float(np.median(v)) for name, v in times.items()}
    one = med["one pass"]
    return {name: (ms, ms / one) for name, ms in med.items()}, med["minigan"] / med["torch"]


def layer_cases():
    """[(label, shape)]: the layer table's batch norms (the paper's shapes at batch 64)."""
    from bench_layers import CASES

    return [(label, shape) for label, name, _, _, shape in CASES if name == "BatchNorm2d"]


def run(torch, rounds, cases=None, calls=5, settle_s=SETTLE_S, warm_s=WARM_S):
    """[(label, shape, {name: (ms, passes)}, minigan / torch)] for each case (default: `layer_cases`)."""
    out = []
    for label, shape in cases or layer_cases():
        rows, ratio = summary(turns(torch, shape, rounds, calls, settle_s, warm_s))
        out.append((label, shape, rows, ratio))
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shape", default="64,64,32,32", help="N,C,H,W (default: G's last batch norm)")
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--calls", type=int, default=5, help="timed calls of each per round")
    args = parser.parse_args(argv)
    try:
        shape = tuple(int(v) for v in args.shape.split(","))
    except ValueError:
        shape = ()
    if len(shape) != 4 or min(shape) < 1:
        parser.error(f"--shape takes four positive sizes N,C,H,W, got {args.shape!r}")

    import torch

    torch.set_num_threads(THREADS)  # the threads of the layer table
    rows, ratio = summary(turns(torch, shape, args.rounds, args.calls))
    print(f"batch norm backward at {'x'.join(map(str, shape))}, float32, medians of {args.rounds} rounds;"
          f" one pass (dout times a per-channel row into a second batch) {rows['one pass'][0]:.2f} ms")
    for name in ("minigan", "torch"):
        print(f"  {name:8s} {rows[name][0]:8.2f} ms = {rows[name][1]:5.2f} passes")
    print(f"  minigan / torch {ratio:.2f}x; within 2.0x would take at most {2 * rows['torch'][1]:.2f} passes")


if __name__ == "__main__":
    main()
