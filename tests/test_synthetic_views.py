"""The synthetic data as NTU records it: Kinect's right-handed camera space, three views, names, noise."""
import numpy as np
import pytest

from minigan.data import stats
from minigan.data.ntu import parse_sample_name
from minigan.data.synthetic import (
    PERFORMERS,
    VIEWS_PER_ACTION,
    generate_dataset,
    generate_performance,
    performer,
    sample_view,
)
from minigan.data.synthetic_views import FACED_CAMERA, camera_pose, to_camera

SHOULDER_L, SHOULDER_R, HAND_L, HAND_R = 4, 8, 7, 11  # 0-based: NTU joints 5, 9, 8, 12
RIGHT_HANDED = next(p for p in range(1, PERFORMERS + 1) if not performer(p).left_handed)
LEFT_HANDED = next(p for p in range(1, PERFORMERS + 1) if performer(p).left_handed)


def _up(setup, camera):
    """The world's up direction in the camera's space (the Kinects are tilted)."""
    return camera_pose(setup, camera)[1][1]  # row 1 of R: R.T @ e_y


@pytest.mark.parametrize("setup,replication", [(1, 1), (7, 2), (16, 1), (9, 2)])
def test_a_body_facing_the_camera_has_the_right_shoulder_at_the_larger_x(setup, replication):
    camera = FACED_CAMERA[replication]
    pos, _ = generate_performance(35, setup, RIGHT_HANDED, replication)[camera]  # (T, 25, 3)
    assert np.all(pos[:, SHOULDER_R, 0] > pos[:, SHOULDER_L, 0])
    # cross(ShoulderLeft - ShoulderRight, up) points at the camera, which sits at the origin.
    forward = np.cross(pos[:, SHOULDER_L] - pos[:, SHOULDER_R], _up(setup, camera))  # (T, 3)
    to_camera = -pos[:, 0]  # (T, 3)
    assert np.all(np.sum(forward * to_camera, axis=-1) > 0)


@pytest.mark.parametrize("who,waving,still", [(RIGHT_HANDED, HAND_R, HAND_L), (LEFT_HANDED, HAND_L, HAND_R)])
def test_the_right_hand_waves_in_a_right_handed_hand_waving(who, waving, still):
    pos, _ = generate_performance(23, 1, who, 1)[FACED_CAMERA[1]]
    travel = np.ptp(pos[:, [waving, still]], axis=0).max(axis=-1)  # (2,) metres
    assert travel[0] > 0.4 and travel[0] > 3 * travel[1]
    if waving == HAND_R:  # seen from the front, the waving hand is on the camera's left: larger x
        assert np.median(pos[:, HAND_R, 0] - pos[:, HAND_L, 0]) > 0


def test_the_three_views_are_one_performance():
    views = generate_performance(1, 4, 3, 2)
    world = []
    for camera, (pos, states) in views.items():
        position, rotation = camera_pose(4, camera)
        world.append(pos @ rotation.T + position)  # (T, 25, 3) back in the world frame
        assert states.shape == pos.shape[:2] and np.all(states == 2)
    np.testing.assert_allclose(world[0], to_camera(world[0], 4, 1) @ camera_pose(4, 1)[1].T
                               + camera_pose(4, 1)[0], atol=1e-5)
    trunk = [w[:, [0, 1, 20]] for w in world]
    for other in trunk[1:]:  # the same motion; each camera's own noise (trunk ~0.2 cm)
        assert np.abs(other - trunk[0]).mean() < 0.01
    turns = {c: stats.sequence_stats(pos)["turn_deg"] for c, (pos, _) in views.items()}
    assert turns[FACED_CAMERA[2]] < 35 and 15 < turns[1] < 75 and turns[2] > 55  # front, 45 degrees, side


def test_sample_names_say_the_view():
    seqs, labels, names = generate_dataset(60, actions=(1, 43), names=True)
    assert len(set(names)) == len(names) == len(seqs)
    views = [parse_sample_name(n) for n in names]
    assert [v["action"] for v in views] == labels.tolist()
    assert {v["camera"] for v in views} == {1, 2, 3} and {v["replication"] for v in views} == {1, 2}
    assert {v["setup"] for v in views} == set(range(1, 18)) and len({v["performer"] for v in views}) == 40
    again, _ = generate_dataset(1, actions=(43,))
    view = views[60]
    pos, _ = generate_performance(43, view["setup"], view["performer"], view["replication"])[view["camera"]]
    np.testing.assert_array_equal(again[0], pos)  # a dataset sample is that view of that performance
    # Past the first 1360 samples an action's performances come back from their other cameras.
    assert sample_view(1360)[0::2] == sample_view(0)[0::2] and sample_view(1360)[1] != sample_view(0)[1]
    with pytest.raises(ValueError, match="4080 views per action"):
        sample_view(VIEWS_PER_ACTION)


def test_glitches_are_flagged_as_inferred_and_off_by_default():
    clean = generate_performance(10, 2, 5, 1)
    glitchy = generate_performance(10, 2, 5, 1, glitch_rate=3.0)
    for camera in (1, 2, 3):
        pos, states = glitchy[camera]
        assert np.all(clean[camera][1] == 2) and np.any(states == 1) and set(np.unique(states)) == {1, 2}
        moved = np.any(pos != clean[camera][0], axis=-1)  # (T, 25)
        np.testing.assert_array_equal(moved, states == 1)  # exactly the flagged joints are off


def test_noise_matches_the_real_kinect_statistics():
    seqs, _ = generate_dataset(40, actions=(1,))  # drink water, like the measured NTU file
    measured = stats.dataset_stats(seqs)
    for group, real in stats.NTU_REFERENCE["jitter_cm"].items():
        assert measured["jitter_cm"][group] == pytest.approx(real, rel=0.25), group
    assert measured["bone_std_cm"] == pytest.approx(stats.NTU_REFERENCE["bone_std_cm"], rel=0.25)
    x, y, z = measured["trunk_jitter_axis_cm"]
    assert z > max(x, y)  # depth is Kinect's noisiest axis


def test_the_noise_scale_changes_the_noise_only():
    noisy, acts = generate_dataset(6, actions=(9, 24))
    same, _ = generate_dataset(6, actions=(9, 24), noise=1.0)
    half, _ = generate_dataset(6, actions=(9, 24), noise=0.5)
    clean, clean_acts = generate_dataset(6, actions=(9, 24), noise=0.0)
    np.testing.assert_array_equal(acts, clean_acts)
    for n, s, h, c in zip(noisy, same, half, clean):
        np.testing.assert_array_equal(n, s)
        assert n.shape == c.shape  # the same motions (durations), the same draws
        np.testing.assert_allclose(h - c, 0.5 * (n - c), atol=2e-6)  # the noise, scaled
        assert 0.1 < np.abs(n - c).mean() * 100 < 5  # cm: the noise is a few cm, not the motion
    assert stats.dataset_stats(clean)["bone_std_cm"] < 0.5 * stats.dataset_stats(noisy)["bone_std_cm"]
    with pytest.raises(ValueError, match="noise must be a scale >= 0"):
        generate_dataset(1, actions=(9,), noise=-1.0)


def test_a_performer_keeps_their_body_across_actions():
    lengths = []
    for action in (1, 27):
        pos, _ = generate_performance(action, 3, 11, 1)[1]
        lengths.append(np.linalg.norm(pos[:, 17] - pos[:, 16], axis=-1).mean())  # right thigh
    assert abs(lengths[0] - lengths[1]) < 0.02
    with pytest.raises(ValueError, match="performer number in 1..40"):
        performer(41)
    with pytest.raises(ValueError, match="setup 18"):
        generate_performance(1, 18)
