"""Shared by the hyper-parameter studies (lr, batch, dim-z): one TrainConfig field swept, FID compared.

Each setting trains `seeds` runs; the summary reports, per setting, the final FID (class average and
whole dataset), the best class-average FID along the run and where it was reached, recognition
accuracy and bone-length consistency, and draws the loss curves, the FID curves and the final FIDs.
"""

import math

from minigan.commands._common import CLIError
from minigan.studies import figures
from minigan.studies.runner import Setting, Study, train_gan
from minigan.studies.stats import fmt, mean_std, separation

METRICS = (
    ("fid_average", "FID, class average"),
    ("fid_total", "FID, whole dataset"),
    ("accuracy", "recognition accuracy"),
    ("bone_std_cm", "bone length std (cm)"),
)


def best_along(record, key="fid_average"):
    """(lowest value of `key` over the run's evaluations, the step where it was reached)."""
    curve = [p for p in record["curve"] if p.get(key) is not None and math.isfinite(p[key])]
    if not curve:
        return float("nan"), float("nan")
    best = min(curve, key=lambda p: p[key])
    return best[key], best["iteration"]


def sweep_rows(groups):
    rows = []
    for setting, runs in groups:
        for key, name in METRICS:
            rows.append((setting.label, f"final {name}", [r["final"].get(key) for r in runs]))
        rows.append(
            (setting.label, "best FID, class average, along the run", [best_along(r)[0] for r in runs])
        )
        rows.append((setting.label, "step of that best FID", [best_along(r)[1] for r in runs]))
    return rows


def ranking_text(groups, default_label, n_seeds):
    """Which setting ends with the lowest mean class-average FID, and whether seeds separate it."""
    stats = [(s.label, *mean_std([r["final"].get("fid_average") for r in runs])) for s, runs in groups]
    stats = [t for t in stats if math.isfinite(t[1])]
    if not stats:
        return "No finite FID was measured."
    stats.sort(key=lambda t: t[1])
    best, second = stats[0], stats[1] if len(stats) > 1 else None
    lines = [
        "Final class-average FID, lowest first: "
        + ", ".join(f"{lab} {fmt(m)} ± {fmt(s)}" for lab, m, s in stats)
        + "."
    ]
    if second is not None:
        lines.append(
            f"The lowest is {best[0]}; against the next ({second[0]}) it is "
            f"{separation(best[1], best[2], second[1], second[2], n_seeds)}."
        )
    default = next((t for t in stats if t[0] == default_label), None)
    if default is not None and default is not best:
        lines.append(f"The paper's default ({default_label}) ends at {fmt(default[1])} ± {fmt(default[2])}.")
    return " ".join(lines)


class SweepStudy(Study):
    """One TrainConfig field (`field`) over `values`; `kind` parses a --settings value."""

    field = ""
    kind = float
    default_label = ""  # the paper's default value's label
    xlabel = ""
    log_x = True
    samples_budget = False  # compare at equal samples seen instead of equal steps

    def parse_value(self, text):
        try:
            return self.kind(text)
        except ValueError:
            raise CLIError(
                f"study {self.name}: --settings expects {self.kind.__name__} values, got {text!r}"
            ) from None

    def label(self, value):
        return f"{self.field.replace('_', ' ')} {value:g}"

    def setting(self, value):
        return Setting(
            name=f"{self.field}_{value:g}",
            label=self.label(value),
            overrides={self.field: value},
            value=value,
        )

    def run(self, ctx, setting, seed, run_dir):
        return train_gan(ctx, setting, seed, run_dir, samples_budget=self.samples_budget)

    def summarize(self, ctx, records):
        settings = self.settings(ctx)
        groups = figures.by_setting(records, settings)
        out = ctx.out
        x, xlabel = ("iteration", "training step")
        x_scale = None
        if self.samples_budget:
            xlabel = "samples seen"

            def x_scale(runs):
                return float(runs[0]["config"]["batch_size"])

        paths = [
            figures.loss_figure(
                [(s.label, runs) for s, runs in groups],
                lambda r: out / "runs" / r["setting"] / f"seed_{r['seed']}",
                out / "losses.png",
                x_scale=x_scale,
            ),
            figures.curves_figure(
                [(s.label, runs) for s, runs in groups],
                [
                    ("fid_average", "FID, class average"),
                    ("fid_total", "FID, whole dataset"),
                    ("accuracy", "recognition accuracy"),
                ],
                out / "fid_curves.png",
                x,
                xlabel,
                x_scale,
            ),
            figures.finals_figure(
                [(s.label.split()[-1], s.value if self.log_x else None, runs) for s, runs in groups],
                [("fid_average", "final FID, class average"), ("accuracy", "final accuracy")],
                out / "final_fid.png",
                self.xlabel,
                log_x=self.log_x,
            ),
        ]
        ranking = ranking_text(groups, self.default_label, ctx.sizes.seeds)
        body = ["## Reading", "", self.reading(ctx, groups), "", ranking]
        return sweep_rows(groups), "\n".join(body), paths

    def reading(self, ctx, groups):
        return ""


def samples_seen_text(groups):
    parts = []
    for s, runs in groups:
        if runs:
            parts.append(f"{s.label}: {runs[0]['steps']} steps, {runs[0]['samples_seen']} samples")
    return "; ".join(parts)

