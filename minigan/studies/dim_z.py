"""`minigan study dim-z`: the size of the latent space (the paper's Figure 12)."""

import math

from minigan.studies import claims, figures
from minigan.studies.runner import Sizes
from minigan.studies.stats import fmt, mean_std
from minigan.studies.sweep import SweepStudy


class DimZStudy(SweepStudy):
    name = "dim-z"
    title = "Latent dimension (Figure 12)"
    figure = "Figure 12, section 4.5"
    claim = (
        "The paper trains with dim_z 5, (10,) 30 and 100: the losses do not depend on it, FID does; "
        "larger dim_z "
        "converges faster and 100 reaches much the lowest FID, but more epochs would be needed to be sure."
    )
    field = "dim_z"
    kind = int
    default_label = "dim_z 100"
    xlabel = "dim_z"
    values = (5, 10, 30, 100)
    quick_values = (2, 8)
    # 4 settings x 3 seeds x 800 steps, ~36 min with evaluations (dim_z barely changes the step cost).
    full = Sizes(steps=800)

    def label(self, value):
        return f"dim_z {value:d}"

    def reading(self, ctx, groups):
        return (
            "Everything but dim_z is the miniature model's (whose own default is 32). A FID on few "
            "samples per "
            "class also measures diversity, which a small latent space limits."
        )


    claim_texts = (
        ("a larger latent space converges faster", "Fig. 12"),
        ("dim_z 100 reaches the lowest FID", "Fig. 12"),
    )

    def claims(self, ctx, records):
        groups = figures.by_setting(records, self.settings(ctx))
        command = f"minigan study {self.name}"
        (faster, fig_faster), (best, fig_best) = self.claim_texts
        # "Faster": the FID half-way through the budget, which falls as dim_z grows if the claim holds.
        n = min((len(r["curve"]) for _, runs in groups for r in runs), default=0)
        mid = n // 2
        step = records[0]["curve"][mid]["iteration"] if records and n else 0
        means = [(s.value, mean_std([claims.at_evaluation(r, mid) for r in runs])) for s, runs in groups]
        means = sorted((v, m) for v, (m, _) in means if math.isfinite(m))
        measured = f"FID at step {step}: " + ", ".join(f"dim_z {v} {fmt(m)}" for v, m in means)
        falling = all(b[1] < a[1] for a, b in zip(means, means[1:]))
        largest_lowest = bool(means) and min(means, key=lambda t: t[1])[0] == means[-1][0]
        if len(means) < 2:
            holds = claims.NO
        elif falling:
            holds = f"{claims.YES}: lower at every larger dim_z"
        elif largest_lowest:
            holds = f"{claims.PARTLY}: the largest dim_z is lowest, but not in order"
        else:
            holds = f"{claims.NO}: not lowest at the largest dim_z"
        first = claims.Claim(faster, fig_faster, measured, holds, command)
        measured, holds = claims.best_of(groups, self.default_label)
        return [first, claims.Claim(best, fig_best, f"final FID: {measured}", holds, command)]

STUDY = DimZStudy()
