"""The `train`, `sample` and `demo` commands: help, one-line errors, and a small run end to end."""
import subprocess
import sys

import numpy as np
import pytest
from preset_checks import tiny_options

from minigan.cli import main

SMALL = ["--preset", "tiny", "--epochs", "1", "--n-per-class", "4", "--batch-size", "8", "--width", "8",
         "--d-width", "2", "--dim-z", "8", "--no-progress"]


@pytest.mark.parametrize("command", ["train", "sample", "demo"])
def test_help(command):
    res = subprocess.run([sys.executable, "-m", "minigan", command, "--help"],
                         capture_output=True, text=True, timeout=60)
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
    assert res.stderr.strip().splitlines() == [
        f"minigan sample: error: no checkpoint at {tmp_path / 'none' / 'checkpoint.npz'}"]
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

    assert main(["sample", "--checkpoint", str(run), "--action", "23", "--n", "2",
                 "--out", str(tmp_path / "s")]) == 0
    out = capsys.readouterr().out
    seqs = np.load(tmp_path / "s" / "A023_sequences.npy")
    assert seqs.shape == (2, 100, 25, 3) and np.all(np.isfinite(seqs))
    assert (tmp_path / "s" / "A023_poses.png").stat().st_size > 0
    assert (tmp_path / "s" / "A023_sample0.gif").read_bytes()[:6] == b"GIF89a"
    assert str(tmp_path / "s" / "A023_sequences.npy") in out
    # The same action into the same folder again: refused before sampling, kept unless --overwrite.
    before = (tmp_path / "s" / "A023_sequences.npy").stat().st_mtime_ns
    again = ["sample", "--checkpoint", str(run), "--action", "23", "--n", "2", "--out", str(tmp_path / "s")]
    _one_line_error(capsys, again, "A023_sequences.npy already exists: pass --overwrite")
    assert (tmp_path / "s" / "A023_sequences.npy").stat().st_mtime_ns == before
    assert main([*again, "--overwrite", "--no-gif"]) == 0
    capsys.readouterr()
    # Truncated codes: other sequences, said so; a bound below 0.1 is refused before any work.
    truncated = ["sample", "--checkpoint", str(run), "--action", "23", "--n", "2", "--no-gif"]
    assert main([*truncated, "--out", str(tmp_path / "t"), "--truncation", "0.5"]) == 0
    assert "from codes truncated at |z_i| < 0.5" in capsys.readouterr().out
    seqs_t = np.load(tmp_path / "t" / "A023_sequences.npy")
    plain = np.load(tmp_path / "s" / "A023_sequences.npy")
    assert seqs_t.shape == plain.shape and not np.allclose(seqs_t, plain)
    _one_line_error(capsys, [*truncated, "--out", str(tmp_path / "u"), "--truncation", "0.05"],
                    "--truncation: truncation must be at least 0.1")
    assert not (tmp_path / "u").exists()

    err = _one_line_error(capsys, ["sample", "--checkpoint", str(run), "--action", "99"],
                          "action 99 is not one of the trained classes")
    assert "23 (hand waving)" in err
    _one_line_error(capsys, ["train", *SMALL, "--out", str(run)], "already holds a run")
    _one_line_error(capsys, ["train", "--resume", str(run), "--width", "16"],
                    "contradict the checkpoint: --width 16 (the run's: 8)")
    # Continue the same run for one more epoch.
    assert main(["train", "--resume", str(run), "--epochs", "2", "--no-progress"]) == 0
    assert "trained 2 epochs" in capsys.readouterr().out


def test_train_evaluates_with_the_shipped_classifier(capsys, tmp_path):
    run = tmp_path / "run"
    assert main(["train", *SMALL, "--out", str(run), "--evaluate-every", "1", "--eval-per-class", "4"]) == 0
    assert "eval.jsonl" in capsys.readouterr().out
    from minigan.train.logs import read_eval_log

    records = read_eval_log(run / "eval.jsonl")
    assert [r["epoch"] for r in records] == [1]
    assert 0.0 <= records[0]["accuracy"] <= 1.0 and records[0]["fid_total"] > 0
    assert (run / "fid_curves.png").stat().st_size > 0
    # A feature network that does not exist is one line, before any training.
    _one_line_error(capsys, ["train", *SMALL, "--out", str(tmp_path / "r2"), "--evaluate-every", "1",
                             "--classifier", str(tmp_path / "none.npz")], "no classifier at")


def test_demo_writes_every_class_and_evaluate_reads_its_run(capsys, tmp_path):
    run = tmp_path / "demo"
    small = [a for a in SMALL if a not in ("--preset", "tiny")]
    assert main(["demo", "--out", str(run), *small, "--n-samples", "1", "--no-gif"]) == 0
    out = capsys.readouterr().out
    assert f"minigan evaluate --checkpoint {run}" in out
    from minigan.data.synthetic import SYNTHETIC_ACTIONS

    for action in SYNTHETIC_ACTIONS:
        assert (run / "by_action" / f"A{action:03d}.png").stat().st_size > 0, action
        assert np.load(run / "by_action" / f"A{action:03d}_generated.npy").shape == (1, 100, 25, 3)
    assert main(["evaluate", "--checkpoint", str(run), "--n-per-class", "4", "--no-progress"]) == 0
    table = capsys.readouterr().out
    assert "FID" in table and "accuracy" in table
    assert (run / "evaluation.json").is_file()
    assert main(["evaluate", "--checkpoint", str(run), "--n-per-class", "4", "--no-progress",
                 "--markdown"]) == 0
    md = capsys.readouterr().out
    assert "| metric | generated | real (test vs train) |" in md and "| recognition accuracy |" in md


def test_the_options_beyond_the_paper_reach_the_config(capsys, tmp_path):
    from minigan.train import load_checkpoint

    run = tmp_path / "plain"
    assert main(["train", *SMALL, "--no-d-projection", "--ema", "0", "--out", str(run)]) == 0
    ck = load_checkpoint(run)
    assert ck.config["d_projection"] is False and ck.config["ema"] == 0 and ck.generator_avg is None
    assert "embed.weight" not in ck.discriminator
    run = tmp_path / "tiny"
    assert main(["train", *SMALL, "--out", str(run)]) == 0  # the tiny preset's own: both on
    ck = load_checkpoint(run)
    assert ck.config["d_projection"] is True and ck.config["ema"] == 0.99 and ck.generator_avg is not None
    _one_line_error(capsys, ["train", *SMALL, "--ema", "1", "--out", str(tmp_path / "bad")],
                    "ema must lie in [0, 1)")


def test_train_help_gives_the_tiny_presets_value_of_every_option_beyond_the_paper():
    import argparse

    from minigan.commands.train import add_training_options

    parser = argparse.ArgumentParser()
    add_training_options(parser)
    helps = {a.dest: a.help for a in parser._actions}
    for name, value in tiny_options().items():  # every field where tiny is not the paper (off), sizes aside
        shown = "on" if isinstance(value, bool) else value if isinstance(value, str) else f"{value:g}"
        assert f"tiny: {shown}" in helps[name], (name, helps[name])


def test_d_r1_reaches_the_config_and_its_errors_are_one_line(capsys, tmp_path):
    from minigan.train import load_checkpoint

    run = tmp_path / "r1"
    assert main(["train", *SMALL, "--d-r1", "0.05", "--d-r1-every", "2", "--out", str(run)]) == 0
    ck = load_checkpoint(run)
    assert ck.config["d_r1"] == 0.05 and ck.config["d_r1_every"] == 2
    bad = ["--out", str(tmp_path / "bad")]
    _one_line_error(capsys, ["train", *SMALL, "--d-r1", "1", "--d-mbstd", "2", *bad],
                    "d_r1 and d_mbstd cannot be combined")
    _one_line_error(capsys, ["train", *SMALL, "--d-r1", "-1", *bad], "d_r1 must be 0")


def test_g_channels_train_sample_and_resume(capsys, tmp_path):
    run = tmp_path / "run"
    assert main(["train", *SMALL, "--g-channels", "8,12,2,4", "--out", str(run)]) == 0
    capsys.readouterr()
    from minigan.train import load_checkpoint
    from minigan.train.build import load_generator
    ck = load_checkpoint(run)
    assert ck.config["g_channels"] == [8, 12, 2, 4] and ck.config["width"] == 8
    assert load_generator(run).channels == (8, 12, 2, 4)  # rebuilt from the checkpoint's config
    assert main(["sample", "--checkpoint", str(run), "--action", "23", "--n", "1",
                 "--out", str(tmp_path / "s")]) == 0
    _one_line_error(capsys, ["train", "--resume", str(run), "--g-channels", "8,4,2,1"],
                    "--g-channels [8, 4, 2, 1] (the run's: [8, 12, 2, 4])")
    # The run's own channels given again are no contradiction: one more epoch trains.
    assert main(["train", "--resume", str(run), "--g-channels", "8,12,2,4", "--epochs", "2",
                 "--no-progress"]) == 0
    assert load_checkpoint(run).epoch == 2
    with pytest.raises(SystemExit) as exc:
        main(["train", "--g-channels", "8,4", "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    assert "expected four positive integers such as 160,80,16,8, got '8,4'" in capsys.readouterr().err


def test_g_noise_trains_samples_and_a_resume_keeps_it(capsys, tmp_path):
    from minigan.train import load_checkpoint
    from minigan.train.build import load_generator

    run = tmp_path / "run"
    # The tiny preset holds its noise off until step 1200: from step 0 here, to see it trained.
    assert main(["train", *SMALL, "--g-noise-from", "0", "--out", str(run)]) == 0
    ck = load_checkpoint(run)
    assert ck.config["g_noise"] is True and ck.config["g_noise_from"] == 0
    assert "joint_noise.scale" in ck.generator
    assert np.abs(ck.generator["joint_noise.scale"]).max() > 0  # trained from zero
    assert load_generator(run).joint_noise is not None  # rebuilt from the checkpoint's config
    out = tmp_path / "s"
    assert main(["sample", "--checkpoint", str(run), "--action", "23", "--n", "2", "--no-gif",
                 "--out", str(out)]) == 0
    assert np.all(np.isfinite(np.load(out / "A023_sequences.npy")))
    capsys.readouterr()
    _one_line_error(capsys, ["train", "--resume", str(run), "--no-g-noise"],
                    "--g-noise False (the run's: True)")
    _one_line_error(capsys, ["train", "--resume", str(run), "--g-noise-from", "3"],
                    "--g-noise-from 3 (the run's: 0)")
    _one_line_error(capsys, ["train", *SMALL, "--no-g-noise", "--g-noise-from", "3",
                             "--out", str(tmp_path / "bad")],
                    "holds off a joint noise this run does not have")
    plain = load_checkpoint(_plain(tmp_path))  # --no-g-noise alone: the preset's hold-off goes too
    assert "joint_noise.scale" not in plain.generator
    assert plain.config["g_noise"] is False and plain.config["g_noise_from"] == 0


def _plain(tmp_path):
    run = tmp_path / "plain"
    assert main(["train", *SMALL, "--no-g-noise", "--out", str(run)]) == 0
    return run
