"""Every picture minigan draws: skeleton sequences and pseudo-images (the paper's Figures 3 and 7),
a run's loss and FID curves (Figure 5), its per-epoch sample grids and latent interpolations (Figure 13).

Figures are built with `matplotlib.figure.Figure` and the Agg canvas directly, never through pyplot,
so nothing needs a display and no figure stays open in a global registry. Each function returns the
Figure (a notebook shows it) and writes it when given `path`.
"""
import pathlib

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure, SubFigure
from PIL import Image

from minigan.logs import read_eval_log, read_loss_log, smooth
from minigan.sampling import generate_images, interpolate_latent
from minigan.skeleton import BONES, NUM_JOINTS, action_name

# Joints of the left side (0-based): arm, hand and leg; the right side likewise. The rest is the trunk.
LEFT = frozenset([4, 5, 6, 7, 21, 22, 12, 13, 14, 15])
RIGHT = frozenset([8, 9, 10, 11, 23, 24, 16, 17, 18, 19])
COLOURS = {"left": "tab:red", "right": "tab:blue", "trunk": "0.25"}
# The camera of the pose strips and of the GIFs (degrees): a front view turned a little, as
# matplotlib's `view_init(elev, azim)` would show it (`_screen` projects onto it).
VIEW_ELEV, VIEW_AZIM = 10.0, -80.0


def _side(joint):
    return "left" if joint in LEFT else "right" if joint in RIGHT else "trunk"


def _bone_colours():
    """One colour per bone of `BONES`, by the side of its child joint."""
    return [COLOURS[_side(int(child))] for child, _ in BONES]


_BONE_ENDS = np.asarray(BONES)  # (24, 2) child, parent


def _bone_lines(poses, linewidth):
    """Every bone of `poses` (..., 25, 2) as one LineCollection, coloured by side: one artist for
    all of them, where one Line2D per bone (1,440 in a sample grid) took most of a figure's time."""
    segments = poses[..., _BONE_ENDS, :].reshape(-1, 2, 2)  # (poses * 24, 2 ends, 2)
    colours = _bone_colours() * (len(segments) // len(BONES))
    return LineCollection(segments, colors=colours, linewidths=linewidth)


def _new_figure(figsize):
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)  # attach a canvas so the figure can be drawn and saved headless
    return fig


def _save(fig, path, dpi=100):
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig


def _check_seq(seq, name):
    seq = np.asarray(seq, dtype=np.float64)
    if seq.ndim != 3 or seq.shape[1:] != (NUM_JOINTS, 3) or len(seq) == 0:
        raise ValueError(f"{name}: expected a skeleton sequence of shape (T, 25, 3), got {np.shape(seq)}")
    return seq


def _strip_frames(seq, n_poses):
    return np.linspace(0, len(seq) - 1, min(n_poses, len(seq))).round().astype(int)


def _draw_pose(ax, screen, centre, half):
    """One pose on a 2D axes, seen from the strips' camera: `screen` (25, 2) from `_screen`, in a
    square of half-width `half` around `centre` (2,). A 3D axes per pose drew the same picture 3.8x
    slower (a demo draws 10 figures of 24 poses)."""
    ax.add_collection(_bone_lines(screen, 1.5))
    ax.scatter(screen[:, 0], screen[:, 1], s=2, color="k", zorder=3)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_aspect("equal")
    ax.set_axis_off()


def _draw_strip(fig, seq, n_poses, title):
    """`n_poses` evenly spaced frames, one axes each, all at the same scale, in one row of `fig`."""
    frames = _strip_frames(seq, n_poses)
    screen = _screen(seq[frames])  # (P, 25, 2)
    # Each pose is framed around its own middle across the screen (so a walk stays in view) and
    # shares the vertical centre, so that a jump is seen going up.
    centres = screen.mean(axis=1)  # (P, 2)
    centres[:, 1] = (screen[..., 1].min() + screen[..., 1].max()) / 2
    half = max(np.abs(screen - centres[:, None, :]).max(), 0.1) * 1.05
    axes = [fig.add_subplot(1, len(frames), i + 1) for i in range(len(frames))]
    for ax, pose, c, t in zip(axes, screen, centres, frames):
        _draw_pose(ax, pose, c, half)
        ax.set_title(f"t={t}", fontsize=7, y=1.0)
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.85, wspace=0)
    if title is not None:
        fig.suptitle(title, fontsize=9)


def _draw_strip_2d(ax, seq, n_poses, title):
    """The same strip on a 2D axes: front view (x right, y up), poses side by side."""
    frames = _strip_frames(seq, n_poses)
    poses = seq[frames][..., :2] - seq[frames, :1, :2] * np.array([1.0, 0.0])  # (P, 25, 2)
    step = np.ptp(poses[..., 0]) + 0.3
    poses = poses + np.arange(len(poses))[:, None, None] * np.array([step, 0.0])  # side by side
    ax.add_collection(_bone_lines(poses, 1.5))  # P * 24 bones
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_axis_off()
    if title is not None:
        ax.set_title(title, fontsize=9)


def plot_pose_strip(seq, n_poses=8, ax_or_fig=None, title=None, path=None):
    """A `(T, 25, 3)` sequence as a strip of `n_poses` poses seen from the camera (`VIEW_ELEV`,
    `VIEW_AZIM`), left limbs red, right limbs blue.

    `ax_or_fig`: None for a new figure, a Figure or SubFigure to fill with one axes per pose, or an
    Axes to draw the whole strip into as a front view (the sample grids do).
    """
    seq = _check_seq(seq, "plot_pose_strip")
    if n_poses < 1:
        raise ValueError(f"plot_pose_strip: n_poses must be at least 1, got {n_poses}")
    if ax_or_fig is None:
        ax_or_fig = _new_figure((1.3 * min(n_poses, len(seq)), 2.4))
    if isinstance(ax_or_fig, (Figure, SubFigure)):
        _draw_strip(ax_or_fig, seq, n_poses, title)
        fig = ax_or_fig
    elif hasattr(ax_or_fig, "plot") and getattr(ax_or_fig, "name", None) != "3d":
        _draw_strip_2d(ax_or_fig, seq, n_poses, title)
        fig = ax_or_fig.get_figure()
    else:
        raise ValueError("plot_pose_strip: ax_or_fig must be None, a Figure/SubFigure or a 2D Axes")
    return _save(fig.get_figure(root=True) if isinstance(fig, SubFigure) else fig, path)


def plot_pose_strips(seqs, titles=None, n_poses=8, path=None):
    """Several sequences, one strip a row (for example generated above real)."""
    seqs = [_check_seq(s, "plot_pose_strips") for s in seqs]
    if not seqs:
        raise ValueError("plot_pose_strips: expected at least one sequence")
    titles = [None] * len(seqs) if titles is None else list(titles)
    if len(titles) != len(seqs):
        raise ValueError(f"plot_pose_strips: {len(seqs)} sequences but {len(titles)} titles")
    fig = _new_figure((1.3 * n_poses, 2.4 * len(seqs)))
    rows = fig.subfigures(len(seqs), 1, squeeze=False)[:, 0]
    for row, seq, title in zip(rows, seqs, titles):
        _draw_strip(row, seq, n_poses, title)
    return _save(fig, path)


def _screen(points, elev=VIEW_ELEV, azim=VIEW_AZIM):
    """`(..., 3)` body coordinates (y up) -> `(..., 2)` screen coordinates of an orthographic camera.

    matplotlib's camera `view_init(elev, azim)` on 3D axes that plot (x, z, y), the y up: its right
    vector is (-sin azim, cos azim, 0) and its up vector (-sin elev cos azim, -sin elev sin azim,
    cos elev) in those plot coordinates. Drawing the projection on 2D axes looks the same and is
    several times faster than a 3D axes per pose or frame (the strips and the GIFs both do).
    """
    e, a = np.radians(elev), np.radians(azim)
    right = np.array([-np.sin(a), np.cos(a), 0.0])
    up = np.array([-np.sin(e) * np.cos(a), -np.sin(e) * np.sin(a), np.cos(e)])
    plot_xyz = points[..., [0, 2, 1]]  # (..., 3) as 3D axes would plot them: x, z, y
    return np.stack([plot_xyz @ right, plot_xyz @ up], axis=-1)  # (..., 2)


def save_pose_gif(seq, path, fps=15, title=None):
    """An animated GIF of the sequence, one frame per time step, 180 x 180 pixels.

    Seen from the strips' camera (`_screen`): one collection of bones whose segments change per
    frame. The frames are written with Pillow (which matplotlib itself depends on), all in the first
    frame's colours: they only move the same lines, and matplotlib's PillowWriter, which chooses a
    palette for every frame, took 3x as long.
    """
    seq = _check_seq(seq, "save_pose_gif")
    screen = _screen(seq)  # (T, 25, 2)
    fig = _new_figure((3.0, 3.0))
    fig.set_dpi(60)  # (180, 180) pixels
    ax = fig.add_subplot()
    lo, hi = screen.reshape(-1, 2).min(axis=0), screen.reshape(-1, 2).max(axis=0)
    mid, half = (lo + hi) / 2, max(np.max(hi - lo) / 2, 0.1) * 1.1
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_aspect("equal")
    ax.set_axis_off()
    lines = ax.add_collection(_bone_lines(screen[0], 2))
    if title:  # a figure text: an axes title re-measures the (hidden) tick labels on every frame
        fig.text(0.5, 0.97, title, ha="center", va="top", fontsize=9)

    # Blitting: the figure without the bones is drawn once and restored under each frame's bones
    # (the same pixels as a full redraw per frame, tested; a GIF takes a third of the time).
    lines.set_animated(True)
    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)
    frames = []
    for t in range(len(seq)):
        lines.set_segments(screen[t, _BONE_ENDS])  # (24, 2 ends, 2)
        fig.canvas.restore_region(background)
        ax.draw_artist(lines)
        frame = Image.fromarray(np.asarray(fig.canvas.buffer_rgba())[..., :3])  # (180, 180, 3) RGB
        # The first frame picks the palette as Pillow does for RGBA frames (anti-aliased edges
        # included); the rest map onto it.
        frames.append(frame.quantize(method=Image.Quantize.FASTOCTREE) if t == 0 else
                      frame.quantize(palette=frames[0], dither=Image.Dither.NONE))
    frames[0].save(path, format="GIF", save_all=True, append_images=frames[1:], duration=1000 / fps, loop=0)
    return fig


def _image_rgb(img):
    """A `(3, H, W)` image in [-1, 1] or a `(T, J, 3)` array -> `(H, W, 3)` RGB in [0, 1]."""
    img = np.asarray(img, dtype=np.float64)
    if img.ndim == 3 and img.shape[0] == 3 and img.shape[-1] != 3:
        return np.clip((img.transpose(1, 2, 0) + 1.0) / 2.0, 0.0, 1.0)  # (H, W, 3)
    if img.ndim == 3 and img.shape[-1] == 3:
        # Positions in metres: stretch each of x, y, z to [0, 1] on its own, as in the paper's Figure 7a.
        lo = img.min(axis=(0, 1), keepdims=True)
        span = np.maximum(img.max(axis=(0, 1), keepdims=True) - lo, 1e-12)
        return (img - lo) / span
    raise ValueError(f"plot_pseudo_image: expected a (3, H, W) image or a (T, J, 3) array, got {img.shape}")


def plot_pseudo_image(img, ax=None, title=None, path=None):
    """A pseudo-image with x, y, z as red, green, blue; time runs down, joint columns across."""
    rgb = _image_rgb(img)
    if ax is None:
        fig = _new_figure((3.2, 3.2))
        ax = fig.add_subplot()
    ax.imshow(rgb, aspect="auto", interpolation="nearest")
    ax.set_xlabel("joint column")
    ax.set_ylabel("time")
    if title is not None:
        ax.set_title(title, fontsize=9)
    return _save(ax.get_figure(root=True), path)


def plot_image_grid(images, titles=None, ncols=None, path=None):
    """Several pseudo-images in a grid (each `(3, H, W)` in [-1, 1] or `(T, J, 3)`)."""
    images = list(images) if not isinstance(images, np.ndarray) else [im for im in images]
    if not images:
        raise ValueError("plot_image_grid: expected at least one image")
    titles = [None] * len(images) if titles is None else list(titles)
    if len(titles) != len(images):
        raise ValueError(f"plot_image_grid: {len(images)} images but {len(titles)} titles")
    ncols = min(len(images), 6) if ncols is None else int(ncols)
    nrows = -(-len(images) // ncols)
    fig = _new_figure((2.2 * ncols, 2.4 * nrows))
    for i, (img, title) in enumerate(zip(images, titles)):
        ax = fig.add_subplot(nrows, ncols, i + 1)
        ax.imshow(_image_rgb(img), aspect="auto", interpolation="nearest")
        ax.set_xticks([])
        ax.set_yticks([])
        if title is not None:
            ax.set_title(title, fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def plot_loss_curves(log, path=None, window=None):
    """Loss_D and Loss_G (top) and mean D(x), D(G(z)) (bottom) against the iteration, smoothed.

    `log`: the dict of `read_loss_log` or a run folder. The raw values are drawn faint behind their
    moving average; `window` defaults to about a fiftieth of the run. Returns the Figure (saved to
    `path` when given).
    """
    if not isinstance(log, dict):
        log = read_loss_log(log)
    it = log["iteration"]
    window = window or max(1, len(it) // 50)
    fig = _new_figure((7, 5))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    for ax, keys, labels in ((ax1, ("loss_d", "loss_g"), ("Loss_D", "Loss_G")),
                             (ax2, ("d_real", "d_fake"), ("D(x)", "D(G(z))"))):
        for key, label, color in zip(keys, labels, ("tab:blue", "tab:orange")):
            ax.plot(it, log[key], color=color, alpha=0.2, lw=0.8)
            ax.plot(it, smooth(log[key], window), color=color, lw=1.5, label=label)
        ax.legend(loc="upper right")
        ax.grid(alpha=0.3)
    ax1.set_ylabel("BCE loss")
    ax2.set_ylabel("mean probability")
    ax2.set_ylim(0, 1)
    ax2.set_xlabel("iteration")
    ax1.set_title("training curves" + (f" (moving average over {window} steps)" if window > 1 else ""))
    fig.tight_layout()
    return _save(fig, path)


MAX_GRID_CLASSES = 12  # rows of a sample grid; with more classes, evenly spaced ones are shown


def grid_classes(num_classes, max_rows=MAX_GRID_CLASSES):
    """The class indices a sample grid shows: all of them, or `max_rows` evenly spaced."""
    if num_classes <= max_rows:
        return np.arange(num_classes)
    return np.unique(np.linspace(0, num_classes - 1, max_rows).round().astype(np.int64))


def save_sample_grid(generator, codec, path, seed=0, title=None, classes=None, n_poses=6):
    """One row per class: the generated pseudo-image and its decoded poses, for one fixed z.

    Every row uses the same z (drawn with `seed`), so the rows differ only by the requested class
    and successive epochs of a run show the same latent point. The draw uses its own generator,
    not the run's, so writing a grid never shifts the training randomness.
    """
    classes = grid_classes(codec.num_classes) if classes is None else np.asarray(classes, np.int64)
    z = np.random.default_rng(seed).standard_normal((1, generator.dim_z))  # (1, dim_z)
    z = np.repeat(z, len(classes), axis=0)  # (K, dim_z)
    images = generate_images(generator, classes, z=z)  # (K, 3, 64, 64)
    seqs = codec.decode(images)  # (K, 100, 25, 3)
    # Front views on plain 2D axes: a grid is drawn every epoch, and 3D axes would cost seconds.
    fig = _new_figure((0.9 * n_poses + 1.6, 1.3 * len(classes) + 0.5))
    grid = fig.add_gridspec(len(classes), 2, width_ratios=[1.2, 0.9 * n_poses])
    for k, (c, img, seq) in enumerate(zip(classes, images, seqs)):
        ax = fig.add_subplot(grid[k, 0])
        plot_pseudo_image(img, ax=ax)
        ax.set_axis_off()
        name = f"A{int(codec.actions[c]):03d} {codec.class_names[c]}"
        plot_pose_strip(seq, n_poses=n_poses, ax_or_fig=fig.add_subplot(grid[k, 1]), title=name)
    height = fig.get_figheight()
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.1 / height, top=1 - 0.45 / height, hspace=0.45,
                        wspace=0.05)
    if title:
        fig.suptitle(title, fontsize=11, y=1 - 0.1 / height)
    fig.savefig(path, dpi=80)
    return path


def plot_fid_curves(records, path=None):
    """FID against the epoch for each class, the class average and the whole dataset, plus accuracy
    (the paper's Figure 5). `records`: the list of `read_eval_log` or a run folder / eval.jsonl path.
    Returns the Figure (saved to `path` when given).
    """
    if not isinstance(records, list):
        p = pathlib.Path(records)
        records = read_eval_log(p / "eval.jsonl" if p.is_dir() else p)
    if not records:
        raise ValueError("plot_fid_curves: no evaluations recorded (train with evaluate_every > 0)")
    epochs = [r["epoch"] for r in records]
    class_keys = sorted(k for k in records[0] if k.startswith("fid_A"))
    panels = [(k, f"A{k[5:]} {action_name(int(k[5:]))}"[:28]) for k in class_keys]
    panels += [("fid_average", "class average"), ("fid_total", "whole dataset"),
               ("accuracy", "recognition accuracy")]
    cols = 4
    rows = -(-len(panels) // cols)
    fig = _new_figure((3.2 * cols, 2.4 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax, (key, title) in zip(axes.flat, panels):
        color = "tab:red" if key == "accuracy" else "tab:blue"
        ax.plot(epochs, [r.get(key, np.nan) for r in records], marker="o", color=color)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
        ax.set_xlabel("epoch", fontsize=8)
        if key == "accuracy":
            ax.set_ylim(0, 1)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    fig.suptitle("FID on the classifier's features during training")
    fig.tight_layout()
    return _save(fig, path)


def plot_latent_interpolation(generator, label, dim, values=np.linspace(-1, 1, 5), base_z=None, seed=0,
                              codec=None, **strip_kwargs):
    """A Figure of `sampling.interpolate_latent`: one pose strip per value, titled with z[dim].

    `strip_kwargs` go to `plot_pose_strips` (`n_poses`, `path`).
    """
    values = np.asarray(values, dtype=np.float64).reshape(-1)
    seqs = interpolate_latent(generator, label, dim, values=values, base_z=base_z, seed=seed, codec=codec)
    titles = [f"z[{int(dim)}] = {v:+.2f}" for v in values]
    return plot_pose_strips(seqs, titles, **strip_kwargs)
