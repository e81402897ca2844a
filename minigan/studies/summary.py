"""Writing a study's results: `summary.csv` (every seed's value), `summary.md` (mean +- std, the command,
the wall time, the reasoning) and the figures, all in the study's folder."""

import csv
import math
import os
import platform
import time

from minigan.nn.functional._blocks import usable_cores
from minigan.studies import claims
from minigan.studies.stats import fmt, fmt_mean_std, mean_std

QUICK_NOTE = (
    "**Quick mode: a smoke test of the machinery, not a measurement.** A model of width 8 trained for "
    "a few steps on a few samples per class; no number here says anything about the paper's claims."
)


def table(rows, seeds):
    """Markdown: one line per (setting, metric) with mean ± std and every seed's value."""
    lines = [
        "| setting | metric | mean ± std | " + " | ".join(f"seed {s}" for s in seeds) + " |",
        "|---|---|---|" + "---|" * len(seeds),
    ]
    for label, metric, values in rows:
        lines.append(
            f"| {label} | {metric} | {fmt_mean_std(values)} | " + " | ".join(fmt(v) for v in values) + " |"
        )
    return "\n".join(lines)


def write_csv(path, rows, seeds):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["setting", "metric", "mean", "std", "n_seeds"] + [f"seed_{s}" for s in seeds])
        for label, metric, values in rows:
            m, s = mean_std(values)
            w.writerow(
                [
                    label,
                    metric,
                    repr(m),
                    repr(s),
                    sum(1 for v in values if v is not None and math.isfinite(v)),
                ]
                + [repr(float(v)) if v is not None else "" for v in values]
            )


def _sizes_text(ctx, records):
    base = ctx.base
    steps = sorted({r["steps"] for r in records})
    per_epoch = sorted({r["steps_per_epoch"] for r in records})
    data = ctx.data or f"the embedded synthetic motions, {ctx.sizes.n_per_class} per action (made in memory)"
    return "\n".join(
        [
            f"- data: {data}; {ctx.n_train()} training samples, {ctx.dataset.num_classes} classes",
            f"- model: generator width {base.width}, discriminator width {base.d_width}, dim_z {base.dim_z}, "
            f"batch {base.batch_size}, lr {base.lr:g}, Adam beta1 {base.beta1} (unless the setting "
            "changes it); "
            f"projection discriminator {'on' if base.d_projection else 'off'}, averaged generator "
            f"{'on (decay %g)' % base.ema if base.ema else 'off'} — the same in every arm",
            f"- budget: {ctx.sizes.steps} steps at batch {base.batch_size} per run; trained "
            f"{', '.join(map(str, steps))} "
            f"steps ({', '.join(map(str, per_epoch))} steps per epoch of this data; a synthetic epoch "
            "at batch 64 is "
            f"~25 steps, an NTU RGB+D epoch ~890, so the paper's 200 epochs are ~178,000 steps)",
            f"- evaluation: {ctx.sizes.evaluations} evaluations per run plus one before training, "
            f"{ctx.sizes.eval_per_class} generated samples per class, FID on the features of "
            f"{ctx.classifier_path or 'the shipped classifier (data_samples/classifier.npz)'}",
            f"- seeds: {ctx.sizes.seeds} ({', '.join(str(s) for s in range(ctx.sizes.seeds))}); every "
            "number below is "
            "mean ± std over seeds (sample std), with each seed's value beside it",
        ]
    )


def threads_text():
    """How many cores the BLAS may use: timings depend on it, and two studies may share a machine."""
    cores = usable_cores()
    threads = os.environ.get("OMP_NUM_THREADS") or os.environ.get("OPENBLAS_NUM_THREADS")
    return f"{threads} thread(s) of {cores} cores" if threads else f"{cores} cores"


def _recorded_threads(records):
    """The thread settings the runs recorded (this process's for runs from before they did)."""
    return " / ".join(sorted({r.get("threads") or threads_text() for r in records}))


def write_summary(ctx, settings, records, command, seconds, trained=None):
    """Write summary.md, summary.csv and the study's figures into `ctx.out`; returns the written paths."""
    study = ctx.study
    seeds = list(range(ctx.sizes.seeds))
    rows, body, figure_paths = study.summarize(ctx, records)
    found = study.claims(ctx, records)  # [Claim]: the paper's claims, measured
    why = "" if ctx.quick else study.why_differs(ctx, records, found)  # a quick run measures nothing
    csv_path = ctx.out / "summary.csv"
    write_csv(csv_path, rows, seeds)
    compute = sum(r.get("seconds", 0.0) for r in records)
    md = [f"# {study.title}", ""]
    if ctx.quick:
        md += [QUICK_NOTE, ""]
    md += [
        f"Paper: {study.figure}. {study.claim}",
        "",
        "Regenerate with:",
        "",
        "```",
        command,
        "```",
        "",
        f"Training and evaluation of all {len(records)} runs: {compute / 60:.1f} min of wall time "
        f"(on {platform.machine()}, {_recorded_threads(records)}, "
        f"{time.strftime('%Y-%m-%d', time.gmtime())}); "
        f"the invocation that wrote this took {seconds / 60:.1f} min"
        + ("" if trained is None or trained == len(records) else f" ({trained} of the runs trained in it)")
        + ".",
        "",
        "## Setup",
        "",
        _sizes_text(ctx, records),
        "",
        *(["## The paper's claims, measured here", "", *claims.markdown(found), "",
           claims.RULE, ""] if found else []),
        "## Results",
        "",
        table(rows, seeds),
        "",
        body.strip(),
        "",
        *([f"Why this may differ from the paper: {why}", ""] if why else []),
    ]
    for path in figure_paths:
        md += [f"![{path.stem}]({path.name})", ""]
    md_path = ctx.out / "summary.md"
    md_path.write_text("\n".join(md))
    written = [md_path, csv_path]
    if found:
        claims.write_claims(ctx.out / "claims.json", found)
        written.append(ctx.out / "claims.json")
    return written + list(figure_paths)

