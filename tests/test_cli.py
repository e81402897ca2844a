"""The `train`, `sample` and `demo` commands: help, one-line errors, and a small run end to end."""
import subprocess
import sys

import numpy as np
import pytest

from minigan.cli import main

SMALL = ["--preset", "tiny", "--epochs", "1", "--n-per-class", "4", "--batch-size", "8", "--width", "8",
         "--d-width", "2", "--dim-z", "8", "--no-progress"]


@pytest.mark.parametrize("command", ["train", "sample", "demo"])
def test_help(command):
    res = subprocess.run([sys.executable, "-m", "minigan", command, "--help"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith(f"usage: minigan {command}")
    assert "--epochs" in res.stdout if command != "sample" else "--action" in res.stdout


def _one_line_error(capsys, argv, fragment):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert fragment in err, err
    return err


def test_missing_checkpoint_is_one_line_exit_2(capsys, tmp_path):
    res = subprocess.run([sys.executable, "-m", "minigan", "sample", "--checkpoint", str(tmp_path / "none"),
                          "--action", "23"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [f"minigan sample: error: no checkpoint at {tmp_path / 'none' / 'checkpoint.npz'}"]
    _one_line_error(capsys, ["train", "--resume", str(tmp_path / "none")], "no checkpoint at")


def test_bad_arguments_are_one_line_exit_2(capsys, tmp_path):
    _one_line_error(capsys, ["train", "--epochs", "0", "--out", str(tmp_path)], "--epochs must be positive")
    _one_line_error(capsys, ["train", "--data", str(tmp_path / "none.npz")], "no dataset at")
    with pytest.raises(SystemExit) as exc:  # argparse's own errors also exit with 2
        main(["sample", "--checkpoint", str(tmp_path)])
    assert exc.value.code == 2


def test_train_then_sample_end_to_end(capsys, tmp_path):
    run = tmp_path / "run"
    assert main(["train", *SMALL, "--out", str(run)]) == 0
    out = capsys.readouterr().out
    assert str(run / "checkpoint.npz") in out
    for name in ("checkpoint.npz", "losses.csv", "loss_curves.png", "samples/epoch_001.png"):
        assert (run / name).is_file(), name

    assert main(["sample", "--checkpoint", str(run), "--action", "23", "--n", "2", "--out", str(tmp_path / "s")]) == 0
    out = capsys.readouterr().out
    seqs = np.load(tmp_path / "s" / "A023_sequences.npy")
    assert seqs.shape == (2, 100, 25, 3) and np.all(np.isfinite(seqs))
    assert (tmp_path / "s" / "A023_poses.png").stat().st_size > 0
    assert (tmp_path / "s" / "A023_sample0.gif").read_bytes()[:6] == b"GIF89a"
    assert str(tmp_path / "s" / "A023_sequences.npy") in out

    err = _one_line_error(capsys, ["sample", "--checkpoint", str(run), "--action", "99"], "action 99 was not trained")
    assert "23 (hand waving)" in err
    _one_line_error(capsys, ["train", *SMALL, "--out", str(run)], "already holds a run")
    _one_line_error(capsys, ["train", "--resume", str(run), "--width", "16"], "only --epochs and --data")
    # Continue the same run for one more epoch.
    assert main(["train", "--resume", str(run), "--epochs", "2", "--no-progress"]) == 0
    assert "trained 2 epochs" in capsys.readouterr().out
