"""Adam follows torch.optim.Adam step for step, and its state survives a save/restore."""
import numpy as np
import pytest

from minigan.nn.module import Parameter
from minigan.optim import Adam


def _problem(rng):
    # A small least-squares problem with two parameter tensors of different shapes.
    a = rng.standard_normal((7, 5))
    b = rng.standard_normal((7, 3))
    w0 = rng.standard_normal((5, 3))
    c0 = rng.standard_normal(3)
    return a, b, w0, c0


def _grads(a, b, w, c):
    r = a @ w + c - b  # (7, 3)
    return a.T @ r, r.sum(axis=0)


@pytest.mark.parametrize("lr,betas,wd", [(2e-4, (0.5, 0.999), 0.0), (1e-2, (0.9, 0.99), 0.0),
                                         (5e-3, (0.5, 0.999), 0.1)])
def test_adam_matches_torch_for_20_steps(torch, rng, lr, betas, wd):
    a, b, w0, c0 = _problem(rng)
    w, c = Parameter(w0.copy()), Parameter(c0.copy())
    opt = Adam([w, c], lr=lr, betas=betas, eps=1e-8, weight_decay=wd)
    tw = torch.tensor(w0.copy(), requires_grad=True)
    tc = torch.tensor(c0.copy(), requires_grad=True)
    topt = torch.optim.Adam([tw, tc], lr=lr, betas=betas, eps=1e-8, weight_decay=wd)
    ta, tb = torch.from_numpy(a), torch.from_numpy(b)
    for _ in range(20):
        opt.zero_grad()
        gw, gc = _grads(a, b, w.data, c.data)
        w.grad += gw
        c.grad += gc
        opt.step()
        topt.zero_grad()
        (0.5 * ((ta @ tw + tc - tb) ** 2).sum()).backward()
        topt.step()
        np.testing.assert_allclose(w.data, tw.detach().numpy(), rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(c.data, tc.detach().numpy(), rtol=1e-10, atol=1e-10)
    # The parameters moved: the comparison above was not between two unchanged copies.
    assert np.max(np.abs(w.data - w0)) > 10 * lr


def test_state_dict_restores_the_trajectory(rng):
    a, b, w0, c0 = _problem(rng)

    def run(steps, opt, w, c):
        for _ in range(steps):
            opt.zero_grad()
            gw, gc = _grads(a, b, w.data, c.data)
            w.grad += gw
            c.grad += gc
            opt.step()

    w, c = Parameter(w0.copy()), Parameter(c0.copy())
    opt = Adam([w, c], lr=1e-2)
    run(10, opt, w, c)
    # Restore a copy of the state into fresh objects halfway, then continue both.
    w2, c2 = Parameter(w0.copy()), Parameter(c0.copy())
    opt2 = Adam([w2, c2], lr=1e-2)
    run(5, opt2, w2, c2)
    saved_state, saved_w, saved_c = opt2.state_dict(), w2.data.copy(), c2.data.copy()
    w3, c3 = Parameter(saved_w), Parameter(saved_c)
    opt3 = Adam([w3, c3], lr=0.5).load_state_dict(saved_state)
    run(5, opt3, w3, c3)
    assert opt3.lr == 1e-2 and opt3.t == 10
    assert np.array_equal(w3.data, w.data) and np.array_equal(c3.data, c.data)


def test_float32_parameters_stay_float32(rng):
    p = Parameter(rng.standard_normal((4, 4)).astype(np.float32))
    opt = Adam([p])
    p.grad += rng.standard_normal((4, 4)).astype(np.float32)
    opt.step()
    assert p.data.dtype == np.float32 and opt.exp_avg[0].dtype == np.float32


def test_load_state_dict_errors(rng):
    p = Parameter(np.zeros((2, 3)))
    opt = Adam([p])
    state = opt.state_dict()
    with pytest.raises(ValueError, match="shape"):
        Adam([Parameter(np.zeros((3, 2)))]).load_state_dict(state)
    with pytest.raises(KeyError, match="exp_avg.1"):
        Adam([p, Parameter(np.zeros(2))]).load_state_dict(state)
    with pytest.raises(ValueError, match="empty"):
        Adam([])


@pytest.mark.parametrize("weight_decay", [0.0, 0.01])
def test_step_in_blocks_equals_the_whole_array_update(rng, monkeypatch, weight_decay):
    # `Adam.step` runs `adam_update` block by block on the flattened parameters; in float32, with
    # blocks of 1 KB (many per parameter, a last one shorter), it gives the whole-array update's bits.
    from minigan.nn.module import Parameter
    from minigan.optim import adam

    monkeypatch.setattr(adam, "_BLOCK_BYTES", 1 << 10)
    shapes = [(33, 17, 4, 4), (7,), (5, 3)]
    ours = [Parameter(rng.standard_normal(s).astype(np.float32)) for s in shapes]
    ref = [p.data.copy() for p in ours]
    opt = Adam(ours, lr=2e-4, betas=(0.5, 0.999), weight_decay=weight_decay)
    m = [np.zeros_like(r) for r in ref]
    v = [np.zeros_like(r) for r in ref]
    for t in range(1, 6):
        grads = [rng.standard_normal(s).astype(np.float32) for s in shapes]
        for p, g in zip(ours, grads):
            p.grad[...] = g
        opt.step()
        for r, g, mi, vi in zip(ref, grads, m, v):
            g = g + weight_decay * r if weight_decay else g
            adam.adam_update(r, g, mi, vi, 0.5, 0.999, 2e-4 / (1 - 0.5**t), np.sqrt(1 - 0.999**t), 1e-8)
        for p, r in zip(ours, ref):
            np.testing.assert_array_equal(p.data, r)
    for a, b in zip(opt.exp_avg + opt.exp_avg_sq, m + v):
        np.testing.assert_array_equal(a, b)


def test_step_updates_a_parameter_that_is_not_contiguous(rng):
    # A parameter whose array is a transposed view cannot be flattened in place: it takes the
    # whole-array update, and the update still lands in it.
    from minigan.nn.module import Parameter

    data = rng.standard_normal((6, 4)).astype(np.float32).T  # (4, 6), not C-contiguous
    p = Parameter(data)
    p.data = data
    before = p.data.copy()
    p.grad = rng.standard_normal(p.data.shape).astype(np.float32)
    Adam([p], lr=0.1).step()
    assert not np.array_equal(p.data, before) and p.data is data
