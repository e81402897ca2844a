"""Binary cross-entropy on probabilities, mean reduction, with torch's BCELoss clamps.

    loss = mean( -(t * log(x) + (1 - t) * log(1 - x)) ),   each log clamped at -100

so a saturated input (x exactly 0 or 1) gives a finite loss of at most 100 per element. The
gradient is torch's, with its own clamp of the denominator (GRAD_EPS, float32(1e-12)):

    dloss/dx = dloss * (x - t) / max(x * (1 - x), GRAD_EPS) / numel

Shapes:
    input, target: any shape (equal) -> loss: () ; dinput: like input
"""
import numpy as np

LOG_CLAMP = -100.0
# torch stores this clamp as a C float, so in float64 it is float32(1e-12) = 9.9999999600e-13, not 1e-12.
GRAD_EPS = float(np.float32(1e-12))


def bce_forward(input, target):
    """Mean binary cross-entropy of probabilities `input` against `target`. Returns (loss, cache)."""
    x, t = np.asarray(input), np.asarray(target)
    if x.shape != t.shape:
        raise ValueError(f"bce_forward: target shape {t.shape} differs from input shape {x.shape}")
    if x.size and not (np.all(x >= 0) and np.all(x <= 1)):
        raise ValueError(
            f"bce_forward: input must be probabilities in [0, 1], got values in [{np.min(x)}, {np.max(x)}]"
        )
    with np.errstate(divide="ignore"):  # log(0) = -inf is clamped just below
        log_x = np.maximum(np.log(x), LOG_CLAMP)
        log_1mx = np.maximum(np.log1p(-x), LOG_CLAMP)
    loss = np.mean((t - 1) * log_1mx - t * log_x)
    return np.asarray(loss, dtype=x.dtype), (x, t)


def bce_backward(dloss, cache):
    """Gradient of the mean BCE with respect to `input`, for an upstream scalar `dloss`."""
    x, t = cache
    dloss = x.dtype.type(dloss)
    return dloss * (x - t) / np.maximum((1 - x) * x, x.dtype.type(GRAD_EPS)) / x.dtype.type(x.size)
