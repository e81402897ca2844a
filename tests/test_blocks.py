"""The block runner of the element-wise kernels: blocks cover the batch once, and results do not
depend on the number of threads (so a run is reproducible on any machine)."""
import os
import signal

import numpy as np
import pytest

from minigan.nn.functional import _blocks
from minigan.nn.functional.activation import leaky_relu_backward, leaky_relu_forward
from minigan.nn.functional.batchnorm import batchnorm2d_backward, batchnorm2d_forward
from minigan.nn.functional.conv import conv2d_backward, conv2d_forward


@pytest.mark.parametrize("n, sample_bytes", [(1, 10), (64, 1 << 16), (7, 1 << 20), (100, 3000)])
def test_blocks_cover_the_batch_once(n, sample_bytes):
    ranges = _blocks.block_ranges(n, sample_bytes)
    assert ranges[0][0] == 0 and ranges[-1][1] == n
    assert all(a[1] == b[0] and a[0] < a[1] for a, b in zip(ranges, ranges[1:]))


def _step(rng):
    x = rng.standard_normal((16, 8, 40, 40)).astype(np.float32)  # 800 KB: several blocks
    out, _, _, bn_cache = batchnorm2d_forward(x, rng.standard_normal(8).astype(np.float32),
                                              rng.standard_normal(8).astype(np.float32), None, None, True)
    act, act_cache = leaky_relu_forward(out, 0.2)
    y, conv_cache = conv2d_forward(act, rng.standard_normal((4, 8, 4, 4)).astype(np.float32), None, 2, 1)
    dact, dw, _ = conv2d_backward(rng.standard_normal(y.shape).astype(np.float32), conv_cache)
    dx, dweight, dbias = batchnorm2d_backward(leaky_relu_backward(dact, act_cache), bn_cache)
    return out, act, y, dw, dx, dweight, dbias


def test_results_do_not_depend_on_the_thread_count(monkeypatch):
    monkeypatch.setattr(_blocks, "_MIN_PARALLEL_BYTES", 0)  # use the pool even for this small batch
    results = {}
    for threads in (1, 2, 3):
        monkeypatch.setattr(_blocks, "THREADS", threads)
        monkeypatch.setattr(_blocks, "_pool", None)
        results[threads] = _step(np.random.default_rng(0))
    for threads in (2, 3):
        for a, b in zip(results[1], results[threads]):
            np.testing.assert_array_equal(a, b)


def test_a_forked_child_makes_its_own_pool(monkeypatch):
    monkeypatch.setattr(_blocks, "_MIN_PARALLEL_BYTES", 0)
    monkeypatch.setattr(_blocks, "THREADS", 2)
    x = np.arange(64 * 40000, dtype=np.float32).reshape(64, 40000)
    assert sum(_blocks.over_samples(lambda i0, i1: float(x[i0:i1].sum()), x)) > 0  # the parent's pool
    pid = os.fork()
    if pid == 0:  # the child: over_samples would wait forever on the parent's pool threads
        signal.signal(signal.SIGALRM, lambda *_: os._exit(2))  # so a hang fails instead of hanging
        signal.alarm(60)
        ok = sum(_blocks.over_samples(lambda i0, i1: float(x[i0:i1].sum()), x)) > 0
        os._exit(0 if ok else 1)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0


@pytest.mark.parametrize("threads", [1, 2, 3, 5])
def test_results_come_back_in_block_order(monkeypatch, threads):
    monkeypatch.setattr(_blocks, "_MIN_PARALLEL_BYTES", 0)
    monkeypatch.setattr(_blocks, "THREADS", threads)
    monkeypatch.setattr(_blocks, "_pool", None)
    x = np.zeros((37, 50000), dtype=np.float32)  # 200 KB a sample: 19 blocks of partial sums
    expected = _blocks.block_ranges(len(x), x[:1].nbytes, _blocks.SUM_BLOCK_BYTES)
    assert len(expected) > threads
    assert _blocks.over_samples(lambda i0, i1: (i0, i1), x, _blocks.SUM_BLOCK_BYTES) == expected


@pytest.mark.parametrize("block_bytes", [1 << 16, 1 << 19, 1 << 23])
def test_results_do_not_depend_on_the_block_size_of_the_passes(monkeypatch, block_bytes):
    # Only partial sums fix an order of addition, and they keep SUM_BLOCK_BYTES: retuning the
    # element-wise passes' blocks must leave every number of every run as it was.
    monkeypatch.setattr(_blocks, "_MIN_PARALLEL_BYTES", 0)
    monkeypatch.setattr(_blocks, "THREADS", 2)
    monkeypatch.setattr(_blocks, "_pool", None)
    reference = _step(np.random.default_rng(0))
    monkeypatch.setattr(_blocks, "_BLOCK_BYTES", block_bytes)
    for a, b in zip(reference, _step(np.random.default_rng(0))):
        np.testing.assert_array_equal(a, b)
