"""Adam (Kingma & Ba 2015), the same update as `torch.optim.Adam` with its defaults otherwise.

For each parameter p with gradient g, at step t = 1, 2, ...:

    m <- beta1 m + (1 - beta1) g             first moment
    v <- beta2 v + (1 - beta2) g^2           second moment
    p <- p - lr / (1 - beta1^t) * m / (sqrt(v) / sqrt(1 - beta2^t) + eps)

The bias corrections undo the zero initialisation of m and v. The defaults are torch's
(lr=1e-3, betas=(0.9, 0.999), eps=1e-8). The paper trains with lr 0.0002 and does not give the
betas; beta1 = 0.5 is DC-GAN's convention (Radford et al.), and the presets pass both explicitly
(`TrainConfig.lr`, `beta1`). The GAN holds two independent Adam objects, one per network.
"""
import numpy as np

from ..nn.functional._blocks import over_samples

# Blocks of the flattened parameter for `Adam.step` (see there).
_BLOCK_BYTES = 1 << 19


def adam_update(p, g, m, v, beta1, beta2, step_size, bias_correction2_sqrt, eps):
    """One Adam update of one parameter, in place on p, m and v (arrays of one shape and dtype).

    The formula of the module docstring as whole-array numpy passes: the reference that
    `Adam.step` runs block by block (the same passes on each block give the same bits).
    """
    m *= beta1
    m += (1 - beta1) * g
    v *= beta2
    v += (1 - beta2) * (g * g)
    denom = np.sqrt(v)
    denom /= bias_correction2_sqrt
    denom += eps
    p -= (step_size * m / denom).astype(p.dtype, copy=False)


def _flat(a):
    """A 1-D view of a contiguous array (writes land in `a`), or None."""
    return a.reshape(-1) if a.flags.c_contiguous else None


class Adam:
    def __init__(self, params, lr=1e-3, betas=(0.9, 0.999), eps=1e-8, weight_decay=0.0):
        self.params = list(params)
        if not self.params:
            raise ValueError("Adam: got an empty parameter list")
        if lr <= 0 or not 0 <= betas[0] < 1 or not 0 <= betas[1] < 1 or eps <= 0 or weight_decay < 0:
            raise ValueError(f"Adam: invalid hyper-parameters lr={lr}, betas={betas}, eps={eps}, "
                             f"weight_decay={weight_decay}")
        self.lr = float(lr)
        self.betas = (float(betas[0]), float(betas[1]))
        self.eps = float(eps)
        self.weight_decay = float(weight_decay)
        self.t = 0
        self.exp_avg = [np.zeros_like(p.data) for p in self.params]
        self.exp_avg_sq = [np.zeros_like(p.data) for p in self.params]

    def zero_grad(self):
        for p in self.params:
            p.grad[...] = 0

    def step(self):
        self.t += 1
        beta1, beta2 = self.betas
        bias_correction1 = 1 - beta1**self.t
        bias_correction2_sqrt = np.sqrt(1 - beta2**self.t)
        step_size = self.lr / bias_correction1
        constants = (beta1, beta2, step_size, bias_correction2_sqrt, self.eps)
        for p, m, v in zip(self.params, self.exp_avg, self.exp_avg_sq):
            g = p.grad
            if self.weight_decay:
                g = g + self.weight_decay * p.data  # L2 penalty folded into the gradient, as torch does
            flats = [_flat(a) for a in (p.data, g, m, v)]
            if any(f is None for f in flats):
                adam_update(p.data, g, m, v, *constants)
                continue
            fp, fg, fm, fv = flats
            # In place and in cache-sized blocks on the thread pool: the update's thirteen passes then
            # read each block from cache, not the parameter (8 MB in D's last block) from memory
            # thirteen times on one core. The paper's D: 42 -> 25 ms a step (medians of 60, alternating).
            over_samples(lambda i0, i1: adam_update(fp[i0:i1], fg[i0:i1], fm[i0:i1], fv[i0:i1], *constants),
                         fp, block_bytes=_BLOCK_BYTES)

    # -- state ------------------------------------------------------------------------------------
    def state_dict(self):
        """A flat {name: ndarray or number} dict, ready for np.savez: hyper-parameters, step, moments."""
        state = {"lr": self.lr, "beta1": self.betas[0], "beta2": self.betas[1], "eps": self.eps,
                 "weight_decay": self.weight_decay, "step": self.t}
        for i, (m, v) in enumerate(zip(self.exp_avg, self.exp_avg_sq)):
            state[f"exp_avg.{i}"] = m.copy()
            state[f"exp_avg_sq.{i}"] = v.copy()
        return state

    def load_state_dict(self, state):
        n = len(self.params)
        for i, p in enumerate(self.params):
            for key in (f"exp_avg.{i}", f"exp_avg_sq.{i}"):
                if key not in state:
                    raise KeyError(f"Adam.load_state_dict: missing {key!r} "
                                   f"(the optimiser has {n} parameters)")
                if np.shape(state[key]) != p.data.shape:
                    raise ValueError(f"Adam.load_state_dict: {key} has shape {np.shape(state[key])}, "
                                     f"parameter {i} has {p.data.shape}")
        if f"exp_avg.{n}" in state:
            raise ValueError(f"Adam.load_state_dict: the state holds more than the optimiser's "
                             f"{n} parameters")
        self.lr = float(state["lr"])
        self.betas = (float(state["beta1"]), float(state["beta2"]))
        self.eps = float(state["eps"])
        self.weight_decay = float(state["weight_decay"])
        self.t = int(state["step"])
        dtypes = [p.data.dtype for p in self.params]
        self.exp_avg = [np.array(state[f"exp_avg.{i}"], dtype=d) for i, d in enumerate(dtypes)]
        self.exp_avg_sq = [np.array(state[f"exp_avg_sq.{i}"], dtype=d) for i, d in enumerate(dtypes)]
        return self
