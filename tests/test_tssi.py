"""TSSI pseudo-images: resampling, traversal, bilinear resizing (against torch), scaling, round trip."""
import numpy as np
import pytest

from minigan.data import tssi
from minigan.skeleton import BONES, PLAIN_ORDER, TSSI_ORDER

# Mean per-joint error (mm) of decode(encode(x)) against x resampled to 100 frames, on the embedded
# synthetic data (5 per class, seed 0, centred, scaler fitted on the same data). Measured 19.9 mm for
# TSSI and 27.8 mm for the plain order; most of it comes from the columns (49 -> 64 -> 49 blends
# neighbouring columns), only 3.4 mm from time (100 -> 64 -> 100). Bounds: measured + ~15%.
ROUND_TRIP_BOUND_MM = {"tssi": 23.0, "plain": 32.0}


def random_walk(rng, t, n=None, dtype=np.float64):
    """Smooth-ish skeleton-like data: a fixed pose plus a random walk in time."""
    shape = (t, 25, 3) if n is None else (n, t, 25, 3)
    pose = rng.normal(0.0, 0.3, size=shape[-2:])
    walk = np.cumsum(rng.normal(0.0, 0.01, size=shape), axis=-3)
    return (pose + walk).astype(dtype)


def test_resample_time_keeps_endpoints_and_is_exact_on_linear_motion(rng):
    t = np.linspace(0.0, 1.0, 37)[:, None, None]  # (37, 1, 1)
    slope, offset = rng.normal(size=(25, 3)), rng.normal(size=(25, 3))
    seq = offset + slope * t  # (37, 25, 3), linear in time
    out = tssi.resample_time(seq, 100)
    assert out.shape == (100, 25, 3) and out.dtype == np.float64
    expected = offset + slope * np.linspace(0.0, 1.0, 100)[:, None, None]
    np.testing.assert_allclose(out, expected, atol=1e-12)
    np.testing.assert_array_equal(out[0], seq[0])
    np.testing.assert_allclose(out[-1], seq[-1], atol=1e-12)


def test_resample_time_identity_batch_and_dtype(rng):
    seq = random_walk(rng, 100, n=3, dtype=np.float32)
    out = tssi.resample_time(seq, 100)
    assert out.shape == (3, 100, 25, 3) and out.dtype == np.float32
    np.testing.assert_allclose(out, seq, atol=1e-6)
    # A batch is resampled like its members one by one.
    np.testing.assert_allclose(tssi.resample_time(seq, 41)[1], tssi.resample_time(seq[1], 41), atol=1e-6)


def test_resample_many_handles_mixed_lengths(rng):
    seqs = [random_walk(rng, t) for t in (50, 73, 50, 1, 140)]
    out = tssi.resample_many(seqs)
    assert out.shape == (5, 100, 25, 3) and out.dtype == np.float32
    for i, s in enumerate(seqs):
        np.testing.assert_allclose(out[i], tssi.resample_time(s, 100), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(out[3], np.broadcast_to(seqs[3], (100, 25, 3)), atol=1e-6)  # one frame: held


def test_tssi_columns_walk_the_bones(rng):
    bones = {frozenset(map(int, b)) for b in BONES}
    pairs = [frozenset((int(a), int(b))) for a, b in zip(TSSI_ORDER[:-1], TSSI_ORDER[1:])]
    assert len(TSSI_ORDER) == 49 and all(p in bones for p in pairs)
    assert {p for p in pairs} == bones  # every bone walked (down and back up)
    seq = random_walk(rng, 100)
    img = tssi.to_pseudo_image(seq)
    assert img.shape == (100, 49, 3)
    np.testing.assert_array_equal(img[:, 6], seq[:, 4])  # column 7 of the traversal is joint 5
    assert tssi.to_pseudo_image(seq, "plain").shape == (100, 25, 3)
    np.testing.assert_array_equal(tssi.to_pseudo_image(seq, PLAIN_ORDER), seq)


def test_averaging_matrix_undoes_the_reordering(rng):
    seq = random_walk(rng, 20)
    for order in ("tssi", "plain"):
        avg = tssi.averaging_matrix(order, np.float64)  # (J', 25)
        np.testing.assert_allclose(avg.sum(axis=0), 1.0)
        back = np.einsum("tkc,kj->tjc", tssi.to_pseudo_image(seq, order), avg)
        np.testing.assert_allclose(back, seq, atol=1e-12)


@pytest.mark.parametrize("src,dst", [((100, 49), (64, 64)), ((64, 64), (100, 49)), ((7, 5), (11, 3)),
                                     ((9, 4), (9, 4))])
def test_resize_bilinear_matches_torch(torch, rng, src, dst):
    img = rng.normal(size=(2, *src, 3))  # (N, H, W, C)
    ours = tssi.resize_bilinear(img, dst)
    assert ours.shape == (2, *dst, 3) and ours.dtype == np.float64
    ref = torch.nn.functional.interpolate(torch.from_numpy(img).permute(0, 3, 1, 2), size=dst,
                                          mode="bilinear", align_corners=False).permute(0, 2, 3, 1).numpy()
    np.testing.assert_allclose(ours, ref, atol=1e-8, rtol=1e-8)
    ours32 = tssi.resize_bilinear(img.astype(np.float32), dst)
    assert ours32.dtype == np.float32
    np.testing.assert_allclose(ours32, ref, rtol=1e-4, atol=1e-5)


def test_scaler_round_trip_and_serialisation(rng):
    x = rng.normal(size=(40, 25, 3)) * np.array([1.0, 2.0, 0.5]) + np.array([0.0, 1.0, 3.0])
    sc = tssi.Scaler().fit(x)
    y = sc.transform(x)
    np.testing.assert_allclose(y.reshape(-1, 3).min(axis=0), -1.0)
    np.testing.assert_allclose(y.reshape(-1, 3).max(axis=0), 1.0)
    np.testing.assert_allclose(sc.inverse(y), x, atol=1e-12)
    sc2 = tssi.Scaler.from_dict(sc.to_dict())
    np.testing.assert_array_equal(sc2.transform(x), y)
    # Equal up to float32 rounding (the same data on another thread count), not up to another range.
    last_bit = np.nextafter(sc.data_max.astype(np.float32), np.float32(np.inf)).astype(np.float64)
    assert sc.matches(sc2) and sc.matches(tssi.Scaler(sc.data_min, last_bit))
    assert not sc.matches(tssi.Scaler(sc.data_min, sc.data_max * 1.01))
    flat = tssi.Scaler().fit(np.ones((5, 3)))  # a channel that never moves: no division by zero
    assert np.all(np.isfinite(flat.transform(np.ones((2, 3)))))
    with pytest.raises(ValueError, match="not fitted"):
        tssi.Scaler().transform(x)
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        tssi.Scaler().fit(np.zeros((4, 2)))


def test_centre_puts_the_first_root_at_the_origin(rng):
    seq = random_walk(rng, 30, n=2) + np.array([0.5, 0.2, 3.0])
    out = tssi.centre(seq)
    np.testing.assert_allclose(out[:, 0, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(out - out[:, :1, :1], seq - seq[:, :1, :1], atol=1e-12)  # motion unchanged


@pytest.mark.parametrize("shape", [(40, 25, 3), (2, 64, 64, 3), (7, 64, 3)])
def test_fast_centre_fit_and_scaling_equal_their_plain_numpy_definitions(rng, shape):
    # centre, Scaler.fit and scale_images run on long rows or in chunks for speed; the values must be
    # exactly those of the one-line definitions, or a prepared dataset would change.
    seq = rng.normal(size=(3, 11, 25, 3)).astype(np.float32)
    np.testing.assert_array_equal(tssi.centre(seq), seq - seq[..., :1, :1, :])
    np.testing.assert_array_equal(tssi.centre(seq[0]), seq[0] - seq[0, :1, :1, :])
    x = rng.normal(size=shape).astype(np.float32)
    sc = tssi.Scaler().fit(x)
    np.testing.assert_array_equal(sc.data_min, x.reshape(-1, 3).min(axis=0))
    np.testing.assert_array_equal(sc.data_max, x.reshape(-1, 3).max(axis=0))
    img = rng.normal(size=(130, 4, 5, 3)).astype(np.float32) * 2  # more than one chunk, some clipped
    expected = np.clip(sc.transform(img), -1.0, 1.0).transpose(0, 3, 1, 2)
    np.testing.assert_array_equal(tssi.scale_images(img, sc), expected)


def test_encode_pipeline_and_range(rng):
    seqs = [random_walk(rng, t).astype(np.float32) for t in (80, 120, 80)]
    sc = tssi.Scaler().fit(tssi.resample_many(seqs))
    images = tssi.encode(seqs, sc)
    assert images.shape == (3, 3, 64, 64) and images.dtype == np.float32
    assert images.min() >= -1.0 and images.max() <= 1.0
    # By hand: resample, reorder, resize, scale, channels first. Channel 0 is x (red).
    by_hand = sc.transform(tssi.resize_bilinear(tssi.to_pseudo_image(tssi.resample_time(seqs[1])), 64))
    np.testing.assert_allclose(images[1], by_hand.transpose(2, 0, 1), atol=1e-6)
    # Values beyond the training range are clipped to the tanh range.
    assert tssi.encode([seqs[0] * 10.0], sc).max() == 1.0


@pytest.mark.parametrize("order", ["tssi", "plain"])
def test_decode_is_the_paper_pipeline_backwards(rng, order):
    images = rng.uniform(-1.0, 1.0, size=(2, 3, 64, 64)).astype(np.float32)
    sc = tssi.Scaler(data_min=[-1.0, -0.5, -2.0], data_max=[1.0, 1.5, 0.5])
    out = tssi.decode(images, sc, order)
    assert out.shape == (2, 100, 25, 3) and out.dtype == np.float32
    # By hand: unscale, resize to (100, J'), average each joint's columns (the neck is columns 3 and 5).
    cols = tssi.resize_bilinear(sc.inverse(images.transpose(0, 2, 3, 1).astype(np.float64)),
                                (100, len(tssi.resolve_order(order))))
    if order == "tssi":
        np.testing.assert_allclose(out[:, :, 2], (cols[:, :, 2] + cols[:, :, 4]) / 2, atol=1e-5)
        np.testing.assert_allclose(out[:, :, 3], cols[:, :, 3], atol=1e-5)  # the head appears once
    else:
        np.testing.assert_allclose(out, cols, atol=1e-5)


@pytest.mark.parametrize("order", ["tssi", "plain"])
def test_round_trip_is_nearly_exact_when_columns_agree(order):
    # All joints at one point moving slowly: column blending cannot hurt, only time resampling can.
    t = np.linspace(0.0, 1.0, 100)[:, None, None]
    seq = np.broadcast_to(0.3 * np.sin(np.pi * t + np.array([0.0, 1.0, 2.0])),
                          (1, 100, 25, 3)).astype(np.float32)
    sc = tssi.Scaler().fit(seq)
    assert tssi.round_trip_error_mm(seq, sc, order) < 1.0


@pytest.fixture(scope="module")
def synthetic_100():
    from minigan.data import synthetic

    seqs, _ = synthetic.generate_dataset(5, seed=0)
    return tssi.centre(tssi.resample_many(seqs))  # (50, 100, 25, 3)


@pytest.mark.parametrize("order", ["tssi", "plain"])
def test_round_trip_error_on_synthetic_data(synthetic_100, order):
    seqs = synthetic_100
    sc = tssi.Scaler().fit(seqs)
    err = tssi.round_trip_error_mm(seqs, sc, order)
    assert 0.0 < err < ROUND_TRIP_BOUND_MM[order], f"{order}: round trip {err:.2f} mm"


def test_bad_inputs_raise():
    sc = tssi.Scaler().fit(np.zeros((2, 3)) + [[0, 0, 0], [1, 1, 1]])
    with pytest.raises(ValueError, match=r"\(T, 25, 3\)"):
        tssi.resample_time(np.zeros((10, 24, 3)))
    with pytest.raises(ValueError, match=r"\(N, 3, H, W\)"):
        tssi.decode(np.zeros((2, 64, 64, 3)), sc)
    with pytest.raises(ValueError, match="unknown joint order"):
        tssi.encode([np.zeros((10, 25, 3))], sc, order="zigzag")
    with pytest.raises(ValueError, match="resize_bilinear"):
        tssi.resize_bilinear(np.zeros((4, 4)), 8)
