"""Fully connected layer, forward and backward, torch's `nn.Linear` layout.

    out = x @ weight.T + bias

`weight` is `(out_features, in_features)` like torch's, so a torch state dict loads unchanged.
The backward pass is two matrix products and a sum:

    dx = dout @ weight,   dweight = dout.T @ x,   dbias = sum over rows of dout

Leading axes beyond the last are flattened into rows, as torch does for `(*, in_features)` inputs.
"""
import numpy as np


def _check(fname, x, weight, bias):
    if not isinstance(x, np.ndarray) or x.ndim < 1:
        raise ValueError(f"{fname}: expected x of shape (N, in_features), got {getattr(x, 'shape', x)}")
    if weight.ndim != 2:
        raise ValueError(f"{fname}: expected weight of shape (out_features, in_features), got {weight.shape}")
    if x.shape[-1] != weight.shape[1]:
        raise ValueError(
            f"{fname}: expected x of shape (N, {weight.shape[1]}) for weight {weight.shape}, got {x.shape}"
        )
    if bias is not None and bias.shape != (weight.shape[0],):
        raise ValueError(f"{fname}: expected bias of shape ({weight.shape[0]},), got {bias.shape}")


def linear_forward(x, weight, bias):
    """Affine map of the last axis. Returns (out, cache).

    Shapes:
        x: (N, in_features) or (*, in_features); weight: (out_features, in_features);
        bias: (out_features,) or None -> out: (N, out_features) or (*, out_features)
    """
    _check("linear_forward", x, weight, bias)
    rows = x.reshape(-1, x.shape[-1])  # (M, in)
    out = rows @ weight.T  # (M, out)
    if bias is not None:
        out += bias
    return out.reshape(x.shape[:-1] + (weight.shape[0],)), (rows, x.shape, weight, bias is not None)


def linear_backward(dout, cache):
    """Gradients of `linear_forward`: (dx, dweight, dbias); dbias is None without a bias.

    Shapes:
        dout: (N, out_features) -> dx: (N, in_features), dweight: (out_features, in_features),
        dbias: (out_features,)
    """
    rows, x_shape, weight, has_bias = cache
    expected = x_shape[:-1] + (weight.shape[0],)
    if dout.shape != expected:
        raise ValueError(f"linear_backward: expected dout of shape {expected}, got {dout.shape}")
    drows = dout.reshape(-1, weight.shape[0])  # (M, out)
    dx = (drows @ weight).reshape(x_shape)  # (*, in)
    dweight = drows.T @ rows  # (out, in)
    dbias = drows.sum(axis=0) if has_bias else None  # (out,)
    return dx, dweight, dbias
