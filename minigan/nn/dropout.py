"""`Dropout`: inverted dropout with its mask drawn from an explicit rng (math in `functional.dropout`)."""
import numpy as np

from .functional.dropout import dropout_backward, dropout_forward
from .module import Module, check_input, check_dout


class Dropout(Module):
    """torch's `nn.Dropout(p=0.5)`: zero each element with probability p in training mode and scale the
    rest by 1 / (1 - p); the identity in eval mode.

    The mask comes from `rng` (an `np.random.Generator`, default `np.random.default_rng(0)`), so a run
    is reproducible; the mask of the last forward pass is `self.last_mask` (True = kept).

    Shapes:
        x: any shape -> out: the same shape
    """

    def __init__(self, p=0.5, *, rng=None):
        super().__init__()
        if not 0.0 <= float(p) <= 1.0:
            raise ValueError(f"Dropout: dropout probability has to be between 0 and 1, got {p}")
        self.p = float(p)
        self.rng = np.random.default_rng(0) if rng is None else rng
        self.last_mask = None

    def forward(self, x, mask=None):
        """`mask` (boolean, like x) replaces the random draw, to replay a given mask."""
        check_input(self, x)
        if mask is not None and (not isinstance(mask, np.ndarray) or mask.shape != x.shape):
            raise ValueError(f"Dropout: expected mask of shape {x.shape}, got {getattr(mask, 'shape', mask)}")
        active = self.training and self.p > 0
        if active and mask is None:
            mask = self.rng.random(x.shape) >= self.p
        out, cache = dropout_forward(x, self.p, active, mask=mask)
        object.__setattr__(self, "last_mask", mask if active else None)
        self._keep_cache((cache, out.shape))
        return out

    def backward(self, dout):
        cache, shape = self._take_cache()
        check_dout(self, dout, shape)
        return dropout_backward(dout, cache)

    def extra_repr(self):
        return f"p={self.p}"
