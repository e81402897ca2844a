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

# The two sides take turns, each after a pause. The threads of the side that just ran spin on both
# cores for a while before they sleep (OpenBLAS's for 2^28 cycles, ~0.13 s at 2 GHz; torch's OpenMP
# threads for their spin count), and a call of the other side in that time shares the cores with
# them: measured with the turns back to back, minigan's LeakyReLU forward took 7.3 ms right after
# torch's call against 4.1 ms after its own, and torch's whole `tiny` training step 372-391 ms right
# after minigan's against 243-263 ms after a pause (193-261 ms alone in its process).
SETTLE_S = 0.3
# A turn times one call of each kind, or as many as fit in about TURN_S (at most MAX_CALLS) for a
# layer of a few ms, whose median would otherwise be at the mercy of a single burst of load.
TURN_S = 0.25
MAX_CALLS = 25
# After the pause the side's first calls are slow (its threads asleep, the idle cores slow to
# wake: a LeakyReLU forward measured 6-8 ms for ~40 ms after a 0.3 s sleep, 4.2 ms after that):
# each turn starts with untimed calls for WARM_S.
WARM_S = 0.1


def _pair(torch, name, args, kwargs):
    from minigan import nn

    ours = getattr(nn, name)(*args, **kwargs)
    theirs = getattr(torch.nn, name)(*args, **kwargs)
    sd = ours.state_dict()
    if sd:
        theirs.load_state_dict({k: torch.from_numpy(np.array(v)) for k, v in sd.items()})
    return ours, theirs


def _turn(fwd, bwd, bwd_setup, calls, warm_s=WARM_S):
    """One side's turn: untimed calls for `warm_s` (at least one), then `calls` timed forwards and
    `calls` timed backwards, each backward after its untimed forward. Times in ms."""
    t_end = time.perf_counter() + warm_s
    fwd()
    while time.perf_counter() < t_end:
        fwd()
    f = [median_ms(fwd, repeats=1, warmup=0) for _ in range(calls)]
    b = [median_ms(bwd, repeats=1, warmup=0, setup=bwd_setup) for _ in range(calls)]
    return f, b


class LayerTurns:
    """One layer case, minigan's module and torch's with the same weights, input and upstream gradient,
    timed one round of turns at a time (`round`); `medians` of the rounds after the first."""

    def __init__(self, torch, name, args, kwargs, shape):
        rng = np.random.default_rng(0)
        self.x = rng.standard_normal(shape).astype(np.float32)
        self.ours, self.theirs = _pair(torch, name, args, kwargs)
        with torch.no_grad():  # the output's shape from torch: a forward of ours would keep its cache
            out_shape = tuple(self.theirs(torch.from_numpy(self.x)).shape)
        self.dy = rng.standard_normal(out_shape).astype(np.float32)
        self.tx = torch.from_numpy(self.x).requires_grad_(True)
        self.tdy = torch.from_numpy(self.dy)
        self.torch, self.state = torch, {}
        self.times = [[[], []], [[], []]]  # side -> (forward times, backward times)
        self.calls, self.rounds = 1, 0

    def _sides(self):
        ours, theirs, state, torch = self.ours, self.theirs, self.state, self.torch

        def torch_setup():
            self.tx.grad = None
            theirs.zero_grad(set_to_none=True)
            state["y"] = theirs(self.tx)

        def torch_fwd():
            with torch.no_grad():
                theirs(self.tx)

        return [(lambda: ours(self.x), lambda: ours.backward(self.dy), lambda: ours(self.x)),
                (torch_fwd, lambda: state["y"].backward(self.tdy), torch_setup)]

    def round(self, settle_s=SETTLE_S, turn_s=TURN_S):
        """Both sides' turns, each after a pause of `settle_s`; the first round warms up caches and
        allocators and sets how many calls a turn times (as many as fit in `turn_s` for a fast layer)."""
        sides, longest = self._sides(), 0.0
        for side in ((0, 1) if self.rounds % 2 == 0 else (1, 0)):  # neither side always goes first
            time.sleep(settle_s)
            t0 = time.perf_counter()
            f, b = _turn(*sides[side], self.calls)
            longest = max(longest, time.perf_counter() - t0)
            if self.rounds:
                self.times[side][0] += f
                self.times[side][1] += b
        if self.rounds == 0:
            self.calls = int(min(MAX_CALLS, max(1, turn_s // max(longest, 1e-9))))
        self.rounds += 1
        self.tx.grad = None  # between rounds a case keeps its input and upstream gradient only
        self.theirs.zero_grad(set_to_none=True)
        self.state.clear()

    def medians(self):
        """(minigan fwd, torch fwd, minigan bwd, torch bwd) in ms: medians over the timed rounds."""
        (of, ob), (tf, tb) = self.times
        return tuple(float(np.median(t)) for t in (of, tf, ob, tb))


def bench_layer(torch, name, args, kwargs, shape, repeats, settle_s=SETTLE_S, turn_s=TURN_S):
    """Medians (minigan fwd, torch fwd, minigan bwd, torch bwd) in ms over `repeats` rounds of turns,
    one after another."""
    case = LayerTurns(torch, name, args, kwargs, shape)
    for _ in range(repeats + 1):
        case.round(settle_s, turn_s)
    return case.medians()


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


def run(torch, repeats=7, progress=print, cases=None, settle_s=SETTLE_S, turn_s=TURN_S):
    """Rows (label, name, args, shape, minigan fwd, torch fwd, minigan bwd, torch bwd) of `cases`
    (default: CASES), the medians of `repeats` rounds after a warm-up round."""
    from minigan.train.blas_threads import set_blas_spin, training_spin
    from minigan.train.trainer import reuse_large_buffers

    # As `minigan train` does: without it every large np.empty is a fresh mapping whose pages fault
    # in on first touch, a cost training does not pay and the elementwise layers' times are mostly.
    reuse_large_buffers()
    set_blas_spin(training_spin("paper"))  # the paper's shapes: as the paper's training sets it
    # The rounds go over all the layers in turn, so a layer's rounds are spread over the whole run:
    # a minute of load from elsewhere on a shared machine then lands in a round or two of every
    # layer, which the medians drop, and not in all the rounds of the few layers timed in it.
    chosen = CASES if cases is None else cases
    turns = [LayerTurns(torch, name, args, kwargs, shape) for _, name, args, kwargs, shape in chosen]
    for r in range(repeats + 1):
        progress(f"  round {r} of {repeats}" + (" (warm-up)" if r == 0 else ""))
        for case in turns:
            case.round(settle_s, turn_s)
    return [(label, name, args, shape) + case.medians()
            for (label, name, args, _, shape), case in zip(chosen, turns)]
