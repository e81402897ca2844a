"""`minigan study`: every distinct code path end to end in --quick mode, resuming, and bad input.

The studies share one small prepared dataset (10 samples per action) passed with --data, so the
synthetic motions are made once for the whole file.
"""

import csv
import dataclasses
import json
import re

import numpy as np
import pytest

from minigan.classifier import Classifier, shipped_classifier_path
from minigan.cli import main
from minigan.data.dataset import PseudoImageDataset
from minigan.data.prepare import prepare_synthetic
from minigan.studies import STUDIES
from minigan.studies.augment import few_shot
from minigan.studies.latent import coordinate_effects, facing_angle
from minigan.studies.measure import Measure
from minigan.studies.order import reorder_dataset
from minigan.studies.stats import mean_std
from minigan.studies.training import evaluation_steps
from minigan.studies.upsampling import steps_to_reach


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    path = tmp_path_factory.mktemp("study-data") / "synthetic.npz"
    prepare_synthetic(n_per_class=10, progress=False).save(path)
    return str(path)


def study(capsys, name, out, data, *extra):
    code = main(["study", name, "--quick", "--out", str(out), "--data", data, "--no-progress", *extra])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def check_written(out_text, out_dir, figures):
    written = re.findall(r"^wrote (.+)$", out_text, flags=re.M)
    names = {p.rsplit("/", 1)[-1] for p in written}
    assert {"summary.md", "summary.csv"} <= names and set(figures) <= names, names
    for p in written:
        assert (out_dir / p.rsplit("/", 1)[-1]).is_file(), p
    md = (out_dir / "summary.md").read_text()
    assert "Quick mode" in md and "minigan study" in md and "min of wall time" in md
    assert "Why this may differ" not in md  # a quick run measures nothing, so nothing to explain
    for fig in figures:
        assert f"({fig})" in md  # every figure is shown in the summary
    with open(out_dir / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert rows and {"setting", "metric", "mean", "std", "seed_0"} <= set(rows[0])
    return md, rows


@pytest.mark.parametrize(
    "name, figures",
    [
        ("batch", ["losses.png", "fid_curves.png", "final_fid.png"]),
        ("upsampling", ["losses.png", "curves.png", "images_at_steps.png", "skeletons.png"]),
        ("order", ["losses.png", "curves.png", "skeletons.png"]),
        ("latent", ["angle_per_coordinate.png", "pose_strip.png"]),
        ("snapshots", ["fid_per_class.png", "samples_early.png", "samples_best.png"]),
        ("augment", ["accuracy.png"]),
    ],
)
def test_quick_study_end_to_end(capsys, tmp_path, data, name, figures):
    # snapshots' claim correlates FID with accuracy over a run: it needs 3 evaluations after the start
    extra = ["--evaluations", "3"] if name == "snapshots" else []
    code, out, err = study(capsys, name, tmp_path / name, data, *extra)
    assert code == 0, err
    md, rows = check_written(out, tmp_path / name, figures)
    # The paper's claims this study measures: in the summary and in claims.json, in claim_texts' order
    found = json.loads((tmp_path / name / "claims.json").read_text())
    assert [c["claim"] for c in found] == [c for c, _ in STUDIES[name].claim_texts]
    assert all(c["measured"] and c["holds"] for c in found)
    assert "## The paper's claims, measured here" in md and found[0]["holds"] in md
    settings = json.loads((tmp_path / name / "study.json").read_text())["settings"]
    for s in settings:
        record = json.loads((tmp_path / name / "runs" / s / "seed_0" / "run.json").read_text())
        assert record["config"]["seed"] == 0 and record["curve"][0]["iteration"] == 0
    if name == "batch":
        # equal samples seen: batch 4 takes twice the steps of batch 8 for the same samples
        seen = {
            r["label"]: r
            for r in (
                json.loads((tmp_path / name / "runs" / s / "seed_0" / "run.json").read_text())
                for s in settings
            )
        }
        assert seen["batch 4"]["samples_seen"] == seen["batch 8"]["samples_seen"]
        assert seen["batch 4"]["steps"] == 2 * seen["batch 8"]["steps"]
    if name == "upsampling":
        energy = {r["setting"]: float(r["mean"]) for r in rows if r["metric"] == "final checkerboard energy"}
        assert set(energy) == {"upsample", "convtranspose"}


def test_finished_runs_are_skipped_and_other_configurations_refused(capsys, tmp_path, data):
    from minigan.data.dataset import PseudoImageDataset

    ds = PseudoImageDataset.load(data)
    data = str(ds.save(tmp_path / "data.npz"))  # a copy, rewritten below
    out = tmp_path / "lr"
    small = ["--settings", "2e-4", "--steps", "4", "--evaluations", "1"]
    assert study(capsys, "lr", out, data, *small)[0] == 0
    code, text, _ = study(capsys, "lr", out, data, *small)
    assert code == 0 and text.count("done, skipped") == 1 and "training in" not in text
    # a folder made before an option existed records no value for it: read as the option's default
    record = json.loads((out / "study.json").read_text())
    original = json.dumps(record)
    del record["base"]["d_mismatch"]
    (out / "study.json").write_text(json.dumps(record))
    code, text, _ = study(capsys, "lr", out, data, *small)
    assert code == 0 and text.count("done, skipped") == 1 and "training in" not in text
    record["base"]["d_mismatch"] = 1.0  # but a recorded value other than the default is another base
    (out / "study.json").write_text(json.dumps(record))
    code, _, err = study(capsys, "lr", out, data, *small)
    assert code == 2 and "(differs in base)" in err
    (out / "study.json").write_text(original)
    code, _, err = study(capsys, "lr", out, data, "--settings", "2e-4", "--steps", "5", "--evaluations", "1")
    assert (
        code == 2 and "another configuration" in err and "sizes" in err and len(err.strip().splitlines()) == 1
    )
    code, _, err = study(capsys, "lr", out, data, "--settings", "1e-3", "--steps", "4", "--evaluations", "1")
    assert code == 2 and "settings" in err
    # other data under the same path is another configuration too
    dataclasses.replace(ds, images=ds.images * 0.5).save(data)
    code, _, err = study(capsys, "lr", out, data, *small)
    assert code == 2 and "(differs in data_fingerprint)" in err
    ds.save(data)
    # more seeds extend the study: only the new run trains
    code, text, _ = study(capsys, "lr", out, data, *small, "--seeds", "2")
    assert code == 0 and text.count("done, skipped") == 1 and text.count("training in") == 1
    assert "seed 1" in (out / "summary.md").read_text()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["nonsense"], "unknown study 'nonsense'"),
        (["dim-z", "--settings", "0", "5"], "dim_z must be at least 1"),
        (["batch", "--settings", "1000"], "batch size 1000 is larger than the 80 training samples"),
        (["lr", "--settings", "fast"], "expects float values"),
        (["augment", "--settings", "1"], "k must be at least 2"),
    (["augment", "--settings", "2", "9"], "k = 9 but a class has only 8 training samples"),
        (["latent", "--settings", "3"], "takes no --settings"),
    ],
)
def test_bad_input_is_one_line(capsys, tmp_path, data, argv, message):
    code = main(["study", *argv[:1], "--quick", "--out", str(tmp_path / "x"), "--data", data, *argv[1:]])
    err = capsys.readouterr().err
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "x" / "runs").exists()  # refused before any training


def test_full_mode_needs_three_seeds_and_list_shows_every_study(capsys, tmp_path):
    code = main(["study", "lr", "--seeds", "1", "--out", str(tmp_path / "lr")])
    assert code == 2 and "at least 3 seeds" in capsys.readouterr().err
    assert main(["study", "--list"]) == 0
    listing = capsys.readouterr().out
    for name in STUDIES:
        assert re.search(rf"^{re.escape(name)}\s", listing, flags=re.M), name
    assert set(STUDIES) == {"upsampling", "order", "lr", "batch", "dim-z", "latent", "snapshots", "augment"}
    for s in STUDIES.values():
        assert s.estimate_minutes(s.full) <= 45, s.name  # each full study fits the 45-minute budget


def test_evaluation_steps_spread_over_the_budget():
    assert evaluation_steps(100, 4) == [25, 50, 75, 100]
    assert evaluation_steps(3, 8) == [1, 2, 3]


def test_steps_to_reach_and_mean_std():
    record = {
        "curve": [
            {"iteration": 0, "fid_average": 9.0},
            {"iteration": 50, "fid_average": 4.0},
            {"iteration": 100, "fid_average": 2.0},
        ]
    }
    assert steps_to_reach(record, 4.5) == 50 and np.isnan(steps_to_reach(record, 1.0))
    m, s = mean_std([1.0, 3.0, float("nan")])
    assert m == 2.0 and s == pytest.approx(np.sqrt(2.0))


def test_facing_angle_and_coordinate_effects():
    seqs = np.zeros((3, 2, 25, 3))
    for i, deg in enumerate((0.0, 30.0, -45.0)):
        a = np.radians(deg)
        seqs[i, 0, 16] = [0.1 * np.cos(a), 0.0, 0.1 * np.sin(a)]  # right hip
        seqs[i, 0, 12] = -seqs[i, 0, 16]  # left hip
    np.testing.assert_allclose(facing_angle(seqs), [0.0, 30.0, -45.0], atol=1e-9)
    values = np.linspace(-1, 1, 5)
    angles = np.zeros((2, 3, 5))
    angles[1] = 20.0 * values  # coordinate 1 turns the body by 40 degrees over [-1, 1]
    corr, span = coordinate_effects(angles, values)
    np.testing.assert_allclose(corr, [0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(span, [0.0, 40.0], atol=1e-12)


def test_reorder_and_few_shot(data):
    from minigan.data.dataset import PseudoImageDataset

    ds = PseudoImageDataset.load(data)
    plain = reorder_dataset(ds, "plain")
    assert plain.order == "plain" and plain.images.shape == ds.images.shape
    # The same motions: re-encoding the decoded TSSI skeletons adds less than the plain format itself
    # loses (its 25 columns stretched to 64 and back), measured against the plain data made directly.
    direct = prepare_synthetic(n_per_class=10, progress=False, order="plain")
    tssi_seqs, direct_seqs = ds.decode(ds.images[:16]), direct.decode(direct.images[:16])
    added = np.linalg.norm(plain.decode(plain.images[:16]) - direct_seqs, axis=-1).mean()
    own_loss = np.linalg.norm(direct_seqs - tssi_seqs, axis=-1).mean()
    assert added < own_loss, (added, own_loss)
    few = few_shot(ds, 3, seed=0)
    assert np.all(np.bincount(few.labels[few.is_train]) == 3)
    assert int((~few.is_train).sum()) == int((~ds.is_train).sum())  # the whole test split is kept
    assert len(few.names) == len(few)  # the sample names follow the samples they name


def test_measure_recognises_real_data_among_the_datasets_own_classes(data):
    # The shipped classifier knows more actions than the study's data: its predictions must be
    # restricted to the data's classes, in the data's order, or accuracy compares two index spaces
    # (it once read 0.0-0.03 on generated samples and on real ones alike).
    ds = PseudoImageDataset.load(data)
    classifier = Classifier.load(shipped_classifier_path())
    assert len(classifier.meta["actions"]) > ds.num_classes
    real = Measure(ds, classifier, n_per_class=2).real
    assert real["accuracy"] >= 0.9, real["accuracy"]
