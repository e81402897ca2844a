"""results/tiny_preset/README.md, written from the evaluation files of the measured runs.

    python results/tiny_preset/noise_free.py           # rewrites noise_free.json (the data without noise)
    python results/tiny_preset/confusion.py RUN ...    # rewrites confusion.json (which class becomes which)
    python results/tiny_preset/truncation.py RUN ...   # rewrites truncation.json (truncated latent codes)
    python results/tiny_preset/speed_by_class.py RUN ...  # rewrites speed_by_class.json (slow classes)
    python results/tiny_preset/joint_tremble.py RUN ...   # rewrites joint_tremble.json (fastest joints)
    python results/tiny_preset/joint_tremble.py --out joint_tremble_cap.json RUN ...   # the capped runs
    python results/tiny_preset/summarize.py            # rewrites README.md and truncation.png here

Each `evaluations/FOLDER/SETTING_sSEED.json` is the `evaluation.json` that
`minigan evaluate --checkpoint RUN` wrote for `minigan demo --seed SEED OPTIONS --out RUN`
(OPTIONS: the SETTING's entry in a `GROUP.json`, relative to today's `tiny` preset; setting names
are unique over all groups, and a group that repeats another's setting for comparison lists it
with null options).
"""
import json
import pathlib

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
COLUMNS = ("accuracy", "worst class", "FID (class avg)", "diversity", "multimodality", "bone std (cm)",
           "joint speed (m/s)")


def metrics(result):
    g = result["generated"]
    return (g["accuracy"]["overall"], min(g["accuracy"]["per_class"]), g["fid"]["average"], g["diversity"],
            g["multimodality"], g["motion"]["bone_std_cm"], g["motion"]["mean_mps"])


def targets(real):
    """The issue's targets for the tiny preset, from the real data's values."""
    return (f">= 0.9 | - | - | {0.9 * real['diversity']:.1f}-{1.1 * real['diversity']:.1f} | "
            f">= {0.7 * real['multimodality']:.2f} | <= {2 * real['motion']['bone_std_cm']:.2f} | "
            f"{0.75 * real['motion']['mean_mps']:.3f}-{1.25 * real['motion']['mean_mps']:.3f}")


def table(settings, runs):
    lines = ["| setting | seed | " + " | ".join(COLUMNS) + " |", "|---|---|" + "---|" * len(COLUMNS)]
    real = None
    for name, options in settings.items():
        rows = []
        for path in sorted(runs.get(name, []), key=lambda p: int(p.stem.rsplit("_s", 1)[1])):
            result = json.loads(path.read_text())
            real = real or result["real"]
            rows.append(metrics(result))
            seed = path.stem.rsplit("_s", 1)[1]
            lines.append(f"| `{options or '(the preset)'}` | {seed} | "
                         + " | ".join(f"{v:.3g}" for v in rows[-1]) + " |")
        if len(rows) > 1:
            mean = np.mean(rows, axis=0)
            cells = " | ".join(f"**{v:.3g}**" for v in mean)
            lines.append(f"| `{options or '(the preset)'}` | mean | {cells} |")
    if real is not None:
        r = (real["accuracy"]["overall"], min(real["accuracy"]["per_class"]), real["fid"]["average"],
             real["diversity"], real["multimodality"], real["motion"]["bone_std_cm"],
             real["motion"]["mean_mps"])
        lines.append("| real (test vs train) | | " + " | ".join(f"{v:.3g}" for v in r) + " |")
        clean = json.loads((HERE / "noise_free.json").read_text())["noise removed"]
        lines.append("| real, Kinect noise removed (`noise_free.py`) | | | | | | | "
                     f"{clean['bone_std_cm']:.3g} | {clean['mean_mps']:.3g} |")
        lines.append("| target | | " + targets(real) + " |")
    return "\n".join(lines)


GROUPS = ("final", "cap", "halved", "next", "r1", "upsample", "jointnoise", "width", "channels", "avx2",
          "kinematic", "round2", "outnoise", "before", "mismatch", "combinations", "seeking", "balance",
          "settings", "levers", "screening")


def tables():
    """{group: its markdown table}. A group's SETTINGs may be measured in another group's folder
    (the preset's runs, say, compared with an option's), so every folder is searched."""
    runs = {}
    for path in (HERE / "evaluations").glob("*/*.json"):
        runs.setdefault(path.stem.rsplit("_s", 1)[0], []).append(path)
    settings = {group: json.loads((HERE / f"{group}.json").read_text()) for group in GROUPS}
    # A setting repeated from another group for comparison is listed with null options there.
    options = {name: o for group in settings.values() for name, o in group.items() if o is not None}
    out = {group: table({name: options[name] for name in s}, runs) for group, s in settings.items()}
    out["confusion"] = confusion_tables()
    out["truncation"] = truncation_table()
    out["speed_by_class"] = speed_tables(json.loads((HERE / "speed_by_class.json").read_text()))
    out["joint_tremble"] = tremble_table(json.loads((HERE / "joint_tremble.json").read_text()))
    out["cap_tremble"] = tremble_table(json.loads((HERE / "joint_tremble_cap.json").read_text()))
    return out


def confusion_table(entry):
    """One run's matrix of `confusion.json` as a markdown table: rows generated as, columns recognised
    as; the largest entry of each row in bold."""
    short = [name.split(" (")[0] for name in entry["classes"]]
    lines = ["| generated as \\ recognised as | " + " | ".join(short) + " |",
             "|---|" + "---|" * len(short)]
    for name, row in zip(short, entry["counts"]):
        lines.append(f"| {name} | " + " | ".join(f"**{v}**" if v == max(row) else str(v) for v in row) + " |")
    return "\n".join(lines)


def confusion_tables():
    """Every run of `confusion.json` (written by `confusion.py`), each table under its RUN."""
    entries = json.loads((HERE / "confusion.json").read_text())
    return "\n\n".join(f"`{e['run']}` (seed {e['seed']}):\n\n{confusion_table(e)}" for e in entries)


def truncation_table():
    """`truncation.json` (written by `truncation.py`): a row per bound over the runs, every seed's
    accuracy shown, then a row per run and bound."""
    entries = json.loads((HERE / "truncation.json").read_text())
    bounds = [r["bound"] for r in entries[0]["rows"]]
    seeds = ", ".join(str(e["seed"]) for e in entries)

    def name(bound):
        return "none" if bound == float("inf") else f"{bound:g}"

    lines = [f"| bound t | accuracy, seeds {seeds} | mean ± std | seeds >= 0.9 | worst class, mean "
             "| FID, mean | diversity | multimodality |", "|---|---|---|---|---|---|---|---|"]
    for i, bound in enumerate(bounds):
        rows = [e["rows"][i] for e in entries]
        assert all(r["bound"] == bound for r in rows), "every run is measured at the same bounds"
        acc = np.array([r["accuracy"] for r in rows])
        div, mm = [r["diversity"] for r in rows], [r["multimodality"] for r in rows]
        lines.append(f"| {name(bound)} | {', '.join(f'{a:.3f}' for a in acc)} | {acc.mean():.3f} ± "
                     f"{acc.std(ddof=1):.3f} | {int((acc >= 0.9).sum())} of {len(acc)} "
                     f"| {np.mean([r['worst_class'] for r in rows]):.3g} "
                     f"| {np.mean([r['fid'] for r in rows]):.3g} | {min(div):.3g}-{max(div):.3g} "
                     f"| {min(mm):.3g}-{max(mm):.3g} |")
    keys = ("accuracy", "worst_class", "fid", "diversity", "multimodality")
    lines += ["", "| run | seed | bound t | " + " | ".join(COLUMNS[:5]) + " |", "|---|---|---|" + "---|" * 5]
    for e in entries:
        for r in e["rows"]:
            cells = " | ".join(f"{r[k]:.3g}" for k in keys)
            lines.append(f"| `{e['run']}` | {e['seed']} | {name(r['bound'])} | {cells} |")
    return "\n".join(lines)


def _run_label(run):
    """'seed 0, bilinear-h, noise from 1200, ms 0.05': a run of speed_by_class.json by its seed, G's
    upsampling, its joint noise and its mode-seeking weight (each shown when the run records it)."""
    label = f"seed {run['seed']}, {run.get('upsample', 'bilinear')}"
    if run["g_noise"]:
        label += ", noise" + (f" from {run['g_noise_from']}" if run.get("g_noise_from") else "")
    if "g_mode_seeking" in run:
        label += f", ms {run['g_mode_seeking']:g}"
    return label



def tremble_table(result):
    """`joint_tremble.json` (or another file `joint_tremble.py --out` wrote) as a markdown table: a row
    per run, its fastest joint against the real data's speed of that joint, and how many joints move
    at more than twice the real speed; then a row per setting (mode-seeking weight, noise cap) over
    its runs. Runs recorded before the cap existed had none (0)."""
    real = np.array(result["real"])  # (25,)
    lines = ["| run | seed | mode seeking | noise cap | fastest joint (over the real) | its speed (m/s) "
             "| real's (m/s) | ratio | joints above 2x |", "|---|---|---|---|---|---|---|---|---|"]
    by_setting = {}
    for run in result["runs"]:
        ratio = np.array(run["joint"]) / real  # (25,)
        j = int(np.argmax(ratio))
        cap = run.get("g_noise_cap", 0.0)
        by_setting.setdefault((run["g_mode_seeking"], cap), []).append(ratio)
        lines.append(f"| `{run['run']}` | {run['seed']} | {run['g_mode_seeking']:g} | {cap:g} "
                     f"| {result['joints'][j]} | {run['joint'][j]:.3g} | {real[j]:.3g} | {ratio[j]:.2f} "
                     f"| {int((ratio > 2).sum())} |")
    for (weight, cap), ratios in by_setting.items():
        worst = np.max(ratios, axis=1)  # (runs,)
        lines.append(f"| **mode seeking {weight:g}, cap {cap:g}, {len(ratios)} runs** | | | | median of the "
                     f"worst ratios | | | **{np.median(worst):.2f}** "
                     f"| **{int((worst > 2).sum())} runs with one** |")
    return "\n".join(lines)


def speed_tables(result):
    """`speed_by_class.json` (written by `speed_by_class.py`) as two markdown tables of mean joint
    speed (m/s): a row per class, then a row per joint group (the mean of the classes' values);
    columns the real data with and without its Kinect noise and each run, a generated value also
    as a fraction of the noise-free one."""
    runs = result["runs"]
    head = "| {} | real | real, noise removed | " + " | ".join(_run_label(r) for r in runs) + " |"
    rule = "|---|---|---|" + "---|" * len(runs)

    def row(name, real, clean, generated):
        cells = " | ".join(f"{g:.3f} ({g / clean:.2f})" for g in generated)
        return f"| {name} | {real:.3f} | {clean:.3f} | {cells} |"

    real, clean = result["real"], result["real, noise removed"]
    lines = [head.format("class"), rule]
    for c, name in enumerate(result["classes"]):
        lines.append(row(name, real["class"][c], clean["class"][c], [r["class"][c] for r in runs]))
    lines.append(row("**mean of the classes**", np.mean(real["class"]), np.mean(clean["class"]),
                     [np.mean(r["class"]) for r in runs]))
    lines += ["", head.format("joints (mean of the classes)"), rule]
    for group in real["group"]:
        lines.append(row(group, np.mean(real["group"][group]), np.mean(clean["group"][group]),
                         [np.mean(r["group"][group]) for r in runs]))
    return "\n".join(lines)


def plot_truncation(path):
    """Accuracy and multimodality against the truncation bound, a line per seed, the targets dashed."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    entries = json.loads((HERE / "truncation.json").read_text())
    names = ["none" if r["bound"] == float("inf") else f"{r['bound']:g}" for r in entries[0]["rows"]]
    real = _real_side()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), constrained_layout=True)
    for ax, key, target, title in ((axes[0], "accuracy", 0.9, "recognition accuracy"),
                                   (axes[1], "multimodality", 0.7 * real["multimodality"], "multimodality")):
        values = np.array([[r[key] for r in e["rows"]] for e in entries])  # (runs, bounds)
        for e, v in zip(entries, values):
            ax.plot(names, v, color="0.6", lw=1, marker=".")
            if key == "accuracy":  # the seeds' multimodalities end too close together to label
                ax.annotate(f"s{e['seed']}", (len(names) - 1, v[-1]), xytext=(4, 0),
                            textcoords="offset points", fontsize=7, color="0.4", va="center")
        ax.plot(names, values.mean(axis=0), color="C0", lw=2.5, marker="o", label="mean of the seeds")
        ax.axhline(target, color="C3", ls="--", lw=1, label=f"target ({target:.3g})")
        ax.set(title=title, xlabel="truncation bound t (codes redrawn until |z_i| < t)")
        ax.legend(fontsize=8, loc="best")
    fig.suptitle("tiny preset, seeds " + ", ".join(str(e["seed"]) for e in entries)
                 + ": sampling with truncated codes", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _real_side():
    """The real data's column of any evaluation of the final group (the same for every run)."""
    path = sorted((HERE / "evaluations" / "final").glob("*.json"))[0]
    return json.loads(path.read_text())["real"]


def main():
    t = tables()
    text = (HERE / "intro.md").read_text().format(**t)
    (HERE / "README.md").write_text(text)
    print(f"wrote {HERE / 'README.md'}")
    print(f"wrote {plot_truncation(HERE / 'truncation.png')}")


if __name__ == "__main__":
    main()
