"""The synthetic dataset: determinism, shapes, a plausible body, and actions that differ by motion."""
import numpy as np
import pytest

from minigan.data.ntu import parse_sample_name
from minigan.data.synthetic import (
    ALL_ACTIONS,
    DEFAULT_ACTIONS,
    SYNTHETIC_ACTIONS,
    generate_dataset,
    generate_sequence,
)
from minigan.data.synthetic_kinematics import (
    MEAN_LENGTHS,
    REST_DIRS,
    forward_kinematics,
    reach,
    rot_x,
    swing,
    unit,
)
from minigan.data.synthetic_views import camera_pose
from minigan.skeleton import BONES, PARENTS, bone_lengths

N_PER_CLASS = 12
FEET = [14, 15, 18, 19]  # ankles and feet, 0-based
HEAD, ROOT, WRISTS = 3, 0, [6, 10]


@pytest.fixture(scope="module")
def data():
    return generate_dataset(N_PER_CLASS, seed=7, names=True)


def _level(seq, name):
    """A camera-space sequence turned so that y is the world's up (Kinects are tilted): (T, 25, 3)."""
    view = parse_sample_name(name)
    _, rotation = camera_pose(view["setup"], view["camera"])
    return seq @ rotation.T  # (T, 25, 3) rows: R @ p


def _of(data, action):
    """The sequences of `action`, levelled."""
    return [_level(s, n) for s, a, n in zip(*data) if a == action]


def test_required_actions_are_present():
    assert SYNTHETIC_ACTIONS == DEFAULT_ACTIONS == (8, 9, 10, 23, 24, 26, 27, 35, 38, 43)
    assert {1, 3, 6, 7, 22, 31, 33, 36, 40, 42, 49} | set(DEFAULT_ACTIONS) == set(ALL_ACTIONS)


def test_same_seed_same_data_and_other_seed_differs():
    a, la = generate_dataset(2, actions=(10, 43), seed=3)
    b, lb = generate_dataset(2, actions=(10, 43), seed=3)
    c, _ = generate_dataset(2, actions=(10, 43), seed=4)
    np.testing.assert_array_equal(la, lb)
    for x, y, z in zip(a, b, c):
        np.testing.assert_array_equal(x, y)
        assert x.shape != z.shape or not np.allclose(x, z)


def test_worker_processes_make_the_same_sequences(monkeypatch):
    # 66 sequences: above the size at which the workers start (and not a multiple of their chunk).
    import minigan.data.synthetic as synthetic

    started, real_pool = [], synthetic.ProcessPoolExecutor

    def pool(*args, **kwargs):
        started.append(args)
        return real_pool(*args, **kwargs)

    monkeypatch.setattr(synthetic, "ProcessPoolExecutor", pool)
    here, labels_here = generate_dataset(33, actions=(8, 43), seed=2, workers=1)
    assert not started
    pooled, labels_pooled = generate_dataset(33, actions=(8, 43), seed=2, workers=2)
    assert started == [(2,)]  # the pool did the work
    np.testing.assert_array_equal(labels_here, labels_pooled)
    assert len(here) == len(pooled) == 66
    for x, y in zip(here, pooled):
        assert x.dtype == y.dtype == np.float32
        np.testing.assert_array_equal(x, y)
    # Inside a daemonic process (a worker of the caller's own pool), which may not start processes:
    # the sequences are made in it.
    monkeypatch.setattr(synthetic.multiprocessing, "current_process", lambda: type("P", (), {"daemon": True}))
    inside, _ = generate_dataset(33, actions=(8, 43), seed=2, workers=2)
    assert started == [(2,)] and all(np.array_equal(x, y) for x, y in zip(here, inside))
    with pytest.raises(ValueError, match="workers must be at least 1"):
        generate_dataset(2, actions=(8,), workers=0)


def test_a_sample_does_not_depend_on_the_other_classes_requested():
    alone, _ = generate_dataset(3, actions=(27,), seed=5)
    mixed, labels = generate_dataset(3, actions=(8, 27, 43), seed=5)
    for x, y in zip(alone, [s for s, a in zip(mixed, labels) if a == 27]):
        np.testing.assert_array_equal(x, y)


def test_generate_sequence_is_deterministic_for_a_generator():
    x = generate_sequence(23, np.random.default_rng(11))
    y = generate_sequence(23, np.random.default_rng(11))
    np.testing.assert_array_equal(x, y)


def test_shapes_dtype_duration_and_labels(data):
    seqs, labels, _ = data
    assert labels.dtype == np.int64 and labels.shape == (len(seqs),)
    assert len(seqs) == N_PER_CLASS * len(SYNTHETIC_ACTIONS)
    for a in SYNTHETIC_ACTIONS:
        assert np.sum(labels == a) == N_PER_CLASS
    lengths = [len(s) for s in seqs]
    assert min(lengths) >= 60 and max(lengths) <= 150
    assert np.std(lengths) > 10  # durations vary
    for s in seqs:
        assert s.dtype == np.float32 and s.shape[1:] == (25, 3) and np.isfinite(s).all()


def test_unknown_action_raises():
    with pytest.raises(ValueError, match="generate_sequence"):
        generate_sequence(2, np.random.default_rng(0))
    with pytest.raises(ValueError, match="generate_dataset"):
        generate_dataset(1, actions=(8, 60))


def test_bone_lengths_vary_only_by_kinect_noise_and_are_adult(data):
    seqs, _, _ = data
    for s in seqs:
        std = bone_lengths(s).std(axis=0)  # (24,) over time
        assert std[:4].max() < 0.012  # the spine and neck: Kinect's steadiest joints
        assert 0.006 < std.mean() < 0.02  # NTU's file: 1.27 cm averaged over bones
    mean = np.mean([bone_lengths(s).mean(axis=0) for s in seqs], axis=0)  # (24,)
    reference = MEAN_LENGTHS[BONES[:, 0]]
    long = reference > 0.1  # noise of a few cm lengthens the short hand and foot bones, as in NTU's files
    np.testing.assert_allclose(mean[long], reference[long], rtol=0.15, atol=0.01)
    assert np.all(mean[~long] < reference[~long] + 0.06)
    heights = [bone_lengths(s).mean(0)[[0, 1, 2, 3, 17, 18]].sum() for s in seqs]  # spine to ankle
    assert 0.95 < min(heights) and max(heights) < 1.75
    assert np.std(heights) > 0.03  # body size varies


def test_placement_in_front_of_the_camera(data):
    seqs, _, _ = data
    depth = np.array([s[:, ROOT, 2].mean() for s in seqs])
    assert depth.min() > 1.3 and depth.max() < 5.2  # NTU's camera distances: 2.0-4.5 m
    xs = np.array([s[:, ROOT, 0].mean() for s in seqs])
    assert np.abs(xs).max() < 1.5 and xs.std() > 0.1
    # The first frame of every class but standing up is a standing pose; the floor lies where the
    # camera's height and tilt put it (NTU's file: the lowest foot joint at y = -0.53 m).
    lowest = np.array([s[0, FEET, 1].min() for s in seqs])
    assert -2.0 < lowest.min() and lowest.max() < -0.2 and lowest.std() > 0.1
    for s, a in zip(*data[:2]):
        if a != 9:
            assert np.linalg.norm(s[0, HEAD] - s[0, FEET].mean(axis=0)) > 1.0


def test_position_and_facing_do_not_depend_on_the_class(data):
    start = {a: np.array([s[0, ROOT] for s in _of(data, a)]) for a in SYNTHETIC_ACTIONS}
    pooled = np.concatenate(list(start.values()))
    for a in SYNTHETIC_ACTIONS:  # each class's mean start lies within the pooled spread
        assert np.all(np.abs(start[a].mean(0)[[0, 2]] - pooled.mean(0)[[0, 2]]) < 0.35)


def test_waving_moves_a_wrist_far_more_than_nodding(data):
    def wrist_travel(s):
        return max(np.ptp(s[:, w], axis=0).max() for w in WRISTS)

    waving = np.median([wrist_travel(s) for s in _of(data, 23)])
    nodding = np.median([wrist_travel(s) for s in _of(data, 35)])
    assert waving > 0.5 and waving > 2.5 * nodding


def test_jump_up_lifts_the_feet_off_the_floor(data):
    for s in _of(data, 27):
        floor = s[:10, FEET, 1].min()
        assert s[:, FEET, 1].min(axis=1).max() - floor > 0.1  # flight
        assert s[:, ROOT, 1].max() - s[0, ROOT, 1] > 0.1


def test_hopping_keeps_one_foot_up(data):
    for s in _of(data, 26):
        feet = s[:, [15, 19], 1]  # (T, 2)
        assert np.abs(feet[:, 0] - feet[:, 1]).max() > 0.12


def test_sitting_down_ends_lower_and_standing_up_higher(data):
    for s in _of(data, 8):
        assert s[0, ROOT, 1] - s[-1, ROOT, 1] > 0.25
    for s in _of(data, 9):
        assert s[-1, ROOT, 1] - s[0, ROOT, 1] > 0.25


def test_falling_ends_with_the_head_near_the_floor(data):
    for s in _of(data, 43):
        floor = s[0, FEET, 1].min()
        assert s[-1, HEAD, 1] - floor < 0.45
        assert s[0, HEAD, 1] - floor > 1.0


def test_kicking_swings_a_foot_forward(data):
    for s in _of(data, 24):
        ankle_height = s[:, [14, 18], 1] - s[0, FEET, 1].min()  # (T, 2)
        assert ankle_height.max() > 0.12


def test_classes_differ_by_motion_not_by_a_frame(data):
    # Total joint travel separates the still classes from the moving ones, and the first frame
    # of the standing classes looks alike (no class marker in the rest pose).
    travel = {a: np.median([np.abs(np.diff(s, axis=0)).sum() for s in _of(data, a)])
              for a in SYNTHETIC_ACTIONS}
    assert travel[43] > travel[35] and travel[27] > travel[35]
    rest = {a: np.mean([s[0] - s[0, ROOT] for s in _of(data, a)], axis=0) for a in (10, 23, 24, 35, 38)}
    ref = rest[10]
    for a, pose in rest.items():
        assert np.abs(pose - ref).max() < 0.08, a


def test_swing_maps_a_onto_b_and_is_a_rotation(rng):
    a = unit(rng.standard_normal(3))
    b = unit(rng.standard_normal((5, 3)))
    r = swing(a, b)  # (5, 3, 3)
    np.testing.assert_allclose(r @ a, b, atol=1e-12)
    np.testing.assert_allclose(r @ np.swapaxes(r, 1, 2), np.broadcast_to(np.eye(3), r.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-12)


def test_forward_kinematics_keeps_lengths_and_rotates_subtrees():
    T = 4
    rots = np.broadcast_to(np.eye(3), (T, 25, 3, 3)).copy()
    rots[:, 1] = rot_x(-np.linspace(0.0, 1.0, T))  # bend the lower spine forward: the upper body turns
    pos = forward_kinematics(MEAN_LENGTHS, rots, PARENTS)
    np.testing.assert_allclose(bone_lengths(pos), np.broadcast_to(MEAN_LENGTHS[BONES[:, 0]], (T, 24)),
                               atol=1e-12)
    # The legs do not move.
    np.testing.assert_allclose(pos[:, 14], np.broadcast_to(pos[0, 14], (T, 3)), atol=1e-12)
    np.testing.assert_allclose(pos[0, 1], MEAN_LENGTHS[1] * REST_DIRS[1], atol=1e-12)
    assert pos[-1, 3, 2] < pos[0, 3, 2] - 0.3  # the head went forward (-z)


def test_reach_puts_the_wrist_on_the_target(rng):
    shoulder = np.array([-0.15, -0.03, 0.0])
    targets = shoulder + unit(rng.standard_normal((6, 3))) * rng.uniform(0.1, 0.4, (6, 1))  # (6, 3)
    upper, fore = reach(shoulder, targets, 0.28, 0.25, np.array([-1.0, -1.0, 0.0]))
    np.testing.assert_allclose(shoulder + 0.28 * upper + 0.25 * fore, targets, atol=1e-9)
    far = reach(shoulder, shoulder + np.array([[0.0, 0.0, -2.0]]), 0.28, 0.25, np.array([0.0, -1.0, 0.0]))
    np.testing.assert_allclose(far[0], [[0.0, 0.0, -1.0]], atol=0.1)  # out of reach: the arm points there
