"""Sampling: shapes, seeds, the generator's train/eval flags, latent interpolation, missing codec."""
import numpy as np
import pytest

from minigan import sampling, viz
from minigan.models import Generator
from minigan.nn import BatchNorm2d, Conv2d
from minigan.sampling import generate_images, interpolate_latent, latent_codes, sample
from minigan.skeleton import BONES


class StandInCodec:
    """decode(images) -> (N, 100, 25, 3): pixels rearranged, so different images give different output."""

    def __init__(self):
        self.calls = []

    def decode(self, images):
        self.calls.append(images)
        seq = images[:, :, :50, :25].transpose(0, 2, 3, 1)  # (N, 50, 25, 3)
        return np.repeat(seq, 2, axis=1).astype(np.float64)  # (N, 100, 25, 3)


@pytest.fixture
def generator():
    rng = np.random.default_rng(3)
    G = Generator(dim_z=4, num_classes=3, width=16, rng=rng)
    for m in G.modules():
        if isinstance(m, Conv2d):  # He-scaled weights: DC-GAN's 0.02 makes a tiny model's images ~0
            m.weight.data *= np.float32(np.sqrt(2 / m.weight.data[0].size) / 0.02)
        if isinstance(m, BatchNorm2d):  # statistics away from (0, 1): eval and train modes then differ
            m._set_buffer("running_mean", rng.normal(0, 0.1, m.num_features).astype(np.float32))
            m._set_buffer("running_var", rng.uniform(0.5, 1.5, m.num_features).astype(np.float32))
    return G


def test_sample_shape_dtype_and_default_codec(generator):
    codec = StandInCodec()
    generator.codec = codec
    seqs = sample(generator, [0, 2, 1, 1, 0])
    assert seqs.shape == (5, 100, 25, 3) and seqs.dtype == np.float32
    assert len(codec.calls) == 1 and codec.calls[0].shape == (5, 3, 64, 64)
    other = StandInCodec()
    sample(generator, [0], codec=other)  # an explicit codec wins over generator.codec
    assert len(other.calls) == 1 and len(codec.calls) == 1


def test_sample_is_deterministic_for_a_seed_and_uses_eval_mode(generator):
    codec = StandInCodec()
    labels = np.array([0, 1, 2, 2])
    a = sample(generator, labels, seed=5, codec=codec)
    b = sample(generator, labels, seed=5, codec=codec)
    c = sample(generator, labels, seed=6, codec=codec)
    assert np.array_equal(a, b) and not np.allclose(a, c)
    z = np.random.default_rng(5).standard_normal((4, 4)).astype(np.float32)
    expected = generator.eval()(z, labels)
    generator.train()
    assert np.array_equal(generate_images(generator, labels, seed=5), expected)
    # Eval mode makes each sample independent of its batch, so batching changes nothing.
    assert np.allclose(generate_images(generator, labels, seed=5, batch_size=3), expected, rtol=0, atol=1e-6)
    assert not np.allclose(generator(z, labels), expected, atol=1e-3)  # train mode would have differed


def test_sampling_restores_every_module_mode(generator):
    codec = StandInCodec()
    generator.train()
    generator.blocks[1].eval()  # a partly frozen model comes back exactly as it was
    before = [m.training for m in generator.modules()]
    stats = generator.blocks[0][3].running_mean.copy()
    sample(generator, [0, 1], codec=codec)
    assert [m.training for m in generator.modules()] == before
    assert np.array_equal(generator.blocks[0][3].running_mean, stats)  # eval: no statistics update
    generator.eval()
    sample(generator, [0, 1], codec=codec)
    assert not any(m.training for m in generator.modules())


def test_sample_restores_mode_after_an_error(generator):
    generator.train()
    with pytest.raises(ValueError, match="labels must lie in"):
        generate_images(generator, [0, 7])
    assert all(m.training for m in generator.modules())


def test_sample_without_codec_is_a_clear_error(generator):
    with pytest.raises(ValueError, match="no codec.*pass codec=.*generator.codec"):
        sample(generator, [0, 1])


def test_given_z_is_used_and_checked(generator):
    z = np.stack([np.zeros(4, np.float32), np.ones(4, np.float32), np.zeros(4, np.float32)])  # (3, 4)
    images = generate_images(generator, [1, 1, 1], z=z)
    with generator.modes_kept():
        generator.eval()
        direct = generator(z, np.array([1, 1, 1]))
    np.testing.assert_array_equal(images, direct)  # the codes given, in eval mode, in their order
    assert np.abs(images[1] - images[0]).max() > 1e-2  # another code, another image
    # The same code twice: the same image up to float32 rounding, not to the bit: a BLAS product
    # may round a column by its position in the call (seen with OpenBLAS on an AVX2 CPU, ~1 ulp).
    np.testing.assert_allclose(images[2], images[0], rtol=0, atol=1e-6)
    with pytest.raises(ValueError, match=r"expected z of shape \(2, 4\)"):
        generate_images(generator, [1, 1], z=np.zeros((2, 5)))


def record_inputs(generator):
    seen = []
    forward = generator.forward

    def recording(z, labels):
        seen.append((z.copy(), np.asarray(labels).copy()))
        return forward(z, labels)

    generator.forward = recording
    return seen


def test_interpolation_varies_exactly_one_dimension(generator):
    seen = record_inputs(generator)
    values = np.array([-2.0, -0.5, 0.0, 1.5])
    base = np.array([0.1, -0.7, 0.9, 0.4])
    seqs = interpolate_latent(generator, 2, dim=1, values=values, base_z=base, codec=StandInCodec())
    assert seqs.shape == (4, 100, 25, 3)
    (z, labels), = seen
    assert np.array_equal(labels, [2, 2, 2, 2])
    np.testing.assert_allclose(z[:, 1], values, rtol=1e-7)
    others = np.delete(z, 1, axis=1)  # (V, dim_z - 1)
    np.testing.assert_allclose(others, np.tile(np.delete(base, 1), (4, 1)), rtol=1e-7)
    assert len({seq.tobytes() for seq in seqs}) == 4  # the swept dimension changes the motion


def test_interpolation_default_base_depends_on_seed_only(generator):
    seen = record_inputs(generator)
    interpolate_latent(generator, 0, dim=3, seed=4, codec=StandInCodec())
    interpolate_latent(generator, 0, dim=3, seed=4, codec=StandInCodec())
    interpolate_latent(generator, 0, dim=3, seed=9, codec=StandInCodec())
    (z1, _), (z2, _), (z3, _) = seen
    assert np.array_equal(z1, z2) and not np.allclose(z1[:, :3], z3[:, :3])
    np.testing.assert_allclose(z1[:, 3], np.linspace(-1, 1, 5), rtol=1e-7)
    assert np.all(z1[:, :3] == z1[:1, :3])
    with pytest.raises(ValueError, match=r"dim must lie in \[0, 4\)"):
        interpolate_latent(generator, 0, dim=4, codec=StandInCodec())


def test_plot_latent_interpolation_draws_one_strip_per_value(generator):
    """The real figure: one row per value, titled with z[dim], n_poses axes in each row."""
    values = [-1, 0, 1]
    fig = viz.plot_latent_interpolation(generator, 1, dim=0, values=values, codec=StandInCodec(), n_poses=2)
    rows = fig.subfigs
    assert [row._suptitle.get_text() for row in rows] == ["z[0] = -1.00", "z[0] = +0.00", "z[0] = +1.00"]
    assert [len(row.axes) for row in rows] == [2, 2, 2]
    # Each row draws its own sequence of `interpolate_latent`: the first bone of the first pose.
    seqs = interpolate_latent(generator, 1, dim=0, values=values, codec=StandInCodec())
    child, parent = BONES[0]
    for row, seq in zip(rows, seqs):  # bone 0 of pose 0, as the strips' camera sees it
        np.testing.assert_allclose(row.axes[0].collections[0].get_segments()[0],
                                   viz._screen(seq[0])[[child, parent]], rtol=1e-12)
    assert not np.array_equal(seqs[0], seqs[2])
    with pytest.raises(TypeError, match="frames"):  # only plot_pose_strips' own arguments pass through
        viz.plot_latent_interpolation(generator, 1, dim=0, codec=StandInCodec(), frames=4)


def test_plot_latent_interpolation_moved_to_viz():
    with pytest.raises(AttributeError, match="moved to minigan.viz.plot_latent_interpolation"):
        sampling.plot_latent_interpolation


def test_latent_codes_plain_and_truncated():
    plain = latent_codes(300, 16, seed=3)
    np.testing.assert_array_equal(plain, np.random.default_rng(3).standard_normal((300, 16)))
    np.testing.assert_array_equal(latent_codes(300, 16, seed=3, truncation=np.inf), plain)  # inf: none
    z = latent_codes(300, 16, seed=3, truncation=0.5)
    assert z.shape == (300, 16) and np.abs(z).max() < 0.5 and np.abs(z).max() > 0.49
    inside = np.abs(plain) < 0.5
    np.testing.assert_array_equal(z[inside], plain[inside])  # entries already inside are kept
    assert not np.any(z[~inside] == plain[~inside])  # the others are redrawn
    np.testing.assert_array_equal(latent_codes(300, 16, seed=3, truncation=0.5), z)  # deterministic
    # Redrawn, not clipped: inside the bound the codes stay spread like N(0, 1) conditioned on |z| < t.
    assert abs(np.mean(np.abs(z)) - 0.2447) < 0.01  # E|z| given |z| < 0.5 for N(0, 1)
    for bad in (0.05, 0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="truncation must be at least 0.1"):
            latent_codes(4, 2, truncation=bad)


def test_generate_images_and_sample_with_truncation(generator):
    labels = np.array([0, 1, 2, 2, 1])
    z = latent_codes(5, generator.dim_z, seed=7, truncation=1.0).astype(np.float32)
    expected = generate_images(generator, labels, z=z)
    np.testing.assert_array_equal(generate_images(generator, labels, seed=7, truncation=1.0), expected)
    assert not np.allclose(generate_images(generator, labels, seed=7), expected)
    codec = StandInCodec()
    sample(generator, labels, seed=7, codec=codec, truncation=1.0)
    np.testing.assert_array_equal(codec.calls[-1], expected)
    with pytest.raises(ValueError, match="pass z or truncation, not both"):
        generate_images(generator, labels, z=z, truncation=1.0)
