"""`minigan train`: train the conditional DC-GAN from a preset, or continue a run with --resume."""
import argparse
import pathlib
import sys

import numpy as np

from minigan.classifier import Classifier, shipped_classifier_path
from minigan.commands import _validate
from minigan.commands._common import CLIError, check_positive
from minigan.evaluate import evaluator
from minigan.train import (
    TrainConfig,
    TrainingDiverged,
    build_models,
    get_preset,
    load_checkpoint,
    load_training_data,
    train,
)
from minigan.train.checkpoint import checkpoint_path
from minigan.train.resume import contradictions

__all__ = ["add_training_options", "config_from_args", "check_positive", "make_evaluator", "run_training",
           "checkpoint_bytes", "check_space", "config_for_resume"]


def add_training_options(parser):
    """The hyper-parameters every training command accepts; unset ones keep the preset's value."""
    g = parser.add_argument_group("hyper-parameters (default: the preset's)")
    g.add_argument("--epochs", type=int, help="number of epochs (on --resume: the new total)")
    g.add_argument("--batch-size", type=int, help="samples per step")
    g.add_argument("--lr", type=float, help="Adam learning rate of both networks")
    g.add_argument("--beta1", type=float, help="Adam beta1 (DC-GAN: 0.5)")
    g.add_argument("--seed", type=int, help="seed of the run's generator: weights, shuffling and z")
    g.add_argument("--width", type=int, help="generator width (paper: 512)")
    g.add_argument("--d-width", type=int, help="discriminator width (paper: 64)")
    g.add_argument("--dim-z", type=int, help="latent dimension (paper: 100)")
    g.add_argument("--generator", choices=["upsample", "convtranspose"],
                   help="upsample + conv (paper) or the DC-GAN baseline")
    g.add_argument("--upsample", choices=["bilinear", "nearest", "bilinear-h"],
                   help="upsampling mode of the generator (paper: bilinear; bilinear-h, not in the paper: "
                        "bilinear along time, nearest across the joint columns; tiny: bilinear-h)")
    g.add_argument("--d-projection", action=argparse.BooleanOptionalAction, default=None,
                   help="add the class projection term to D (not in the paper; tiny: on)")
    g.add_argument("--ema", type=float, metavar="DECAY",
                   help="sample from an average of G's weights with this decay per step "
                        "(0: off, the paper; tiny: 0.99)")
    g.add_argument("--g-labels", action=argparse.BooleanOptionalAction, default=None,
                   help="the label planes in every generator block (the paper's further work, "
                        "not its model; tiny: on, paper: off)")
    g.add_argument("--d-mbstd", type=int, metavar="GROUP",
                   help="give D a minibatch standard-deviation channel over groups of GROUP samples "
                        "(not in the paper; 0: off)")
    g.add_argument("--bone-weight", type=float, metavar="W",
                   help="add W x the bone-stretch penalty (cm^2) to G's loss (not in the paper; 0: off)")
    g.add_argument("--d-mismatch", type=float, metavar="W",
                   help="D also learns to call real images with wrong labels fake, weight W "
                        "(a matching-aware D; not in the paper; 0: off, the paper; tiny: 1)")
    g.add_argument("--g-mode-seeking", type=float, metavar="W",
                   help="ask G for each label twice and add W x the mode-seeking term (MSGAN) to its "
                        "loss (not in the paper; 0: off, the paper; tiny: 0.05)")
    g.add_argument("--d-r1", type=float, metavar="GAMMA",
                   help="add the R1 penalty (GAMMA / 2 x the squared gradient of D's logit at the real "
                        "images, Mescheder et al. 2018) to D's loss (not in the paper; 0: off, the paper; "
                        "tiny: 0.02)")
    g.add_argument("--d-r1-every", type=int, metavar="K",
                   help="take the R1 penalty every K steps with K x GAMMA (lazy, as StyleGAN2; default 16)")
    g.add_argument("--g-kinematic", choices=["off", "own", "data"],
                   help="G's output re-made along the kinematic tree with bones that keep their length: "
                        "each sequence's own mean length or the training data's (not in the paper; "
                        "paper: off; tiny: data)")
    g.add_argument("--g-noise", action=argparse.BooleanOptionalAction, default=None,
                   help="add sensor-like noise to G's joints, one learned scale per joint and axis from "
                        "zero (StyleGAN's noise inputs; not in the paper; paper: off; tiny: on, from step "
                        "1200, bounded at 2x the data's tremble; --no-g-noise turns it, its hold-off and "
                        "its bound off)")
    g.add_argument("--g-noise-from", type=int, metavar="STEP",
                   help="with --g-noise: G's joint noise drawn from step STEP on, held at zero before it "
                        "(0: from the start, the default outside tiny; tiny: 1200)")
    g.add_argument("--g-noise-cap", type=float, metavar="K",
                   help="with --g-noise: bound each joint's noise scale at K x the data's own row-to-row "
                        "tremble of that joint and axis, smoothly (b tanh(s / b), b = K x tremble; not in "
                        "the paper; 0: no bound, the default outside tiny; tiny: 2)")
    g.add_argument("--g-channels", type=_channel_list, metavar="C0,C1,C2,C3",
                   help="the input channels of G's four blocks instead of width, width/2, width/4, "
                        "width/8 (not in the paper; e.g. 160,80,16,8: wide where the maps are small); "
                        "C0 is the width")
    g.add_argument("--n-per-class", type=int, help="synthetic samples per action when no --data is given")
    g.add_argument("--evaluate-every", type=int, help="run the evaluation every N epochs (0: never)")
    parser.add_argument("--classifier", metavar="PATH.npz",
                        help="feature network for --evaluate-every "
                             "(default: the shipped data_samples/classifier.npz)")
    parser.add_argument("--eval-per-class", type=int, default=250, metavar="N",
                        help="generated samples per class in each evaluation (default: 250, as in the paper)")
    g.add_argument("--sample-every", type=int,
                   help="write a sample grid every N epochs "
                        "(0: none; the last epoch always gets one otherwise)")
    g.add_argument("--keep-every", type=int, metavar="N",
                   help="also keep the checkpoint of every N-th epoch in RUN/snapshots/ (0: none, default)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def _channel_list(text):
    """'160,80,16,8' -> (160, 80, 16, 8), for --g-channels."""
    try:
        channels = tuple(int(part) for part in text.split(","))
    except ValueError:
        channels = ()
    if len(channels) != 4 or min(channels) < 1:
        raise argparse.ArgumentTypeError(f"expected four positive integers such as 160,80,16,8, got {text!r}")
    return channels


def config_from_args(args, preset):
    return get_preset(
        preset, epochs=args.epochs, batch_size=args.batch_size, lr=args.lr, beta1=args.beta1, seed=args.seed,
        width=args.width, d_width=args.d_width, dim_z=args.dim_z, generator=args.generator,
        upsample=args.upsample, n_per_class=args.n_per_class, evaluate_every=args.evaluate_every,
        sample_every=args.sample_every, d_projection=args.d_projection, ema=args.ema, g_labels=args.g_labels,
        d_mbstd=args.d_mbstd, bone_weight=args.bone_weight, d_mismatch=args.d_mismatch,
        g_mode_seeking=args.g_mode_seeking, g_kinematic=args.g_kinematic, keep_every=args.keep_every,
        g_channels=args.g_channels, d_r1=args.d_r1, d_r1_every=args.d_r1_every, g_noise=args.g_noise,
        g_noise_from=args.g_noise_from, g_noise_cap=args.g_noise_cap,
    )


def make_evaluator(config, dataset, classifier=None, n_per_class=250):
    """The evaluation hook of a run (None when `config.evaluate_every` is 0): FID, accuracy, ... on
    the features of `classifier` (a path; default: the shipped one), checked against the dataset."""
    if not config.evaluate_every:
        return None
    model = Classifier.load(classifier or shipped_classifier_path())
    model.check_dataset(dataset)  # a ValueError (one line) before any training time is spent
    return evaluator(dataset, model, n_per_class=n_per_class, seed=config.seed)


def run_training(config, out, resume=False, progress=True, classifier=None, eval_per_class=250):
    """Prepare or load the data, train, print where everything went. Returns the exit status."""
    dataset = load_training_data(config, progress=progress)
    evaluate = make_evaluator(config, dataset, classifier, eval_per_class)
    try:
        result = train(config, dataset, out, resume=resume, evaluator=evaluate, progress=progress)
    except TrainingDiverged as exc:
        print(f"minigan train: stopped: {exc}", file=sys.stderr)
        return 1
    out = pathlib.Path(out)
    if result.interrupted:
        print(f"interrupted at epoch {result.epoch + 1}, iteration {result.iteration};"
              f" saved {result.checkpoint}")
        print(f"continue with: minigan train --resume {out}")
        return 130
    print(f"trained {result.epoch} epoch{'s' if result.epoch != 1 else ''}"
          f" ({result.iteration} steps) in {result.seconds:.0f} s")
    print(f"checkpoint:  {result.checkpoint}")
    print(f"loss log:    {out / 'losses.csv'}")
    print(f"curves:      {out / 'loss_curves.png'}")
    if config.sample_every:  # 0: no grid was written
        print(f"samples:     {out / 'samples'}/epoch_{result.epoch:03d}.png")
    if evaluate is not None:
        print(f"evaluations: {out / 'eval.jsonl'}, curves in {out / 'fid_curves.png'}")
    return 0


# Options that, given with --resume, are applied and recorded; any other must agree with the run.
RESUME_CHANGES = ("epochs", "sample_every", "evaluate_every", "keep_every")
OPTIONS = ("batch_size", "lr", "beta1", "seed", "width", "d_width", "dim_z", "generator", "upsample",
           "n_per_class", "d_projection", "ema", "g_labels", "d_mbstd", "bone_weight", "d_mismatch",
           "g_mode_seeking", "g_kinematic", "g_channels", "d_r1", "d_r1_every", "g_noise", "g_noise_from",
           "g_noise_cap", "epochs", "sample_every", "evaluate_every", "keep_every")


def checkpoint_bytes(config, num_classes):
    """About the size of a checkpoint of `config`: weights and Adam's two moments of G and D, and the
    averaged G. A model is built to count them (a second or less, even for the paper's)."""
    G, D = build_models(config, num_classes, np.random.default_rng(0))
    n_g = sum(p.data.size for p in G.parameters())
    n_d = sum(p.data.size for p in D.parameters())
    return np.dtype(config.dtype).itemsize * (3 * (n_g + n_d) + (n_g if config.ema else 0))


def check_space(config, out, num_classes=10):
    """Room for a checkpoint (written beside the previous one) and the logs, before any training."""
    _validate.enough_space(out, checkpoint_bytes(config, num_classes) + 10_000_000, "--out")


def config_for_resume(args, ck):
    """The checkpoint's config with the changes --resume allows; options that contradict it are an
    error listing them all, an option equal to the run's own value is accepted."""
    saved = TrainConfig.from_dict(ck.config)
    given = {n: getattr(args, n) for n in OPTIONS if n not in RESUME_CHANGES and getattr(args, n) is not None}
    if args.preset is not None:
        given["preset"] = args.preset
    bad = contradictions(ck.config, given)
    if bad:
        listed = ", ".join(f"--{n.replace('_', '-')} {v} (the run's: {old})" for n, v, old in bad)
        raise CLIError(f"a resumed run keeps its settings; these contradict the checkpoint: {listed}. "
                       "Only --epochs, --data, --sample-every, --evaluate-every and --keep-every may change "
                       "on --resume")
    changes = {n: getattr(args, n) for n in RESUME_CHANGES}
    if args.data:
        _validate.input_file(args.data, "--data", "dataset", ": run `minigan prepare` first")
        changes["data"] = str(pathlib.Path(args.data).resolve())
    config = saved.replace(**changes)
    if config.epochs <= ck.epoch:
        said = f"--epochs {args.epochs} is not above" if args.epochs is not None else "the run's epochs reach"
        raise CLIError(f"{said} the {ck.epoch} epochs {args.resume} has already trained: "
                       f"give the new total with --epochs N, N > {ck.epoch}")
    return config


def add_arguments(parser):
    parser.add_argument("--preset", choices=["tiny", "paper"], default=None,
                        help="starting hyper-parameters (default: paper; tiny: minutes on 2 CPU cores)")
    parser.add_argument("--data", metavar="PATH.npz",
                        help="a dataset from `minigan prepare` "
                             "(default: the embedded synthetic motions, made in memory)")
    parser.add_argument("--out", metavar="RUN", help="run folder (default: runs/PRESET)")
    parser.add_argument("--resume", metavar="RUN", help="continue the run in this folder from its checkpoint")
    add_training_options(parser)


def run(args):
    check_positive(args, ["epochs", "batch_size", "lr", "width", "d_width", "dim_z", "n_per_class",
                          "eval_per_class"])
    progress = not args.no_progress
    if args.resume:
        if args.out:
            raise CLIError(f"--out is not used with --resume: the run stays in {args.resume}")
        ck = load_checkpoint(args.resume)  # FileNotFoundError / ValueError: one line from the CLI
        config = config_for_resume(args, ck)
        _validate.writable_dir(checkpoint_path(args.resume).parent, "--resume")
        check_space(config, checkpoint_path(args.resume).parent, len(ck.data["actions"]))
        return run_training(config, checkpoint_path(args.resume).parent, resume=True, progress=progress,
                            classifier=args.classifier, eval_per_class=args.eval_per_class)
    config = config_from_args(args, args.preset or "paper")
    if args.data:
        _validate.input_file(args.data, "--data", "dataset", ": run `minigan prepare` first")
        config = config.replace(data=str(pathlib.Path(args.data).resolve()))
    out = pathlib.Path(args.out or f"runs/{config.preset}")
    if checkpoint_path(out).exists():
        raise CLIError(f"{out} already holds a run: continue it with --resume {out}, or choose another --out")
    _validate.new_run_folder(out)  # before the data is made and the first epoch trained
    check_space(config, out)
    return run_training(config, out, progress=progress, classifier=args.classifier,
                        eval_per_class=args.eval_per_class)
