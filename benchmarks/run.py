"""Run the benchmarks and write BENCHMARKS.md at the top of the repository.

    python benchmarks/run.py            # everything (about half an hour on 2 quiet cores)
    python benchmarks/run.py --quick    # fewer repeats
    python benchmarks/run.py --before-code OLD   # also profile a checkout OLD of older code, in turns

It writes the layer table, batch norm's backward counted in passes over the batch, the training
steps, a per-layer profile of one `paper` step, the cost curves (table and
`benchmarks/cost_curves.png`) and the machine's state while it ran.

minigan and torch CPU are timed in the same process, same thread count, float32. The machines
are shared and noisy: the numbers are medians and the ratios matter more than the milliseconds.
"""
import argparse
import datetime
import json
import os
import pathlib
import subprocess
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from common import THREADS, load_line, machine_line, markdown_table, ratio  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
BEFORE_COMMIT = "7eb438c"  # main before the speed work of #13; `git worktree add OLD 7eb438c`


def _commit_of(code):
    """The short commit of the checkout at `code` (its label in the profile), or the folder's name."""
    out = subprocess.run(["git", "-C", str(code), "rev-parse", "--short", "HEAD"],
                         capture_output=True, text=True)
    return out.stdout.strip() or pathlib.Path(code).name


def _args_text(args, kwargs):
    return "(" + ", ".join([repr(a) for a in args] + [f"{k}={v!r}" for k, v in kwargs.items()]) + ")"


def turns_text():
    """How the two sides take turns, for the header of BENCHMARKS.md."""
    import bench_layers

    return (f"each side's turn after a {bench_layers.SETTLE_S:g} s pause, in which the other side's idle "
            f"threads stop spinning; a layer of a few ms times up to {bench_layers.MAX_CALLS} calls a turn, "
            "and the layer table's rounds go over all its layers in turn, so that each layer's rounds are "
            "spread over the whole run")


def layer_section(torch, repeats):
    import bench_layers

    rows = bench_layers.run(torch, repeats)
    table = []
    kwargs_of = {c[0]: c[3] for c in bench_layers.CASES}
    for label, name, args, shape, of, tf, ob, tb in rows:
        kwargs = kwargs_of[label]
        table.append([label, f"`{name}{_args_text(args, kwargs)}`", "x".join(map(str, shape)),
                      f"{of:.2f}", f"{tf:.2f}", ratio(of, tf), f"{ob:.2f}", f"{tb:.2f}", ratio(ob, tb)])
    worst = max(rows, key=lambda r: max(r[4] / r[5], r[6] / r[7]))
    label, shape, ours_mb, torch_mb = bench_layers.heaviest_memory()
    text = [
        "## Layers (batch 64, the paper's shapes)",
        "",
        markdown_table(["layer", "module", "input", "minigan fwd ms", "torch fwd ms", "ratio",
                        "minigan bwd ms", "torch bwd ms", "ratio"], table),
        "",
        f"Worst ratio: {worst[0]} ({max(worst[4] / worst[5], worst[6] / worst[7]):.2f}x).",
        "",
        f"Peak extra resident memory of one forward + backward of `{label}` on {'x'.join(map(str, shape))}: "
        f"minigan {ours_mb:.0f} MB, torch {torch_mb:.0f} MB (each in a fresh process).",
    ]
    return "\n".join(text)


def bn_section(torch, repeats):
    import bench_bn_passes

    table = [[label, "x".join(map(str, shape)), f"{rows['minigan'][0]:.2f}", f"{rows['torch'][0]:.2f}",
              f"{r:.2f}x", f"{rows['one pass'][0]:.2f}", f"{rows['minigan'][1]:.1f}",
              f"{rows['torch'][1]:.1f}"]
             for label, shape, rows, r in bench_bn_passes.run(torch, repeats)]
    text = [
        "## Batch norm's backward in passes over the batch",
        "",
        "By `benchmarks/bench_bn_passes.py` (`--shape N,C,H,W` for one of them): each backward in turns",
        "with one pass over the batch (dout times a per-channel row into a second batch, in the",
        "backward's blocks on its thread pool), and its time in such passes. torch's kernel makes two",
        "loops over the batch, the sums and then dx, with all its arithmetic on a value in a register;",
        "numpy rounds and stores every operation, so minigan's backward is seven operations on each",
        "block (the centring subtraction, two per-channel sums, four updates of dx), each a pass over",
        "the block in cache. Within 2.0x of torch is at most twice torch's passes. Below about 4 MB",
        "(D's last batch norm) a pass is mostly the thread pool's dispatch, and the counts mean little.",
        "",
        markdown_table(["layer", "input", "minigan bwd ms", "torch bwd ms", "ratio", "one pass ms",
                        "minigan passes", "torch passes"], table),
    ]
    return "\n".join(text)


def train_section(torch, repeats):
    import bench_train
    from bench_layers import SETTLE_S

    rows = bench_train.run(torch, repeats)
    table = [[name, str(batch), f"{ours:.0f}", f"{theirs:.0f}", ratio(ours, theirs)]
             for name, ours, theirs, batch in rows]
    timeout = bench_train.THREAD_TIMEOUT
    print(f"  paper, OPENBLAS_THREAD_TIMEOUT={timeout} (a fresh process)")
    ours, theirs = _paper_step_with_thread_timeout(timeout, repeats)
    paper_batch = next(batch for name, _, _, batch in rows if name == "paper")
    table.append([f"paper, `OPENBLAS_THREAD_TIMEOUT={timeout}` (OpenBLAS's own)", str(paper_batch),
                  f"{ours:.0f}", f"{theirs:.0f}", ratio(ours, theirs)])
    ours_mb, torch_mb = bench_train.step_memory("paper")
    return "\n".join([
        "## One training step (D step then G step, at each preset's batch)",
        "",
        "The paper preset is Appendix A's model (G width 512, D width 64, 60 classes); tiny is the",
        "preset `minigan demo` trains (its models: G of width 96 with the label in every block and its",
        "kinematic output, D of width 8, 10 classes). torch runs the twin",
        "of the same models with the same weights. Both sides take the paper's step: the tiny preset's",
        "extra loss terms (the matching-aware D's pass, mode seeking) are in neither. Each step follows",
        f"a {SETTLE_S:g} s pause, in which the other side's idle threads stop spinning. minigan's `paper`",
        "step, as `minigan train` does for that preset, has OpenBLAS's idle threads sleep after 2^22",
        "cycles instead of spinning for 2^28 on the cores that the element-wise passes after each product",
        "need (README, \"Speed\"; the `tiny` step keeps OpenBLAS's own 2^28, as its training does); the",
        "last row is the `paper` step again in a fresh process started with",
        f"`OPENBLAS_THREAD_TIMEOUT={timeout}`, OpenBLAS's own value, which then wins.",
        "",
        markdown_table(["preset", "batch", "minigan ms", "torch ms", "ratio"], table),
        "",
        f"Peak extra resident memory of one `paper` step: minigan {ours_mb:.0f} MB, torch {torch_mb:.0f} MB "
        "(each in a fresh process after building the models; torch's Adam allocates its moments in that "
        "first step, minigan's at construction).",
    ])


def _json_of(script, args, **env):
    """The JSON that benchmarks/`script` prints last, run with `args` in a fresh process whose
    environment is this one's with `env` added."""
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), *args],
                         env=dict(os.environ, **env), capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _paper_step_with_thread_timeout(timeout, repeats):
    """(minigan ms, torch ms) of a `paper` step in a fresh process with OPENBLAS_THREAD_TIMEOUT set."""
    result = _json_of("bench_train.py", ["paper", "--json", "--repeats", str(repeats)],
                      OPENBLAS_THREAD_TIMEOUT=str(timeout))
    return result["minigan_ms"], result["torch_ms"]


def _profile_in(code):
    """profile_step.py's rows and step time with the minigan found at `code` (a fresh process)."""
    result = _json_of("profile_step.py", ["paper", "--json"], PYTHONPATH=str(code))
    return {r[0]: r for r in result["rows"]}, result["step_ms"]


def profile_section(before_code=None, rounds=2):
    """The per-layer profile of one paper step; with `before_code` (a checkout of older code) the
    same profile of that code beside it, the two versions taking turns in fresh processes."""
    runs = {"now": [], "before": []}
    for _ in range(rounds):
        runs["now"].append(_profile_in(ROOT))
        if before_code:
            runs["before"].append(_profile_in(before_code))

    def median_total(version, name):
        totals = [rows[name][2] + rows[name][3] for rows, _ in runs[version] if name in rows]
        return float(np.median(totals)) if totals else float("nan")

    first = runs["now"][0][0]
    names = sorted(first, key=lambda n: -median_total("now", n))
    header = ["layer", "kind", "fwd ms", "bwd ms", "total ms"]
    header += ["before ms", "now / before"] if before_code else []
    table = []
    for name in names:
        f = float(np.median([rows[name][2] for rows, _ in runs["now"]]))
        b = float(np.median([rows[name][3] for rows, _ in runs["now"]]))
        row = [name, first[name][1], f"{f:.1f}", f"{b:.1f}", f"{f + b:.1f}"]
        if before_code:
            old = median_total("before", name)
            row += [f"{old:.1f}", f"{(f + b) / old:.2f}" if old > 0 else ""]
        table.append(row)
    step_now = float(np.median([step for _, step in runs["now"]]))
    text = [
        "## Where one `paper` step's time goes",
        "",
        "Each layer's forward and backward summed over its calls in one step (D runs three times:",
        "real, fake, and fake again for G's step); medians of three steps after a warm-up, by",
        f"`benchmarks/profile_step.py`, {rounds} fresh processes per version of the code.",
    ]
    if before_code:
        step_before = float(np.median([step for _, step in runs["before"]]))
        text += [
            f"The before columns are older code (`--before-code`, commit {_commit_of(before_code)}),",
            "profiled in turns with the current code, so both see the same machine load. Whole step with the",
            f"timers in: {step_before:.0f} ms before, {step_now:.0f} ms now ({step_now / step_before:.2f}x).",
        ]
    else:
        text += [f"The step took {step_now:.0f} ms with the timers in."]
    return "\n".join(text + ["", markdown_table(header, table)])


BATCH_GROWTH = (": a step's work is linear in the batch, so on a quiet machine the slope is near 1 (a little "
                "below it at small batches, where fixed costs such as the optimisers weigh more); a slope "
                "far from 1 means the machine's load changed while the curve was measured.")
WIDTH_GROWTH = (": only G's convolutions grow with the square of its width, while D (width 64) and G's "
                "3-channel last layer stay fixed, so the slope stays well below 2 and rises towards it only "
                "once G dominates the step; here too a load that changes during the curve bends it.")


def curves_section(torch, repeats):
    import bench_curves

    curves = bench_curves.run(torch, repeats)
    png = ROOT / "benchmarks" / "cost_curves.png"
    bench_curves.plot(curves, png)
    text = ["## Cost curves (one `paper` training step)", "",
            f"![step time against batch size and generator width]({png.relative_to(ROOT).as_posix()})", ""]
    for key, what in (("batch", "batch size (G width 512)"), ("width", "G width (batch 64, D width 64)")):
        table = [[size, f"{ours:.0f}", f"{theirs:.0f}", ratio(ours, theirs)]
                 for size, ours, theirs in curves[key]]
        a_ours, a_theirs = bench_curves.growth(curves[key])
        text += [markdown_table([what, "minigan ms", "torch ms", "ratio"], table), "",
                 f"Step time grows as {key}^{a_ours:.2f} for minigan and {key}^{a_theirs:.2f} for torch "
                 "(least-squares slope on log-log axes)"
                 + (BATCH_GROWTH if key == "batch" else WIDTH_GROWTH), ""]
    return "\n".join(text)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="3 repeats instead of 9")
    parser.add_argument("--out", default=str(ROOT / "BENCHMARKS.md"))
    parser.add_argument("--before-code", metavar="DIR",
                        help="a checkout of older code to profile beside this one "
                             f"(e.g. commit {BEFORE_COMMIT}, main before the speed work)")
    parser.add_argument("--skip", nargs="*", default=[],
                        choices=["layers", "bn", "steps", "profile", "curves"],
                        help="sections to leave out")
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(THREADS)
    repeats = 3 if args.quick else 9
    sections = []
    load_before = load_line()
    if "layers" not in args.skip:
        print("layers:")
        sections.append(layer_section(torch, repeats))
    if "bn" not in args.skip:
        print("batch norm's backward in passes:")
        sections.append(bn_section(torch, repeats))
    if "steps" not in args.skip:
        print("training steps:")
        sections.append(train_section(torch, repeats))
    if "profile" not in args.skip:
        print("profile of one paper step:")
        sections.append(profile_section(args.before_code))
    if "curves" not in args.skip:
        print("cost curves:")
        sections.append(curves_section(torch, max(2, repeats // 3)))
    header = [
        "# Benchmarks",
        "",
        f"Measured {datetime.date.today().isoformat()} by `python benchmarks/run.py"
        f"{' --quick' if args.quick else ''}`; medians of {repeats} rounds, minigan and torch taking turns "
        f"({turns_text()}), float32.",
        "",
        f"Machine: {machine_line(torch)}.",
        "",
        f"Machine state: {load_before} at the start, {load_line()} at the end. On a shared machine",
        "with a load above its core count every time is several times its quiet value and torch's",
        "threads suffer more from waiting for a core than numpy's: compare ratios from quiet runs.",
        "",
    ]
    pathlib.Path(args.out).write_text("\n".join(header + [s for s in sections if s]) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
