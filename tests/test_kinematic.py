"""The generator's kinematic output: loops, finite differences, torch, what it does to a skeleton, and
the models, runs and torch route that carry it."""
import numpy as np
import pytest

from minigan.data import tssi
from minigan.data.codec import Codec
from minigan.metrics.motion import bone_length_consistency
from minigan.models import Generator, LabelledGenerator
from minigan.models.kinematic import (
    KinematicOutput,
    kinematic_backward,
    kinematic_forward,
    kinematic_matrices,
    kinematic_naive,
)
from minigan.models.torch_twin import torch_kinematic, twin_of, twins_of_config
from minigan.nn import numerical_gradient
from minigan.train.presets import get_preset


def _lengths(codec, kind):
    return None if kind == "own" else codec.bone_lengths


def _mats(codec, width, dtype=np.float64):
    return kinematic_matrices(codec.order, width, codec.scaler._range()[1] / 2.0, dtype)


KINDS = ["own", "data"]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("shape", [(2, 3, 64, 64), (3, 3, 7, 40)])
def test_forward_equals_the_loops(codec, rng, shape, kind):
    x = rng.uniform(-1, 1, shape)
    out, _ = kinematic_forward(x, _mats(codec, shape[3]), _lengths(codec, kind))
    np.testing.assert_allclose(out, kinematic_naive(x, codec.scaler, codec.order, _lengths(codec, kind)),
                               rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("kind", KINDS)
def test_gradient_matches_finite_differences(codec, rng, kind):
    x = rng.uniform(-1, 1, (2, 3, 9, 64))
    mats, lengths = _mats(codec, 64), _lengths(codec, kind)
    out, cache = kinematic_forward(x, mats, lengths)
    dout = rng.standard_normal(out.shape)
    dx = kinematic_backward(dout, cache, mats)
    idx = rng.choice(x.size, 60, replace=False)
    numeric = numerical_gradient(lambda: kinematic_forward(x, mats, lengths)[0], x, dout, indices=idx)
    np.testing.assert_allclose(dx.reshape(-1)[idx], numeric.reshape(-1)[idx], rtol=1e-6,
                               atol=1e-8 * np.abs(dx).max())


@pytest.mark.parametrize("kind", KINDS)
def test_forward_and_backward_match_torch(torch, codec, rng, kind):
    x = rng.uniform(-1, 1, (3, 3, 11, 64))
    mats, lengths = _mats(codec, 64), _lengths(codec, kind)
    out, cache = kinematic_forward(x, mats, lengths)
    dout = rng.standard_normal(out.shape)
    dx = kinematic_backward(dout, cache, mats)
    t = torch.from_numpy(x).requires_grad_(True)
    tm = {k: torch.from_numpy(v) for k, v in mats.items()}
    tout = torch_kinematic(torch, t, tm["a"], tm["P"], tm["AE"], tm["half_span"],
                           None if lengths is None else torch.from_numpy(lengths))
    tout.backward(torch.from_numpy(dout))
    np.testing.assert_allclose(out, tout.detach().numpy(), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(dx, t.grad.numpy(), rtol=1e-9, atol=1e-10 * np.abs(dx).max())


def test_float32_stays_float32_and_close_to_float64(codec, rng):
    x = rng.uniform(-1, 1, (2, 3, 64, 64))
    out64, _ = kinematic_forward(x, _mats(codec, 64))
    out32, cache = kinematic_forward(x.astype(np.float32), _mats(codec, 64, np.float32))
    assert out32.dtype == np.float32
    assert kinematic_backward(out32, cache, _mats(codec, 64, np.float32)).dtype == np.float32
    np.testing.assert_allclose(out32, out64, atol=2e-5)


def _walking_images(n=4):
    """Real (synthetic) images and their codec: hand waving and hopping."""
    from minigan.data.prepare import prepare_synthetic

    ds = prepare_synthetic(n_per_class=n, progress=False, actions=[23, 26])
    return ds.images[: 2 * n].astype(np.float64), Codec.of(ds)


def test_a_real_skeleton_keeps_its_motion_and_loses_its_stretch():
    images, codec = _walking_images()
    out, _ = kinematic_forward(images, _mats(codec, 64))  # each sequence's own lengths
    before = codec.decode(images.astype(np.float32))  # (N, 100, 25, 3) metres
    after = codec.decode(out.astype(np.float32))
    # Every joint stays within a few centimetres of where the data put it ...
    assert np.linalg.norm(after - before, axis=-1).mean() < 0.03
    # ... and the bones no longer stretch over time as the (noisy) data's do.
    assert bone_length_consistency(after)["std_cm"] < 0.6 * bone_length_consistency(before)["std_cm"]
    # Bodies keep their own sizes (the lengths are the sequence's own mean, not one skeleton's), ~5%
    # smaller: the column resizes of the encoding and the decoding blur neighbouring joints once more.
    from minigan.skeleton import bone_lengths

    size_before = bone_lengths(before.astype(np.float64)).mean(axis=1).sum(axis=1)  # (N,) metres of bone
    size_after = bone_lengths(after.astype(np.float64)).mean(axis=1).sum(axis=1)
    assert np.all((0.9 < size_after / size_before) & (size_after / size_before < 1.0))
    assert np.corrcoef(size_after, size_before)[0, 1] > 0.99  # a larger body stays larger


def test_the_data_lengths_give_every_body_the_datas_bones():
    images, codec = _walking_images()
    out, _ = kinematic_forward(images, _mats(codec, 64), codec.bone_lengths)
    from minigan.skeleton import bone_lengths

    after = bone_lengths(codec.decode(out.astype(np.float32)).astype(np.float64))  # (N, 100, 24) metres
    # The same ~5% shrink as above, the same for every sequence: one body.
    np.testing.assert_allclose(after.mean(axis=1).sum(axis=1) / codec.bone_lengths.sum(), 0.95, atol=0.02)
    assert np.ptp(after.mean(axis=1).sum(axis=1)) < 0.01 * codec.bone_lengths.sum()


def test_module_needs_a_codec_and_checks_shapes(codec, rng):
    with pytest.raises(ValueError, match="lengths must be one of"):
        KinematicOutput("mean")
    with pytest.raises(ValueError, match="bone_lengths"):
        KinematicOutput("data")(rng.uniform(-1, 1, (2, 3, 8, 64)), Codec(actions=[1], class_names=["a"],
                                                                         scaler=codec.scaler))
    layer = KinematicOutput()
    x = rng.uniform(-1, 1, (2, 3, 8, 64))
    with pytest.raises(ValueError, match="no codec"):
        layer(x, None)
    with pytest.raises(ValueError, match=r"\(N, 3, H, W\)"):
        layer(x[:, :2], codec)
    out = layer(x, codec)
    with pytest.raises(ValueError, match="expected dout of shape"):
        layer.backward(out[:, :, :4])
    layer(x, codec)
    np.testing.assert_array_equal(layer.backward(out), kinematic_backward(out, *kinematic_forward(
        x, _mats(codec, 64, x.dtype))[1:], _mats(codec, 64, x.dtype)))
    with pytest.raises(RuntimeError, match="before forward"):
        layer.backward(out)


@pytest.mark.parametrize("cls,kind", [(Generator, "own"), (LabelledGenerator, "own"),
                                      (LabelledGenerator, "data")])
def test_generator_with_it_has_the_same_weights_and_matches_its_torch_twin(torch, codec, rng, cls, kind):
    plain = cls(dim_z=6, num_classes=2, width=16, rng=np.random.default_rng(3), dtype=np.float64)
    G = cls(dim_z=6, num_classes=2, width=16, rng=np.random.default_rng(3), dtype=np.float64, kinematic=kind)
    shapes = {k: v.shape for k, v in G.state_dict().items()}
    assert shapes == {k: v.shape for k, v in plain.state_dict().items()}
    assert G.config["kinematic"] == kind and "kinematic" not in plain.config
    z, y = rng.standard_normal((3, 6)), np.array([0, 1, 1])
    with pytest.raises(ValueError, match="no codec"):
        G(z, y)
    G.codec = plain.codec = codec
    out = G(z, y)
    raw = plain(z, y)
    mats = _mats(codec, 64)
    np.testing.assert_allclose(out, kinematic_forward(raw, mats, _lengths(codec, kind))[0], rtol=1e-12,
                               atol=1e-12)
    dout = rng.standard_normal(out.shape)
    dz = G.backward(dout)
    tG = twin_of(torch, G)
    assert list(tG.state_dict()) == list(G.state_dict())
    tz = torch.from_numpy(z).requires_grad_(True)
    tout = tG(tz, torch.from_numpy(y))
    tout.backward(torch.from_numpy(dout))
    np.testing.assert_allclose(out, tout.detach().numpy(), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(dz, tz.grad.numpy(), rtol=1e-8, atol=1e-10 * np.abs(dz).max())
    for name, p in G.named_parameters():
        np.testing.assert_allclose(p.grad, dict(tG.named_parameters())[name].grad.numpy(), rtol=1e-8,
                                   atol=1e-10 * np.abs(p.grad).max())


def test_config_twins_need_the_runs_data(torch, codec):
    config = get_preset("tiny", g_kinematic="data", epochs=1)
    with pytest.raises(ValueError, match="data information"):
        twins_of_config(torch, config, 2)
    tG, _ = twins_of_config(torch, config, 2, codec.to_info())
    assert tG.kinematic and "kinematic_P" not in tG.state_dict()


def test_the_paper_preset_keeps_it_off_and_a_wrong_value_is_refused():
    assert get_preset("paper").g_kinematic == "off"
    with pytest.raises(ValueError, match="g_kinematic must be 'off', 'own' or 'data'"):
        get_preset("paper", g_kinematic="yes")


def test_the_module_rebuilds_its_matrices_when_the_codecs_values_change(codec, rng):
    layer = KinematicOutput("data")
    x = rng.uniform(-1, 1, (2, 3, 8, 64))
    first = layer(x, codec)
    same = Codec(actions=codec.actions, class_names=codec.class_names, scaler=codec.scaler,
                 bone_lengths=codec.bone_lengths.copy())
    np.testing.assert_array_equal(layer(x, same), first)  # another object, the same values
    wider = tssi.Scaler(data_min=[-1.9, -1.1, -0.5], data_max=[0.8, 0.9, 0.7])
    other = Codec(actions=codec.actions, class_names=codec.class_names, scaler=wider,
                  bone_lengths=codec.bone_lengths)
    expected, _ = kinematic_forward(x, _mats(other, 64), other.bone_lengths)
    np.testing.assert_allclose(layer(x, other), expected, rtol=1e-12, atol=1e-12)
    assert np.abs(expected - first).max() > 1e-3
