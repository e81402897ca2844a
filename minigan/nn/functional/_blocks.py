"""Element-wise passes in cache-sized blocks of samples, on all cores.

numpy runs a ufunc on one thread, and an (N, C, H, W) batch of the paper's model (4-17 MB) does not
fit in cache, so a kernel written as four numpy passes reads and writes the batch from memory four
times on one core. Cutting the batch into blocks of a few samples (about `_BLOCK_BYTES`) fixes both:
the passes over one block hit the L2 cache after the first, and the blocks run on a small thread
pool, since numpy releases the GIL inside its loops.

Blocks depend only on the array's shape, never on the number of threads, and partial results come
back in block order, so every result (sums included) is the same on any machine. Partial sums use
their own, fixed block size (`SUM_BLOCK_BYTES`): the blocks of a sum are its order of addition, so
tuning the passes' block size must not change a single result. The pool runs
numpy loops and copies only, never a BLAS product: OpenBLAS threads its own products, and called
from several threads at once it oversubscribes the cores (bilinear upsampling in blocks measured 5x
slower). MINIGAN_BLOCK_THREADS sets the pool's size (default: the usable cores, at most 4).
"""
import os
from concurrent.futures import ThreadPoolExecutor

# Element-wise passes: 2 MB blocks (a core's L2 here). With one task per thread they made the tiny
# preset's step 3-5% faster than 512 KB blocks, a task each (measured alternating in one process),
# and batch norm's forward up to 1.7x; the temporaries then live in the large shared cache.
_BLOCK_BYTES = 1 << 21
# Blocks of partial sums (batch norm's statistics and gradients): the size they were always summed
# in, so that every run gives the numbers it gave before the element-wise blocks were retuned.
SUM_BLOCK_BYTES = 1 << 19
# Below this a batch is done in one block on the calling thread: a pool dispatch costs ~20 us.
_MIN_PARALLEL_BYTES = 1 << 20


def usable_cores():
    """The cores this process may use (its CPU affinity where the OS tells it)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def _default_threads():
    """MINIGAN_BLOCK_THREADS if set, else the cores this process may use (at most 4)."""
    if os.environ.get("MINIGAN_BLOCK_THREADS"):
        return max(1, int(os.environ["MINIGAN_BLOCK_THREADS"]))
    return max(1, min(4, usable_cores()))


THREADS = _default_threads()

_pool = None


def _get_pool():
    global _pool
    if _pool is None:
        _pool = ThreadPoolExecutor(THREADS, thread_name_prefix="minigan-block")
    return _pool


def _forget_pool():
    global _pool
    _pool = None


if hasattr(os, "register_at_fork"):  # a forked child has none of the pool's threads: it makes its own
    os.register_at_fork(after_in_child=_forget_pool)


def block_ranges(n, sample_bytes, block_bytes=None):
    """[(i0, i1), ...] covering range(n), each about `block_bytes` (default `_BLOCK_BYTES`; at least
    one sample)."""
    step = max(1, (block_bytes or _BLOCK_BYTES) // max(1, sample_bytes))
    return [(i0, min(i0 + step, n)) for i0 in range(0, n, step)]


def over_samples(fn, a, block_bytes=None):
    """[fn(i0, i1) for each block of samples of `a`], the blocks spread over the thread pool.

    `fn` works on `a[i0:i1]` (and the same rows of any array of the same batch) and may write into
    preallocated outputs; its return values come back in block order. A kernel that returns partial
    sums passes `block_bytes=SUM_BLOCK_BYTES`.
    """
    ranges = block_ranges(a.shape[0], a[:1].nbytes, block_bytes)
    if THREADS == 1 or len(ranges) == 1 or a.nbytes < _MIN_PARALLEL_BYTES:
        return [fn(i0, i1) for i0, i1 in ranges]
    # One task per thread, each a contiguous run of blocks: a task per block cost 1.5x on LeakyReLU
    # (64x64x32x32, measured), the pool's hand-offs and the GIL's, not the work.
    groups = _split(ranges, min(THREADS, len(ranges)))
    parts = _get_pool().map(lambda group: [fn(i0, i1) for i0, i1 in group], groups)
    return [result for part in parts for result in part]  # block order, whatever the thread count


def _split(items, n):
    """`items` cut into `n` contiguous runs of nearly equal length, in order."""
    cuts = [len(items) * t // n for t in range(n + 1)]
    return [items[cuts[t]:cuts[t + 1]] for t in range(n)]
