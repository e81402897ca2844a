"""The truncation trick, measured: latent codes drawn nearer the centre of N(0, I).

    python results/tiny_preset/truncation.py RUN [RUN ...]   # rewrites truncation.json beside this file

For each RUN (a run folder or checkpoint) and each bound t of `BOUNDS`, the generated side of
`minigan evaluate` (250 samples a class, seed 0, the shipped classifier) with every latent entry
redrawn until |z_i| < t (Brock et al. 2019's truncation trick): `minigan evaluate RUN --truncation t`,
and t = inf is `minigan evaluate` itself. Sampling only: nothing is trained. `summarize.py` writes
the table.
"""
import json
import pathlib
import sys

from minigan import evaluate
from minigan.classifier import Classifier, shipped_classifier_path
from minigan.train import TrainConfig, load_checkpoint, load_generator, load_training_data

HERE = pathlib.Path(__file__).resolve().parent
BOUNDS = (float("inf"), 1.5, 1.0, 0.5)


def measure(run, bounds=BOUNDS, n_per_class=250, data=None):
    """[{"bound", and the generated side's accuracy, worst class, FID, diversity, multimodality}]."""
    config = TrainConfig.from_dict(load_checkpoint(run).config)
    if data is None:
        data = load_training_data(config, progress=False)
    reference = evaluate.RealReference(data, Classifier.load(shipped_classifier_path()))
    G = load_generator(run)
    rows = []
    for bound in bounds:
        g = reference.evaluate(G, n_per_class, truncation=bound)  # as `minigan evaluate --truncation`
        rows.append({"bound": bound, "accuracy": g["accuracy"]["overall"],
                     "worst_class": min(g["accuracy"]["per_class"]), "fid": g["fid"]["average"],
                     "diversity": g["diversity"], "multimodality": g["multimodality"]})
    return {"run": str(run), "seed": config.seed, "rows": rows}


def main(runs):
    if not runs:
        sys.exit(__doc__)
    entries = [measure(run) for run in runs]
    (HERE / "truncation.json").write_text(json.dumps(entries, indent=1) + "\n")
    for entry in entries:
        for row in entry["rows"]:
            print(entry["run"], " ".join(f"{k} {v:.3g}" for k, v in row.items()))
    print(f"wrote {HERE / 'truncation.json'}")


if __name__ == "__main__":
    main(sys.argv[1:])
