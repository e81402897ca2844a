"""`minigan study lr`: the learning rate of both Adams (the paper's Figure 10)."""

from minigan.studies import claims, figures
from minigan.studies.runner import Sizes
from minigan.studies.sweep import SweepStudy


class LearningRateStudy(SweepStudy):
    name = "lr"
    title = "Learning rate (Figure 10)"
    figure = "Figure 10, section 4.5"
    claim = (
        "The paper trains with lr 1e-3, 5e-4, 2e-4 and 1e-4: the smaller rates' losses converge faster, the "
        "larger ones reach their lowest FID at epoch 150 and rise after, and at epoch 200 all four FIDs "
        "are close."
    )
    field = "lr"
    default_label = "lr 0.0002"
    xlabel = "learning rate"
    values = (1e-3, 5e-4, 2e-4, 1e-4)
    quick_values = (1e-3, 2e-4)
    # 4 settings x 3 seeds x 800 steps: ~31 min of training at ~0.19 s per step, ~36 min with evaluations.
    full = Sizes(steps=800)

    def reading(self, ctx, groups):
        return (
            "Same steps for every rate. The miniature trains for ~1 NTU epoch's worth of steps, not 200 "
            "epochs, so "
            "this compares the early phase: a larger rate moves further in the same steps, and the paper's "
            "late-training rise of FID at high rates cannot show."
        )


    claim_texts = (("at the end, the four learning rates reach similar FIDs", "Fig. 10"),)

    def claims(self, ctx, records):
        measured, holds = claims.all_similar(figures.by_setting(records, self.settings(ctx)))
        text, figure = self.claim_texts[0]
        return [claims.Claim(text, figure, f"final FID: {measured}", holds, f"minigan study {self.name}")]

STUDY = LearningRateStudy()
