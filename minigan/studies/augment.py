"""`minigan study augment`: does generated data help a classifier trained on few real samples?

Beyond the paper, but its stated motivation. For each k (real samples per class): draw k training
samples of every class (seeded), train the miniature GAN on them alone, then train two action
classifiers with the same recipe and number of steps: one on the k real samples per class, one on
those plus `GENERATED_PER_CLASS` samples per class from that GAN. Both are tested on the whole
held-out real test split. The gain is the second accuracy minus the first.
"""

import dataclasses

import numpy as np

from minigan.classifier import evaluate_accuracy, train_classifier
from minigan.commands._common import CLIError
from minigan.sampling import generate_images
from minigan.studies import claims, figures
from minigan.studies.measure import Measure
from minigan.studies.runner import Setting, Sizes, Study, train_gan
from minigan.studies.stats import fmt, mean_std
from minigan.train import load_generator

GENERATED_PER_CLASS = 100
CLASSIFIER_STEPS = 400
CLASSIFIER_BATCH = 32
CLASSIFIER_WIDTH = 16  # train-classifier's default


def few_shot(dataset, k, seed):
    """`k` training samples per class (drawn with `seed`) and the whole test split."""
    rng = np.random.default_rng(seed)
    keep = ~dataset.is_train
    for c in range(dataset.num_classes):
        idx = np.flatnonzero(dataset.is_train & (dataset.labels == c))
        if len(idx) < k:
            raise CLIError(f"study augment: k = {k} but class {c} has only {len(idx)} training samples")
        keep[rng.choice(idx, size=k, replace=False)] = True
    return dataset.subset(np.flatnonzero(keep))


def with_generated(dataset, images, labels):
    """`dataset` with generated `images` added to its training split."""
    return dataclasses.replace(
        dataset,
        images=np.concatenate([dataset.images, images]),
        labels=np.concatenate([dataset.labels, labels]),
        is_train=np.concatenate([dataset.is_train, np.ones(len(labels), bool)]),
        names=[],  # generated samples have no NTU name, so the names are dropped for all
    )


def classifier_accuracy(dataset, seed, steps, width=16):
    """Held-out accuracy of a classifier trained for ~`steps` steps on `dataset`'s training split."""
    n = int(dataset.is_train.sum())
    batch = min(CLASSIFIER_BATCH, n)
    epochs = max(1, int(round(steps * batch / n)))
    model = train_classifier(dataset, epochs=epochs, batch_size=batch, width=width, seed=seed, progress=False)
    return evaluate_accuracy(model, dataset.split("test"))[0]


def _generated_per_class(records):
    """The generated samples per class the runs added (the module's number before any run)."""
    return records[0]["augment"]["generated_per_class"] if records else GENERATED_PER_CLASS


class AugmentStudy(Study):
    name = "augment"
    title = "Generated samples as training data for a classifier (beyond the paper)"
    figure = "none (section 1's motivation)"
    claim = (
        "The paper motivates generation by the cost of collecting motion data: generated sequences could "
        "enlarge a training set. It does not test this."
    )
    values = (5, 10, 20, 40)
    quick_values = (2, 4)
    # 4 values of k x 3 seeds x (1000 GAN steps at batch <= 32, ~0.1 s each, + 2 classifiers of 400 steps):
    # ~30 min.
    full = Sizes(steps=1000)

    def parse_value(self, text):
        try:
            k = int(text)
        except ValueError:
            raise CLIError(
                f"study augment: --settings expects samples per class (integers), got {text!r}"
            ) from None
        if k < 2:
            raise CLIError(
                f"study augment: k must be at least 2 samples per class (FID needs a covariance), got {k}"
            )
        return k

    def setting(self, k):
        return Setting(name=f"k_{k}", label=f"k {k}", value=k)

    def validate(self, ctx):
        ds = ctx.dataset
        fewest = np.bincount(ds.labels[ds.is_train], minlength=ds.num_classes).min()
        for s in self.settings(ctx):
            if fewest < s.value:
                raise CLIError(f"study augment: k = {s.value} but a class has only {fewest} training samples")

    def n_train(self, ctx, setting):
        return setting.value * ctx.dataset.num_classes

    def settings(self, ctx):
        out = []
        for s in super().settings(ctx):
            batch = min(ctx.base.batch_size, 32, s.value * ctx.dataset.num_classes)
            out.append(dataclasses.replace(s, overrides={"batch_size": batch}))
        return out

    def run(self, ctx, setting, seed, run_dir):
        k = setting.value
        data = few_shot(ctx.dataset, k, seed)
        measure = Measure(data, ctx.classifier, ctx.sizes.eval_per_class)
        record = train_gan(ctx, setting, seed, run_dir, dataset=data, measure=measure)
        G = load_generator(run_dir)
        m = 4 if ctx.quick else GENERATED_PER_CLASS
        labels = np.repeat(np.arange(data.num_classes), m)  # (C * m,)
        images = generate_images(G, labels, seed=seed + 1)  # (C * m, 3, 64, 64)
        steps, width = (4, 4) if ctx.quick else (CLASSIFIER_STEPS, CLASSIFIER_WIDTH)
        real = classifier_accuracy(data, seed, steps, width)
        mixed = classifier_accuracy(with_generated(data, images, labels), seed, steps, width)
        record["augment"] = {
            "k": k,
            "generated_per_class": m,
            "classifier_steps": steps,
            "accuracy_real": real,
            "accuracy_real_plus_generated": mixed,
            "gain": mixed - real,
        }
        return record

    def summarize(self, ctx, records):
        settings = self.settings(ctx)
        groups = figures.by_setting(records, settings)
        rows = []
        for s, runs in groups:
            for key in ("accuracy_real", "accuracy_real_plus_generated", "gain"):
                rows.append((s.label, key.replace("_", " "), [r["augment"][key] for r in runs]))
            rows.append(
                (
                    s.label,
                    "GAN final FID, class average (against its k per class)",
                    [r["final"]["fid_average"] for r in runs],
                )
            )
        fig = figures.new_figure((5.0, 3.2))
        ax = fig.add_subplot()
        ks = [s.value for s, _ in groups]
        for key, colour, name in (
            ("accuracy_real", "tab:blue", "k real per class"),
            ("accuracy_real_plus_generated", "tab:orange", "+ generated"),
        ):
            stats = [mean_std([r["augment"][key] for r in runs]) for _, runs in groups]
            m = np.array([t[0] for t in stats])
            sd = np.array([t[1] for t in stats])
            ax.errorbar(ks, m, yerr=sd, marker="o", capsize=3, color=colour, label=name)
        ax.set_xscale("log")
        ax.set_xticks(ks)
        ax.set_xticklabels([str(k) for k in ks])
        ax.minorticks_off()
        ax.set_xlabel("real training samples per class (k)")
        ax.set_ylabel("held-out real accuracy")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        paths = [figures.save(fig, ctx.out / "accuracy.png")]
        lines = []
        for s, runs in groups:
            g = mean_std([r["augment"]["gain"] for r in runs])
            lines.append(f"k {s.value}: gain {fmt(g[0])} ± {fmt(g[1])}")
        m = _generated_per_class(records)
        body = [
            "## Reading",
            "",
            f"Each classifier trains for the same steps (batch {CLASSIFIER_BATCH}); the augmented one "
            f"sees {m} "
            "generated samples per class besides the k real ones. Accuracy gain from the generated samples: "
            + "; ".join(lines)
            + ". A gain larger than its std says the generated samples help at that k.",
        ]
        return rows, "\n".join(body), paths

    def why_differs(self, ctx, records, found):
        m = _generated_per_class(records)
        return (
            "the paper states this motivation but does not measure it. A GAN trained on k samples per "
            f"class for {ctx.sizes.steps} steps makes samples that are still far from the data (the FIDs "
            f"above), and {m} of them per class outweigh the k real ones, so the classifier learns partly "
            "from the generator's errors. Weighting the generated samples lower, or a better generator, "
            "could change that; neither is tried here."
        )

    claim_texts = (("generated samples help a classifier trained on few real ones", "(motivation)"),)

    def claims(self, ctx, records):
        groups = figures.by_setting(records, self.settings(ctx))
        gains = [(s.value, [r["augment"]["gain"] for r in runs]) for s, runs in groups if runs]
        if not gains:
            return []
        measured = "accuracy gain: " + ", ".join(f"k {k} {claims.ms(g, '+.3f')}" for k, g in gains)
        helped = [k for k, g in gains if claims.clearly_lower([0.0] * len(g), g) == claims.YES]
        hurt = [k for k, g in gains if claims.clearly_lower(g, [0.0] * len(g)) == claims.YES]
        if helped:
            holds = f"{claims.YES} at k = {', '.join(map(str, helped))}" + (
                f"; it hurts at k = {', '.join(map(str, hurt))}" if hurt else ""
            )
        elif hurt:
            holds = f"{claims.NO}: it hurts at k = {', '.join(map(str, hurt))}"
        else:
            holds = f"{claims.UNRESOLVED}: no gain larger than its seed std"
        text, figure = self.claim_texts[0]
        return [claims.Claim(text, figure, measured, holds, f"minigan study {self.name}")]


STUDY = AugmentStudy()
