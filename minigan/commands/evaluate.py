"""`minigan evaluate`: FID, recognition accuracy, diversity, multimodality and motion quality of a run."""
import json
import math
import pathlib

from minigan.classifier import Classifier, shipped_classifier_path
from minigan.commands import _validate
from minigan.commands._common import CLIError, add_truncation_option, check_truncation
from minigan.data.dataset import PseudoImageDataset
from minigan.data.tssi import Scaler
from minigan.evaluate import evaluate_generator, format_markdown, format_table
from minigan.logs import read_eval_log
from minigan.shipped import shipped_generator_path
from minigan.train import TrainConfig, load_checkpoint, load_generator, load_training_data
from minigan.train.checkpoint import checkpoint_path
from minigan.viz import plot_fid_curves


def add_arguments(parser):
    parser.add_argument("--checkpoint", metavar="RUN", required=True,
                        help="a run folder or its checkpoint.npz")
    parser.add_argument("--classifier", metavar="PATH.npz",
                        help="the feature network (default: the shipped data_samples/classifier.npz)")
    parser.add_argument("--data", metavar="PATH.npz",
                        help="the real dataset (default: the run's own data, "
                             "e.g. the synthetic motions remade in memory)")
    parser.add_argument("--n-per-class", type=int, default=250,
                        help="generated samples per class (default 250, the paper's)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the latent draws and the random pairs (default 0)")
    parser.add_argument("--json", metavar="OUT",
                        help="where to write the results (default RUN/evaluation.json; for the shipped "
                             "generator, ./evaluation.json)")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing --json file")
    parser.add_argument("--plot", action="store_true",
                        help="also plot RUN/eval.jsonl's FID curves to RUN/fid_curves.png")
    parser.add_argument("--markdown", action="store_true",
                        help="print the summary as a Markdown table (for a README)")
    parser.add_argument("--rigid", action="store_true",
                        help="also report the motion metrics of the same samples decoded rigidly (every "
                             "bone at the training data's mean length; post-processing, not in the paper), "
                             "in a separate table and JSON key generated_rigid; the raw ones are unchanged")
    add_truncation_option(parser, "the generated samples")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar while remaking the data")


def _real_dataset(args, ck, progress):
    """--data, or the data the run was trained on: its config's dataset, checked against its scaler."""
    if args.data is not None:
        _validate.input_file(args.data, "--data", "dataset", ": run `minigan prepare` first")
        dataset = PseudoImageDataset.load(args.data)
    else:
        dataset = load_training_data(TrainConfig.from_dict(ck.config), progress=progress)
    if [int(a) for a in dataset.actions] != list(ck.data["actions"]):
        raise CLIError(f"the run was trained on actions {ck.data['actions']}, the data has "
                       f"{[int(a) for a in dataset.actions]}: pass the run's dataset with --data")
    # Up to float32 rounding: a run trained on one BLAS thread is still evaluated on two.
    if not dataset.scaler.matches(Scaler.from_dict(ck.data["scaler"])):
        raise CLIError(f"the data's scaler {dataset.scaler.to_dict()} differs from the run's "
                       f"{ck.data['scaler']} (not the dataset it was trained on): pass it with --data")
    return dataset


def _finite_or_none(obj):
    if isinstance(obj, dict):
        return {k: _finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite_or_none(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _shipped_folder():
    try:
        return shipped_generator_path().parent.resolve()
    except FileNotFoundError:
        return None


def _default_output(run_dir):
    """RUN/evaluation.json, replaced on every evaluation of the run; (path, may replace). The shipped
    generator's folder is the package's data, not a run: its results go to the working directory,
    where an existing file is kept unless --overwrite."""
    if run_dir.resolve() == _shipped_folder():
        return pathlib.Path("evaluation.json"), False
    return run_dir / "evaluation.json", True


def run(args):
    if args.n_per_class < 2:
        raise CLIError(f"--n-per-class must be at least 2 (FID needs a covariance), got {args.n_per_class}")
    truncation = check_truncation(args)
    ck = load_checkpoint(args.checkpoint)
    run_dir = checkpoint_path(args.checkpoint).parent
    out, replace = (pathlib.Path(args.json), False) if args.json else _default_output(run_dir)
    # Everything that can fail is checked before the minutes of sampling and feature extraction.
    # The run's own RUN/evaluation.json is replaced; any other file only with --overwrite.
    _validate.output_file(out, "--json", overwrite=args.overwrite or replace)
    if args.plot:
        if not read_eval_log(run_dir / "eval.jsonl"):
            raise CLIError(f"no {run_dir / 'eval.jsonl'} to plot: train with --evaluate-every N")
        _validate.output_file(run_dir / "fid_curves.png", "--plot", overwrite=True)
    classifier = Classifier.load(args.classifier or shipped_classifier_path())
    dataset = _real_dataset(args, ck, progress=not args.no_progress)
    generator = load_generator(args.checkpoint)  # the averaged G when the run keeps one; needs no D
    results = evaluate_generator(generator, dataset, classifier, n_per_class=args.n_per_class, seed=args.seed,
                                 rigid=args.rigid, truncation=truncation)
    results["checkpoint"] = {"path": str(checkpoint_path(args.checkpoint)), "epoch": ck.epoch,
                             "iteration": ck.iteration}
    print(f"{checkpoint_path(args.checkpoint)}: epoch {ck.epoch}, iteration {ck.iteration}")
    print(format_markdown(results) if args.markdown else format_table(results))
    out.parent.mkdir(parents=True, exist_ok=True)
    # Strict JSON has no NaN: an undefined number (the CV of zero-length bones) is written as null.
    out.write_text(json.dumps(_finite_or_none(results), indent=1, allow_nan=False) + "\n")
    print(f"wrote {out}")
    if args.plot:
        plot_fid_curves(run_dir, run_dir / "fid_curves.png")
        print(f"wrote {run_dir / 'fid_curves.png'}")
    return 0
