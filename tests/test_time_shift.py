"""D's time-shift augmentation: the kernel against its loop reference, finite differences and torch."""
import numpy as np
import pytest

from minigan.nn import numerical_gradient, rel_error
from minigan.nn.functional.time_shift import (
    random_shifts,
    shift_matrices,
    time_shift_backward,
    time_shift_forward,
    time_shift_naive,
)

SHIFTS = np.array([3, -2, 0, 7, -7])


def test_kernel_equals_the_loop_reference(rng):
    x = rng.standard_normal((5, 3, 12, 4))
    dout = rng.standard_normal(x.shape)
    out, cache = time_shift_forward(x, SHIFTS)
    ref_out, ref_dx = time_shift_naive(x, SHIFTS, dout)
    assert rel_error(out, ref_out) < 1e-14
    assert rel_error(time_shift_backward(dout, cache), ref_dx) < 1e-14


def test_rows_move_and_the_edge_frame_repeats(rng):
    x = rng.standard_normal((5, 2, 12, 3))
    out, _ = time_shift_forward(x, SHIFTS)
    np.testing.assert_array_equal(out[0, :, 3:], x[0, :, :-3])  # later by 3 rows
    np.testing.assert_array_equal(out[0, :, :3], np.repeat(x[0, :, :1], 3, axis=1))  # the first frame held
    np.testing.assert_array_equal(out[1, :, :-2], x[1, :, 2:])  # earlier by 2 rows
    np.testing.assert_array_equal(out[1, :, -2:], np.repeat(x[1, :, -1:], 2, axis=1))
    np.testing.assert_array_equal(out[2], x[2])


def test_backward_matches_finite_differences(rng):
    x = rng.standard_normal((5, 2, 10, 3))
    dout = rng.standard_normal(x.shape)
    out, cache = time_shift_forward(x, SHIFTS)
    numeric = numerical_gradient(lambda: time_shift_forward(x, SHIFTS)[0], x, dout)
    np.testing.assert_allclose(time_shift_backward(dout, cache), numeric, rtol=1e-8, atol=1e-9)


def test_matches_torch_gather(torch, rng):
    x = rng.standard_normal((5, 3, 16, 6))
    dout = rng.standard_normal(x.shape)
    out, cache = time_shift_forward(x, SHIFTS)
    dx = time_shift_backward(dout, cache)
    tx = torch.from_numpy(x).requires_grad_(True)
    src = torch.clamp(torch.arange(16)[None, :] - torch.from_numpy(SHIFTS)[:, None], 0, 15)  # (N, H)
    tout = torch.gather(tx, 2, src[:, None, :, None].expand(-1, 3, -1, 6))
    tout.backward(torch.from_numpy(dout))
    np.testing.assert_allclose(out, tout.detach().numpy(), rtol=1e-12, atol=0)
    np.testing.assert_allclose(dx, tx.grad.numpy(), rtol=1e-12, atol=1e-12)


def test_float32_stays_float32_and_shapes_are_checked(rng):
    x = rng.standard_normal((2, 3, 8, 8)).astype(np.float32)
    out, cache = time_shift_forward(x, np.array([1, -1]))
    assert out.dtype == np.float32 and time_shift_backward(out, cache).dtype == np.float32
    with pytest.raises(ValueError, match=r"one shift per sample, shape \(2,\), got \(3,\)"):
        time_shift_forward(x, np.array([1, 2, 3]))


def test_random_shifts_cover_the_range_and_follow_the_seed():
    a = random_shifts(np.random.default_rng(1), 2000, 4)
    assert a.min() == -4 and a.max() == 4
    np.testing.assert_array_equal(a, random_shifts(np.random.default_rng(1), 2000, 4))
    m = shift_matrices(np.array([2]), 5)
    np.testing.assert_array_equal(m[0].sum(axis=1), np.ones(5))  # every output row reads one source row
