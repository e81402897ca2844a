"""Evaluating a generator the way the motion-generation field does, beside the same numbers for real data.

For generated samples (`n_per_class` of each class, 250 by default as in the paper's section 3.7):

* FID (equation (2)) on the action classifier's features, against the real *training* split: per
  class, the class average and the whole dataset (the paper's Figure 5).
* Recognition accuracy: how often the classifier names the class a sample was generated for.
* Diversity (200 random pairs) and multimodality (20 pairs per class), mean feature distances.
* Motion quality of the decoded skeletons: bone-length consistency and joint speeds.
* Checkerboard energy: the share of the images' spectral energy at period 2 (`metrics/checkerboard.py`).
* Optionally (`rigid=True`, not in the paper), the motion quality of the same samples decoded rigidly,
  every bone at the training data's mean length: a separate entry that never replaces the raw one.
* Optionally (`truncation=t`, not in the paper), the generated side is measured on codes redrawn
  until |z_i| < t (`minigan.sampling`); the results' config says so.

The "real" column computes each number for the real *test* split against the training split:
FID between two real samples is the floor a perfect generator would reach with this many samples,
and the test accuracy is the classifier's own ceiling. Every random draw comes from `seed`.
"""
import numpy as np

from minigan.data import rigid as rigid_decoding
from minigan.data.codec import Codec
from minigan.metrics import accuracy, diversity, feature_statistics, fid, motion_quality, multimodality
from minigan.metrics.checkerboard import checkerboard_energy
from minigan.sampling import check_truncation, generate_images
from minigan.viz import plot_fid_curves  # noqa: F401 (its old home; the picture of `RUN/eval.jsonl`)


def _fid_table(feats, labels, ref_stats, ref_total, classes):
    """FID of each class of `feats` against the real training statistics, their average, and all together."""
    per_class = [fid(*feature_statistics(feats[labels == c]), *ref_stats[c]) for c in classes]
    total = fid(*feature_statistics(feats), *ref_total)
    return {"per_class": per_class, "average": float(np.mean(per_class)), "total": total}


def _summary(feats, labels, predicted, skeletons, ref_stats, ref_total, classes, C, rng, n_div, n_mm):
    acc, acc_per_class = accuracy(predicted, labels, C)
    return {
        "fid": _fid_table(feats, labels, ref_stats, ref_total, classes),
        "accuracy": {"overall": acc, "per_class": [float(acc_per_class[c]) for c in classes]},
        "diversity": diversity(feats, n_div, rng),
        "multimodality": multimodality(feats, labels, n_mm, rng),
        "motion": motion_quality(skeletons),
    }


class RealReference:
    """The real data's side of the evaluation, computed once: training-split statistics and the real column.

    `classes` (class indices, default all) restricts everything to those classes.
    """

    def __init__(self, dataset, classifier, classes=None, seed=0, n_div=200, n_mm=20):
        classifier = classifier.for_dataset(dataset)  # predictions among the dataset's classes
        self.dataset, self.classifier = dataset, classifier
        self.classes = list(range(dataset.num_classes)) if classes is None else [int(c) for c in classes]
        bad = [c for c in self.classes if not 0 <= c < dataset.num_classes]
        if bad:
            raise ValueError(f"evaluate: class indices {bad} are not in 0..{dataset.num_classes - 1}")
        self.n_div, self.n_mm = n_div, n_mm
        keep = np.isin(dataset.labels, self.classes)
        train_mask, test_mask = keep & dataset.is_train, keep & ~dataset.is_train
        train_images = classifier.adapt(dataset.images[train_mask], dataset.scaler)
        train_feats = classifier.features(train_images)  # (n_train, F)
        train_labels = dataset.labels[train_mask]
        for c in self.classes:
            if np.sum(train_labels == c) < 2:
                raise ValueError(f"evaluate: class {c} has fewer than 2 training samples; "
                                 "FID needs a covariance")
        self.stats = {c: feature_statistics(train_feats[train_labels == c]) for c in self.classes}
        self.total = feature_statistics(train_feats)
        self.real = None
        test_labels = dataset.labels[test_mask]
        if all(np.sum(test_labels == c) >= 2 for c in self.classes):
            images = dataset.images[test_mask]
            # What the classifier sees; decoding uses the data's own scale.
            seen = classifier.adapt(images, dataset.scaler)
            feats = classifier.features(seen)
            self.real = _summary(feats, test_labels, classifier.predict(seen), dataset.decode(images),
                                 self.stats, self.total, self.classes, dataset.num_classes,
                                 np.random.default_rng(seed), n_div, n_mm)
            self.real["samples"] = int(test_mask.sum())
            self.real["checkerboard"] = float(checkerboard_energy(images).mean())

    def evaluate(self, generator, n_per_class=250, seed=0, truncation=None):
        """The generated column for `generator`: a dict like `self.real`. `truncation`: see the
        module's docstring (None: the plain draws)."""
        return self._generated(generator, n_per_class, seed, rigid=False, truncation=truncation)[0]

    def _generated(self, generator, n_per_class, seed, rigid, truncation=None):
        """The generated column, and with `rigid` the motion metrics of the same samples decoded rigidly
        (each bone at the training data's mean length, `minigan.data.rigid`), else None."""
        labels = np.repeat(np.asarray(self.classes, np.int64), n_per_class)  # (K * n,)
        images = generate_images(generator, labels, seed=seed, truncation=truncation)  # (K * n, 3, 64, 64)
        images = np.asarray(images, dtype=self.classifier.dtype)
        seen = self.classifier.adapt(images, self.dataset.scaler)
        feats = self.classifier.features(seen)
        skeletons = self.dataset.decode(images)  # (K * n, 100, 25, 3) metres, the raw decoding
        out = _summary(feats, labels, self.classifier.predict(seen), skeletons,
                       self.stats, self.total, self.classes, self.dataset.num_classes,
                       np.random.default_rng(seed + 1), self.n_div, self.n_mm)
        out["samples"] = int(len(labels))
        out["checkerboard"] = float(checkerboard_energy(images).mean())
        if not rigid:
            return out, None
        lengths = self._bone_lengths(generator)  # (24,)
        rigid_skeletons = rigid_decoding.rigid(skeletons, lengths)  # (K * n, 100, 25, 3)
        return out, {"motion": motion_quality(rigid_skeletons), "samples": int(len(labels)),
                     "bone_lengths_m": [float(x) for x in lengths]}

    def _bone_lengths(self, generator):
        """The generator's codec's mean bone lengths, or (a checkpoint without them) the dataset's."""
        lengths = getattr(getattr(generator, "codec", None), "bone_lengths", None)
        if lengths is None:
            lengths = Codec.of(self.dataset).bone_lengths  # its training split, like the trainer's
        return lengths


def evaluate_generator(generator, dataset, classifier, n_per_class=250, seed=0, classes=None, reference=None,
                       rigid=False, truncation=None):
    """All metrics for `generator` and for real data, as one nested dict (JSON-ready).

    `{"config": ..., "classes": [{"index", "action", "name"}], "generated": {...}, "real": {...}}`, where
    each side holds `fid` {per_class, average, total}, `accuracy` {overall, per_class}, `diversity`,
    `multimodality` and `motion` {bone_std_cm, bone_cv, mean_mps, p95_mps}. `real` is None when the
    dataset has no test split. Pass a `RealReference` to reuse the real side between calls.
    `rigid=True` adds `"generated_rigid"`: {`motion`, `samples`, `bone_lengths_m`} of the same generated
    samples decoded rigidly (post-processing, not in the paper); "generated" stays the raw decoding.
    `truncation=t` draws the generated side's codes with every entry below t in magnitude (not in the
    paper); `config.truncation` records it (null: the plain draws).
    """
    truncation = check_truncation(truncation, "evaluate_generator")  # before the real side's minutes
    ref = reference or RealReference(dataset, classifier, classes, seed)
    train_labels = dataset.labels[dataset.is_train]
    generated, generated_rigid = ref._generated(generator, n_per_class, seed, rigid, truncation)
    results = {
        "config": {"n_per_class": int(n_per_class), "seed": int(seed), "truncation": truncation,
                   "feature_dim": int(classifier.feature_dim),
                   "train_samples": int(sum(np.sum(train_labels == c) for c in ref.classes))},
        "classes": [{"index": c, "action": int(dataset.actions[c]), "name": str(dataset.class_names[c])}
                    for c in ref.classes],
        "generated": generated,
        "real": ref.real,
    }
    if rigid:
        results["generated_rigid"] = generated_rigid
    return results


def flatten_results(results):
    """The scalar numbers of `evaluate_generator`'s generated side, {name: float}, for `RUN/eval.jsonl`."""
    gen = results["generated"]
    flat = {"fid_average": gen["fid"]["average"], "fid_total": gen["fid"]["total"],
            "accuracy": gen["accuracy"]["overall"], "diversity": gen["diversity"],
            "multimodality": gen["multimodality"]}
    for info, value in zip(results["classes"], gen["fid"]["per_class"]):
        flat[f"fid_A{info['action']:03d}"] = value
    flat.update({f"motion_{k}": v for k, v in gen["motion"].items()})
    flat["checkerboard"] = gen["checkerboard"]
    return flat


def evaluator(dataset, classifier, n_per_class=250, seed=0, classes=None):
    """The training hook: `fn(generator, epoch) -> {name: float}` (see `flatten_results`).

    The real statistics are computed once, here; each call generates and measures `n_per_class`
    samples per class with the same `seed`, so epochs differ only by the generator's weights.
    """
    ref = RealReference(dataset, classifier, classes, seed)

    def evaluate_epoch(generator, epoch):
        results = evaluate_generator(generator, dataset, classifier, n_per_class, seed, reference=ref)
        return flatten_results(results)

    return evaluate_epoch


def _fmt(v, spec=".4g"):
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "-"
    return format(v, spec)


def format_table(results):
    """Two plain-text tables: per class (FID, accuracy), then the summary with the real data's values."""
    gen, real = results["generated"], results["real"] or {}
    rfid = real.get("fid", {})
    racc = real.get("accuracy", {})
    lines = [f"{'class':<44s} {'FID gen':>9s} {'FID real':>9s} {'acc gen':>8s} {'acc real':>8s}"]
    for i, info in enumerate(results["classes"]):
        label = f"{info['index']:2d} A{info['action']:03d} {info['name']}"[:44]
        lines.append(f"{label:<44s} {_fmt(gen['fid']['per_class'][i]):>9s} "
                     f"{_fmt(rfid.get('per_class', [None] * (i + 1))[i]):>9s} "
                     f"{_fmt(gen['accuracy']['per_class'][i], '.3f'):>8s} "
                     f"{_fmt(racc.get('per_class', [None] * (i + 1))[i], '.3f'):>8s}")
    rows = _summary_rows(gen, real)
    n_real = real.get("samples")

    def spec(name):
        return ".3f" if name == "recognition accuracy" else ".4g"

    lines += ["", f"{'metric':<44s} {'generated':>10s} {'real':>10s}"]
    lines += [f"{name:<44s} {_fmt(g, spec(name)):>10s} {_fmt(r, spec(name)):>10s}" for name, g, r in rows]
    lines.append(f"generated: {gen['samples']} samples ({results['config']['n_per_class']} per class); "
                 f"real: {n_real if n_real else 'no'} test samples vs "
                 f"{results['config']['train_samples']} training samples")
    note = _truncation_note(results)
    if note:
        lines.append(note)
    if results.get("generated_rigid"):
        lines += ["", f"{'rigid decoding (not in the paper)':<44s} {'rigid':>10s} "
                      f"{'generated':>10s} {'real':>10s}"]
        lines += [f"{name:<44s} {_fmt(g):>10s} {_fmt(raw):>10s} {_fmt(r):>10s}"
                  for name, g, raw, r in _rigid_rows(results)]
    return "\n".join(lines)


def format_markdown(results):
    """The summary of `format_table` as a Markdown table: metric, generated, real held-out data."""
    gen, real = results["generated"], results["real"] or {}
    lines = ["| metric | generated | real (test vs train) |", "|---|---|---|"]
    for name, g, r in _summary_rows(gen, real):
        spec = ".3f" if name == "recognition accuracy" else ".3g"
        lines.append(f"| {name} | {_fmt(g, spec)} | {_fmt(r, spec)} |")
    note = _truncation_note(results)
    if note:
        lines += ["", note + "."]
    if results.get("generated_rigid"):
        lines += ["", "| metric, rigid decoding (post-processing, not in the paper) | generated, rigid "
                      "| generated | real (test vs train) |", "|---|---|---|---|"]
        lines += [f"| {name} | {_fmt(g, '.3g')} | {_fmt(raw, '.3g')} | {_fmt(r, '.3g')} |"
                  for name, g, raw, r in _rigid_rows(results)]
    return "\n".join(lines)


def _truncation_note(results):
    """A line saying the generated side's codes were truncated, or "" when they were plain draws."""
    t = results["config"].get("truncation")  # absent in results written before the option
    if t is None:
        return ""
    return (f"generated from truncated codes: every |z_i| < {t:g} (the truncation trick, not in the paper;"
            f" more recognisable, less varied)")


def _summary_rows(gen, real):
    rfid, racc, rmot = real.get("fid", {}), real.get("accuracy", {}), real.get("motion", {})
    return [
        ("FID, class average", gen["fid"]["average"], rfid.get("average")),
        ("FID, whole dataset", gen["fid"]["total"], rfid.get("total")),
        ("recognition accuracy", gen["accuracy"]["overall"], racc.get("overall")),
        ("diversity (200 pairs)", gen["diversity"], real.get("diversity")),
        ("multimodality (20 pairs per class)", gen["multimodality"], real.get("multimodality")),
        ("bone length std over time (cm)", gen["motion"]["bone_std_cm"], rmot.get("bone_std_cm")),
        ("bone length coefficient of variation", gen["motion"]["bone_cv"], rmot.get("bone_cv")),
        ("joint speed, mean (m/s)", gen["motion"]["mean_mps"], rmot.get("mean_mps")),
        ("joint speed, 95th percentile (m/s)", gen["motion"]["p95_mps"], rmot.get("p95_mps")),
        ("checkerboard energy (share at period 2)", gen.get("checkerboard"), real.get("checkerboard")),
    ]


_MOTION_ROWS = (("bone length std over time (cm)", "bone_std_cm"),
                ("bone length coefficient of variation", "bone_cv"),
                ("joint speed, mean (m/s)", "mean_mps"), ("joint speed, 95th percentile (m/s)", "p95_mps"))


def _rigid_rows(results):
    """(name, rigidly decoded, raw generated, real) for each motion metric."""
    rigid, raw = results["generated_rigid"]["motion"], results["generated"]["motion"]
    real = (results["real"] or {}).get("motion", {})
    return [(name, rigid[key], raw[key], real.get(key)) for name, key in _MOTION_ROWS]
