"""The embedded default dataset: seeded procedural skeleton sequences recorded as NTU RGB+D records them.

The real dataset cannot be shipped, so minigan generates sequences of 25 Kinect joints in Kinect's
right-handed camera space (metres; x to the sensor's left, y up, z away from it; 30 fps), labelled
as NTU labels them, for 21 of its single-person actions (`ALL_ACTIONS`; `DEFAULT_ACTIONS` are the
ten the demo uses). As in NTU, 40 performers (P001-P040) each have their own body, handedness,
tempo, vigour and style; a performance (setup, performer, replication, action) is filmed by NTU's
three cameras at -45, 0 and +45 degrees from the setup's height and distance, with the subject
facing one side camera in R001 and the other in R002 (`synthetic_views`), and each camera adds its
own Kinect-like noise (and, as an option, tracking glitches). Sample names say which view a
sequence is: `SsssCcccPpppRrrrAaaa`. Position, facing and body are drawn the same way for every
action, so a class can only be told from its motion.

How a sequence is made: the action's builder writes time curves of bone directions and joint
angles (`synthetic_actions`); forward kinematics on the joint tree turns them into positions
(`synthetic_kinematics`); the feet are then kept on the floor (the lowest joint touches it, the
planted ankles do not slide), flights are added for jumps, and the body is turned and placed.
"""
import multiprocessing
import sys
import warnings
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from functools import partial

import numpy as np
from tqdm import tqdm

from ..nn.functional._blocks import usable_cores
from ..skeleton import NUM_JOINTS, PARENTS
from .synthetic_actions import ACTIONS, DIR_BONES, Context, rest_controls
from .synthetic_actions_daily import DAILY_ACTIONS
from .synthetic_kinematics import (
    FPS,
    REST_DIRS,
    forward_kinematics,
    rot_x,
    rot_y,
    rot_z,
    sample_lengths,
    swing,
    unit,
    wobble,
)
from .synthetic_views import (
    FACED_CAMERA,
    SETUPS,
    check_view,
    facing_angle,
    kinect_noise,
    to_camera,
    tracking_glitches,
)

BUILDERS = {**ACTIONS, **DAILY_ACTIONS}  # action number -> (builder, duration range, lateral?)
ALL_ACTIONS = tuple(sorted(BUILDERS))
DEFAULT_ACTIONS = tuple(sorted(ACTIONS))  # the ten the demo trains on, for speed
SYNTHETIC_ACTIONS = DEFAULT_ACTIONS  # the name earlier versions used for the default set
PERFORMERS = 40  # as NTU RGB+D 60: P001-P040

MIN_FRAMES, MAX_FRAMES = 60, 150
_CONTACT_HEIGHT = 0.03  # the lowest joint's height above the floor (Kinect's foot joint)
_LEFT_HANDED = 0.25  # share of performers who do one-handed actions with the left hand

# Each bone's rotation is relative to this joint's frame: the parent, except that the forearms
# are posed in the chest frame and the shins and feet in the pelvis frame.
_REFS = PARENTS.copy()
_REFS[[6, 10]] = [4, 8]
_REFS[[14, 15, 18, 19]] = [12, 12, 16, 16]
_ROTATION_BONES = {"root": 0, "spine_lo": 1, "spine_hi": 20, "neck": 2, "head": 3}
_HAND_CLUSTERS = ([6, 7, 21, 22], [10, 11, 23, 24])  # wrist, hand, tip, thumb (0-based)
_MIRROR_X = np.diag([-1.0, 1.0, 1.0])


def _mirror_controls(ctrl):
    """The same motion done with the other side of the body."""
    out = {key: _MIRROR_X @ ctrl[key] @ _MIRROR_X for key in _ROTATION_BONES}
    for key in DIR_BONES:
        other = key[:-1] + ("r" if key.endswith("l") else "l")
        out[other] = ctrl[key] * np.array([-1.0, 1.0, 1.0])
    out["lift"] = ctrl["lift"]
    out["shift"] = ctrl["shift"] * np.array([-1.0, 1.0, 1.0])
    out["plant"] = {"left": "right", "right": "left"}.get(ctrl["plant"], ctrl["plant"])
    return out


def _add_idle(ctrl, t, rng):
    """Small slow sway of weight, trunk, head and arms, added on top of every action."""
    ctrl["root"] = ctrl["root"] @ rot_z(wobble(t, rng, np.deg2rad(1.5)))
    ctrl["spine_lo"] = ctrl["spine_lo"] @ rot_x(wobble(t, rng, np.deg2rad(2.0)))
    ctrl["head"] = (ctrl["head"] @ rot_y(wobble(t, rng, np.deg2rad(8.0)))
                    @ rot_x(wobble(t, rng, np.deg2rad(4.0))))
    for key in ("arm_l", "arm_r", "fore_l", "fore_r"):
        drift = np.stack([wobble(t, rng, 0.05) for _ in range(3)], axis=-1)  # (T, 3)
        ctrl[key] = unit(ctrl[key] + drift)


def _pose(ctrl, lengths):
    """Joint positions `(T, 25, 3)` in the body frame (x left, y up, z back), on the floor y = 0.

    That frame is left-handed (the mirror image of a right-handed one with x to the person's
    right); `perform` reflects x to bring the body into right-handed space."""
    T = len(ctrl["lift"])
    rots = np.broadcast_to(np.eye(3), (T, NUM_JOINTS, 3, 3)).copy()  # (T, 25, 3, 3)
    for key, bone in _ROTATION_BONES.items():
        rots[:, bone] = ctrl[key]
    for key, bone in DIR_BONES.items():
        rots[:, bone] = swing(REST_DIRS[bone], ctrl[key])
    pos = forward_kinematics(lengths, rots, _REFS)  # (T, 25, 3)
    # Planted ankles do not slide: the hips move over them instead (backwards when sitting down).
    ankles = {"both": [14, 18], "left": [14], "right": [18]}[ctrl["plant"]]
    anchor = pos[:, ankles].mean(axis=1)  # (T, 3)
    pos[..., [0, 2]] -= anchor[:, None, [0, 2]] - ctrl["shift"][:, None, [0, 2]]
    # The lowest joint touches the floor, except in flight.
    pos[..., 1] -= pos[..., 1].min(axis=1, keepdims=True) - _CONTACT_HEIGHT - ctrl["lift"][:, None]
    return pos


_MIRROR_WORLD = np.array([-1.0, 1.0, 1.0])  # the body frame's x is the person's left: reflect it


@dataclass(frozen=True)
class Performer:
    """One person's traits, the same in every action they perform."""

    lengths: np.ndarray  # (25,) bone lengths, metres
    left_handed: bool  # one-handed actions done with the left hand
    tempo: float  # duration factor (> 1: slower)
    vigour: float  # amplitude factor of swings and oscillations
    habit: float  # style in [0, 1): builders with variants lean towards one of them
    jitter: float  # this person's Kinect noise factor (clothes, build)


def draw_performer(rng):
    """A random `Performer`; draws in a fixed order."""
    lengths = sample_lengths(rng)
    return Performer(lengths=lengths, left_handed=bool(rng.random() < _LEFT_HANDED),
                     tempo=float(rng.uniform(0.8, 1.25)), vigour=float(rng.uniform(0.8, 1.2)),
                     habit=float(rng.random()), jitter=float(rng.uniform(0.8, 1.2)))


def performer(number, seed=0):
    """Performer P`number` (1-40) of the dataset with `seed`."""
    if not 1 <= int(number) <= PERFORMERS:
        raise ValueError(f"performer: expected a performer number in 1..{PERFORMERS}, got {number}")
    return draw_performer(_rng(seed, (0, int(number))))  # key (0, p): action keys start at 1


def _rng(seed, key):
    """The generator of one draw of the dataset: a child of `seed` named by the integer tuple `key`."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))


def _check_action(fname, action):
    if int(action) not in BUILDERS:
        raise ValueError(f"{fname}: action {action} is not synthetic; expected one of {ALL_ACTIONS}")


def perform(action, who, replication, rng):
    """One performance of `action` by `who` in world space (subject's mark at the origin, floor y = 0).

    Shapes: -> (T, 25, 3) float64 metres, 60 <= T <= 150, right-handed, joints labelled as in NTU.
    """
    builder, (d_lo, d_hi), lateral = BUILDERS[int(action)]
    # Drawn in the same order for every action, so nothing but the motion depends on the class.
    duration = (d_lo + rng.random() * (d_hi - d_lo)) * who.tempo  # seconds
    active = min(int(round(duration * FPS)), MAX_FRAMES - 10)  # frames
    duration = active / FPS
    T = int(rng.integers(max(MIN_FRAMES, active + 10), MAX_FRAMES + 1))
    lead_in = int(round((T - active) * rng.uniform(0.2, 0.8)))
    warp = rng.uniform(-0.5, 0.5)
    turn = np.deg2rad(np.clip(rng.normal(0.0, 12.0), -30.0, 30.0))  # not quite square to the camera
    spot = np.array([rng.uniform(-0.3, 0.3), 0.0, rng.uniform(-0.3, 0.3)])

    t = (np.arange(T) - lead_in) / FPS  # (T,) seconds since the action starts
    s_lin = np.clip(t / duration, 0.0, 1.0)
    s = s_lin + warp * np.sin(2 * np.pi * s_lin) / (2 * np.pi)  # monotonic: |warp| < 1
    ctrl = rest_controls(T)
    builder(Context(t=t, s=s, duration=duration, lengths=who.lengths, rng=rng, tempo=who.tempo,
                    vigour=who.vigour, habit=who.habit), ctrl)
    _add_idle(ctrl, t, rng)  # after the action, so that no class is stiller than another at rest
    if lateral and who.left_handed:
        ctrl = _mirror_controls(ctrl)
    body = _pose(ctrl, who.lengths) * _MIRROR_WORLD  # (T, 25, 3) x right, y up, z back
    # The body faces -z; turn it towards the camera it faces in this replication.
    return body @ rot_y(facing_angle(replication) + turn).T + spot  # (T, 25, 3) world


def view(world, setup, camera, rng, jitter=1.0, glitch_rate=0.0):
    """What camera `camera` of `setup` records of a performance: its camera space, noise, glitches.

    Shapes: world (T, 25, 3) -> (positions (T, 25, 3) float32, tracking states (T, 25) int64).
    """
    pos = to_camera(world, setup, camera) + kinect_noise(len(world), rng, jitter)  # (T, 25, 3)
    pos, states = tracking_glitches(pos, rng, glitch_rate)
    return pos.astype(np.float32), states


def generate_performance(action, setup=1, performer_number=1, replication=1, seed=0, glitch_rate=0.0):
    """One performance seen by NTU's three cameras: {camera: (positions (T, 25, 3), states (T, 25))}.

    The same motion in all three views; each camera's noise is its own. A sequence of
    `generate_dataset` with the same (seed, setup, camera, performer, replication, action) is
    identical to this view.
    """
    _check_action("generate_performance", action)
    check_view(setup, 1, replication)
    key = (int(action), int(setup), int(performer_number), int(replication))
    who = performer(performer_number, seed)
    world = perform(action, who, replication, _rng(seed, key))
    return {c: view(world, setup, c, _rng(seed, key + (c,)), who.jitter, glitch_rate) for c in (1, 2, 3)}


def generate_sequence(action, rng=None):
    """One synthetic sequence of NTU action number `action` (one of `ALL_ACTIONS`): a random
    performer, setup, replication and camera, all drawn from `rng`.

    Shapes: -> (T, 25, 3) float32, metres in camera space, 30 fps, 60 <= T <= 150.
    """
    _check_action("generate_sequence", action)
    rng = np.random.default_rng(0) if rng is None else rng
    who = draw_performer(rng)
    setup, replication, camera = int(rng.integers(1, 18)), int(rng.integers(1, 3)), int(rng.integers(1, 4))
    return view(perform(action, who, replication, rng), setup, camera, rng, who.jitter)[0]


# Per action, sample k is view (setup, camera, performer, replication) number k of this schedule:
# every performer in turn, setups and replications interleaved (17 and 40 are coprime), one camera
# per performance for the first 1360 samples, then the other cameras of the same performances.
VIEWS_PER_ACTION = len(SETUPS) * PERFORMERS * len(FACED_CAMERA) * 3  # 4080


def sample_view(k):
    """The (setup, camera, performer, replication) of sample `k` (0-based) of an action."""
    if not 0 <= int(k) < VIEWS_PER_ACTION:
        raise ValueError(f"sample_view: NTU has {VIEWS_PER_ACTION} views per action, got sample index {k}")
    round_, j = divmod(int(k), VIEWS_PER_ACTION // 3)
    setup, who = j % len(SETUPS) + 1, j % PERFORMERS + 1
    replication = (j // len(SETUPS) + round_) % 2 + 1
    camera = (j + round_) % 3 + 1
    return setup, camera, who, replication


def sample_name(action, k):
    """The NTU sample name `SsssCcccPpppRrrrAaaa` of sample `k` of `action`."""
    setup, camera, who, replication = sample_view(k)
    return f"S{setup:03d}C{camera:03d}P{who:03d}R{replication:03d}A{int(action):03d}"


def _one_sample(action, k, seed, performers, glitch_rate, noise=1.0):
    setup, camera, who, replication = sample_view(k)
    key = (int(action), setup, who, replication)
    world = perform(action, performers[who], replication, _rng(seed, key))
    jitter = noise * performers[who].jitter
    return view(world, setup, camera, _rng(seed, key + (camera,)), jitter, glitch_rate)[0]


def resolve_actions(actions):
    """None -> `DEFAULT_ACTIONS`; "all" -> `ALL_ACTIONS`; else the given action numbers, checked."""
    if actions is None:
        return DEFAULT_ACTIONS
    if isinstance(actions, str):
        if actions == "all":
            return ALL_ACTIONS
        if actions == "default":
            return DEFAULT_ACTIONS
        actions = [a for a in actions.replace(",", " ").split()]
    actions = tuple(int(a) for a in actions)
    unknown = [a for a in actions if a not in BUILDERS]
    if unknown:
        raise ValueError(f"generate_dataset: actions {unknown} are not synthetic; expected a subset "
                         f"of {ALL_ACTIONS}")
    return actions


# Below this many sequences a process pool costs more than it saves (starting two workers: ~0.1 s).
_MIN_PARALLEL_JOBS = 64
_CHUNK = 16  # sequences per hand-off to a worker: ~0.1 s of work against ~1 ms of pickling


def _default_workers():
    """The cores this process may use, at most 4."""
    return max(1, min(4, usable_cores()))


def _one_job(job, seed, performers, glitch_rate, noise):
    return _one_sample(job[0], job[1], seed, performers, glitch_rate, noise)


def _run_jobs(jobs, one, workers, progress):
    """[one(job) for job in jobs], in order; on `workers` processes when there are enough jobs.

    Every sequence has its own seeded generator (`_one_sample`), so the result is the same on any
    number of processes. The workers are forked, on Linux only: a spawned worker would import the
    caller's script again (an error in a script without a `__main__` guard) and take ~1 s to start.
    Elsewhere, and on a machine that cannot start processes (no semaphores, say), the sequences
    are made here, one after another.
    """
    def bar(items):
        return tqdm(items, total=len(jobs), desc="synthetic sequences", unit="seq") if progress else items

    # A daemonic process (a worker of the caller's own pool) may not start processes of its own.
    can_fork = sys.platform.startswith("linux") and not multiprocessing.current_process().daemon
    if workers > 1 and len(jobs) >= _MIN_PARALLEL_JOBS and can_fork:
        try:
            with warnings.catch_warnings():
                # Python >= 3.12 warns on forking a process that has threads (BLAS's, a notebook's):
                # the workers only run numpy on their own arrays and hold none of those locks.
                warnings.filterwarnings("ignore", category=DeprecationWarning, message=".*fork.*")
                with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork")) as pool:
                    return list(bar(pool.map(one, jobs, chunksize=_CHUNK)))
        except (OSError, BrokenProcessPool):
            pass
    return [one(job) for job in bar(jobs)]


def generate_dataset(n_per_class, actions=None, seed=0, progress=False, glitch_rate=0.0, names=False,
                     noise=1.0, workers=None):
    """`n_per_class` sequences of each action, in class order (`actions`: see `resolve_actions`).

    `noise` scales the Kinect noise (0: the motions as performed, every other draw unchanged; a
    measuring aid: how much of the data's joint speed and bone stretch is the sensor's).

    Sample k of action a is the view `sample_view(k)` of its own performance, seeded by
    (seed, a, setup, performer, replication) and its camera, so it is the same whatever other
    actions or counts are requested. Up to 1360 samples per action, no two are views of one
    performance (a random train/test split then never holds the same motion twice).

    `workers`: processes that make the sequences (default: the usable cores, at most 4; 1: this
    process only); the sequences are the same for any number.

    Returns (sequences: list of (T, 25, 3) float32, actions: (N,) int64 NTU action numbers), and the
    sample names (list of N str) as a third item when `names`.
    """
    actions = resolve_actions(actions)
    if int(n_per_class) < 0:
        raise ValueError(f"generate_dataset: n_per_class must be >= 0, got {n_per_class}")
    if int(n_per_class) > VIEWS_PER_ACTION:
        raise ValueError(f"generate_dataset: n_per_class must be <= {VIEWS_PER_ACTION} (NTU's views per "
                         f"action), got {n_per_class}")
    performers = {p: performer(p, seed) for p in range(1, PERFORMERS + 1)}
    jobs = [(a, k) for a in actions for k in range(int(n_per_class))]
    if not noise >= 0:
        raise ValueError(f"generate_dataset: noise must be a scale >= 0, got {noise}")
    workers = _default_workers() if workers is None else int(workers)
    if workers < 1:
        raise ValueError(f"generate_dataset: workers must be at least 1, got {workers}")
    one = partial(_one_job, seed=seed, performers=performers, glitch_rate=glitch_rate, noise=noise)
    sequences = _run_jobs(jobs, one, workers, progress)
    labels = np.repeat(np.asarray(actions, dtype=np.int64), int(n_per_class))
    if names:
        return sequences, labels, [sample_name(a, k) for a, k in jobs]
    return sequences, labels
