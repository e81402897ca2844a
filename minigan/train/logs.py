"""What a run writes besides checkpoints: the per-iteration loss log, evaluation results, plots.

`RUN/losses.csv` has one row per training step (flushed as it is written, so a crashed or running
job can be plotted); `RUN/eval.jsonl` one JSON object per evaluation. On resume both are cut back to
the checkpoint, so the rows of steps that are trained again do not appear twice.
"""
import csv
import json
import pathlib

import numpy as np

LOSS_COLUMNS = ("epoch", "iteration", "loss_d", "loss_g", "d_real", "d_fake", "seconds")


class LossLog:
    """Append-only CSV of `LOSS_COLUMNS`; `keep_until`: drop existing rows after that iteration."""

    def __init__(self, path, keep_until=None):
        self.path = pathlib.Path(path)
        rows = []
        if keep_until is not None and self.path.is_file():
            rows = [r for r in read_rows(self.path) if int(r["iteration"]) <= keep_until]
        # Rewritten from scratch: a fresh run starts empty, a resumed one with the surviving rows.
        self._file = open(self.path, "w", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=LOSS_COLUMNS)
        self._writer.writeheader()
        for r in rows:
            self._writer.writerow(r)
        self._file.flush()

    def write(self, **row):
        self._writer.writerow({k: _fmt(row[k]) for k in LOSS_COLUMNS})
        self._file.flush()

    def close(self):
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _fmt(v):
    return repr(float(v)) if isinstance(v, (float, np.floating)) else v


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def read_loss_log(path):
    """`RUN/losses.csv` (or the run folder) -> {column: (n,) array}."""
    path = pathlib.Path(path)
    if path.is_dir():
        path = path / "losses.csv"
    rows = read_rows(path)
    out = {}
    for col in LOSS_COLUMNS:
        dtype = np.int64 if col in ("epoch", "iteration") else np.float64
        out[col] = np.array([r[col] for r in rows], dtype=dtype)
    return out


def truncate_eval_log(path, keep_until_epoch):
    """Keep the evaluations of epochs up to `keep_until_epoch` (None: start an empty log)."""
    path = pathlib.Path(path)
    kept = []
    if keep_until_epoch is not None and path.is_file():
        kept = [line for line in path.read_text().splitlines() if line.strip() and json.loads(line)["epoch"] <= keep_until_epoch]
    path.write_text("".join(line + "\n" for line in kept))


def append_eval(path, epoch, iteration, results):
    """One JSON line: the epoch, the iteration and the evaluator's {name: float}."""
    # A metric that is undefined (NaN: e.g. bone-length variation of a collapsed skeleton) is written
    # as null, so the file stays strict JSON; read_eval_log turns it back into NaN.
    values = {k: (float(v) if np.isfinite(float(v)) else None) for k, v in results.items()}
    record = {"epoch": int(epoch), "iteration": int(iteration), **values}
    with open(path, "a") as f:
        f.write(json.dumps(record) + "\n")


def read_eval_log(path):
    path = pathlib.Path(path)
    if not path.is_file():
        return []
    records = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return [{k: (np.nan if v is None else v) for k, v in r.items()} for r in records]


def smooth(values, window):
    """Trailing moving average over `window` steps (shorter at the start); `(n,)` -> `(n,)`."""
    values = np.asarray(values, dtype=np.float64)
    if values.size == 0 or window <= 1:
        return values
    c = np.cumsum(np.insert(values, 0, 0.0))  # (n + 1,)
    idx = np.arange(1, values.size + 1)  # (n,)
    lo = np.maximum(idx - window, 0)
    return (c[idx] - c[lo]) / (idx - lo)


def _figure(figsize):
    """A Figure on the Agg canvas, without pyplot: nothing stays open in a global registry."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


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
    fig = _figure((7, 5))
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
    if path is not None:
        fig.savefig(path, dpi=100)
    return fig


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
    from minigan import sampling, viz

    classes = grid_classes(codec.num_classes) if classes is None else np.asarray(classes, np.int64)
    z = np.random.default_rng(seed).standard_normal((1, generator.dim_z))  # (1, dim_z)
    z = np.repeat(z, len(classes), axis=0)  # (K, dim_z)
    images = sampling.generate_images(generator, classes, z=z)  # (K, 3, 64, 64)
    seqs = codec.decode(images)  # (K, 100, 25, 3)
    # Front views on plain 2D axes: a grid is drawn every epoch, and 3D axes would cost seconds.
    fig = _figure((0.9 * n_poses + 1.6, 1.3 * len(classes) + 0.5))
    grid = fig.add_gridspec(len(classes), 2, width_ratios=[1.2, 0.9 * n_poses])
    for k, (c, img, seq) in enumerate(zip(classes, images, seqs)):
        ax = fig.add_subplot(grid[k, 0])
        viz.plot_pseudo_image(img, ax=ax)
        ax.set_axis_off()
        name = f"A{int(codec.actions[c]):03d} {codec.class_names[c]}"
        viz.plot_pose_strip(seq, n_poses=n_poses, ax_or_fig=fig.add_subplot(grid[k, 1]), title=name)
    height = fig.get_figheight()
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.1 / height, top=1 - 0.45 / height, hspace=0.45, wspace=0.05)
    if title:
        fig.suptitle(title, fontsize=11, y=1 - 0.1 / height)
    fig.savefig(path, dpi=80)
    return path
