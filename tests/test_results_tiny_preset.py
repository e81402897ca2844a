"""results/tiny_preset/README.md is what its script writes from the evaluation files beside it."""
import importlib.util
import json
import pathlib

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
HERE = ROOT / "results" / "tiny_preset"


def _script():
    spec = importlib.util.spec_from_file_location("summarize", HERE / "summarize.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_readme_is_current():
    module = _script()
    t = module.tables()
    expected = (HERE / "intro.md").read_text().format(**t)
    assert (HERE / "README.md").read_text() == expected, "run: python results/tiny_preset/summarize.py"


def test_the_truncation_figure_is_drawn_and_shown(tmp_path):
    path = _script().plot_truncation(tmp_path / "t.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20_000
    assert "](truncation.png)" in (HERE / "README.md").read_text()
    assert (HERE / "truncation.png").stat().st_size > 20_000  # written by summarize.py beside the README


def test_every_listed_setting_has_runs_and_every_run_a_setting():
    groups = _script().GROUPS
    listed = [set(json.loads((HERE / f"{g}.json").read_text())) for g in groups]
    stems = {p.stem.rsplit("_s", 1)[0] for p in (HERE / "evaluations").glob("*/*.json")}
    assert stems == set().union(*listed)
    defined = [name for g in groups for name, o in json.loads((HERE / f"{g}.json").read_text()).items()
               if o is not None]
    assert sorted(defined) == sorted(stems)  # each setting's options are given once, in one group
    for name in stems:  # a setting's runs sit in one folder only
        assert len({p.parent.name for p in (HERE / "evaluations").glob(f"*/{name}_s*.json")}) == 1, name


def test_the_main_readme_shows_the_same_table():
    final = _script().tables()["final"]
    assert final in (ROOT / "README.md").read_text(), "paste results/tiny_preset's final table into README.md"


def test_the_noise_free_reference_is_what_its_script_measures():
    spec = importlib.util.spec_from_file_location("noise_free", HERE / "noise_free.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    recorded = json.loads((HERE / "noise_free.json").read_text())
    measured = module.measure()
    assert measured.keys() == recorded.keys()
    for name in measured:
        for key, value in measured[name].items():
            assert abs(value - recorded[name][key]) <= 1e-6 * abs(value), (name, key)
    # Most of the data's bone stretch and a third of its joint speed is the sensor's.
    assert recorded["noise removed"]["bone_std_cm"] < 0.5 * recorded["with noise"]["bone_std_cm"]
    assert recorded["noise removed"]["mean_mps"] < 0.8 * recorded["with noise"]["mean_mps"]


@pytest.fixture(scope="module")
def shipped():
    """(the shipped generator's path, its training data): the run both result scripts are tested on."""
    from minigan.shipped import shipped_generator_path
    from minigan.train import TrainConfig, load_checkpoint, load_training_data

    run = shipped_generator_path()
    return run, load_training_data(TrainConfig.from_dict(load_checkpoint(run).config), progress=False)


def test_the_confusion_matrix_holds_evaluates_per_class_accuracy(shipped, monkeypatch):
    """confusion.py classifies the samples `minigan evaluate` does: its diagonal is evaluate's accuracy
    (on the shipped generator, whose classes are neither all right nor all wrong)."""
    from minigan.classifier import Classifier, shipped_classifier_path
    from minigan.evaluate import evaluate_generator
    from minigan.train import load_generator

    monkeypatch.syspath_prepend(str(HERE))  # confusion.py imports summarize.py from beside it
    spec = importlib.util.spec_from_file_location("confusion", HERE / "confusion.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    run, data = shipped
    entry = module.confusion(run, n_per_class=20, data=data)
    counts = np.array(entry["counts"])  # (C, C)
    assert counts.shape == (data.num_classes,) * 2 and (counts.sum(axis=1) == 20).all()
    assert entry["classes"] == list(data.class_names) and entry["seed"] == 0
    result = evaluate_generator(load_generator(run), data, Classifier.load(shipped_classifier_path()),
                                n_per_class=20)
    per_class = result["generated"]["accuracy"]["per_class"]
    assert 0 < min(per_class) < 1  # a matrix with off-diagonal entries: the test can tell samples apart
    np.testing.assert_allclose(np.diag(counts) / 20, per_class)
    table = _script().confusion_table(entry)
    assert table.count("\n") == data.num_classes + 1 and "recognised as" in table


def test_truncation_without_a_bound_is_evaluate_and_a_bound_is_evaluate_truncated(shipped):
    from minigan.classifier import Classifier, shipped_classifier_path
    from minigan.evaluate import evaluate_generator
    from minigan.train import load_generator

    spec = importlib.util.spec_from_file_location("truncation", HERE / "truncation.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    run, data = shipped
    entry = module.measure(run, bounds=(np.inf, 0.5), n_per_class=20, data=data)
    G, classifier = load_generator(run), Classifier.load(shipped_classifier_path())
    plain = evaluate_generator(G, data, classifier, n_per_class=20)["generated"]
    truncated_05 = evaluate_generator(G, data, classifier, n_per_class=20, truncation=0.5)["generated"]
    untruncated, truncated = entry["rows"]
    assert untruncated["accuracy"] == plain["accuracy"]["overall"]
    assert untruncated["fid"] == plain["fid"]["average"]
    assert truncated["fid"] == truncated_05["fid"]["average"] != plain["fid"]["average"]
    assert truncated["multimodality"] == truncated_05["multimodality"]
    assert truncated["multimodality"] < untruncated["multimodality"]  # codes near the centre: less variety


def test_speeds_by_class_average_to_what_evaluate_and_noise_free_measure(shipped, monkeypatch):
    """speed_by_class.py's generated samples are evaluate's (their classes average to its mean joint
    speed), and its recorded real rows average, weighted by their sequences, to noise_free.json's."""
    from minigan.classifier import Classifier, shipped_classifier_path
    from minigan.evaluate import evaluate_generator
    from minigan.train import load_generator

    monkeypatch.syspath_prepend(str(HERE))  # speed_by_class.py imports summarize.py from beside it
    spec = importlib.util.spec_from_file_location("speed_by_class", HERE / "speed_by_class.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    run, data = shipped
    table = module.generated_table(run, data, n_per_class=20)
    assert table["samples"] == [20] * data.num_classes
    result = evaluate_generator(load_generator(run), data, Classifier.load(shipped_classifier_path()),
                                n_per_class=20)
    assert abs(np.mean(table["class"]) - result["generated"]["motion"]["mean_mps"]) < 1e-6
    for group, values in table["group"].items():  # the groups' joints are all 25, each once
        assert len(values) == data.num_classes, group
    assert sorted(sum(module.GROUPS.values(), [])) == list(range(25))

    recorded = json.loads((HERE / "speed_by_class.json").read_text())
    clean = json.loads((HERE / "noise_free.json").read_text())
    for name, key in (("real", "with noise"), ("real, noise removed", "noise removed")):
        counts, speeds = np.array(recorded[name]["samples"]), np.array(recorded[name]["class"])
        assert abs(counts @ speeds / counts.sum() - clean[key]["mean_mps"]) < 1e-6, name
    assert len(recorded["runs"]) >= 3 and recorded["classes"] == list(data.class_names)
    text = _script().speed_tables(recorded)
    assert text.count("\n") == data.num_classes + 3 + 2 + len(module.GROUPS)


def test_joint_speeds_average_to_what_evaluate_measures(shipped, monkeypatch):
    """joint_tremble.py's generated samples are evaluate's (their 25 joints average to its mean joint
    speed), and every recorded run averages to the mean speed of its row in the tables."""
    from minigan.classifier import Classifier, shipped_classifier_path
    from minigan.evaluate import evaluate_generator
    from minigan.train import load_generator

    monkeypatch.syspath_prepend(str(HERE))  # joint_tremble.py imports summarize.py from beside it
    spec = importlib.util.spec_from_file_location("joint_tremble", HERE / "joint_tremble.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    run, data = shipped
    speeds = module.generated_per_joint(run, data, n_per_class=20)  # (25,)
    result = evaluate_generator(load_generator(run), data, Classifier.load(shipped_classifier_path()),
                                n_per_class=20)
    assert speeds.shape == (25,) and abs(speeds.mean() - result["generated"]["motion"]["mean_mps"]) < 1e-6

    # (mode-seeking weight, noise cap) -> setting, per file: the preset before and the one before it
    # (on the AVX2 machine); the preset before, a cap of 1 and today's preset, a cap of 2 (on the
    # AVX-512 machine)
    files = {"joint_tremble.json": {(0.05, 0): "bhn_ms005", (0.1, 0): "avx2_bilinear_h_jnoise"},
             "joint_tremble_cap.json": {(0.05, 0): "x512_preset", (0.05, 1): "x512_cap1",
                                        (0.05, 2): "x512_cap2"}}
    for name, setting in files.items():
        recorded = json.loads((HERE / name).read_text())
        seen = set()
        for entry in recorded["runs"]:
            key = (entry["g_mode_seeking"], entry.get("g_noise_cap", 0))
            seen.add(key)
            path, = HERE.glob(f"evaluations/*/{setting[key]}_s{entry['seed']}.json")
            evaluation = json.loads(path.read_text())
            generated, real = (evaluation[side]["motion"]["mean_mps"] for side in ("generated", "real"))
            assert abs(np.mean(entry["joint"]) - generated) < 1e-6, entry["run"]
            assert abs(np.mean(recorded["real"]) - real) < 1e-6
        assert len(_script().tremble_table(recorded).splitlines()) == 2 + len(recorded["runs"]) + len(seen)

