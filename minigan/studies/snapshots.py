"""`minigan study snapshots`: does a lower FID look better? (the paper's Figures 4 and 5)

Runs of the miniature model keep a snapshot checkpoint at every evaluation (as `train --keep-every`
does for epochs).
The summary draws the FID curve of every class, the class average and the whole dataset (mean ±
std over seeds, Figure 5), then picks, for one seed, two snapshots of clearly different class-average
FID (the first kept and the best) and draws a sample grid of each (Figure 4): the same latent
point, every class, pseudo-image and decoded poses. The recognition accuracy of each snapshot's
samples is a second, independent opinion on whether the lower-FID snapshot is the better one.
"""

import numpy as np
from scipy.stats import spearmanr

from minigan.studies import claims, figures
from minigan.studies.latent import raise_values
from minigan.studies.runner import Setting, Sizes, Study, train_gan
from minigan.studies.stats import fmt
from minigan.studies.training import list_step_snapshots
from minigan.train import load_generator
from minigan.viz import save_sample_grid

# FID and recognition accuracy agree over a run when their rank correlation is at most -AGREE_RHO.
AGREE_RHO = 0.5


class SnapshotsStudy(Study):
    name = "snapshots"
    title = "FID over training and what it looks like (Figures 4-5)"
    figure = "Figures 4-5, section 4.2"
    claim = (
        "FID per class decreases globally during training (some classes rise again after epoch 150), and the "
        "snapshot with the much smaller FID is visibly better: FID on pseudo-images measures the quality of "
        "the pose sequences."
    )
    # 3 seeds x 2000 steps: ~19 min of training, ~23 min with evaluations (12 per run) and snapshots.
    full = Sizes(steps=2000, evaluations=12)

    def settings(self, ctx):
        if ctx.values is not None:
            raise_values(self)
        return [Setting(name="tiny", label="miniature model")]

    def run(self, ctx, setting, seed, run_dir):
        return train_gan(ctx, setting, seed, run_dir, keep_snapshots=True)

    def summarize(self, ctx, records):
        out = ctx.out
        label = "miniature model"
        keys = sorted(k for k in records[0]["final"] if k.startswith("fid_A"))
        names = {
            f"fid_A{int(a):03d}": f"A{int(a):03d} {n}"[:26]
            for a, n in zip(ctx.dataset.actions, ctx.dataset.class_names)
        }
        panels = [(k, names.get(k, k)) for k in keys] + [
            ("fid_average", "class average"),
            ("fid_total", "whole dataset"),
        ]
        rows = [(label, f"final FID {title}", [r["final"].get(k) for r in records]) for k, title in panels]
        paths = [figures.curves_figure([(label, records)], panels, out / "fid_per_class.png")]
        first = records[0]
        run_dir = out / "runs" / first["setting"] / f"seed_{first['seed']}"
        kept = list_step_snapshots(run_dir)
        by_step = {p["iteration"]: p for p in first["curve"]}
        candidates = [(step, by_step[step]) for step in kept if step in by_step]
        body = ["## Reading", ""]
        if len(candidates) >= 2:
            early = candidates[0]
            best = min(candidates[1:], key=lambda c: c[1]["fid_average"])
            for tag, (step, point) in (("early", early), ("best", best)):
                G = load_generator(kept[step])
                path = out / f"samples_{tag}.png"
                save_sample_grid(
                    G,
                    G.codec,
                    path,
                    seed=0,
                    title=f"step {point['iteration']}: class-average FID "
                    f"{point['fid_average']:.3g}, accuracy {point['accuracy']:.2f}",
                    n_poses=4 if ctx.quick else 6,
                )
                paths.append(path)
            e, b = early[1], best[1]
            body.append(
                f"Seed {first['seed']}: the snapshot at step {e['iteration']} has class-average FID "
                f"{fmt(e['fid_average'])} and recognition accuracy {fmt(e['accuracy'])}; the one at step "
                f"{b['iteration']} has {fmt(b['fid_average'])} and {fmt(b['accuracy'])}. "
                + agreement(e, b)
                + " Compare the two sample grids below."
            )
        else:
            body.append("Fewer than two snapshots were kept: no comparison of sample grids.")
        return rows, "\n".join(body), paths


    claim_texts = (("a lower FID looks better", "Fig. 4, 5"),)

    def claims(self, ctx, records):
        # "Looks better" measured by the shipped classifier: over a run's evaluations after the
        # start, lower FID should go with higher recognition accuracy (a negative rank correlation).
        rhos = []
        for r in records:
            points = [p for p in r["curve"][1:] if np.isfinite([p["fid_average"], p["accuracy"]]).all()]
            if len(points) >= 3:
                fids, accs = [p["fid_average"] for p in points], [p["accuracy"] for p in points]
                # A constant side (accuracy stuck at one value) ranks nothing: no agreement, 0.
                flat = np.ptp(fids) == 0 or np.ptp(accs) == 0
                rhos.append(0.0 if flat else float(spearmanr(fids, accs)[0]))
        if not rhos:
            return []
        measured = (
            f"rank correlation of FID with recognition accuracy over each run's evaluations: "
            f"{claims.ms(rhos, '.2f')} (per seed {', '.join(format(v, '.2f') for v in rhos)})"
        )
        agree = sum(v <= -AGREE_RHO for v in rhos)
        rule = f"(rho <= -{AGREE_RHO:g})"
        holds = claims.in_seeds(agree, len(rhos), rule)
        text, figure = self.claim_texts[0]
        return [claims.Claim(text, figure, measured, holds, f"minigan study {self.name}")]


STUDY = SnapshotsStudy()


def agreement(early, best):
    """Whether the recognition accuracy of two snapshots' samples ranks them as their FIDs do."""
    if best["fid_average"] >= early["fid_average"]:
        return "The later snapshot is not better by FID: no pair of clearly different FID to compare."
    if best["accuracy"] == early["accuracy"]:
        return "Their recognition accuracies are equal: accuracy does not tell them apart."
    if best["accuracy"] > early["accuracy"]:
        return "Lower FID and higher recognition accuracy agree."
    return "FID and recognition accuracy disagree here."
