"""The shared machinery of `minigan study`: sizes, settings, resumable runs, one folder per study.

A study is a list of settings (a learning rate, a generator, ...) times a number of seeds. Every
(setting, seed) pair is one run in `OUT/runs/<setting>/seed_<k>/`: a training run folder of
`minigan train` (checkpoint, losses.csv, eval.jsonl) plus `run.json`, written last, which records
the run's full configuration and its results. A run with a `run.json` is finished and skipped the
next time; an unfinished one (interrupted) starts afresh, which costs at most one run.
`OUT/study.json` records what the folder is for
(the study, its sizes, settings, base configuration, data and classifier): a folder made with
other settings is refused, so results of two configurations never mix. The number of seeds is not
part of it: asking for more seeds adds runs.

Budgets are training steps (one D update and one G update), not epochs, because an epoch means
~25 steps on the embedded synthetic data (1600 training samples at batch 64) and ~890 on NTU RGB+D
(56,880 samples): the paper's 200 epochs are ~178,000 steps, 150-200x what a study here can afford
(~1000 steps, about 40 synthetic epochs or one NTU epoch). A budget is exact (the last epoch may
stop part-way), and the steps and samples actually trained are reported.
"""

import dataclasses
import hashlib
import json
import pathlib
import shutil
import time

import numpy as np

from minigan.classifier import Classifier, shipped_classifier_path
from minigan.commands._common import CLIError
from minigan.data.dataset import PseudoImageDataset
from minigan.data.prepare import prepare_synthetic
from minigan.studies.measure import Measure
from minigan.studies.summary import threads_text, write_summary
from minigan.studies.training import train_steps
from minigan.train import TrainConfig, get_preset

# Measured on the 2-core build machine while it was quiet (tiny preset, float32, December 2026): one
# training step at batch 64 costs ~0.19 s (transposed-conv generator ~0.12 s), batch 16 ~0.05 s and
# batch 128 ~0.40 s, i.e. ~3 ms per sample seen whatever the batch. An evaluation (1000 generated
# samples, the averaged generator's BatchNorm statistics re-measured, features, FID per class) is
# budgeted at ~2 s. `estimate_minutes` uses these; a study's full run has not been timed end to end.
SECONDS_PER_SAMPLE = 0.003
SECONDS_PER_EVALUATION = 2.0


@dataclasses.dataclass(frozen=True)
class Sizes:
    """How big a study is: steps per run (at the base batch size), seeds, data and evaluation sizes."""

    steps: int
    seeds: int = 3
    n_per_class: int = 200  # synthetic samples per action (ignored with --data)
    eval_per_class: int = 100  # generated samples per class in each evaluation
    evaluations: int = 8  # evaluations over a run, besides the one before training


# The miniature model of every study: the tiny preset's model as it was (G 64 -> 3, D 8 -> 64, dim_z
# 32, batch 64, lr 5e-4, projection discriminator and averaged G on), with no sample grids written. The
# studies were measured before the matching-aware D, the labels in G's blocks, the mode-seeking term,
# the kinematic output, batch 32, width 96, the R1 penalty, bilinear-h and the joint noise joined the
# preset: their model keeps the earlier setting, so that results/<study>/ stays what this code reruns.
# (Their budgets are steps: epochs do not count.)
FULL_BASE = get_preset("tiny", sample_every=0, g_labels=False, d_mismatch=0.0, g_mode_seeking=0.0,
                       g_kinematic="off", batch_size=64, width=64, epochs=40, d_r1=0.0, upsample="bilinear",
                       g_noise=False)
# Quick mode: seconds, not a measurement. A model this small learns little; the averaged generator is
# off because re-measuring its BatchNorm statistics at each evaluation would cost most of the time.
QUICK_BASE = FULL_BASE.replace(width=8, d_width=4, dim_z=8, batch_size=8, ema=0.0)
QUICK_SIZES = Sizes(steps=20, seeds=1, n_per_class=10, eval_per_class=4, evaluations=2)


@dataclasses.dataclass(frozen=True)
class Setting:
    """One arm of a study: `name` its folder, `label` its name in tables, `overrides` its config changes."""

    name: str
    label: str
    overrides: dict = dataclasses.field(default_factory=dict)
    value: object = None  # the swept value, for plots against it


class Study:
    """A study: settings x seeds of runs, then a summary. Subclasses set the class attributes and
    may override `settings`, `run` and `summarize`."""

    name = ""
    title = ""
    figure = ""  # the paper's figure(s)
    claim = ""  # what the paper finds
    full = Sizes(steps=1000)
    values = ()  # the default swept values (full mode)
    quick_values = ()  # the same in quick mode (they must fit the quick data)

    def n_train(self, ctx, setting):
        """The training samples a run of `setting` learns from (the whole training split by default)."""
        return ctx.n_train()

    def validate(self, ctx):
        """Raise a CLIError for settings this data cannot run, before any folder is written."""

    def parse_value(self, text):
        raise CLIError(f"study {self.name} takes no --settings")

    def _choice(self, text, choices, what):
        """`text` if it is one of `choices`, else the one-line error naming them (`what`: "generators")."""
        if text not in choices:
            raise CLIError(f"study {self.name}: --settings takes {what} among {', '.join(choices)},"
                           f" got {text!r}")
        return text

    def setting(self, value):
        raise NotImplementedError

    def settings(self, ctx):
        values = ctx.values if ctx.values is not None else (self.quick_values if ctx.quick else self.values)
        return [self.setting(v) for v in values]

    def run(self, ctx, setting, seed, run_dir):
        """Train one run; returns its record (a JSON-ready dict). Default: a GAN with evaluations."""
        return train_gan(ctx, setting, seed, run_dir)

    def summarize(self, ctx, records):
        """-> (rows: [(setting_label, metric, [values by seed])], markdown: str, figures: [path])."""
        raise NotImplementedError

    # The paper's claims this study measures: [(claim, figure)], in the order `claims` returns them.
    claim_texts = ()

    def claims(self, ctx, records):
        """-> [claims.Claim], one per `claim_texts` entry: what was measured and whether it holds."""
        return []

    # Why the paper's finding may not show at this size: the summary of a full run prints it after
    # the reading. A fixed text here; `why_differs` for one that depends on the runs or the verdicts.
    differs = ""

    def why_differs(self, ctx, records, found):
        """The text for "Why this may differ from the paper: ..." ("" for none); `found`: the claims."""
        return self.differs

    def estimate_minutes(self, sizes):
        """Compute of a full run of this study at `sizes`, from the measured per-sample cost."""
        n_runs = len(self.values or (None,)) * sizes.seeds
        seconds = n_runs * (
            sizes.steps * FULL_BASE.batch_size * SECONDS_PER_SAMPLE
            + (sizes.evaluations + 1) * SECONDS_PER_EVALUATION * sizes.eval_per_class / 100
        )
        return seconds / 60


class StudyContext:
    """What the runs of one invocation share: options, the data, the classifier and its reference."""

    def __init__(
        self,
        study,
        out,
        quick=False,
        sizes=None,
        values=None,
        data=None,
        classifier=None,
        progress=True,
        extra=None,
    ):
        self.study, self.out, self.quick = study, pathlib.Path(out), bool(quick)
        self.sizes = sizes or (QUICK_SIZES if quick else study.full)
        self.base = QUICK_BASE if quick else FULL_BASE
        self.values = values
        self.data, self.classifier_path = data, classifier
        self.progress = progress
        self.extra = dict(extra or {})
        self._dataset = self._classifier = self._measure = None
        self.cache = {}  # what a study computes once per invocation (e.g. the order study's datasets)

    @property
    def dataset(self):
        if self._dataset is None:
            if self.data:
                self._dataset = PseudoImageDataset.load(self.data)
            else:
                self._dataset = prepare_synthetic(n_per_class=self.sizes.n_per_class, progress=self.progress)
        return self._dataset

    @property
    def classifier(self):
        if self._classifier is None:
            self._classifier = Classifier.load(self.classifier_path or shipped_classifier_path())
        return self._classifier

    @property
    def measure(self):
        if self._measure is None:
            self._measure = Measure(self.dataset, self.classifier, self.sizes.eval_per_class)
        return self._measure

    def n_train(self, dataset=None):
        ds = self.dataset if dataset is None else dataset
        return int(ds.is_train.sum()) if np.any(~ds.is_train) else len(ds)

    def identity(self):
        """What `study.json` records: everything that changes results, except the number of seeds."""
        sizes = dataclasses.asdict(self.sizes)
        sizes.pop("seeds")
        if self.data:
            sizes.pop("n_per_class")
        return {
            "study": self.study.name,
            "quick": self.quick,
            "sizes": sizes,
            "settings": [s.name for s in self.study.settings(self)],
            "base": self.base.to_dict(),
            "data": str(pathlib.Path(self.data).resolve()) if self.data else "synthetic",
            # The contents, not only the names: a regenerated dataset or retrained classifier is another
            # configuration even under the same path.
            "data_fingerprint": fingerprint(self.dataset.images, self.dataset.labels, self.dataset.is_train),
            "classifier_fingerprint": fingerprint(*self.classifier.state_dict().values()),
            "classifier": str(pathlib.Path(self.classifier_path).resolve())
            if self.classifier_path
            else "shipped",
            "extra": self.extra,
        }


def check_config(study, setting, config, n_train):
    """A CLIError for a setting that cannot run: a bad hyper-parameter, a batch larger than the data."""
    try:
        config = dataclasses.replace(config)  # re-runs TrainConfig's checks
    except ValueError as exc:
        raise CLIError(f"study {study.name}, setting {setting.label}: {exc}") from None
    if config.batch_size > n_train:
        raise CLIError(
            f"study {study.name}, setting {setting.label}: batch size {config.batch_size} is larger than "
            f"the {n_train} training samples"
        )


def fingerprint(*arrays):
    """A short hash of the bytes of `arrays` (16 hex digits)."""
    h = hashlib.sha1()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def run_config(ctx, setting, seed):
    """The TrainConfig of one run: the base with the setting's overrides and the seed."""
    return ctx.base.replace(**setting.overrides, seed=seed)


def train_gan(
    ctx, setting, seed, run_dir, dataset=None, measure=None, keep_snapshots=False, samples_budget=False
):
    """Train one GAN run of `ctx.sizes.steps` steps, evaluated before training and `evaluations` times.

    `samples_budget`: the budget is `steps x base batch size` samples, whatever the setting's batch
    size (the batch study compares at equal samples seen). Returns the run's record.
    """
    dataset = ctx.dataset if dataset is None else dataset
    measure = ctx.measure if measure is None else measure
    config = run_config(ctx, setting, seed)
    steps = ctx.sizes.steps
    if samples_budget:
        steps = max(1, int(round(steps * ctx.base.batch_size / config.batch_size)))
    if run_dir.exists():
        shutil.rmtree(run_dir)  # an unfinished run (no run.json): start it afresh
    t0 = time.perf_counter()
    curve, diverged, trained = train_steps(
        config,
        dataset,
        run_dir,
        steps,
        lambda G: measure.generator(G, dataset, seed=seed),
        ctx.sizes.evaluations,
        keep_snapshots=keep_snapshots,
    )
    n_batches = ctx.n_train(dataset) // config.batch_size
    final = curve[-1] if diverged is None else {k: float("nan") for k in curve[0]}
    return {
        "setting": setting.name,
        "label": setting.label,
        "seed": seed,
        "config": config.to_dict(),
        "steps": trained,
        "samples_seen": trained * config.batch_size,
        "steps_per_epoch": n_batches,
        "diverged": diverged,
        "seconds": time.perf_counter() - t0,
        "threads": threads_text(),  # the seconds depend on it
        "curve": curve,
        "final": final,
    }


def _check_folder(ctx):
    """Create `OUT/study.json`, or refuse a folder that holds results of another configuration."""
    path = ctx.out / "study.json"
    identity = json.loads(json.dumps(ctx.identity()))
    if path.is_file():
        old = json.loads(path.read_text())
        if isinstance(old.get("base"), dict):
            # An option added to TrainConfig after the folder was made is missing from its record; the
            # older code ran with the option's default, so it is read as that, as checkpoints are.
            old["base"] = TrainConfig.from_dict(old["base"]).to_dict()
        if old != identity:
            diff = sorted(k for k in set(old) | set(identity) if old.get(k) != identity.get(k))
            raise CLIError(
                f"{ctx.out} holds results of another configuration (differs in {', '.join(diff)}): "
                f"choose another --out or delete that folder"
            )
    else:
        ctx.out.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(identity, indent=1) + "\n")


def run_study(ctx, command, log=print):
    """Run every missing (setting, seed) run of `ctx.study`, then write the summary; returns the files."""
    study = ctx.study
    if ctx.sizes.seeds < 1:
        raise CLIError(f"--seeds must be at least 1, got {ctx.sizes.seeds}")
    if not ctx.quick and ctx.sizes.seeds < 3:
        raise CLIError(
            f"a study reports mean +- std over at least 3 seeds, got --seeds {ctx.sizes.seeds} "
            "(one seed is for --quick only)"
        )
    for name in ("steps", "n_per_class", "evaluations"):
        if getattr(ctx.sizes, name) < 1:
            raise CLIError(f"--{name.replace('_', '-')} must be at least 1, got {getattr(ctx.sizes, name)}")
    if ctx.sizes.eval_per_class < 2:
        raise CLIError(
            f"--eval-per-class must be at least 2 (FID needs a covariance), got {ctx.sizes.eval_per_class}"
        )
    settings = study.settings(ctx)
    for setting in settings:
        check_config(study, setting, ctx.base.replace(**setting.overrides), study.n_train(ctx, setting))
    study.validate(ctx)
    ctx.classifier.check_dataset(ctx.dataset)  # a one-line ValueError before any training time is spent
    _check_folder(ctx)
    start = time.perf_counter()
    records, trained = [], 0
    for setting in settings:
        for seed in range(ctx.sizes.seeds):
            run_dir = ctx.out / "runs" / setting.name / f"seed_{seed}"
            record_path = run_dir / "run.json"
            if record_path.is_file():
                log(f"{study.name}: {setting.label}, seed {seed}: done, skipped")
                records.append(json.loads(record_path.read_text()))
                continue
            log(f"{study.name}: {setting.label}, seed {seed}: training in {run_dir}")
            record = study.run(ctx, setting, seed, run_dir)
            trained += 1
            record_path.write_text(json.dumps(record, indent=1, default=_json_default) + "\n")
            records.append(json.loads(record_path.read_text()))
    return write_summary(ctx, settings, records, command, time.perf_counter() - start, trained)


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return str(obj)
