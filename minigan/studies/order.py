"""`minigan study order`: TSSI pseudo-images against the plain joint order 1..25 (the paper's Figure 9).

The plain arm trains on the same motions encoded in the plain order: the reference dataset's
skeletons are decoded and encoded again with `prepare`'s steps (time already resampled, same
centring, a scaler fitted on the plain training images). The two arms' images have different
columns, so a classifier of TSSI images cannot compare them directly: each run's samples are
decoded to skeletons with their own codec and re-encoded in the TSSI order before the features are
taken (`Measure(reencode=True)`); the real data take the same round trip.
"""

import dataclasses

import numpy as np

from minigan.data import tssi
from minigan.studies import claims, figures, pictures
from minigan.studies.measure import Measure
from minigan.studies.runner import Setting, Sizes, Study, train_gan
from minigan.studies.stats import fmt, mean_std, separation

ORDERS = ("tssi", "plain")
METRICS = (
    ("fid_average", "FID, class average (re-encoded in TSSI)"),
    ("fid_total", "FID, whole dataset"),
    ("bone_std_cm", "bone length std (cm)"),
    ("bone_cv", "bone length coefficient of variation"),
    ("accuracy", "recognition accuracy"),
)


def reorder_dataset(dataset, order):
    """The same motions as pseudo-images in another joint order: decode, encode, refit the scaler."""
    if dataset.order == order:
        return dataset
    seqs = dataset.decode(dataset.images)  # (N, 100, 25, 3) metres
    raw = tssi.pseudo_images(seqs, order)  # (N, 64, 64, 3)
    train = dataset.is_train if np.any(~dataset.is_train) else np.ones(len(dataset), bool)
    scaler = tssi.Scaler().fit(raw[train])
    return dataclasses.replace(
        dataset,
        images=tssi.scale_images(raw, scaler),
        scaler=scaler,
        order=order,
        meta={**dataset.meta, "reordered_from": dataset.order},
    )


class OrderStudy(Study):
    name = "order"
    title = "TSSI against the plain joint order (Figure 9)"
    figure = "Figure 9, section 4.4"
    claim = (
        "After the same training epochs, the model trained on pseudo-images without the tree traversal "
        "(joints 1..25) cannot output a realistic skeleton; the TSSI model can."
    )
    values = ORDERS
    quick_values = ORDERS
    # 2 arms x 3 seeds x 1500 steps: ~29 min of training, ~33 min with evaluations.
    full = Sizes(steps=1500)

    def parse_value(self, text):
        return self._choice(text, ORDERS, "joint orders")

    def setting(self, value):
        return Setting(name=value, label=value, value=value)

    def _arm(self, ctx, order):
        """(dataset, Measure) of one arm, made once per invocation."""
        cache = ctx.cache.setdefault("order_arms", {})
        if order not in cache:
            reference = ctx.dataset
            measure = cache.get("_measure") or Measure(
                reference, ctx.classifier, ctx.sizes.eval_per_class, reencode=True
            )
            cache["_measure"] = measure
            cache[order] = (reorder_dataset(reference, order), measure)
        return cache[order]

    def run(self, ctx, setting, seed, run_dir):
        dataset, measure = self._arm(ctx, setting.value)
        return train_gan(ctx, setting, seed, run_dir, dataset=dataset, measure=measure, keep_snapshots=True)

    def summarize(self, ctx, records):
        settings = self.settings(ctx)
        groups = figures.by_setting(records, settings)
        out = ctx.out
        rows = [
            (s.label, f"final {name}", [r["final"].get(key) for r in runs])
            for s, runs in groups
            for key, name in METRICS
        ]
        _, measure = self._arm(ctx, "tssi")
        plain = self._arm(ctx, "plain")[0]
        real = measure.real or {}
        seqs = ctx.dataset.decode(ctx.dataset.images[:64])  # (64, 100, 25, 3) metres
        loss = {
            o: tssi.round_trip_error_mm(seqs, d.scaler, o)
            for o, d in (("plain", plain), ("tssi", ctx.dataset))
        }
        paths = [
            figures.loss_figure(
                [(s.label, runs) for s, runs in groups],
                lambda r: out / "runs" / r["setting"] / f"seed_{r['seed']}",
                out / "losses.png",
            ),
            figures.curves_figure([(s.label, runs) for s, runs in groups], METRICS[:4], out / "curves.png"),
        ]
        run_dirs = [(s.label, out / "runs" / s.name / "seed_0") for s, runs in groups if runs]
        real_row = [("real (test split)", pictures.real_sequence(ctx.dataset))]
        paths.append(pictures.pose_strips(real_row + run_dirs, out / "skeletons.png"))
        stats = {s.name: mean_std([r["final"]["fid_average"] for r in runs]) for s, runs in groups}
        verdict = ""
        if set(stats) == set(ORDERS):
            (mt, st), (mp, sp) = stats["tssi"], stats["plain"]
            better = "lower" if mt < mp else "higher"
            verdict = (
                f"TSSI ends with a {better} class-average FID than the plain order: {fmt(mt)} ± {fmt(st)} "
                f"against {fmt(mp)} ± {fmt(sp)} ({separation(mt, st, mp, sp, ctx.sizes.seeds)})."
            )
        body = [
            "## Reading",
            "",
            "Real test data after the same decode/re-encode: class-average FID "
            f"{fmt(real.get('fid_average'))} "
            f"(the floor), bone length std {fmt(real.get('bone_std_cm'))} cm. Encoding a real skeleton "
            "and decoding it "
            f"again moves its joints by {fmt(loss['tssi'])} mm on average in the TSSI order and by "
            f"{fmt(loss['plain'])} mm in the plain order (25 columns stretched to 64 and back blend "
            "neighbouring "
            "joints): part of what separates the arms is the format's own loss.",
            "",
            verdict,
        ]
        return rows, "\n".join(body), paths

    claim_texts = (("without the TSSI order the skeletons are not realistic", "Fig. 9"),)

    def claims(self, ctx, records):
        runs = {s.name: rs for s, rs in figures.by_setting(records, self.settings(ctx))}
        if not runs.get("tssi") or not runs.get("plain"):
            return []
        fid = {o: [r["final"]["fid_average"] for r in runs[o]] for o in ORDERS}
        bone = {o: [r["final"]["bone_std_cm"] for r in runs[o]] for o in ORDERS}
        measured = (
            f"FID (re-encoded in TSSI): TSSI {claims.ms(fid['tssi'])}, plain {claims.ms(fid['plain'])}; "
            f"bone length std: TSSI {claims.ms(bone['tssi'])} cm, plain {claims.ms(bone['plain'])} cm"
        )
        by_fid, by_bone = claims.clearly_lower(fid["tssi"], fid["plain"]), claims.clearly_lower(
            bone["tssi"], bone["plain"]
        )
        if by_fid == by_bone:
            holds = f"{by_fid} (FID and bone lengths agree)"
        else:
            holds = f"{claims.PARTLY}: by FID {by_fid}, by bone lengths {by_bone}"
        text, figure = self.claim_texts[0]
        return [claims.Claim(text, figure, measured, holds, f"minigan study {self.name}")]


STUDY = OrderStudy()
