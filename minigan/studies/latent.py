"""`minigan study latent`: does one latent coordinate steer the body's orientation? (the paper's Figure 13)

A generator with dim_z = 5 is trained per seed. Then, for `BASES` latent points drawn from N(0, I)
and every class, each coordinate d is swept over `VALUES` in [-1, 1] with the others fixed, and the
body's facing is measured on the decoded skeleton's first frame: the angle of the hip line (left
hip 13 -> right hip 17) in the ground plane (x, z; y is up), 0 degrees for a body square to the
camera. Per coordinate: the mean over sweeps of the Pearson correlation between the coordinate's
value and the angle, and the mean range of the angle along a sweep (degrees). The coordinate with
the largest range steers the orientation most; the real data's spread of facing angles says how
much there is to steer.
"""

import numpy as np

from minigan import viz
from minigan.commands._common import CLIError
from minigan.sampling import generate_images
from minigan.studies import claims, figures
from minigan.studies.runner import Setting, Sizes, Study, train_gan
from minigan.studies.stats import fmt, mean_std
from minigan.train import load_generator

DIM_Z = 5
VALUES = np.linspace(-1.0, 1.0, 9)
BASES = 8
# A coordinate steers the facing angle when it turns the body at least this many times as far as the
# next coordinate does, almost monotonically (|correlation of angle with value| at least STEER_CORR).
STEER_FACTOR = 2.0
STEER_CORR = 0.8
LEFT_HIP, RIGHT_HIP = 12, 16  # 0-based joints 13 and 17


def facing_angle(seqs):
    """Degrees of the hip line in the ground plane at the first frame. Shapes: (N, T, 25, 3) -> (N,)."""
    hip = seqs[:, 0, RIGHT_HIP] - seqs[:, 0, LEFT_HIP]  # (N, 3)
    return np.degrees(np.arctan2(hip[:, 2], hip[:, 0]))  # (N,) 0 when the hips are parallel to x


def circular_spread(angles):
    """(circular mean, std about it) of angles in degrees, so a spread around +-180 is not read as 360."""
    a = np.radians(np.asarray(angles, dtype=np.float64))
    centre = np.arctan2(np.sin(a).mean(), np.cos(a).mean())
    offsets = (a - centre + np.pi) % (2 * np.pi) - np.pi  # (N,) in [-pi, pi)
    return float(np.degrees(centre)), float(np.degrees(offsets.std()))


def sweep_angles(generator, codec, num_classes, bases=BASES, values=VALUES, seed=0):
    """Facing angles of every sweep. Shapes: -> (dim_z, bases * num_classes, V) degrees."""
    rng = np.random.default_rng(seed)
    base = rng.standard_normal((bases, generator.dim_z))  # (B, dim_z)
    out = np.empty((generator.dim_z, bases * num_classes, len(values)))
    for d in range(generator.dim_z):
        z = np.repeat(base, len(values), axis=0)  # (B * V, dim_z)
        z[:, d] = np.tile(values, bases)
        z = np.tile(z, (num_classes, 1))  # (C * B * V, dim_z)
        labels = np.repeat(np.arange(num_classes), bases * len(values))  # (C * B * V,)
        seqs = codec.decode(generate_images(generator, labels, z=z))  # (C * B * V, 100, 25, 3)
        angles = facing_angle(seqs).reshape(num_classes * bases, len(values))  # (C * B, V)
        # Unwrap along the sweep so a turn through +-180 degrees does not jump.
        out[d] = np.degrees(np.unwrap(np.radians(angles), axis=1))
    return out


def coordinate_effects(angles, values=VALUES):
    """Per coordinate: mean correlation of angle with value, mean range of the angle along a sweep.

    Shapes: angles (dim_z, S, V) -> corr (dim_z,), range (dim_z,) degrees. A flat sweep has correlation 0.
    """
    a = angles - angles.mean(axis=2, keepdims=True)  # (dim_z, S, V)
    v = values - values.mean()  # (V,)
    norm = np.sqrt((a**2).sum(axis=2)) * np.sqrt((v**2).sum())  # (dim_z, S)
    corr = np.where(norm > 1e-9, (a * v).sum(axis=2) / np.maximum(norm, 1e-9), 0.0)  # (dim_z, S)
    return corr.mean(axis=1), np.ptp(angles, axis=2).mean(axis=1)


class LatentStudy(Study):
    name = "latent"
    title = "A latent coordinate that turns the body (Figure 13)"
    figure = "Figure 13, section 4.6"
    claim = (
        "With dim_z = 5, moving along one coordinate of z over [-1, 1] changes in particular the initial "
        "orientation of the skeleton (the body turns from the front to its right), continuously, while the "
        "action stays the requested one."
    )
    # 3 seeds x 2000 steps: ~19 min of training, ~22 min with evaluations and the sweeps.
    full = Sizes(steps=2000)

    def settings(self, ctx):
        if ctx.values is not None:
            raise_values(self)
        return [
            Setting(name=f"dim_z_{DIM_Z}", label=f"dim_z {DIM_Z}", overrides={"dim_z": DIM_Z}, value=DIM_Z)
        ]

    def run(self, ctx, setting, seed, run_dir):
        record = train_gan(ctx, setting, seed, run_dir)
        G = load_generator(run_dir)
        bases = 2 if ctx.quick else BASES
        angles = sweep_angles(G, G.codec, ctx.dataset.num_classes, bases=bases, seed=seed)
        corr, span = coordinate_effects(angles)
        record["latent"] = {
            "corr": corr.tolist(),
            "range_deg": span.tolist(),
            "steering": int(np.argmax(span)),
            "mean_curve": angles.mean(axis=1).tolist(),
        }
        return record

    def summarize(self, ctx, records):
        out = ctx.out
        label = self.settings(ctx)[0].label
        rows = []
        for d in range(DIM_Z):
            rows.append(
                (
                    label,
                    f"z[{d}]: correlation of facing angle with value",
                    [r["latent"]["corr"][d] for r in records],
                )
            )
            rows.append(
                (
                    label,
                    f"z[{d}]: facing angle range along a sweep (deg)",
                    [r["latent"]["range_deg"][d] for r in records],
                )
            )
        rows.append(
            (label, "largest range over coordinates (deg)", [max(r["latent"]["range_deg"]) for r in records])
        )
        rows.append((label, "final FID, class average", [r["final"]["fid_average"] for r in records]))
        train = ctx.dataset.split("train") if np.any(~ctx.dataset.is_train) else ctx.dataset
        real_angles = facing_angle(ctx.dataset.decode(train.images))
        real_centre, real_std = circular_spread(real_angles)
        paths = [self.angle_figure(records, out / "angle_per_coordinate.png")]
        first = out / "runs" / records[0]["setting"] / f"seed_{records[0]['seed']}"
        paths.append(
            self.strip_figure(
                first, records[0]["latent"]["steering"], out / "pose_strip.png", n_poses=3 if ctx.quick else 6
            )
        )
        steering = [r["latent"]["steering"] for r in records]
        top = mean_std([max(r["latent"]["range_deg"]) for r in records])
        others = mean_std([float(np.median(r["latent"]["range_deg"])) for r in records])
        body = [
            "## Reading",
            "",
            f"Real training data: the hip line's angle has circular mean {fmt(real_centre)} degrees and std "
            f"{fmt(real_std)} degrees about it; that spread is what a coordinate could learn to steer.",
            "",
            "The coordinate with the largest effect (per seed: "
            f"{', '.join(f'z[{s}]' for s in steering)}; which "
            f"one is arbitrary, as latent coordinates are not aligned across seeds) turns the body by "
            f"{fmt(top[0])} ± {fmt(top[1])} degrees along [-1, 1]; the median coordinate by "
            f"{fmt(others[0])} ± {fmt(others[1])}. A steering coordinate exists here when the first clearly "
            "exceeds the second and its correlation is near ±1.",
            "",
            f"The pose strip shows seed {records[0]['seed']}'s steering coordinate z[{steering[0]}] for "
            f"{ctx.dataset.class_names[0]}, first frame on the left.",
        ]
        return rows, "\n".join(body), paths

    def why_differs(self, ctx, records, found):
        if not records or not found or found[0].holds.startswith(claims.YES):
            return ""
        return (
            "its Figure 13 shows one coordinate of one trained model, not a measurement over seeds; a run "
            f"here trains {records[0]['steps']} steps, about 1% of the paper's 200 NTU epochs; and in both "
            "datasets the facing takes a few discrete values (NTU's three cameras at -45, 0 and +45 "
            "degrees, the subject turned to one side camera), which a smooth coordinate can only "
            "approximate."
        )

    def angle_figure(self, records, path):
        fig = figures.new_figure((4.2 * min(len(records), 3), 3.0))
        for i, r in enumerate(records[:3]):
            ax = fig.add_subplot(1, min(len(records), 3), i + 1)
            for d, curve in enumerate(r["latent"]["mean_curve"]):
                ax.plot(VALUES, curve, marker="o", ms=3, color=figures.COLOURS[d], label=f"z[{d}]")
            ax.set_title(f"seed {r['seed']}: mean facing angle", fontsize=9)
            ax.set_xlabel("coordinate value", fontsize=9)
            ax.set_ylabel("degrees", fontsize=9)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        return figures.save(fig, path)

    def strip_figure(self, run_dir, d, path, label=0, n_poses=6):
        G = load_generator(run_dir)
        values = np.linspace(-1.0, 1.0, 5)
        base = np.random.default_rng(0).standard_normal(G.dim_z)
        z = np.tile(base, (len(values), 1))  # (5, dim_z)
        z[:, d] = values
        seqs = G.codec.decode(generate_images(G, np.full(len(values), label), z=z))  # (5, 100, 25, 3)
        fig = viz.plot_pose_strips(seqs, [f"z[{d}] = {v:+.1f}" for v in values], n_poses=n_poses)
        fig.savefig(path, dpi=70)
        return path

    claim_texts = (("one latent coordinate steers the body's initial orientation", "Fig. 13"),)

    def claims(self, ctx, records):
        if not records:
            return []
        # Per seed: the coordinate that turns the body most, the next one, and its correlation.
        top, second, corr, steers = [], [], [], 0
        for r in records:
            span = np.asarray(r["latent"]["range_deg"])  # (dim_z,) degrees
            order = np.argsort(span)[::-1]
            top.append(float(span[order[0]]))
            second.append(float(span[order[1]]) if len(span) > 1 else 0.0)
            corr.append(abs(float(r["latent"]["corr"][order[0]])))
            steers += top[-1] >= STEER_FACTOR * second[-1] and corr[-1] >= STEER_CORR
        measured = (
            f"the strongest coordinate turns the body {claims.ms(top)} deg over [-1, 1], the next "
            f"{claims.ms(second)} deg; its absolute correlation with the value {claims.ms(corr, '.2f')}"
        )
        rule = f"(>= {STEER_FACTOR:g}x the next, absolute correlation >= {STEER_CORR:g})"
        holds = claims.in_seeds(steers, len(records), rule)
        text, figure = self.claim_texts[0]
        return [claims.Claim(text, figure, measured, holds, f"minigan study {self.name}")]


def raise_values(study):
    raise CLIError(f"study {study.name} takes no --settings")


STUDY = LatentStudy()
