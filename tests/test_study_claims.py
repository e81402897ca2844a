"""The verdicts of `minigan study` (one rule for every claim) and the README table made from them."""

import json
import pathlib
from types import SimpleNamespace

import pytest

from minigan.studies import STUDIES, claims
from minigan.studies.readme_table import BEGIN, END, replace_table, rows
from minigan.studies.runner import Sizes

ROOT = pathlib.Path(__file__).resolve().parent.parent


@pytest.mark.parametrize(
    "a, b, verdict",
    [
        ([1.0, 1.1, 0.9], [3.0, 3.1, 2.9], claims.YES),  # apart by far more than the stds
        ([1.0, 2.0, 3.0], [2.0, 3.0, 4.0], claims.UNRESOLVED),  # lower, inside the stds
        ([3.0, 3.1, 2.9], [1.0, 1.1, 0.9], claims.NO),  # higher
        ([1.0], [3.0], claims.UNRESOLVED),  # one seed: no spread to judge by
        ([float("nan")] * 3, [1.0, 2.0, 3.0], claims.NO),  # nothing finite
    ],
)
def test_clearly_lower(a, b, verdict):
    assert claims.clearly_lower(a, b) == verdict


def ctx_stub(steps=100, real=None):
    measure = SimpleNamespace(real=real)
    return SimpleNamespace(values=None, quick=False, sizes=Sizes(steps=steps), measure=measure)


def record(setting, final, curve=()):
    return {"setting": setting, "final": final, "curve": list(curve)}


def fid_curve(*points):
    return [{"iteration": i, "fid_average": f, "accuracy": 0.5} for i, f in points]


def test_upsampling_claims_follow_the_measurements():
    study = STUDIES["upsampling"]
    up = [record("upsample", {"checkerboard": e, "fid_average": 100.0, "bone_std_cm": 2.0 + e,
                              "mean_mps": 0.3 + e}, fid_curve((0, 900), (20, 110), (40, 100)))
          for e in (1e-4, 2e-4, 1.5e-4)]
    ct = [record("convtranspose", {"checkerboard": e, "fid_average": 300.0, "bone_std_cm": 3.0 + e,
                                   "mean_mps": 0.3 + e}, fid_curve((0, 900), (40, 400), (100, 120)))
          for e in (0.3, 0.35, 0.4)]
    real = {"checkerboard": 1e-4, "mean_mps": 0.3, "bone_std_cm": 0.9}
    board, speed, skeleton = study.claims(ctx_stub(real=real), up + ct)
    # Bones vary more, joints move further from the data's speed (0.65-0.7 against 0.3): both hold.
    assert skeleton.holds == "yes (bone lengths and joint speeds agree)", skeleton.holds
    assert board.holds == claims.YES and "transposed 0.35 ± 0.05" in board.measured
    # Threshold 125: the upsample arm gets there at step 20, the transposed arm at 100 (5x).
    assert speed.holds == "yes (5x; paper ~5x)" and "3 of 3 seeds" in speed.measured
    # The same energies swapped: the claim fails.
    swapped = [dict(r, setting="convtranspose") for r in up] + [dict(r, setting="upsample") for r in ct]
    board, _, skeleton = study.claims(ctx_stub(real=real), swapped)
    assert board.holds == claims.NO and skeleton.holds == "no (bone lengths and joint speeds agree)"


def test_sweep_claims_name_the_winner():
    batch = STUDIES["batch"]
    finals = {16: (150, 160, 155), 32: (140, 150, 145), 64: (100, 104, 102), 128: (170, 180, 175)}
    recs = [record(f"batch_size_{b}", {"fid_average": f}) for b, fs in finals.items() for f in fs]
    (claim,) = batch.claims(ctx_stub(), recs)
    assert claim.holds == claims.YES and claim.measured.startswith("final FID: batch 64 102 ± 2")
    finals[32] = (90, 95, 92)
    recs = [record(f"batch_size_{b}", {"fid_average": f}) for b, fs in finals.items() for f in fs]
    assert batch.claims(ctx_stub(), recs)[0].holds == "no: batch 32 has the lowest final class-average FID"
    lr = STUDIES["lr"]
    close = [record(f"lr_{v:g}", {"fid_average": f}) for v in lr.values for f in (100, 130, 115)]
    assert lr.claims(ctx_stub(), close)[0].holds.startswith(claims.YES)
    far = [record(f"lr_{v:g}", {"fid_average": f}) for v in lr.values[1:] for f in (300, 310, 305)]
    apart = close[:3] + far
    assert lr.claims(ctx_stub(), apart)[0].holds.startswith(claims.NO)


def test_latent_and_augment_claims():
    latent = STUDIES["latent"]
    steer = [{"latent": {"range_deg": [5.0, 60.0, 4.0, 6.0, 3.0], "corr": [0.1, -0.95, 0.2, 0.0, 0.1]}}] * 3
    assert latent.claims(ctx_stub(), steer)[0].holds.startswith(claims.YES)
    flat = [{"latent": {"range_deg": [5.0, 6.0, 4.0, 6.0, 3.0], "corr": [0.1, 0.9, 0.2, 0.0, 0.1]}}] * 3
    assert latent.claims(ctx_stub(), flat)[0].holds.startswith(claims.NO)
    augment = STUDIES["augment"]
    gains = {5: (0.2, 0.25, 0.22), 10: (0.0, 0.05, -0.05), 20: (-0.2, -0.25, -0.22), 40: (0.0, 0.0, 0.01)}
    recs = [{"setting": f"k_{k}", "augment": {"gain": g}} for k, gs in gains.items() for g in gs]
    ctx = SimpleNamespace(values=None, quick=False, dataset=SimpleNamespace(num_classes=10),
                          base=SimpleNamespace(batch_size=64))
    (claim,) = augment.claims(ctx, recs)
    assert claim.holds == "yes at k = 5; it hurts at k = 20"


def test_readme_table_is_written_from_the_committed_results():
    readme = (ROOT / "README.md").read_text()
    assert BEGIN in readme and END in readme
    assert replace_table(readme, ROOT / "results") == readme, "run: python scripts/update_readme_results.py"


def test_readme_table_uses_full_size_results_only(tmp_path):
    for name, quick in (("lr", True), ("batch", False)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "study.json").write_text(json.dumps({"quick": quick}))
        claims.write_claims(tmp_path / name / "claims.json",
                            [claims.Claim("c", "Fig. X", f"measured {name}", "yes", f"minigan study {name}")])
    table = "\n".join(rows(tmp_path))
    assert "measured batch" in table and "measured lr" not in table
    assert "| at the end, the four learning rates reach similar FIDs | Fig. 10 | pending |" in table
    every_claim = sum(len(s.claim_texts) for s in STUDIES.values())
    assert len(rows(tmp_path)) == 2 + every_claim  # batch's one claim: one measured row instead of pending


def test_dim_z_claims_read_the_middle_of_the_runs():
    dim_z = STUDIES["dim-z"]

    def runs(mid_by_dim, final_by_dim, seed_offsets=(0.0, 1.0, 2.0)):
        return [
            record(f"dim_z_{d}", {"fid_average": final_by_dim[d] + k},
                   fid_curve((0, 900), (50, mid_by_dim[d] + k), (100, final_by_dim[d] + k)))
            for d in dim_z.values
            for k in seed_offsets
        ]

    ordered = runs({5: 400, 10: 300, 30: 200, 100: 150}, {5: 90, 10: 80, 30: 70, 100: 50})
    faster, best = dim_z.claims(ctx_stub(), ordered)
    assert faster.measured.startswith("FID at step 50: dim_z 5 401") and faster.holds.startswith(claims.YES)
    assert best.holds == claims.YES
    small_wins = runs({5: 100, 10: 300, 30: 200, 100: 150}, {5: 40, 10: 80, 30: 70, 100: 50})
    faster, best = dim_z.claims(ctx_stub(), small_wins)
    assert faster.holds.startswith(claims.NO) and best.holds.startswith("no: dim_z 5 has the lowest")
    # Lower means inside the seed stds are not a verdict either way, whichever setting leads.
    close = runs({5: 150, 10: 300, 30: 200, 100: 170}, {5: 60, 10: 80, 30: 70, 100: 75},
                 seed_offsets=(0.0, 30.0, 60.0))
    faster, best = dim_z.claims(ctx_stub(), close)
    assert faster.holds == "not resolved: dim_z 100 and dim_z 5 inside the seed stds", faster.holds
    assert "± 30" in faster.measured
    assert best.holds == "not resolved: dim_z 5 is lowest, dim_z 100 inside the seed stds", best.holds
