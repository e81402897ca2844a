"""Timing and memory helpers shared by the benchmarks: medians, ratios, peak memory, markdown."""
import os
import platform
import subprocess
import sys
import time

import numpy as np

THREADS = 2


def median_ms(fn, repeats=7, warmup=2, setup=None):
    """Median wall time of `fn()` in milliseconds; `setup()` runs untimed before each call."""
    for _ in range(warmup):
        if setup:
            setup()
        fn()
    times = []
    for _ in range(repeats):
        if setup:
            setup()
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def peak_rss_mb(code):
    """Peak resident memory (MB) that `code`'s `work()` adds, in a fresh interpreter.

    Each framework runs in its own process so one cannot inherit the other's allocations. The
    snippet defines `setup()` (imports, layer, inputs; not counted) and `work()`. Linux resets the
    high-water mark when 5 is written to /proc/self/clear_refs, so the import's own peak is excluded.
    """
    script = code + (
        "\ndef _kb(field):\n"
        "    for line in open('/proc/self/status'):\n"
        "        if line.startswith(field):\n"
        "            return int(line.split()[1])\n"
        "setup()\n"
        "open('/proc/self/clear_refs', 'w').write('5')\n"
        "base = _kb('VmRSS:')\nwork()\nprint((_kb('VmHWM:') - base) / 1024)\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def machine_line(torch):
    blas = "unknown BLAS"
    try:
        cfg = np.show_config(mode="dicts")
        blas = cfg["Build Dependencies"]["blas"]["name"] + " " + cfg["Build Dependencies"]["blas"]["version"]
    except Exception:  # older numpy without mode="dicts"
        pass
    names = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OPENBLAS_THREAD_TIMEOUT", "OMP_NUM_THREADS",
             "MINIGAN_BLOCK_THREADS")
    env = ", ".join(f"{k}={os.environ[k]}" for k in names if k in os.environ)
    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
            f"Python {platform.python_version()}, numpy {np.__version__} ({blas}), "
            f"torch {torch.__version__} with {torch.get_num_threads()} threads"
            + (f"; {env}" if env else ""))


def load_line():
    """The 1, 5 and 15 minute load averages, to record how busy the machine was."""
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.1f} / {five:.1f} / {fifteen:.1f} on {os.cpu_count()} cores"


def markdown_table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def ratio(a, b):
    return f"{a / b:.2f}x"
