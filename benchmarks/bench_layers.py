"""Forward and backward time of every layer at the paper's shapes (batch 64), minigan beside torch CPU.

Both run in this process, in float32, with the same thread count, on the same input and the same
random upstream gradient. Backward is timed alone: the forward that fills the cache runs untimed.
"""
import time

import numpy as np
from common import THREADS, median_ms, peak_rss_mb

B = 64

# (label, layer name, constructor arguments, input shape). The arguments are the same for
# minigan.nn and torch.nn, by design.
CASES = [
    ("G project 1x1", "Conv2d", (160, 8192, 1), {"bias": False}, (B, 160, 1, 1)),
    ("G upsample 1", "Upsample", (), {"scale_factor": 2, "mode": "bilinear"}, (B, 512, 4, 4)),
    ("G pad 1", "ReflectionPad2d", (1,), {}, (B, 512, 8, 8)),
    ("G conv 1", "Conv2d", (512, 256, 3), {"bias": False}, (B, 512, 10, 10)),
    ("G bn 1", "BatchNorm2d", (256,), {}, (B, 256, 8, 8)),
    ("G upsample 2", "Upsample", (), {"scale_factor": 2, "mode": "bilinear"}, (B, 256, 8, 8)),
    ("G conv 2", "Conv2d", (256, 128, 3), {"bias": False}, (B, 256, 18, 18)),
    ("G bn 2", "BatchNorm2d", (128,), {}, (B, 128, 16, 16)),
    ("G upsample 3", "Upsample", (), {"scale_factor": 2, "mode": "bilinear"}, (B, 128, 16, 16)),
    ("G pad 3", "ReflectionPad2d", (1,), {}, (B, 128, 32, 32)),
    ("G conv 3", "Conv2d", (128, 64, 3), {"bias": False}, (B, 128, 34, 34)),
    ("G bn 3", "BatchNorm2d", (64,), {}, (B, 64, 32, 32)),
    ("G relu 3", "ReLU", (), {}, (B, 64, 32, 32)),
    ("G upsample 4", "Upsample", (), {"scale_factor": 2, "mode": "bilinear"}, (B, 64, 32, 32)),
    ("G pad 4", "ReflectionPad2d", (1,), {}, (B, 64, 64, 64)),
    ("G conv 4", "Conv2d", (64, 3, 3), {"bias": False}, (B, 64, 66, 66)),
    ("G tanh", "Tanh", (), {}, (B, 3, 64, 64)),
    ("D conv 1", "Conv2d", (63, 64, 4, 2, 1), {"bias": False}, (B, 63, 64, 64)),
    ("D lrelu 1", "LeakyReLU", (0.2,), {}, (B, 64, 32, 32)),
    ("D conv 2", "Conv2d", (64, 128, 4, 2, 1), {"bias": False}, (B, 64, 32, 32)),
    ("D bn 2", "BatchNorm2d", (128,), {}, (B, 128, 16, 16)),
    ("D conv 3", "Conv2d", (128, 256, 4, 2, 1), {"bias": False}, (B, 128, 16, 16)),
    ("D conv 4", "Conv2d", (256, 512, 4, 2, 1), {"bias": False}, (B, 256, 8, 8)),
    ("D bn 4", "BatchNorm2d", (512,), {}, (B, 512, 4, 4)),
    ("D conv 5", "Conv2d", (512, 1, 4), {"bias": False}, (B, 512, 4, 4)),
    ("D sigmoid", "Sigmoid", (), {}, (B, 1, 1, 1)),
    ("baseline deconv 1", "ConvTranspose2d", (512, 256, 4, 2, 1), {"bias": False}, (B, 512, 4, 4)),
    ("baseline deconv 2", "ConvTranspose2d", (256, 128, 4, 2, 1), {"bias": False}, (B, 256, 8, 8)),
    ("baseline deconv 3", "ConvTranspose2d", (128, 64, 4, 2, 1), {"bias": False}, (B, 128, 16, 16)),
    ("baseline deconv 4", "ConvTranspose2d", (64, 3, 4, 2, 1), {"bias": False}, (B, 64, 32, 32)),
    ("REFERENCE conv 128->64", "Conv2d", (128, 64, 3), {"padding": 1}, (B, 128, 32, 32)),
]

HEAVIEST = "REFERENCE conv 128->64"

# A layer of a few ms is at the mercy of a shared machine's bursts: 3 or 9 rounds left the same
# code's element-wise ratios 0.75x-2.9x apart on two runs. Fast layers therefore take as many
# rounds as fit in about a second (their medians then settle); the convolutions keep `repeats`.
BUDGET_S = 1.0
MAX_ROUNDS = 101


def _pair(torch, name, args, kwargs):
    from minigan import nn

    ours = getattr(nn, name)(*args, **kwargs)
    theirs = getattr(torch.nn, name)(*args, **kwargs)
    sd = ours.state_dict()
    if sd:
        theirs.load_state_dict({k: torch.from_numpy(np.array(v)) for k, v in sd.items()})
    return ours, theirs


def bench_layer(torch, name, args, kwargs, shape, repeats, budget_s=BUDGET_S):
    """Medians (minigan fwd, torch fwd, minigan bwd, torch bwd) in ms over at least `repeats` rounds."""
    rng = np.random.default_rng(0)
    x = rng.standard_normal(shape).astype(np.float32)
    ours, theirs = _pair(torch, name, args, kwargs)
    dy = rng.standard_normal(ours(x).shape).astype(np.float32)
    tx = torch.from_numpy(x).requires_grad_(True)
    tdy = torch.from_numpy(dy)

    state = {}

    def torch_setup():
        tx.grad = None
        theirs.zero_grad(set_to_none=True)
        state["y"] = theirs(tx)

    def torch_fwd():
        with torch.no_grad():
            theirs(tx)

    # The four timings take turns, one call each per round, so that a burst of load on the shared
    # machine hits minigan and torch alike instead of skewing one side's median. The order flips
    # every round: a call that follows the other side's call on the same input finds it in cache
    # (measured: LeakyReLU's forward up to 2x faster), and neither side should always be second.
    calls = [(0, lambda: ours(x), None), (1, torch_fwd, None),
             (2, lambda: ours.backward(dy), lambda: ours(x)),
             (3, lambda: state["y"].backward(tdy), torch_setup)]
    flipped = [calls[1], calls[0], calls[3], calls[2]]
    rounds = [[], [], [], []]
    r, total = 0, repeats + 2
    while r < total:
        t0 = time.perf_counter()
        for i, fn, setup in (flipped if r % 2 else calls):
            ms = median_ms(fn, repeats=1, warmup=0, setup=setup)
            if r >= 2:  # the first two rounds warm up caches and allocators
                rounds[i].append(ms)
        if r == 1:  # a fast layer gets more rounds, as many as fit in `budget_s` (at most MAX_ROUNDS)
            total = 2 + min(MAX_ROUNDS, max(repeats, int(budget_s / max(time.perf_counter() - t0, 1e-9))))
        r += 1
    return tuple(float(np.median(t)) for t in rounds)  # minigan fwd, torch fwd, minigan bwd, torch bwd


def heaviest_memory():
    """Peak extra resident memory (MB) of one forward + backward of the heaviest layer."""
    label, name, args, kwargs, shape = next(c for c in CASES if c[0] == HEAVIEST)
    common = (
        "import numpy as np\n"
        f"shape, args, kwargs = {shape!r}, {args!r}, {kwargs!r}\n"
    )
    ours = common + (
        "def setup():\n"
        "    global m, x, dy\n"
        "    from minigan import nn\n"
        f"    m = nn.{name}(*args, **kwargs)\n"
        "    x = np.random.default_rng(0).standard_normal(shape).astype(np.float32)\n"
        "    dy = np.ones((shape[0], m.out_channels, shape[2], shape[3]), np.float32)\n"
        "def work():\n"
        "    m(x); m.backward(dy)\n"
    )
    theirs = common + (
        "def setup():\n"
        "    global torch, m, x, dy\n"
        f"    import torch; torch.set_num_threads({THREADS})\n"
        f"    m = torch.nn.{name}(*args, **kwargs)\n"
        "    x = np.random.default_rng(0).standard_normal(shape).astype(np.float32)\n"
        "    x = torch.from_numpy(x).requires_grad_(True)\n"
        "    dy = torch.ones(shape[0], m.out_channels, shape[2], shape[3])\n"
        "def work():\n"
        "    m(x).backward(dy)\n"
    )
    # setup() builds only the layer and its input: the measured peak includes the first call's
    # one-time allocations on both sides (the upstream gradient assumes a same-size convolution).
    return label, shape, peak_rss_mb(ours), peak_rss_mb(theirs)


def run(torch, repeats=7, progress=print):
    from minigan.train.trainer import reuse_large_buffers

    # As `minigan train` does: without it every large np.empty is a fresh mapping whose pages fault
    # in on first touch, a cost training does not pay and the elementwise layers' times are mostly.
    reuse_large_buffers()
    rows = []
    for label, name, args, kwargs, shape in CASES:
        progress(f"  {label} {name}{args} on {shape}")
        rows.append((label, name, args, shape) + bench_layer(torch, name, args, kwargs, shape, repeats))
    return rows
