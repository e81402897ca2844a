"""Run the benchmarks and write BENCHMARKS.md at the top of the repository.

    python benchmarks/run.py            # layers and training steps (about ten minutes on 2 cores)
    python benchmarks/run.py --quick    # fewer repeats

minigan and torch CPU are timed in the same process, same thread count, float32. The machines
are shared and noisy: the numbers are medians and the ratios matter more than the milliseconds.
"""
import argparse
import datetime
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from common import THREADS, machine_line, markdown_table, ratio  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent


def _args_text(args, kwargs):
    return "(" + ", ".join([repr(a) for a in args] + [f"{k}={v!r}" for k, v in kwargs.items()]) + ")"


def layer_section(torch, repeats):
    import bench_layers

    rows = bench_layers.run(torch, repeats)
    table = []
    kwargs_of = {c[0]: c[3] for c in bench_layers.CASES}
    for label, name, args, shape, of, tf, ob, tb in rows:
        kwargs = kwargs_of[label]
        table.append([label, f"`{name}{_args_text(args, kwargs)}`", "x".join(map(str, shape)), f"{of:.2f}", f"{tf:.2f}", ratio(of, tf),
                      f"{ob:.2f}", f"{tb:.2f}", ratio(ob, tb)])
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


def train_section(torch, repeats):
    import bench_train

    rows = bench_train.run(torch, repeats)
    table = [[name, f"{ours:.0f}", f"{theirs:.0f}", ratio(ours, theirs)] for name, ours, theirs in rows]
    ours_mb, torch_mb = bench_train.step_memory("paper")
    return "\n".join([
        "## One training step (D step then G step, batch 64)",
        "",
        "The paper preset is Appendix A's model (G width 512, D width 64, 60 classes); tiny is the",
        "preset `minigan demo` trains. torch runs the twin of the same models with the same weights.",
        "",
        markdown_table(["preset", "minigan ms", "torch ms", "ratio"], table),
        "",
        f"Peak extra resident memory of one `paper` step: minigan {ours_mb:.0f} MB, torch {torch_mb:.0f} MB "
        "(each in a fresh process after building the models; torch's Adam allocates its moments in that "
        "first step, minigan's at construction).",
    ])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="3 repeats instead of 9")
    parser.add_argument("--out", default=str(ROOT / "BENCHMARKS.md"))
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(THREADS)
    repeats = 3 if args.quick else 9
    sections = []
    print("layers:")
    sections.append(layer_section(torch, repeats))
    print("training steps:")
    sections.append(train_section(torch, repeats))
    header = [
        "# Benchmarks",
        "",
        f"Measured {datetime.date.today().isoformat()} by `python benchmarks/run.py`"
        f"{' --quick' if args.quick else ''}; medians of {repeats} runs, minigan and torch taking turns, float32.",
        "",
        f"Machine: {machine_line(torch)}.",
        "",
    ]
    pathlib.Path(args.out).write_text("\n".join(header + [s for s in sections if s]) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
