"""`minigan study batch`: the batch size, compared at equal samples seen (the paper's Figure 11)."""

from minigan.studies import claims, figures
from minigan.studies.runner import Sizes
from minigan.studies.sweep import SweepStudy, samples_seen_text


class BatchStudy(SweepStudy):
    name = "batch"
    title = "Batch size at equal samples seen (Figure 11)"
    figure = "Figure 11, section 4.5"
    claim = (
        "The paper trains with batch 16, 32, 64 and 128 for the same epochs: small batches give "
        "smoother losses "
        "and an easier discriminator, and FID converges clearly best with batch 64."
    )
    field = "batch_size"
    kind = int
    default_label = "batch 64"
    xlabel = "batch size"
    values = (16, 32, 64, 128)
    quick_values = (4, 8)
    samples_budget = True
    # Equal samples seen: 800 steps at batch 64 = 51,200 samples per run, whatever the batch; the cost
    # per sample is about constant (~3 ms), so 12 runs take ~31 min, ~36 min with evaluations.
    full = Sizes(steps=800)

    def label(self, value):
        return f"batch {value:d}"

    def reading(self, ctx, groups):
        return (
            "Every run sees the same number of samples (the budget's steps x the base batch 64, rounded "
            "to whole "
            "epochs), as the paper's equal epochs do, so a batch of 16 takes 4x the steps of 64: "
            + samples_seen_text(groups)
            + ". The averaged generator's decay is per step, so at batch 128 it "
            "averages over twice the samples it does at 64."
        )


    differs = (
        "its runs see 200 NTU epochs (~11 million samples) where each run here sees 51,200, so at equal "
        "samples the largest batch gets only 400 steps, and the miniature model's FID is still falling "
        "there (see the curves): at this budget the number of steps weighs more than the batch's "
        "statistics. The seed stds are as large as the gaps between batch 16, 32 and 64."
    )

    claim_texts = (("batch 64 gives clearly the best FID (equal samples seen)", "Fig. 11"),)

    def claims(self, ctx, records):
        measured, holds = claims.best_of(figures.by_setting(records, self.settings(ctx)), self.default_label)
        text, figure = self.claim_texts[0]
        return [claims.Claim(text, figure, f"final FID: {measured}", holds, f"minigan study {self.name}")]


STUDY = BatchStudy()
