"""The route to torch: `minigan export` / `minigan import` lose nothing, one training step in torch
equals one in minigan (float64, every parameter, buffer and Adam moment), and the run comes back
for `minigan sample`. The torch side is the trainer of `examples/train_torch.py`."""
import importlib.util
import pathlib
import socket
import subprocess
import sys

import numpy as np
import pytest

from minigan.cli import main
from minigan.data.codec import Codec
from minigan.data.prepare import prepare_synthetic
from minigan.train import GANTrainer, codec_info, get_preset, load_checkpoint, save_checkpoint
from minigan.train.torch_checkpoint import export_checkpoint, import_checkpoint

ROOT = pathlib.Path(__file__).resolve().parent.parent
# Four configurations: the tiny preset's options (projection D, averaged G, bilinear-h upsampling,
# the joint noise held off past the compared steps), every other option (the label in G's blocks, D's
# minibatch std, the bone penalty, the mismatched labels for D, the mode-seeking term, the kinematic
# output, the joint noise drawn from the first step), the paper's plain model with the conv-transpose
# generator of section 4.3, and the R1 penalty.
CONFIGS = {
    "tiny": dict(name="tiny", dim_z=8, width=16, d_width=4, batch_size=6, seed=5),
    "options": dict(name="tiny", dim_z=8, width=16, d_width=4, batch_size=6, seed=4, g_labels=True, d_mbstd=3,
                    bone_weight=0.2, d_mismatch=0.5, g_mode_seeking=0.3, g_kinematic="data", d_r1=0.0,
                    g_noise=True, g_noise_from=0, upsample="bilinear-h"),
    "convtranspose": dict(name="paper", dim_z=7, width=16, d_width=4, batch_size=6, seed=3,
                          generator="convtranspose", lr=1e-3),
    # The R1 penalty (the tiny preset's; not with the minibatch std) at every second step, so that the
    # compared step has it. minigan takes its gradient by a central difference, torch by a double
    # backward: they differ by the difference's truncation error, 1e-8 or less on the preset before
    # bilinear-h and the joint noise (kept here), 1.1e-8 with them (there it falls with the square of
    # the step: 0.027 at a step of 1e-3, 1.1e-4 at 1e-4, 1.1e-8 at float64's default 1e-6).
    "r1": dict(name="tiny", dim_z=8, width=16, d_width=4, batch_size=6, seed=6, d_r1=0.3, d_r1_every=2,
               upsample="bilinear", g_noise=False),
}


def load_example():
    spec = importlib.util.spec_from_file_location("train_torch", ROOT / "examples" / "train_torch.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def data():
    return prepare_synthetic(n_per_class=5, actions=(9, 27, 43), progress=False)


def trained(data, name, dtype="float64", steps=2, **changes):
    """A trainer after `steps` minigan steps: non-zero Adam moments and running statistics."""
    t = GANTrainer(get_preset(**{**CONFIGS[name], **changes}, dtype=dtype), data.num_classes)
    t.G.codec = Codec.of(data)  # as `train` sets it: the bone penalty decodes with it
    for i in range(steps):
        t.step(data.images[6 * i:6 * i + 6].astype(dtype), data.labels[6 * i:6 * i + 6])
    t.epoch, t.iteration = 1, steps
    return t


def flat(ck):
    """Every array and number of a checkpoint but the run generator, by a unique name."""
    out = {"epoch": ck.epoch, "iteration": ck.iteration, "epoch_batch": ck.epoch_batch}
    parts = (("G", ck.generator), ("D", ck.discriminator), ("opt_g", ck.opt_g), ("opt_d", ck.opt_d),
             ("G_avg", ck.generator_avg or {}))
    for prefix, state in parts:
        out.update({f"{prefix}/{k}": v for k, v in state.items()})
    return out


def run_cli(argv):
    return main([str(a) for a in argv])


@pytest.mark.parametrize("name", CONFIGS)
@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_export_then_import_gives_back_the_same_checkpoint(torch, data, tmp_path, capsys, name, dtype):
    t = trained(data, name, dtype)
    t.epoch_order, t.epoch_batch = np.arange(15)[::-1].copy(), 1  # mid-epoch
    ck = t.to_checkpoint(codec_info(data))
    save_checkpoint(tmp_path / "run", ck)
    assert run_cli(["export", tmp_path / "run", "--to", "torch", tmp_path / "run.pt"]) == 0
    assert run_cli(["import", tmp_path / "run.pt", "--to", tmp_path / "back"]) == 0
    back = load_checkpoint(tmp_path / "back")
    # Saved mid-run, the averaged generator's statistics were stale: torch gets them measured (what
    # sampling there needs), and they come back measured, the same as minigan measures them.
    assert not ck.generator_avg_measured and back.generator_avg_measured
    a, b = flat(t.to_checkpoint(codec_info(data), measure=True)), flat(back)
    assert a.keys() == b.keys() and len(a) > 20
    for k in a:
        assert np.asarray(a[k]).dtype == np.asarray(b[k]).dtype, k
        assert np.array_equal(a[k], b[k]), k
    assert back.rng_state == ck.rng_state and back.config == ck.config and back.data == ck.data
    assert back.epoch_order.tolist() == ck.epoch_order.tolist()


def test_the_file_holds_torch_state_dicts_of_the_twins(torch, data):
    from minigan.models.torch_twin import twins_of_config

    t = trained(data, "tiny")
    state = export_checkpoint(torch, t.to_checkpoint(codec_info(data)))
    tG, tD = twins_of_config(torch, t.config, data.num_classes, state["data"])
    tG.load_state_dict(state["G"])
    tD.load_state_dict(state["D"])
    opt = torch.optim.Adam(tD.parameters())
    opt.load_state_dict(state["opt_d"])
    assert int(opt.state[tD.stem.weight]["step"]) == 2
    z = np.random.default_rng(0).standard_normal((4, 8))
    labels = np.array([0, 1, 2, 1])
    t.G.eval()
    tG.eval()
    np.testing.assert_allclose(tG(torch.from_numpy(z), torch.from_numpy(labels)).detach().numpy(),
                               t.G(z, labels), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", CONFIGS)
def test_one_step_in_torch_equals_one_step_in_minigan_then_samples(torch, data, tmp_path, capsys, name):
    example = load_example()
    t = trained(data, name)
    state = export_checkpoint(torch, t.to_checkpoint(codec_info(data)))
    run = example.TorchRun(torch, state)

    x, y = data.images[9:15].astype(np.float64), data.labels[9:15]
    draw = np.random.default_rng()
    draw.bit_generator.state = t.rng.bit_generator.state
    z = draw.standard_normal((6, t.config.dim_z))  # the z that `t.step` draws next
    y_wrong = None
    if t.config.d_mismatch:  # then the other labels, drawn after z
        y_wrong = torch.from_numpy((y + draw.integers(1, t.num_classes, size=6)) % t.num_classes)
    noise = None
    if t.config.g_noise and t.iteration < t.config.g_noise_from:  # held off: zeros, nothing drawn
        noise = torch.zeros(6, 3, 64, 25, dtype=torch.float64)
    elif t.config.g_noise:  # then the joint noise's draws, a mode-seeking pair's shared
        noise = draw.standard_normal((6, 3, 64, 25))
        if t.config.g_mode_seeking:
            noise[3:] = noise[:3]
        noise = torch.from_numpy(noise)
    t.step(x, y)
    run.step(torch.from_numpy(x), torch.from_numpy(y), torch.from_numpy(z), y_wrong, noise)

    final = run.state()
    ours = flat(t.to_checkpoint(codec_info(data), measure=True))  # statistics measured, as torch's are
    theirs = flat(import_checkpoint(torch, final))
    assert ours.keys() == theirs.keys()
    worst = max(float(np.max(np.abs(np.asarray(ours[k], np.float64) - np.asarray(theirs[k], np.float64))))
                for k in ours)
    assert worst <= 1e-8, worst
    assert {k for k in ours if "running_var" in k or "num_batches_tracked" in k}  # the buffers were compared
    assert ours["opt_g/step"] == theirs["opt_g/step"] == 3

    path = tmp_path / "torch_run.pt"
    torch.save(final, path)
    assert run_cli(["import", path, "--to", tmp_path / "back"]) == 0
    out = tmp_path / "samples"
    assert run_cli(["sample", "--checkpoint", tmp_path / "back", "--action", 27, "--n", 2, "--no-gif",
                    "--out", out]) == 0
    sequences = np.load(out / "A027_sequences.npy")
    assert sequences.shape == (2, 100, 25, 3) and np.all(np.isfinite(sequences))


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_example_script_trains_alone_and_in_a_ddp_group_of_one_alike(torch, data, tmp_path, monkeypatch):
    example = load_example()
    data.save(tmp_path / "data.npz")
    common = ["--preset", "paper", "--data", tmp_path / "data.npz", "--seed", "2", "--batch-size", "6",
              "--width", "16", "--d-width", "4", "--dim-z", "8", "--steps", "3", "--epochs", "3"]
    assert example.main([str(a) for a in common + ["--out", tmp_path / "alone.pt"]]) == 0
    # torchrun's environment for one process: a gloo group of world size 1, G and D in DDP.
    for key, value in {"RANK": "0", "WORLD_SIZE": "1", "LOCAL_RANK": "0", "MASTER_ADDR": "127.0.0.1",
                       "MASTER_PORT": str(_free_port())}.items():
        monkeypatch.setenv(key, value)
    assert example.main([str(a) for a in common + ["--out", tmp_path / "ddp.pt"]]) == 0
    assert not torch.distributed.is_initialized()
    alone = torch.load(tmp_path / "alone.pt", weights_only=True)
    ddp = torch.load(tmp_path / "ddp.pt", weights_only=True)
    # 12 training samples, 2 batches per epoch: 3 steps end mid-epoch.
    assert alone["iteration"] == ddp["iteration"] == 3 and alone["epoch_batch"] == 1
    for part in ("G", "D"):
        for k, v in alone[part].items():
            assert torch.equal(v, ddp[part][k]), (part, k)
    for part in ("opt_g", "opt_d"):
        assert alone[part]["state"].keys() == ddp[part]["state"].keys() and alone[part]["state"]
        for i, moments in alone[part]["state"].items():
            for k, v in moments.items():
                assert torch.equal(v, ddp[part]["state"][i][k]), (part, i, k)
    start = export_start(torch, data, tmp_path)["G"]
    moved = [k for k, v in alone["G"].items() if not torch.equal(v, start[k])]
    assert moved, "training changed nothing"
    # The script continues its own file mid-epoch, and minigan takes it back.
    monkeypatch.delenv("RANK")
    assert example.main(["--init", str(tmp_path / "alone.pt"), "--data", str(tmp_path / "data.npz"),
                         "--out", str(tmp_path / "more.pt")]) == 0
    assert torch.load(tmp_path / "more.pt", weights_only=True)["epoch"] == 3
    assert run_cli(["import", tmp_path / "more.pt", "--to", tmp_path / "back"]) == 0
    assert load_checkpoint(tmp_path / "back").iteration == 6
    # ... and minigan trains on from there.
    assert run_cli(["train", "--resume", tmp_path / "back", "--epochs", 4, "--no-progress"]) == 0
    assert load_checkpoint(tmp_path / "back").iteration == 8


def export_start(torch, data, tmp_path):
    """The state a fresh `--preset paper --seed 2` run of the example starts from."""
    config = get_preset("paper", data=str(tmp_path / "data.npz"), seed=2, batch_size=6, width=16, d_width=4,
                        dim_z=8)
    return export_checkpoint(torch, GANTrainer(config, data.num_classes).to_checkpoint(codec_info(data)))


def _one_line(capsys, argv, fragment):
    assert run_cli(argv) == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err and "\n" not in err, err


def test_refusals_are_one_line(torch, data, tmp_path, capsys):
    t = trained(data, "tiny", steps=1)
    save_checkpoint(tmp_path / "run", t.to_checkpoint(codec_info(data)))
    assert run_cli(["export", tmp_path / "run", "--to", "torch", tmp_path / "run.pt"]) == 0
    _one_line(capsys, ["export", tmp_path / "run", "--to", "torch", tmp_path / "run.pt"], "--overwrite")
    _one_line(capsys, ["import", tmp_path / "run.pt", "--to", tmp_path / "run"], "--overwrite")
    assert run_cli(["import", tmp_path / "run.pt", "--to", tmp_path / "run", "--overwrite"]) == 0
    _one_line(capsys, ["import", tmp_path / "missing.pt", "--to", tmp_path / "new"], "no torch checkpoint")
    (tmp_path / "foreign.pt").write_bytes(b"not a torch file")
    new = tmp_path / "new"
    _one_line(capsys, ["import", tmp_path / "foreign.pt", "--to", new], "not a readable torch checkpoint")
    torch.save({"weights": torch.zeros(2)}, tmp_path / "other.pt")
    _one_line(capsys, ["import", tmp_path / "other.pt", "--to", new], "not a minigan torch checkpoint")
    state = torch.load(tmp_path / "run.pt", weights_only=True)
    state["G"]["project.weight"] = state["G"]["project.weight"][:1]
    torch.save(state, tmp_path / "bad.pt")
    _one_line(capsys, ["import", tmp_path / "bad.pt", "--to", tmp_path / "new"], "G does not fit")
    assert not (tmp_path / "new").exists()


def test_without_torch_minigan_imports_and_the_commands_say_so(tmp_path):
    code = (
        "import sys; sys.modules['torch'] = None\n"  # `import torch` now raises ImportError
        "import minigan, minigan.models.torch_twin, minigan.train.torch_checkpoint\n"
        "from minigan.cli import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    for argv in (["export", "RUN", "--to", "torch", "OUT.pt"], ["import", "OUT.pt", "--to", "RUN"]):
        done = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True,
                              cwd=tmp_path)
        assert done.returncode == 2, done.stderr
        err = done.stderr.strip()
        assert f"torch is needed for minigan {argv[0]}" in err and "\n" not in err, err


@pytest.mark.parametrize("command", ["export", "import"])
def test_help_needs_no_torch(command):
    code = ("import sys; sys.modules['torch'] = None\n"
            "from minigan.cli import main\n"
            "sys.exit(main(sys.argv[1:]))\n")
    done = subprocess.run([sys.executable, "-c", code, command, "--help"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f"usage: minigan {command}") and "--to" in done.stdout


def test_the_r1_penalty_under_torchrun_is_refused(torch, data):
    state = export_checkpoint(torch, trained(data, "r1").to_checkpoint(codec_info(data)))
    with pytest.raises(ValueError, match="R1 penalty .* not supported under torchrun"):
        load_example().TorchRun(torch, state, distributed=True)


def test_example_script_continues_a_run_with_joint_noise_and_minigan_takes_it_back(torch, data, tmp_path):
    example = load_example()
    t = trained(data, "options", dtype="float32")
    assert t.config.g_noise and t.config.g_mode_seeking
    data.save(tmp_path / "data.npz")
    torch.save(export_checkpoint(torch, t.to_checkpoint(codec_info(data))), tmp_path / "run.pt")
    assert example.main(["--init", str(tmp_path / "run.pt"), "--data", str(tmp_path / "data.npz"),
                         "--steps", "2", "--out", str(tmp_path / "more.pt")]) == 0
    more = torch.load(tmp_path / "more.pt", weights_only=True)
    start = t.G.state_dict()["joint_noise.scale"]
    assert not np.array_equal(more["G"]["joint_noise.scale"].numpy(), start)  # torch trained the scales
    assert run_cli(["import", tmp_path / "more.pt", "--to", tmp_path / "back"]) == 0
    assert load_checkpoint(tmp_path / "back").iteration == 4


def test_example_script_holds_the_joint_noise_off_until_the_runs_step(torch, data, tmp_path):
    example = load_example()
    t = trained(data, "options", dtype="float32", g_noise_from=3)  # two steps held off in minigan
    assert not t.G.joint_noise.scale.data.any()
    data.save(tmp_path / "data.npz")
    torch.save(export_checkpoint(torch, t.to_checkpoint(codec_info(data))), tmp_path / "run.pt")
    scales = []
    for steps in (1, 2):  # step 2 is held off as minigan's were, step 3 draws the noise
        out = tmp_path / f"more{steps}.pt"
        assert example.main(["--init", str(tmp_path / "run.pt"), "--data", str(tmp_path / "data.npz"),
                             "--steps", str(steps), "--out", str(out)]) == 0
        scales.append(torch.load(out, weights_only=True)["G"]["joint_noise.scale"].numpy())
    assert not scales[0].any() and np.abs(scales[1]).max() > 0
