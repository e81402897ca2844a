"""`minigan study dim-z`: the size of the latent space (the paper's Figure 12)."""

import math

from minigan.studies import claims, figures
from minigan.studies.runner import Sizes
from minigan.studies.stats import mean_std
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

    differs = (
        "the paper's generator is 8x wider (width 512) and learns NTU's 60 classes over 200 epochs; here "
        "a width-64 generator learns 10 synthetic actions in 800 steps, from 160 training samples per "
        "class whose variety a few latent coordinates may already cover, and every extra coordinate "
        "must first be learned into the 1x1 projection. The seed stds are larger than the gaps between "
        "the settings."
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
        # Judged by the one rule between the smallest and the largest dim_z; the order between says
        # whether it falls at every step.
        n = min((len(r["curve"]) for _, runs in groups for r in runs), default=0)
        mid = n // 2
        step = records[0]["curve"][mid]["iteration"] if records and n else 0
        at_mid = sorted((s.value, [claims.at_evaluation(r, mid) for r in runs]) for s, runs in groups)
        at_mid = [(v, values) for v, values in at_mid if math.isfinite(mean_std(values)[0])]
        measured = f"FID at step {step}: " + ", ".join(f"dim_z {v} {claims.ms(x)}" for v, x in at_mid)
        if len(at_mid) < 2:
            holds = claims.NO
        else:
            (small, fid_small), (large, fid_large) = at_mid[0], at_mid[-1]
            means = [mean_std(x)[0] for _, x in at_mid]
            falling = all(b < a for a, b in zip(means, means[1:]))
            if claims.clearly_lower(fid_large, fid_small) == claims.YES:
                order = "lower at every larger dim_z" if falling else "but not in order between"
                holds = f"{claims.YES}: dim_z {large} clearly below dim_z {small}, {order}"
            elif claims.clearly_lower(fid_small, fid_large) == claims.YES:
                holds = f"{claims.NO}: dim_z {small} clearly below dim_z {large}"
            else:
                holds = f"{claims.UNRESOLVED}: dim_z {large} and dim_z {small} inside the seed stds"
        first = claims.Claim(faster, fig_faster, measured, holds, command)
        measured, holds = claims.best_of(groups, self.default_label)
        return [first, claims.Claim(best, fig_best, f"final FID: {measured}", holds, command)]


STUDY = DimZStudy()
