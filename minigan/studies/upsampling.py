"""`minigan study upsampling`: upsample + conv (the paper's generator) against transposed convolutions
(the DC-GAN baseline), everything else identical (the paper's Figures 6-8).

Per arm: Loss_D and Loss_G overlaid, FID, checkerboard energy, bone-length consistency and joint
speed over training, pseudo-images and decoded poses at matched steps, and the number of steps each
arm needs to reach a FID threshold (the paper: the transposed-conv model needs ~5x more epochs,
349 against 69, to reach the same losses). The threshold is `THRESHOLD_FACTOR` x the upsample
arm's final class-average FID (mean over seeds), so every arm is judged by the paper model's
own end point.
"""

import math

import numpy as np

from minigan.metrics import checkerboard_energy
from minigan.studies import claims, figures, pictures
from minigan.studies.runner import Setting, Sizes, Study, train_gan
from minigan.studies.stats import fmt, mean_std, separation
from minigan.train.presets import GENERATORS

THRESHOLD_FACTOR = 1.25
METRICS = (
    ("fid_average", "FID, class average"),
    ("checkerboard", "checkerboard energy"),
    ("bone_std_cm", "bone length std (cm)"),
    ("mean_mps", "mean joint speed (m/s)"),
    ("accuracy", "recognition accuracy"),
)


def steps_to_reach(record, threshold, key="fid_average"):
    """The first evaluated step at which `key` <= threshold; NaN when the run never gets there."""
    for point in record["curve"]:
        value = point.get(key)
        if value is not None and math.isfinite(value) and value <= threshold:
            return float(point["iteration"])
    return float("nan")


class UpsamplingStudy(Study):
    name = "upsampling"
    title = "Upsample + conv against transposed convolution (Figures 6-8)"
    figure = "Figures 6-8, section 4.3"
    claim = (
        "The paper's upsample + conv generator converges much faster than the DC-GAN's transposed "
        "convolutions (the baseline needs 349 epochs to reach the losses of 69) and leaves no "
        "checkerboard in "
        "its pseudo-images; the baseline's checkerboards become deformed, jerky skeletons."
    )
    values = GENERATORS
    quick_values = GENERATORS
    # 2 arms x 3 seeds x 1500 steps: ~26 min of training (the transposed-conv arm steps ~35% faster),
    # ~30 min with evaluations and snapshots.
    full = Sizes(steps=1500)

    def parse_value(self, text):
        return self._choice(text, GENERATORS, "generators")

    def setting(self, value):
        return Setting(name=value, label=value, overrides={"generator": value}, value=value)

    def run(self, ctx, setting, seed, run_dir):
        return train_gan(ctx, setting, seed, run_dir, keep_snapshots=True)

    def summarize(self, ctx, records):
        settings = self.settings(ctx)
        groups = figures.by_setting(records, settings)
        out = ctx.out
        ref_runs = next((runs for s, runs in groups if s.name == "upsample"), groups[0][1])
        ref_final, _ = mean_std([r["final"]["fid_average"] for r in ref_runs])
        threshold = THRESHOLD_FACTOR * ref_final
        rows = []
        reached = {}
        for s, runs in groups:
            for key, name in METRICS:
                rows.append((s.label, f"final {name}", [r["final"].get(key) for r in runs]))
            reached[s.name] = [steps_to_reach(r, threshold) for r in runs]
            rows.append((s.label, f"steps to FID <= {fmt(threshold)}", reached[s.name]))
        real = ctx.measure.real or {}
        paths = [
            figures.loss_figure(
                [(s.label, runs) for s, runs in groups],
                lambda r: out / "runs" / r["setting"] / f"seed_{r['seed']}",
                out / "losses.png",
            ),
            figures.curves_figure([(s.label, runs) for s, runs in groups], METRICS[:4], out / "curves.png"),
        ]
        run_dirs = [(s.label, out / "runs" / s.name / "seed_0") for s, runs in groups if runs]
        grid = pictures.images_at_steps(run_dirs, out / "images_at_steps.png", energy=checkerboard_energy)
        paths += [p for p in (grid,) if p is not None]
        real_row = [("real (test split)", pictures.real_sequence(ctx.dataset))]
        paths.append(pictures.pose_strips(real_row + run_dirs, out / "skeletons.png"))
        body = [
            "## Reading",
            "",
            f"Real test data: checkerboard energy {fmt(real.get('checkerboard'))}, bone length std "
            f"{fmt(real.get('bone_std_cm'))} cm, mean joint speed {fmt(real.get('mean_mps'))} m/s.",
            "",
            f"FID threshold: {THRESHOLD_FACTOR} x the upsample arm's final class-average FID = "
            f"{fmt(threshold)}. "
            + self.verdict(groups, reached),
        ]
        return rows, "\n".join(body), paths

    claim_texts = (
        ("upsample + conv leaves no checkerboard; transposed convolution does", "Fig. 7"),
        ("transposed convolution needs ~5x more training to get there", "Fig. 6, 8"),
        ("the checkerboards become deformed, jerky skeletons", "Fig. 8"),
    )

    def claims(self, ctx, records):
        runs = {s.name: rs for s, rs in figures.by_setting(records, self.settings(ctx))}
        up, ct = runs.get("upsample", []), runs.get("convtranspose", [])
        (board, fig_board), (speed, fig_speed) = self.claim_texts[:2]
        command = f"minigan study {self.name}"
        if not up or not ct:
            return []
        e_up = [r["final"]["checkerboard"] for r in up]
        e_ct = [r["final"]["checkerboard"] for r in ct]
        real = (ctx.measure.real or {}).get("checkerboard")
        first = claims.Claim(
            board,
            fig_board,
            f"checkerboard energy: upsample {claims.ms(e_up)}, transposed {claims.ms(e_ct)} "
            f"(real data {fmt(real)})",
            claims.clearly_lower(e_up, e_ct),
            command,
        )
        up_ref, _ = mean_std([r["final"]["fid_average"] for r in up])
        threshold = THRESHOLD_FACTOR * up_ref
        s_up = [steps_to_reach(r, threshold) for r in up]
        s_ct = [steps_to_reach(r, threshold) for r in ct]
        n_ct = sum(math.isfinite(v) for v in s_ct)
        measured = (
            f"steps to FID ≤ {fmt(threshold)}: upsample {claims.ms(s_up, '.0f')}, transposed "
            f"{claims.ms(s_ct, '.0f')}"
            f" ({n_ct} of {len(s_ct)} seeds got there in {ctx.sizes.steps} steps)"
        )
        if n_ct == 0:
            holds = f"{claims.YES}: the transposed arm never got there within the budget"
        else:
            m_up, _ = mean_std(s_up)
            m_ct, _ = mean_std(s_ct)
            ratio = fmt(m_ct / m_up) if m_up else "-"
            # A seed that never got there is slower than any that did: count it at the budget.
            s_ct_bounded = [v if math.isfinite(v) else float(ctx.sizes.steps) for v in s_ct]
            word = claims.clearly_lower(s_up, s_ct_bounded)
            holds = f"{word} ({ratio}x; paper ~5x)" if word != claims.NO else f"{claims.NO} ({ratio}x)"
        second = claims.Claim(speed, fig_speed, measured, holds, command)
        return [first, second, self._skeleton_claim(up, ct, real_motion=ctx.measure.real or {})]

    def _skeleton_claim(self, up, ct, real_motion):
        """Deformed: bone lengths that vary more over time. Jerky: joint speeds further from the data's."""
        text, figure = self.claim_texts[2]
        bones = {arm: [r["final"]["bone_std_cm"] for r in runs] for arm, runs in (("up", up), ("ct", ct))}
        speed = {arm: [r["final"]["mean_mps"] for r in runs] for arm, runs in (("up", up), ("ct", ct))}
        real_speed = real_motion.get("mean_mps", float("nan"))
        off = {arm: [abs(v - real_speed) for v in values] for arm, values in speed.items()}
        deformed = claims.clearly_lower(bones["up"], bones["ct"])
        jerky = claims.clearly_lower(off["up"], off["ct"])
        measured = (
            f"bone length std: upsample {claims.ms(bones['up'])} cm, transposed {claims.ms(bones['ct'])} cm "
            f"(real {fmt(real_motion.get('bone_std_cm'))}); mean joint speed: upsample "
            f"{claims.ms(speed['up'])}, transposed {claims.ms(speed['ct'])} m/s (real {fmt(real_speed)})"
        )
        if deformed == jerky:
            holds = f"{deformed} (bone lengths and joint speeds agree)"
        else:
            holds = f"{claims.PARTLY}: deformed {deformed}, jerky {jerky}"
        return claims.Claim(text, figure, measured, holds, f"minigan study {self.name}")

    def verdict(self, groups, reached):
        finals = {s.name: mean_std([r["final"]["checkerboard"] for r in runs]) for s, runs in groups}
        text = []
        if "upsample" in reached and "convtranspose" in reached:
            up = np.nanmean(reached["upsample"]) if np.isfinite(reached["upsample"]).any() else float("nan")
            ct = reached["convtranspose"]
            n_ct = int(np.isfinite(ct).sum())
            if n_ct:
                ratio = np.nanmean(ct) / up if up else float("nan")
                text.append(
                    f"The transposed-conv arm reached it in {n_ct} of {len(ct)} seeds, after "
                    f"{fmt(np.nanmean(ct), '.0f')} steps on average against {fmt(up, '.0f')} ({fmt(ratio)}x; "
                    "paper ~5x)."
                )
            else:
                text.append(
                    f"The transposed-conv arm never reached it in {len(ct)} seeds "
                    f"(the upsample arm: after {fmt(up, '.0f')} steps on average)."
                )
            fu, fc = (mean_std([r["final"]["fid_average"] for r in runs]) for s, runs in groups
                      if s.name in ("upsample", "convtranspose"))
            text.append(
                f"Final class-average FID: upsample {fmt(fu[0])} ± {fmt(fu[1])}, transposed conv "
                f"{fmt(fc[0])} ± {fmt(fc[1])} ({separation(fu[0], fu[1], fc[0], fc[1], len(ct))}); "
                "the checkerboard energy, bone lengths and joint speeds are in the claims above."
            )
            cu, cc = finals["upsample"], finals["convtranspose"]
            text.append(
                f"Final checkerboard energy: upsample {fmt(cu[0])} ± {fmt(cu[1])}, transposed conv "
                f"{fmt(cc[0])} ± {fmt(cc[1])} ({fmt(cc[0] / cu[0] if cu[0] else float('nan'))}x)."
            )
        return " ".join(text)


STUDY = UpsamplingStudy()
