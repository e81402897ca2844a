"""evaluate_generator, the training hook, the table, the FID plot and `minigan evaluate` on tiny data."""
import json

import numpy as np
import pytest

from minigan.classifier import Classifier
from minigan.evaluate import (
    RealReference,
    evaluate_generator,
    evaluator,
    flatten_results,
    format_table,
    plot_fid_curves,
)
from minigan.metrics import feature_statistics, fid
from minigan.nn import Module
from minigan.sampling import generate_images

ACTIONS = [8, 23, 24]


@pytest.fixture(scope="module")
def data():
    from minigan.data.prepare import prepare_synthetic

    # 10 per class: 8 train, 2 test.
    return prepare_synthetic(n_per_class=10, progress=False, actions=ACTIONS)


@pytest.fixture(scope="module")
def classifier(data):
    from minigan.classifier import train_classifier

    return train_classifier(data, epochs=2, batch_size=8, width=4, feature_dim=5, seed=1, progress=False)


class ReplayGenerator(Module):
    """A 'generator' that returns the real training images of each requested class, in turn."""

    def __init__(self, dataset):
        super().__init__()
        train = dataset.split("train")
        self.by_class = [train.by_class(c) for c in range(dataset.num_classes)]
        self.dim_z, self.dtype = 2, np.float32
        self.served = np.zeros(dataset.num_classes, np.int64)

    def forward(self, z, labels):
        out = []
        for label in labels:  # a test double: clarity over speed
            imgs = self.by_class[label]
            out.append(imgs[self.served[label] % len(imgs)])
            self.served[label] += 1
        return np.stack(out)


def test_replaying_the_training_set_gives_zero_fid(data, classifier):
    n_train = int(np.sum(data.is_train)) // data.num_classes  # 8: every class has the same count
    results = evaluate_generator(ReplayGenerator(data), data, classifier, n_per_class=n_train, seed=0)
    gen = results["generated"]
    np.testing.assert_allclose(gen["fid"]["per_class"], 0.0, atol=1e-6)
    assert gen["fid"]["total"] == pytest.approx(0.0, abs=1e-6)
    assert gen["fid"]["average"] == pytest.approx(0.0, abs=1e-6)
    train_pred = classifier.predict(data.split("train").images)
    assert gen["accuracy"]["overall"] == pytest.approx(np.mean(train_pred == data.split("train").labels))


def test_tiny_generator_results_structure(data, classifier):
    from minigan.models import Generator

    G = Generator(dim_z=8, num_classes=3, width=8, rng=np.random.default_rng(0))
    results = evaluate_generator(G, data, classifier, n_per_class=6, seed=4)
    assert [c["action"] for c in results["classes"]] == ACTIONS
    for side in ("generated", "real"):
        r = results[side]
        assert len(r["fid"]["per_class"]) == 3 and len(r["accuracy"]["per_class"]) == 3
        motion = r["motion"]
        values = [r["fid"]["total"], r["diversity"], r["multimodality"], motion["bone_std_cm"],
                  motion["mean_mps"], motion["p95_mps"]]
        assert all(np.isfinite(v) and v >= 0 for v in values), values
        # An untrained generator draws every joint at nearly one point: zero-length bones have no CV.
        assert np.isnan(motion["bone_cv"]) or motion["bone_cv"] >= 0
    assert results["generated"]["samples"] == 18 and results["real"]["samples"] == 6
    # One per-class FID recomputed from its definition, outside `evaluate`: the features of the generated
    # class-1 images (the same z draws) against those of the real class-1 training images.
    labels = np.repeat(np.arange(3), 6)
    fake = classifier.features(classifier.adapt(generate_images(G, labels, seed=4), data.scaler))
    train = data.split("train")
    real = classifier.features(classifier.adapt(train.by_class(1), data.scaler))
    expected = fid(*feature_statistics(fake[labels == 1]), *feature_statistics(real))
    assert results["generated"]["fid"]["per_class"][1] == pytest.approx(expected, rel=1e-9, abs=1e-9)
    # An untrained generator is far from the data: its FID is above the real-vs-real floor.
    assert results["generated"]["fid"]["total"] > results["real"]["fid"]["total"]
    # Reproducible from the seed.
    again = evaluate_generator(G, data, classifier, n_per_class=6, seed=4)
    assert json.dumps(again, sort_keys=True) == json.dumps(results, sort_keys=True)
    json.dumps(results)  # JSON-ready: no numpy scalars
    table = format_table(results)
    assert "A023" in table and "FID, whole dataset" in table and "multimodality" in table
    assert "joint speed, 95th percentile (m/s)" in table


def test_evaluator_hook_returns_flat_floats(data, classifier):
    from minigan.models import Generator

    G = Generator(dim_z=8, num_classes=3, width=8, rng=np.random.default_rng(0))
    hook = evaluator(data, classifier, n_per_class=4, seed=0)
    flat = hook(G, 1)
    expected = {"fid_average", "fid_total", "accuracy", "diversity", "multimodality", "fid_A008", "fid_A024"}
    assert expected <= set(flat)
    assert all(isinstance(v, float) for v in flat.values())
    direct = evaluate_generator(G, data, classifier, n_per_class=4, seed=0)
    np.testing.assert_equal(flat, flatten_results(direct))  # NaN (a degenerate CV) equals NaN here


def test_reference_checks_classes(data, classifier):
    with pytest.raises(ValueError, match=r"class indices \[5\] are not in 0..2"):
        RealReference(data, classifier, classes=[0, 5])
    ref = RealReference(data, classifier, classes=[1])
    assert list(ref.stats) == [1] and len(ref.real["fid"]["per_class"]) == 1


def test_plot_fid_curves(tmp_path):
    records = [{"epoch": e, "iteration": 10 * e, "fid_average": 5.0 / e, "fid_total": 4.0 / e,
                "accuracy": 0.2 * e,
                "fid_A008": 6.0 / e, "fid_A023": 3.0 / e} for e in (1, 2, 3)]
    (tmp_path / "eval.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    fig = plot_fid_curves(tmp_path, tmp_path / "fid.png")
    titles = [ax.get_title() for ax in fig.axes]
    assert "class average" in titles and "whole dataset" in titles
    assert any(t.startswith("A023") for t in titles)
    assert (tmp_path / "fid.png").stat().st_size > 1000
    with pytest.raises(ValueError, match="no evaluations recorded"):
        plot_fid_curves([])


def test_evaluate_command(data, classifier, tmp_path, capsys):
    from minigan.cli import main
    from minigan.train import GANTrainer, TrainConfig, codec_info, save_checkpoint

    config = TrainConfig(preset="tiny", dim_z=8, width=8, d_width=4, batch_size=4, epochs=1)
    run = tmp_path / "run"
    trainer = GANTrainer(config, data.num_classes)
    save_checkpoint(run / "checkpoint.npz", trainer.to_checkpoint(codec_info(data)))
    data_path = data.save(tmp_path / "data.npz")
    clf_path = classifier.save(tmp_path / "clf.npz")
    rc = main(["evaluate", "--checkpoint", str(run), "--classifier", str(clf_path), "--data", str(data_path),
               "--n-per-class", "4"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "FID, class average" in out and "recognition accuracy" in out
    results = json.loads((run / "evaluation.json").read_text())
    assert results["checkpoint"]["epoch"] == 0 and results["config"]["n_per_class"] == 4
    assert len(results["generated"]["fid"]["per_class"]) == 3
    assert results["config"]["truncation"] is None and "truncated codes" not in out

    # --truncation: the generated side from truncated codes, said in the table and in the JSON.
    rc = main(["evaluate", "--checkpoint", str(run), "--classifier", str(clf_path), "--data", str(data_path),
               "--n-per-class", "4", "--truncation", "1", "--json", str(tmp_path / "t.json"), "--markdown"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "generated from truncated codes: every |z_i| < 1 (the truncation trick, not in the paper" in out
    truncated = json.loads((tmp_path / "t.json").read_text())
    assert truncated["config"]["truncation"] == 1.0
    assert truncated["generated"]["fid"]["average"] != results["generated"]["fid"]["average"]
    assert truncated["real"] == results["real"]  # only the generated side changes
    rc = main(["evaluate", "--checkpoint", str(run), "--classifier", str(clf_path), "--data", str(data_path),
               "--truncation", "0", "--json", str(tmp_path / "bad.json")])
    err = capsys.readouterr().err
    assert rc == 2 and "truncation must be at least 0.1" in err and not (tmp_path / "bad.json").exists()

    other = Classifier(3, width=4, feature_dim=5)
    other.meta = {"actions": [1, 2, 3]}
    rc = main(["evaluate", "--checkpoint", str(run), "--classifier", str(other.save(tmp_path / "other.npz")),
               "--data", str(data_path), "--json", str(tmp_path / "x.json")])
    err = capsys.readouterr().err
    assert rc == 2 and "trained on actions [1, 2, 3]" in err and len(err.strip().splitlines()) == 1


def test_evaluate_takes_the_data_up_to_float32_rounding_and_refuses_other_data(data, classifier, tmp_path,
                                                                              capsys):
    # The same data prepared on another number of BLAS threads differs in the last bit of its float32
    # products, so of its scaler: a run trained on one thread is still evaluated on two.
    from minigan.cli import main
    from minigan.train import GANTrainer, TrainConfig, codec_info, save_checkpoint

    config = TrainConfig(preset="tiny", dim_z=8, width=8, d_width=4, batch_size=4, epochs=1)
    args = ["--classifier", str(classifier.save(tmp_path / "clf.npz")), "--data",
            str(data.save(tmp_path / "d.npz")), "--n-per-class", "2"]
    for name, shift in (("last_bit", np.float32(np.inf)), ("other_data", None)):
        info = codec_info(data)
        top = np.asarray(info["scaler"]["data_max"], np.float32)  # (3,)
        moved = np.nextafter(top, shift) if shift is not None else top * np.float32(1.01)
        info["scaler"] = {**info["scaler"], "data_max": [float(v) for v in moved]}
        run = tmp_path / name
        save_checkpoint(run / "checkpoint.npz", GANTrainer(config, data.num_classes).to_checkpoint(info))
        rc = main(["evaluate", "--checkpoint", str(run), *args])
        err = capsys.readouterr().err
        if shift is not None:
            assert rc == 0 and (run / "evaluation.json").is_file(), err
        else:
            assert rc == 2 and "differs from the run's" in err and "pass it with --data" in err
            assert not (run / "evaluation.json").exists()


def test_evaluating_the_shipped_generator_writes_to_the_working_directory(data, classifier, tmp_path, capsys,
                                                                           monkeypatch):
    # The shipped generator's folder is the installed package's data: results go to ./evaluation.json.
    from minigan.cli import main
    from minigan.commands import evaluate as command
    from minigan.train import GANTrainer, TrainConfig, codec_info, save_checkpoint

    shipped = tmp_path / "package_data"  # stands in for the package's data_samples/
    config = TrainConfig(preset="tiny", dim_z=8, width=8, d_width=4, batch_size=4, epochs=1)
    save_checkpoint(shipped / "generator_tiny.npz", GANTrainer(config, data.num_classes).to_checkpoint(
        codec_info(data)))
    monkeypatch.setattr(command, "_shipped_folder", lambda: shipped.resolve())
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    args = ["evaluate", "--checkpoint", str(shipped / "generator_tiny.npz"), "--n-per-class", "4",
            "--classifier", str(classifier.save(tmp_path / "clf.npz")),
            "--data", str(data.save(tmp_path / "d.npz"))]
    assert main(args) == 0, capsys.readouterr().err
    assert "wrote evaluation.json" in capsys.readouterr().out
    assert (work / "evaluation.json").is_file() and not (shipped / "evaluation.json").exists()
    first = (work / "evaluation.json").read_text()
    assert main(args) == 2  # a file of the user's is not replaced without --overwrite
    assert "already exists: pass --overwrite" in capsys.readouterr().err
    assert (work / "evaluation.json").read_text() == first
    assert main(args + ["--overwrite"]) == 0
