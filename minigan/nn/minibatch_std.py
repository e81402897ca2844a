"""`MinibatchStd`: the minibatch standard-deviation channel (`functional/minibatch_std.py`)."""
from .functional.minibatch_std import minibatch_std_backward, minibatch_std_forward
from .kernel_module import KernelModule


class MinibatchStd(KernelModule):
    """Appends one channel holding the mean standard deviation of the sample's group of `group`.

    Shapes:
        x (N, C, H, W) -> out (N, C + 1, H, W)
    """

    _forward_kernel = staticmethod(minibatch_std_forward)
    _backward_kernel = staticmethod(minibatch_std_backward)
    _ndim = 4

    def __init__(self, group=4):
        super().__init__()
        if int(group) < 2:
            raise ValueError(f"MinibatchStd: group must be at least 2, got {group}")
        self.group = int(group)

    def _args(self):
        return (self.group,)

    def extra_repr(self):
        return f"group={self.group}"
