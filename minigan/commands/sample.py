"""`minigan sample`: generate motions of one action from a trained run and save them."""
import pathlib

import numpy as np

from minigan import sampling, viz
from minigan.commands import _validate
from minigan.commands._common import CLIError, add_truncation_option, check_truncation
from minigan.train import load_generator
from minigan.train.checkpoint import checkpoint_path


def add_arguments(parser):
    parser.add_argument("--checkpoint", required=True, metavar="RUN",
                        help="a run folder (or its checkpoint.npz)")
    parser.add_argument("--action", required=True, type=int,
                        help="NTU action number, e.g. 23 for hand waving")
    parser.add_argument("--n", type=int, default=8, help="number of sequences (default: 8)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the latent draws (default: 0)")
    parser.add_argument("--out", metavar="DIR",
                        help="output folder (default: RUN/generated/A<action>_seed<seed>)")
    parser.add_argument("--fps", type=int, default=15, help="frame rate of the GIF (default: 15)")
    parser.add_argument("--no-gif", action="store_true", help="skip the animated GIF (the slowest part)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace sample files of the same action that --out already holds")
    parser.add_argument("--rigid", action="store_true",
                        help="write rigidly decoded sequences: every bone set to the training data's mean "
                             "length along its generated direction (post-processing, not in the paper); "
                             "the .npy, pose strips and GIF all show these")
    add_truncation_option(parser, "the sequences")


def sample_paths(out, action, gif=True):
    """The files `write_samples` writes for NTU action number `action` into folder `out`."""
    out, stem = pathlib.Path(out), f"A{int(action):03d}"
    paths = {"sequences": out / f"{stem}_sequences.npy", "strips": out / f"{stem}_poses.png"}
    if gif:
        paths["gif"] = out / f"{stem}_sample0.gif"
    return paths


def write_samples(generator, codec, label, n, seed, out, fps=15, gif=True, rigid=False, truncation=None):
    """Sample `n` sequences of class `label`, write .npy, pose strips and a GIF. Returns the paths.

    With `rigid`, every file holds the rigidly decoded sequences (`Codec.decode(images, rigid=True)`);
    with `truncation` t, the codes are redrawn until |z_i| < t (`minigan.sampling`).
    """
    paths = sample_paths(out, codec.actions[label], gif)
    pathlib.Path(out).mkdir(parents=True, exist_ok=True)
    seqs = sampling.sample(generator, np.full(n, label, dtype=np.int64),
                           seed=seed, codec=codec, rigid=rigid, truncation=truncation)  # (n, 100, 25, 3)
    stem = f"A{int(codec.actions[label]):03d}"
    np.save(paths["sequences"], seqs)
    name = codec.class_names[label]
    viz.plot_pose_strips(seqs, [f"{stem} {name}, sample {i}" for i in range(n)], path=paths["strips"])
    if gif:
        viz.save_pose_gif(seqs[0], paths["gif"], fps=fps, title=f"{stem} {name}")
    return paths


def run(args):
    if args.n < 1:
        raise CLIError(f"--n must be at least 1, got {args.n}")
    if args.fps < 1:
        raise CLIError(f"--fps must be at least 1, got {args.fps}")
    truncation = check_truncation(args)
    # FileNotFoundError / ValueError: one line from the CLI. With --rigid, an older checkpoint gets its
    # bone lengths from its own training data.
    generator = load_generator(args.checkpoint, for_rigid=args.rigid)
    codec = generator.codec
    label = codec.class_of_action(args.action)  # a ValueError listing the trained actions
    run_dir = checkpoint_path(args.checkpoint).parent
    out = (pathlib.Path(args.out) if args.out
           else run_dir / "generated" / f"A{args.action:03d}_seed{args.seed}")
    _validate.writable_dir(out, "--out")
    for path in sample_paths(out, args.action, gif=not args.no_gif).values():  # before any work
        _validate.output_file(path, "--out", overwrite=args.overwrite)
    paths = write_samples(generator, codec, label, args.n, args.seed, out, fps=args.fps, gif=not args.no_gif,
                          rigid=args.rigid, truncation=truncation)
    kind = (", decoded rigidly (every bone at the training data's mean length; post-processing)"
            if args.rigid else "")
    if truncation is not None:
        kind += f", from codes truncated at |z_i| < {truncation:g}"
    print(f"{args.n} sequences of A{args.action:03d} ({codec.class_names[label]}),"
          f" shape ({args.n}, 100, 25, 3){kind}:")
    for kind, path in paths.items():
        print(f"  {kind:<10s} {path}")
    return 0
