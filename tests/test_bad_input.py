"""Bad input and faults, one test per class: non-finite data, lost work, resume, errors after the
work, tracebacks on broken files, and the small ones (FIFOs, the main actor, divergence, temp files)."""
import contextlib
import io
import os
import pathlib
import pickle
import shutil
import stat
import threading

import numpy as np
import pytest

from minigan.cli import main
from minigan.data import ntu, prepare
from minigan.data.dataset import PseudoImageDataset
from minigan.data.preprocessed import load_ctrgcn_npz, load_stgcn_npy
from minigan.files import write_npz_atomic
from minigan.train import TrainingDiverged, load_checkpoint, train
from minigan.train.divergence import PATIENCE, DivergenceGuard
from minigan.train.presets import get_preset

SAMPLES = pathlib.Path(__file__).resolve().parent.parent / "data_samples"
# No averaged G (--ema 0): measuring its statistics would cost seconds per run.
SMALL = ["--preset", "tiny", "--epochs", "1", "--n-per-class", "4", "--batch-size", "8", "--width", "8",
         "--d-width", "2", "--dim-z", "8", "--ema", "0", "--no-progress"]


def one_line_error(capsys, argv, *fragments):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, err
    return err


# A sample file whose first frame holds one body: lines 5-29 (1-based) are its 25 joints.
SAMPLE = next(p for p in sorted(SAMPLES.glob("*.skeleton")) if p.read_text().split("\n", 2)[1] == "1")


def sample_lines():
    return SAMPLE.read_text().splitlines()


def write_lines(folder, name, lines):
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text("\n".join(lines) + "\n")
    return path


# -- 1. Non-finite input ---------------------------------------------------------------------------

@pytest.mark.parametrize("value, why", [("nan", "not a finite float32"), ("inf", "not a finite float32"),
                                        ("1e39", "not a finite float32")])
def test_a_non_finite_joint_value_names_the_file_and_line(tmp_path, value, why):
    lines = sample_lines()
    fields = lines[7].split()
    fields[1] = value
    lines[7] = " ".join(fields)
    path = write_lines(tmp_path, "S001C001P001R001A023.skeleton", lines)
    with pytest.raises(ValueError, match=rf"{path.name}, line 8: y of joint 4 .*{why}"):
        ntu.read_skeleton_file(path)


def test_far_off_positions_are_refused_by_the_main_actor_choice(tmp_path):
    lines = sample_lines()
    fields = lines[5].split()
    fields[2] = "1e30"  # fits float32, but would squash every other sample in the scaler
    lines[5] = " ".join(fields)
    path = write_lines(tmp_path, "S001C001P001R001A023.skeleton", lines)
    with pytest.raises(ValueError, match=r"A023\.skeleton: frame 1, body .*joint 2 has z = 1e\+30 m"):
        ntu.load_sequence(path)


def test_prepare_ntu_skips_bad_files_and_writes_a_finite_cache(tmp_path, capsys):
    folder = tmp_path / "ntu"
    folder.mkdir()
    for path in sorted(SAMPLES.glob("*.skeleton"))[:4]:
        shutil.copy(path, folder)
    for name, value in (("S000C001P001R001A008.skeleton", "nan"), ("S000C001P002R001A008.skeleton", "1e39"),
                        ("S000C001P003R001A008.skeleton", "1e30")):
        lines = sample_lines()
        fields = lines[6].split()
        fields[0] = value
        lines[6] = " ".join(fields)
        write_lines(folder, name, lines)
    out = tmp_path / "ntu.npz"
    assert main(["prepare", "--source", "ntu", "--input", str(folder), "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "read 4 file(s), skipped 3" in text
    assert "S000C001P001R001A008: " in text and "line 7" in text
    ds = PseudoImageDataset.load(out)
    assert len(ds) == 4 and np.all(np.isfinite(ds.images)) and np.all(np.abs(ds.images) <= 1)
    assert np.all(np.isfinite(ds.scaler.data_min)) and np.all(ds.scaler.data_max - ds.scaler.data_min < 10)
    assert len(ds.meta["skipped"]) == 3


def ctrgcn_arrays(rng, n=6, t=12):
    x = np.zeros((n, t, 2, 25, 3), np.float32)
    x[:, :, 0] = rng.normal(0, 0.3, size=(n, t, 25, 3)) + [0, 0, 3.0]
    y = np.eye(60, dtype=np.float32)[np.arange(n) % 2]
    return x.reshape(n, t, 150), y


def test_ctrgcn_and_stgcn_samples_with_nan_are_skipped_and_listed(tmp_path, rng, capsys):
    x, y = ctrgcn_arrays(rng)
    x[1, 3, 7] = np.nan
    x[4, 0, 0] = 1e30
    path = tmp_path / "NTU60_CS.npz"
    np.savez(path, x_train=x, y_train=y, x_test=x[:2], y_test=y[:2])
    with pytest.raises(ValueError, match=r"NTU60_CS\.npz: sample 1 has 1 NaN or infinite"):
        load_ctrgcn_npz(path)
    ds = prepare.prepare_ctrgcn(path, progress=False)
    assert len(ds) == 5 and np.all(np.isfinite(ds.images))
    skipped = [name for name, _ in ds.meta["skipped"]]
    assert skipped == ["x_train sample 1", "x_train sample 4", "x_test sample 1"]

    data = x.reshape(6, 12, 2, 25, 3).transpose(0, 4, 1, 3, 2).copy()  # (N, 3, T, 25, M)
    np.save(tmp_path / "data.npy", data)
    with open(tmp_path / "label.pkl", "wb") as f:
        pickle.dump(([f"S001C001P001R001A{a:03d}" for a in range(1, 7)], list(np.arange(6) % 2)), f)
    skipped = []
    seqs, acts, names = load_stgcn_npy(tmp_path / "data.npy", tmp_path / "label.pkl", skipped=skipped)
    assert len(seqs) == 4 and names == [f"S001C001P001R001A{a:03d}" for a in (1, 3, 4, 6)]
    assert [n for n, _ in skipped] == ["S001C001P001R001A002", "S001C001P001R001A005"]
    out = tmp_path / "st.npz"
    assert main(["prepare", "--source", "stgcn", "--input", str(tmp_path / "data.npy"), "--labels",
                 str(tmp_path / "label.pkl"), "--out", str(out), "--quiet"]) == 0
    assert "skipped 2 sample(s)" in capsys.readouterr().out


def test_a_cache_with_nan_is_never_written_nor_read(tmp_path, rng):
    ds = prepare.prepare_synthetic(n_per_class=2, progress=False)
    ds.images[3, 1, 2, 3] = np.nan
    with pytest.raises(ValueError, match=r"1 image\(s\) with NaN or infinite values, the first is sample 3"):
        ds.save(tmp_path / "bad.npz")
    assert not (tmp_path / "bad.npz").exists()
    # Written by another tool: refused when loaded, before any training blames "divergence".
    good = prepare.prepare_synthetic(n_per_class=2, progress=False)
    good.save(tmp_path / "good.npz")
    arrays = dict(np.load(tmp_path / "good.npz"))
    arrays["images"] = ds.images
    write_npz_atomic(tmp_path / "foreign.npz", arrays)
    with pytest.raises(ValueError, match=r"foreign\.npz: 1 image\(s\) with NaN"):
        PseudoImageDataset.load(tmp_path / "foreign.npz")
    seqs = [rng.normal(size=(20, 25, 3)).astype(np.float32) for _ in range(4)]
    seqs[2][5, 5, 0] = np.inf
    with pytest.raises(ValueError, match=r"prepare \(test\): 1 sequence\(s\) with NaN .* sample 2"), \
            np.errstate(invalid="ignore"):
        prepare.prepare_sequences(seqs, [1, 1, 2, 2], "test", progress=False)


# -- 2. Lost work ----------------------------------------------------------------------------------

def test_demo_never_replaces_a_folder_it_did_not_make(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "checkpoint.npz").write_bytes(b"a training run")
    (run / "notes.txt").write_text("mine")
    one_line_error(capsys, ["demo", "--out", str(run), "--no-gif", *SMALL[2:]],
                   "was not made by `minigan demo`")
    assert (run / "notes.txt").read_text() == "mine" and (run / "checkpoint.npz").is_file()

    from minigan.commands._validate import DEMO_MARKER, demo_folder

    made = demo_folder(tmp_path / "demo")  # a new folder: made and marked
    (made / "old.png").write_text("from an earlier demo")
    assert (made / DEMO_MARKER).is_file()
    again = demo_folder(made)  # marked: emptied and marked again
    assert sorted(p.name for p in again.iterdir()) == [DEMO_MARKER]


@pytest.mark.parametrize("command", [
    ["prepare", "--per-class", "2", "--quiet"],
    ["train-classifier", "--n-per-class", "2", "--epochs", "1", "--no-progress"],
])
def test_prepare_and_train_classifier_refuse_to_overwrite(tmp_path, capsys, command):
    out = tmp_path / "mine.npz"
    out.write_bytes(b"a user's file")
    one_line_error(capsys, [*command, "--out", str(out)], f"--out {out} already exists", "--overwrite")
    assert out.read_bytes() == b"a user's file"
    assert main([*command, "--out", str(out), "--overwrite"]) == 0
    assert out.read_bytes()[:2] == b"PK"


# -- 3. Resume means the same run ------------------------------------------------------------------

@pytest.fixture(scope="module")
def run_on_data(tmp_path_factory):
    """A one-epoch run trained on a prepared cache without sample grids, and that cache."""
    root = tmp_path_factory.mktemp("resume")
    data = root / "data.npz"
    assert main(["prepare", "--per-class", "4", "--quiet", "--out", str(data)]) == 0
    run = root / "run"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["train", *SMALL, "--data", str(data), "--out", str(run), "--sample-every", "0"]) == 0
    return run, data, printed.getvalue()


def test_resume_refuses_options_that_contradict_the_run(run_on_data, capsys):
    run, _, _ = run_on_data
    err = one_line_error(capsys, ["train", "--resume", str(run), "--preset", "paper", "--ema", "0.5",
                                  "--no-d-projection"], "contradict the checkpoint")
    assert "--preset paper (the run's: tiny)" in err and "--ema 0.5 (the run's: 0.0)" in err
    assert "--d-projection False (the run's: True)" in err
    # Values equal to the run's own are no contradiction.
    assert main(["train", "--resume", str(run), "--preset", "tiny", "--ema", "0", "--epochs", "1",
                 "--no-progress"]) == 2
    assert "not above the 1 epochs" in capsys.readouterr().err
    one_line_error(capsys, ["train", "--resume", str(run), "--epochs", "0"], "--epochs must be positive")


def test_resume_with_new_data_must_match_and_is_recorded(run_on_data, tmp_path, capsys):
    run, data, _ = run_on_data
    run = shutil.copytree(run, tmp_path / "run")
    plain = tmp_path / "plain.npz"
    assert main(["prepare", "--per-class", "4", "--quiet", "--order", "plain", "--out", str(plain)]) == 0
    one_line_error(capsys, ["train", "--resume", str(run), "--data", str(plain), "--epochs", "2"],
                   "the data is not the run's", "order: the run's 'tssi', the data's 'plain'")
    moved = shutil.copy(data, tmp_path / "moved.npz")
    assert main(["train", "--resume", str(run), "--data", str(moved), "--epochs", "2", "--no-progress",
                 "--sample-every", "0"]) == 0
    config = load_checkpoint(run).config
    assert config["data"] == str(moved.resolve()) and config["sample_every"] == 0 and config["epochs"] == 2
    # The next resume remembers it (the original file may be gone).
    assert main(["train", "--resume", str(run), "--epochs", "3", "--no-progress"]) == 0
    assert load_checkpoint(run).config["data"] == str(moved.resolve())


def test_resume_takes_the_data_up_to_float32_rounding_and_refuses_other_data():
    # The embedded data prepared again on another number of BLAS threads differs in the last bit of
    # a scaler value: a run trained on one thread resumes on two. Data 1% off is other data.
    from minigan.train import codec_info
    from minigan.train.resume import check_same_data

    saved = codec_info(prepare.prepare_synthetic(n_per_class=2, progress=False, actions=[8, 23]))
    top = np.asarray(saved["scaler"]["data_max"], np.float32)  # (3,)
    for moved, same in ((np.nextafter(top, np.float32(np.inf)), True), (top * np.float32(1.01), False)):
        info = {**saved, "scaler": {**saved["scaler"], "data_max": [float(v) for v in moved]}}
        if same:
            check_same_data(saved, info)
        else:
            with pytest.raises(ValueError, match="the data is not the run's .*scaler: the run's"):
                check_same_data(saved, info)


# -- 4. Errors before the work ---------------------------------------------------------------------

def test_unwritable_outputs_fail_before_any_work(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    one_line_error(capsys, ["train", *SMALL, "--out", str(blocker / "run")], "cannot be written", "is a file")
    one_line_error(capsys, ["prepare", "--per-class", "2", "--quiet", "--out", str(blocker / "d.npz")],
                   "cannot be written")
    one_line_error(capsys, ["train-classifier", "--out", str(blocker / "c.npz")], "cannot be written")
    one_line_error(capsys, ["demo", "--out", str(blocker / "demo"), *SMALL[2:]], "cannot be written")
    one_line_error(capsys, ["prepare", "--out", str(tmp_path)], "is a folder")
    stale = tmp_path / ".data.npz.x1y2.tmp"  # left by a killed write of data.npz
    stale.write_bytes(b"half a cache")
    assert main(["prepare", "--per-class", "2", "--quiet", "--out", str(tmp_path / "data.npz")]) == 0
    assert not stale.exists()


def test_evaluate_and_sample_check_outputs_first(run_on_data, tmp_path, capsys):
    run, _, _ = run_on_data
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    one_line_error(capsys, ["evaluate", "--checkpoint", str(run), "--json", str(blocker / "e.json")],
                   "cannot be written")
    one_line_error(capsys, ["evaluate", "--checkpoint", str(run), "--plot"], "to plot")
    mine = tmp_path / "mine.json"
    mine.write_text("{}")
    one_line_error(capsys, ["evaluate", "--checkpoint", str(run), "--json", str(mine)], "--overwrite")
    one_line_error(capsys, ["sample", "--checkpoint", str(run), "--action", "23", "--out",
                            str(blocker / "s")],
                   "cannot be written")


# -- 5. Broken files are one line naming them --------------------------------------------------------

def test_broken_files_are_one_line_errors(run_on_data, tmp_path, capsys, rng):
    run, data, _ = run_on_data
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(data.read_bytes()[:5000])
    one_line_error(capsys, ["train", *SMALL, "--data", str(truncated), "--out", str(tmp_path / "r")],
                   str(truncated), "is not a minigan prepared dataset")
    npy = tmp_path / "really_npy.npz"
    with open(npy, "wb") as f:
        np.save(f, np.zeros(3))
    one_line_error(capsys, ["train-classifier", "--data", str(npy), "--out", str(tmp_path / "c.npz")],
                   str(npy))
    ck = tmp_path / "checkpoint.npz"
    ck.write_bytes((run / "checkpoint.npz").read_bytes()[:-100])
    one_line_error(capsys, ["sample", "--checkpoint", str(ck), "--action", "23"], str(ck))
    arrays = dict(np.load(run / "checkpoint.npz"))
    del arrays["rng"]
    write_npz_atomic(ck, arrays)
    one_line_error(capsys, ["train", "--resume", str(ck), "--epochs", "5"], str(ck), "no rng")

    x, y = ctrgcn_arrays(rng)
    np.save(tmp_path / "data.npy", x.reshape(6, 12, 2, 25, 3).transpose(0, 4, 1, 3, 2))
    for name, content in (("empty.pkl", b""), ("garbage.pkl", b"\x80\x04garbage\x00\xff"),
                          ("evil.pkl", pickle.dumps(os.system)), ("dict.pkl", pickle.dumps({"a": 1}))):
        (tmp_path / name).write_bytes(content)
        one_line_error(capsys, ["prepare", "--source", "stgcn", "--input", str(tmp_path / "data.npy"),
                                "--labels", str(tmp_path / name), "--out", str(tmp_path / "st.npz")],
                       str(tmp_path / name))
    zipped = tmp_path / "zipped.npy"
    np.savez(zipped, x=x)
    shutil.move(str(zipped) + ".npz", zipped)
    one_line_error(capsys, ["prepare", "--source", "stgcn", "--input", str(zipped), "--labels",
                            str(tmp_path / "dict.pkl"), "--out", str(tmp_path / "st.npz")],
                   str(zipped), ".npz")
    missing = tmp_path / "missing.txt"
    missing.write_bytes(b"\xff\xfe binary")
    one_line_error(capsys, ["prepare", "--source", "ntu", "--input", str(SAMPLES), "--missing-list",
                            str(missing), "--out", str(tmp_path / "n.npz")], str(missing), "not UTF-8")
    bad = tmp_path / "NTU60_CS.npz"
    bad.write_bytes(b"PK\x03\x04 not really a zip")
    one_line_error(capsys, ["prepare", "--source", "ctrgcn", "--input", str(bad), "--out",
                            str(tmp_path / "c.npz")], str(bad), "cannot read it as an .npz")


# -- 6. The small ones -----------------------------------------------------------------------------

def test_a_fifo_named_skeleton_is_skipped_not_read(tmp_path):
    folder = tmp_path / "ntu"
    folder.mkdir()
    shutil.copy(SAMPLE, folder)
    os.mkfifo(folder / "S000C000P000R000A023.skeleton")
    (folder / "S000C000P000R001A023.skeleton").mkdir()
    result = {}
    worker = threading.Thread(target=lambda: result.update(out=ntu.load_directory(folder, progress=False)),
                              daemon=True)
    worker.start()
    worker.join(timeout=20)
    assert not worker.is_alive(), "load_directory blocked on a FIFO"
    sequences, _, names, report = result["out"]
    assert names == [SAMPLE.stem]
    assert report.skipped == [("S000C000P000R000A023", "not a regular file"),
                              ("S000C000P000R001A023", "not a regular file")]
    with pytest.raises(ValueError, match="is not a regular file"):
        ntu.read_skeleton_file(folder / "S000C000P000R000A023.skeleton")


def test_the_main_actor_is_weighted_by_the_frames_it_is_seen_in(rng):
    t = np.linspace(0, 2 * np.pi, 40)[:, None, None]
    actor = 0.2 * np.sin(t) + rng.normal(0, 0.01, size=(40, 25, 3)) + [0, 0, 3.0]  # (40, 25, 3)
    noise = rng.normal(0, 0.5, size=(2, 25, 3)) + [1.0, 0, 4.0]  # a larger variance, but 2 frames only
    both = ntu.skeleton_file_from_joints(actor, body_id=1)
    for k in range(2):
        both.frames[10 + k].append(ntu.skeleton_file_from_joints(noise[k:k + 1], body_id=2).frames[0][0])
    assert np.var(noise, axis=0).sum() > np.var(actor, axis=0).sum()
    seq = ntu.main_body_joints(both)
    assert seq.shape == (40, 25, 3)
    np.testing.assert_allclose(seq, actor, atol=1e-6)


def test_lr_1e6_stops_with_a_clear_message_and_nonzero_status(tmp_path, capsys):
    run = tmp_path / "run"
    status = main(["train", *SMALL, "--lr", "1e6", "--out", str(run)])
    err = capsys.readouterr().err
    assert status == 1 and "training diverged at epoch 1" in err and "weights exploded" in err
    assert not (run / "checkpoint.npz").exists()


def test_pinned_losses_stop_the_run_keeping_the_last_good_checkpoint_and_files_honour_the_umask(tmp_path):
    data = prepare.prepare_synthetic(n_per_class=3, progress=False)
    config = get_preset("tiny", epochs=1, batch_size=4, width=8, d_width=2, dim_z=8, sample_every=0, ema=0.0)
    run = tmp_path / "run"
    run.mkdir()
    stale = run / ".checkpoint.npz.abc123.tmp"  # what a killed checkpoint write leaves
    stale.write_bytes(b"half a checkpoint")
    other = run / ".notes.tmp"
    other.write_text("not ours")
    old = os.umask(0o027)
    try:
        train(config, data, run, progress=False)
    finally:
        os.umask(old)
    assert not stale.exists() and other.exists()
    assert stat.S_IMODE((run / "checkpoint.npz").stat().st_mode) == 0o640  # not mkstemp's 0600

    good = load_checkpoint(run)
    stamp = (run / "checkpoint.npz").stat().st_mtime_ns
    steps = good.iteration  # per epoch

    def saturate(trainer, stats):  # D certain that everything is real: Loss_D at the clamp
        last = [p for _, p in trainer.D.named_parameters()][-1]
        last.data[...] = 1e3

    pinned = rf"Loss_D has been pinned at the BCE clamp .* for {PATIENCE} steps"
    with pytest.raises(TrainingDiverged, match=pinned):
        train(config.replace(epochs=100), data, run, resume=True, on_step=saturate, progress=False)
    assert PATIENCE > steps  # so epochs ended during the failing stretch: none of them was saved
    assert (run / "checkpoint.npz").stat().st_mtime_ns == stamp
    assert load_checkpoint(run).iteration == good.iteration


def test_divergence_guard_counts_consecutive_pinned_steps():
    class Quiet:
        G = D = type("M", (), {"named_parameters": lambda self: iter(())})()

    guard = DivergenceGuard(patience=3)
    pinned, fine = {"loss_d": 0.1, "loss_g": 99.0}, {"loss_d": 1.3, "loss_g": 0.8}
    for i, stats in enumerate([pinned, pinned, fine, pinned, pinned], start=1):
        guard.check(Quiet(), stats, i)
    assert guard.pinned and guard.since == 4
    with pytest.raises(FloatingPointError, match="Loss_G has been pinned .* for 3 steps since iteration 4"):
        guard.check(Quiet(), pinned, 6)


def test_sample_every_0_prints_only_files_written(run_on_data):
    run, _, out = run_on_data  # trained with --sample-every 0
    assert "samples:" not in out and "checkpoint:" in out and not any((run / "samples").iterdir())


def test_a_file_missing_an_entry_names_the_file(tmp_path):
    from minigan.classifier import Classifier, shipped_classifier_path

    arrays = dict(np.load(shipped_classifier_path()))
    del arrays["config"]
    path = write_npz_atomic(tmp_path / "classifier.npz", arrays)
    incomplete = r"classifier\.npz: not a complete minigan classifier \(no 'config'\)"
    with pytest.raises(ValueError, match=incomplete):
        Classifier.load(path)


def test_train_does_not_write_into_a_folder_of_other_files(tmp_path, capsys):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "losses.csv").write_text("a run that stopped before its first checkpoint")
    (folder / "thesis.tex").write_text("mine")
    one_line_error(capsys, ["train", *SMALL, "--out", str(folder)], "is not a run folder", "thesis.tex")
    assert (folder / "thesis.tex").read_text() == "mine"


def test_a_full_disk_is_found_before_training(tmp_path, capsys, monkeypatch):
    from types import SimpleNamespace

    from minigan.commands import _validate

    monkeypatch.setattr(_validate.shutil, "disk_usage", lambda path: SimpleNamespace(free=3_000_000))
    one_line_error(capsys, ["train", *SMALL, "--out", str(tmp_path / "run")], "only 3.0 MB free", "MB needed")
    assert not (tmp_path / "run").exists()
