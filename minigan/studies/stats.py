"""The few statistics every study summary uses: mean ± std over seeds, and how two means compare."""

import math

import numpy as np


def mean_std(values):
    """Mean and sample standard deviation (ddof 1; 0 for one value) of the finite values, NaN if none."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=np.float64)
    if v.size == 0:
        return float("nan"), float("nan")
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0


def fmt(x, spec=".3g"):
    return "-" if x is None or not math.isfinite(x) else format(x, spec)


def fmt_mean_std(values, spec=".3g"):
    m, s = mean_std(values)
    return f"{fmt(m, spec)} ± {fmt(s, spec)}"


def separation(m1, s1, m2, s2, n_seeds):
    """How two means compare given their stds: the words a summary uses."""
    if n_seeds < 2:
        return "one seed only, so no spread to judge the difference by"
    if abs(m1 - m2) > s1 + s2:
        return "separated by more than the two stds"
    return "within the stds: not resolved at this number of seeds"
