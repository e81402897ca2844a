"""OpenBLAS's idle spin set while Python runs: seen in the CPU time its threads burn after a product."""
import os
import sys
import time

import numpy as np
import pytest

from minigan.train import blas_threads
from minigan.train.blas_threads import VARIABLE, set_blas_spin


def _has_openblas():
    config = np.show_config(mode="dicts")
    return "openblas" in config["Build Dependencies"]["blas"]["name"].lower()


def _cpu_while_idle(seconds=0.2):
    """CPU time (s) of this process's threads in the `seconds` right after a multi-threaded product:
    the main thread sleeps, so it is the time OpenBLAS's idle threads spin."""
    a = np.ones((512, 512), np.float32)
    a @ a  # 134M multiply-adds: OpenBLAS runs them on all its threads
    t0 = time.process_time()
    time.sleep(seconds)
    return time.process_time() - t0


@pytest.fixture
def no_user_value(monkeypatch):
    monkeypatch.delenv(VARIABLE, raising=False)
    yield
    set_blas_spin()  # what the paper preset's training sets, whatever a test left


def _needs_openblas_threads():
    if not blas_threads.loaded_openblas():  # never on Linux with numpy's OpenBLAS (the first test)
        pytest.skip("numpy has no OpenBLAS of its own here")
    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip("one core: OpenBLAS starts no idle threads to watch")


def test_numpy_openblas_on_linux_is_found_and_elsewhere_nothing_is_set(no_user_value):
    # numpy's wheels on Linux bundle OpenBLAS: there the setting must take effect, or the speed that
    # README's "Speed" quotes is not what a run gets.
    if _has_openblas() and sys.platform.startswith("linux"):
        assert blas_threads.loaded_openblas()
    else:
        assert set_blas_spin() is False


def test_the_idle_threads_spin_as_long_as_they_are_told(no_user_value):
    _needs_openblas_threads()
    # OpenBLAS counts the time in the CPU's time-stamp cycles: 2^28 is ~0.13 s at 2 GHz, 54 ms at 5 GHz;
    # 2^22 is 1-2 ms. The bounds between them hold on any clock up to 6 GHz.
    assert set_blas_spin(28)
    spun_long = [_cpu_while_idle() for _ in range(3)]
    assert set_blas_spin(22)  # ~2 ms
    spun_short = [_cpu_while_idle() for _ in range(3)]
    assert min(spun_long) > 0.04, (spun_long, spun_short)
    assert max(spun_short) < 0.02, (spun_long, spun_short)


def test_products_give_the_same_bits_whatever_the_spin(no_user_value):
    _needs_openblas_threads()
    rng = np.random.default_rng(0)
    a = rng.standard_normal((300, 700)).astype(np.float32)
    b = rng.standard_normal((700, 900)).astype(np.float32)
    set_blas_spin(28)
    before = a @ b
    set_blas_spin(22)
    assert np.array_equal(a @ b, before)


def test_a_value_in_the_environment_wins(monkeypatch):
    monkeypatch.setenv(VARIABLE, "26")
    called = []
    monkeypatch.setattr(blas_threads, "loaded_openblas", lambda: called.append(1))
    assert set_blas_spin(22) is False
    assert called == [] and os.environ[VARIABLE] == "26"


def test_the_environment_is_left_as_it_was(no_user_value):
    _needs_openblas_threads()
    assert set_blas_spin(np.int64(22))  # a numpy integer is an exponent too
    assert VARIABLE not in os.environ


@pytest.mark.parametrize("exponent", [3, 31, 22.0, "22", None, True])
def test_an_exponent_outside_openblas_range_is_refused(exponent):
    with pytest.raises(ValueError, match="exponent must be an integer from 4 to 30"):
        set_blas_spin(exponent)


def test_elsewhere_than_numpy_openblas_it_does_nothing(monkeypatch, no_user_value):
    monkeypatch.setattr(blas_threads, "loaded_openblas", lambda: [])
    assert set_blas_spin(22) is False
    assert VARIABLE not in os.environ


@pytest.mark.parametrize("preset, before, spins", [("paper", 28, False), ("tiny", 22, True)])
def test_training_sets_it_for_the_papers_model_and_openblas_own_otherwise(no_user_value, tmp_path, preset,
                                                                          before, spins):
    from minigan.data.prepare import prepare_synthetic
    from minigan.train import get_preset, train

    _needs_openblas_threads()
    data = prepare_synthetic(n_per_class=2, actions=(8, 23), progress=False)
    config = get_preset(preset, dim_z=8, width=8, d_width=2, batch_size=2, epochs=1, seed=0, sample_every=0)
    assert set_blas_spin(before)
    train(config, data, tmp_path / "run", progress=False)
    spun = [_cpu_while_idle() for _ in range(2)]
    assert (min(spun) > 0.04) if spins else (max(spun) < 0.02), spun


def test_training_spin_is_the_default_for_the_paper_only():
    assert blas_threads.training_spin("paper") == blas_threads.DEFAULT_EXPONENT == 22
    assert blas_threads.training_spin("tiny") == blas_threads.OPENBLAS_EXPONENT == 28
