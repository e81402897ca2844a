"""The R1 penalty for D (Mescheder, Geiger and Nowozin, "Which Training Methods for GANs do actually
Converge?", ICML 2018): D's logit should be flat around the real images. Not in the paper.

    R1 = gamma / 2 * mean_i || d S / d x_i ||^2,    S(x) = sum_i logit D(x, y)_i

Its gradient for D's weights theta needs a derivative of a derivative:

    d R1 / d theta = gamma / N * (d g / d theta)^T g,    g = d S / d x  (N, 3, 64, 64)
                   = gamma / N * d/d theta [ v . dS/dx ]  at v = g held fixed

and `v . dS/dx` is S's derivative along v, which two forward passes approximate by a central
difference (a Hessian-vector product without a second backward through every layer):

    d R1 / d theta ~ gamma / (2 eps N) * [ dS/d theta (x + eps g) - dS/d theta (x - eps g) ]

The step eps is chosen so that eps * g moves the images by `step` in root mean square (images lie in
[-1, 1]). D's LeakyReLUs keep the slopes they had at x during the two displaced passes
(`LeakyReLU.hold_slopes`): the exact second derivative of a kink is zero almost everywhere, but a
displacement crosses thousands of them, and their jumps alone would make the difference an O(1)
error at any usable step. With the slopes held, D is smooth in x (batch norm is), and the error is
O(step^2): ~2e-4 of the gradient at the float32 default step 1e-3 (rounding takes over below it),
~1e-10 at float64's 1e-6, against torch's double backward (`tests/test_r1.py`). D's minibatch-std
channel (a square root) is ~1000x more curved: `TrainConfig` refuses the two together.

The penalty costs one backward for g and two forward-backward passes; taken every `d_r1_every`
steps with gamma multiplied by that interval, as StyleGAN2 does (Karras et al. 2020), that is ~3 D
passes per 16 steps.

D is in training mode, so each pass normalises with its own batch's statistics, as the gradient of
S with batch norm does; the passes leave D's running statistics as they were.
"""
import numpy as np

from minigan.nn import LeakyReLU


def _running_statistics(D):
    """A copy of every buffer of D (the batch norms' running statistics)."""
    return [(m, name, np.array(b, copy=True)) for m in D.modules() for name, b in m._buffers.items()]


def _restore(saved):
    for m, name, array in saved:
        m._set_buffer(name, array)


def r1_gradient(D, x, labels, gamma, step=None):
    """Add d R1 / d theta to D's parameter gradients; returns R1 (a float).

    Shapes: x (N, 3, 64, 64) real images, labels (N,) int. `gamma` the penalty's weight, `step`
    the root-mean-square size of the finite-difference displacement in image units (default: 1e-3
    in float32, 1e-6 in float64).
    """
    if step is None:
        step = 1e-6 if x.dtype == np.float64 else 1e-3
    n = len(x)
    saved = _running_statistics(D)
    kinks = [m for m in D.modules() if isinstance(m, LeakyReLU)]
    try:
        D(x, labels, logits=True)  # (N,)
        for m in kinks:
            m.hold_slopes()
        with D.parameter_grads_off():
            g = D.backward(np.ones(n, dtype=x.dtype))  # (N, 3, 64, 64): dS/dx
        value = 0.5 * gamma * float(np.sum(np.square(g, dtype=np.float64))) / n
        rms = float(np.sqrt(np.mean(np.square(g, dtype=np.float64))))
        if rms == 0.0:  # S is flat already: no gradient
            return value
        eps = step / rms
        scale = gamma / (2.0 * eps * n)
        for sign in (1.0, -1.0):
            D((x + (sign * eps) * g).astype(x.dtype, copy=False), labels, logits=True)  # (N,)
            D.backward(np.full(n, sign * scale, dtype=x.dtype), input_grad=False)
    finally:
        for m in kinks:
            m.release_slopes()
        _restore(saved)
    return value
