"""How long OpenBLAS's idle threads spin after a product before they sleep, set while Python runs.

After each multi-threaded product OpenBLAS's worker threads keep spinning, waiting for the next
one, for 2^28 cycles (~0.13 s at 2 GHz) before they sleep. A training step follows most products
with element-wise passes on minigan's block pool (`nn/functional/_blocks.py`), on the same cores,
which then share them with the spinning threads. OpenBLAS takes the time from the environment
variable OPENBLAS_THREAD_TIMEOUT (an exponent, 4-30), read when numpy loads it and used when it
starts its threads; numpy's bundled OpenBLAS also exports the two functions that read the
environment again and stop the threads, so the next product starts them with the new time.

Only the scheduling changes: every product gives the same bits whatever the timeout.
"""
import ctypes
import os
import sys

import numpy as np  # loads numpy's OpenBLAS before this module looks for it

VARIABLE = "OPENBLAS_THREAD_TIMEOUT"
# 2^22 cycles (~2 ms at 2 GHz): a `paper` step 0.92-0.93x its time with OpenBLAS's 2^28 (turns in
# one process, two threads, Intel Xeon: `benchmarks/bench_spin.py`).
DEFAULT_EXPONENT = 22
OPENBLAS_EXPONENT = 28  # OpenBLAS's own (its THREAD_TIMEOUT at build time)


def training_spin(preset):
    """The exponent training sets for a run of `preset`: DEFAULT_EXPONENT for "paper", OpenBLAS's own
    for the others. The `tiny` step's products are small and many, and it pays for waking the threads
    about what it gains on the passes: 0.96-1.06x its time at 2^22 in four runs of turns, the slower
    ones on a loaded machine."""
    return DEFAULT_EXPONENT if preset == "paper" else OPENBLAS_EXPONENT


def loaded_openblas():
    """Every OpenBLAS this process has loaded that exports the two functions this module calls, as
    ctypes libraries (numpy's; scipy's too, once scipy.linalg is imported): Linux only, else []."""
    if not sys.platform.startswith("linux"):
        return []
    try:
        with open("/proc/self/maps") as maps:
            paths = {line.split()[-1] for line in maps if "openblas" in line.rsplit("/", 1)[-1].lower()}
    except OSError:
        return []
    libs = []
    for path in sorted(paths):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        if hasattr(lib, "openblas_read_env") and hasattr(lib, "blas_thread_shutdown_"):
            libs.append(lib)
    return libs


def set_blas_spin(exponent=DEFAULT_EXPONENT):
    """Make OpenBLAS's idle threads sleep after 2^exponent cycles (4-30) from the next product on.

    A value of OPENBLAS_THREAD_TIMEOUT that the user set in the environment wins: this then changes
    nothing. Call it when no product is running (it stops OpenBLAS's threads). Every OpenBLAS loaded
    so far gets it: numpy's, and scipy's own (its linear algebra) if scipy.linalg is imported. Returns
    whether the setting took effect (False elsewhere than an OpenBLAS of numpy's wheels on Linux).
    """
    if isinstance(exponent, bool) or not (isinstance(exponent, (int, np.integer)) and 4 <= exponent <= 30):
        raise ValueError(f"set_blas_spin: exponent must be an integer from 4 to 30, got {exponent!r}")
    if os.environ.get(VARIABLE):
        return False
    libs = loaded_openblas()
    if not libs:
        return False
    os.environ[VARIABLE] = str(exponent)
    try:
        for lib in libs:
            lib.openblas_read_env()  # OpenBLAS keeps its own copy of the value
    finally:
        del os.environ[VARIABLE]  # the user's environment as it was; child processes start with it
    for lib in libs:
        lib.blas_thread_shutdown_()  # the next product starts the threads, with the new timeout
    return True
