"""Pictures are written headless, are real PNG/GIF files, and bad shapes are refused."""
import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from minigan import viz  # noqa: E402
from minigan.skeleton import BONES  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


def standing_sequence(t=12):
    """A stick figure: each joint one step below its parent, swaying in x."""
    pose = np.zeros((25, 3))
    for child, parent in BONES:  # parents come before children in BONES
        pose[child] = pose[parent] + [0.05 * (child % 3 - 1), -0.1 if child >= 12 else 0.1, 0.0]
    sway = 0.1 * np.sin(np.linspace(0, np.pi, t))[:, None, None] * np.array([1.0, 0.0, 0.0])
    return pose[None] + sway + [0.0, 0.0, 3.0]


def assert_png(path):
    data = path.read_bytes()
    assert data[:8] == PNG and len(data) > 2000


def test_pose_strips_and_images(tmp_path):
    seq = standing_sequence()
    fig = viz.plot_pose_strip(seq, n_poses=4, title="sway", path=tmp_path / "strip.png")
    assert isinstance(fig, Figure) and len(fig.axes) == 4
    assert_png(tmp_path / "strip.png")
    fig = viz.plot_pose_strips([seq, seq[::-1]], ["generated", "real"], n_poses=3,
                               path=tmp_path / "strips.png")
    assert len(fig.axes) == 6
    assert_png(tmp_path / "strips.png")
    # A 2D axes gets the front view.
    host = Figure()
    ax = host.add_subplot()
    assert viz.plot_pose_strip(seq, n_poses=3, ax_or_fig=ax) is host
    (bones,) = ax.collections  # every bone of every pose, one segment each, drawn in one collection
    assert len(bones.get_segments()) == 3 * len(BONES)

    img = np.random.default_rng(0).uniform(-1, 1, size=(3, 64, 64))
    viz.plot_pseudo_image(img, path=tmp_path / "img.png")
    assert_png(tmp_path / "img.png")
    viz.plot_pseudo_image(seq, title="(T, J, 3)", path=tmp_path / "tj3.png")
    assert_png(tmp_path / "tj3.png")
    fig = viz.plot_image_grid([img, img * 0.5, seq], ["a", "b", "c"], ncols=2, path=tmp_path / "grid.png")
    assert len(fig.axes) == 3
    assert_png(tmp_path / "grid.png")


def test_rgb_mapping():
    img = np.zeros((3, 4, 5))
    img[0] = 1.0  # x at its maximum -> pure red
    img[1] = -1.0
    rgb = viz._image_rgb(img)
    assert rgb.shape == (4, 5, 3)
    np.testing.assert_array_equal(rgb[0, 0], [1.0, 0.0, 0.5])


def test_pose_gif(tmp_path):
    path = tmp_path / "motion.gif"
    viz.save_pose_gif(standing_sequence(6), path, fps=10)
    data = path.read_bytes()
    assert data[:6] in (b"GIF87a", b"GIF89a") and len(data) > 1000
    assert data.count(b"\x21\xf9\x04") >= 2  # more than one frame (graphic control extensions)
    from PIL import Image

    walking = standing_sequence(6) + np.arange(6)[:, None, None] * np.array([0.05, 0.0, 0.0])  # (6, 25, 3)
    viz.save_pose_gif(walking, path, fps=10)  # every pose differs (GIF merges repeated pictures)
    with Image.open(path) as gif:
        assert gif.n_frames == 6  # one frame per time step


def test_pose_gif_frames_are_full_redraws_of_each_pose(tmp_path):
    # The GIF blits its bones onto a background drawn once; each frame must be the picture a full
    # redraw of the same figure gives at that time step.
    from PIL import Image, ImageSequence

    walking = standing_sequence(5) + np.arange(5)[:, None, None] * np.array([0.05, 0.02, 0.0])  # (5, 25, 3)
    fig = viz.save_pose_gif(walking, tmp_path / "m.gif", title="walking")
    lines = fig.axes[0].collections[0]
    lines.set_animated(False)
    screen = viz._screen(walking)  # (5, 25, 2)
    with Image.open(tmp_path / "m.gif") as gif:
        frames = [np.asarray(frame.convert("RGB")) for frame in ImageSequence.Iterator(gif)]  # (180, 180, 3)
    palette = None
    for t, frame in enumerate(frames):
        lines.set_segments(screen[t, viz._BONE_ENDS])
        fig.canvas.draw()  # the whole figure, bones included
        full = Image.fromarray(np.asarray(fig.canvas.buffer_rgba())[..., :3])
        # The first frame chooses the palette (as the GIF's did), the others map onto it.
        quantized = (full.quantize(method=Image.Quantize.FASTOCTREE) if palette is None else
                     full.quantize(palette=palette, dither=Image.Dither.NONE))
        palette = palette or quantized
        assert np.array_equal(frame, np.asarray(quantized.convert("RGB"))), t
    assert len(frames) == 5 and not np.array_equal(frames[0], frames[-1])


@pytest.mark.parametrize("call, message", [
    (lambda: viz.plot_pose_strip(np.zeros((10, 24, 3))),
     r"plot_pose_strip: expected .*\(T, 25, 3\), got \(10, 24, 3\)"),
    (lambda: viz.plot_pose_strip(np.zeros((25, 3))),
     r"plot_pose_strip: expected .*\(T, 25, 3\), got \(25, 3\)"),
    (lambda: viz.plot_pose_strip(standing_sequence(), n_poses=0),
     "plot_pose_strip: n_poses must be at least 1, got 0"),
    (lambda: viz.plot_pose_strips([np.zeros((5, 25, 2))]), r"plot_pose_strips: expected .*got \(5, 25, 2\)"),
    (lambda: viz.plot_pose_strips([standing_sequence()], ["a", "b"]),
     "plot_pose_strips: 1 sequences but 2 titles"),
    (lambda: viz.save_pose_gif(np.zeros((5, 25)), "never.gif"), r"save_pose_gif: expected .*got \(5, 25\)"),
    (lambda: viz.plot_pseudo_image(np.zeros((64, 64))), r"plot_pseudo_image: expected .*got \(64, 64\)"),
    (lambda: viz.plot_pseudo_image(np.zeros((4, 64, 64))),
     r"plot_pseudo_image: expected .*got \(4, 64, 64\)"),
    (lambda: viz.plot_image_grid([]), "plot_image_grid: expected at least one image"),
])
def test_bad_shapes_raise(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_gif_camera_is_the_strips_camera():
    """The GIF's 2D projection equals matplotlib's own projection of a 3D axes with the same view."""
    from mpl_toolkits.mplot3d import proj3d

    rng = np.random.default_rng(0)
    points = rng.uniform(-1, 1, (30, 3))  # body coordinates, y up
    # Looking straight at the front (elev 0, azim -90), the screen is the body's x and y.
    np.testing.assert_allclose(viz._screen(points, elev=0.0, azim=-90.0), points[:, :2], atol=1e-12)
    fig = Figure()
    ax = fig.add_subplot(projection="3d")
    ax.set_proj_type("ortho")
    ax.view_init(elev=viz.VIEW_ELEV, azim=viz.VIEW_AZIM)
    ax.set_xlim(-1, 1), ax.set_ylim(-1, 1), ax.set_zlim(-1, 1)
    ax.set_box_aspect((1, 1, 1))
    xs, ys, _ = proj3d.proj_transform(points[:, 0], points[:, 2], points[:, 1], ax.get_proj())
    ours = viz._screen(points)  # (30, 2)
    # Up to one scale and shift per screen axis (the axes' own normalisation), the same picture.
    for mine, theirs in ((ours[:, 0], xs), (ours[:, 1], ys)):
        slope, offset = np.polyfit(mine, theirs, 1)
        np.testing.assert_allclose(slope * mine + offset, theirs, atol=1e-9 * np.abs(theirs).max())
        assert slope > 0
