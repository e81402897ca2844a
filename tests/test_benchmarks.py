"""The benchmark scripts run: BENCHMARKS.md is only as true as the code that writes it, and nothing
else imports `benchmarks/`. Small shapes, one repeat: this checks that they run, not how fast."""
import importlib
import math
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))  # the scripts import each other by module name
bench_layers = importlib.import_module("bench_layers")
bench_train = importlib.import_module("bench_train")


def _positive_times(times):
    return all(math.isfinite(t) and t > 0 for t in times)


def test_every_layer_case_builds_the_same_module_on_both_sides(torch):
    for label, name, args, kwargs, _ in bench_layers.CASES:
        ours, theirs = bench_layers._pair(torch, name, args, kwargs)
        assert type(ours).__name__ == type(theirs).__name__ == name, label
        assert set(ours.state_dict()) == set(theirs.state_dict()), label


@pytest.mark.parametrize("name, args, shape", [("LeakyReLU", (0.2,), (2, 3, 8, 8)),
                                               ("BatchNorm2d", (3,), (4, 3, 8, 8)),
                                               ("Conv2d", (3, 4, 3), (2, 3, 8, 8))])
def test_bench_layer_times_both_sides_forward_and_backward(torch, name, args, shape):
    times = bench_layers.bench_layer(torch, name, args, {}, shape, repeats=2, settle_s=0.01)
    assert len(times) == 4 and _positive_times(times)


def test_bench_preset_times_one_step_on_both_sides(torch):
    times = bench_train.bench_preset(torch, "tiny", 1, batch=4, num_classes=3, settle_s=0.01,
                                     width=8, d_width=2, dim_z=4)
    assert len(times) == 2 and _positive_times(times)


def test_profile_step_explains_itself_and_refuses_an_unknown_preset():
    script = ROOT / "benchmarks" / "profile_step.py"
    shown = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True,
                           timeout=60)
    assert shown.returncode == 0 and "{paper,tiny}" in shown.stdout and "--json" in shown.stdout
    refused = subprocess.run([sys.executable, str(script), "big"], capture_output=True, text=True, timeout=60)
    assert refused.returncode == 2 and "invalid choice: 'big'" in refused.stderr


def test_bench_layer_turns_time_as_many_calls_as_fit_in_a_turn(torch, monkeypatch):
    # A fast layer times several calls a turn, a slow one one; each side's times come back as its own.
    monkeypatch.setattr(bench_layers, "MAX_CALLS", 4)
    counts = []
    real_turn = bench_layers._turn

    def counting_turn(fwd, bwd, setup, calls, warm_s=bench_layers.WARM_S):
        counts.append(calls)
        return real_turn(fwd, bwd, setup, calls, warm_s=0.0)

    monkeypatch.setattr(bench_layers, "_turn", counting_turn)
    times = bench_layers.bench_layer(torch, "ReLU", (), {}, (2, 3, 4, 4), repeats=2, settle_s=0.0, turn_s=1.0)
    assert counts == [1, 1, 4, 4, 4, 4] and _positive_times(times)
    counts.clear()
    bench_layers.bench_layer(torch, "ReLU", (), {}, (2, 3, 4, 4), repeats=1, settle_s=0.0, turn_s=0.0)
    assert counts == [1, 1, 1, 1]


def test_bench_train_explains_itself_and_refuses_an_unknown_preset():
    script = ROOT / "benchmarks" / "bench_train.py"
    shown = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True,
                           timeout=60)
    assert shown.returncode == 0 and "{paper,tiny}" in shown.stdout and "--json" in shown.stdout
    refused = subprocess.run([sys.executable, str(script), "big"], capture_output=True, text=True, timeout=60)
    assert refused.returncode == 2 and "invalid choice: 'big'" in refused.stderr


def test_profile_step_times_the_tiny_presets_own_step():
    # The demo's step: its kinematic output decodes with the benchmarks' codec, its extra terms run.
    profile_step = importlib.import_module("profile_step")
    rows, step_ms = profile_step.profile("tiny", steps=1, batch=8)
    kinds = {name: kind for name, kind, _, _ in rows}
    assert kinds["G.kinematic"] == "KinematicOutput" and kinds["D.embed"] == "ClassProjection"
    assert all(f >= 0 and b >= 0 for _, _, f, b in rows[:-1]) and step_ms > 0
    assert math.isclose(sum(f + b for _, _, f, b in rows), step_ms, rel_tol=1e-9)


def test_bench_spin_times_each_exponent_in_every_round(monkeypatch):
    bench_spin = importlib.import_module("bench_spin")
    from minigan.train import presets

    real = presets.get_preset
    small = dict(dim_z=4, width=8, d_width=2, batch_size=4)
    monkeypatch.setattr(presets, "get_preset", lambda name, **kw: real(name, **{**small, **kw}))
    monkeypatch.delenv("OPENBLAS_THREAD_TIMEOUT", raising=False)
    times = bench_spin.rounds_of_turns("tiny", rounds=2, steps=1, exponents=[28, 22], settle_s=0.0)
    assert sorted(times) == [22, 28] and all(len(v) == 2 and _positive_times(v) for v in times.values())


def test_bench_spin_explains_itself():
    script = ROOT / "benchmarks" / "bench_spin.py"
    shown = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True,
                           timeout=60)
    assert shown.returncode == 0 and "--exponents" in shown.stdout and "2^exponent" in shown.stdout


def _winograd_everywhere(monkeypatch):
    """Winograd's path for every 3x3 stride-1 convolution with even outputs; returns its forwards' log."""
    from minigan.nn.functional import _conv_winograd as winograd

    for name, value in [("MIN_CHANNELS", 0), ("MAX_OUT_PIXELS", 10 ** 9), ("MIN_MULTIPLY_ADDS", 0.0)]:
        monkeypatch.setattr(winograd, name, value)
    taken, real = [], winograd.forward
    monkeypatch.setattr(winograd, "forward", lambda *a: taken.append(winograd.ENABLED) or real(*a))
    return taken


def test_bench_winograd_times_the_step_with_and_without_in_every_round(monkeypatch):
    bench_winograd = importlib.import_module("bench_winograd")
    from minigan.nn.functional import _conv_winograd as winograd
    from minigan.train import presets

    real = presets.get_preset
    small = dict(dim_z=4, width=8, d_width=2, batch_size=4)
    monkeypatch.setattr(presets, "get_preset", lambda name, **kw: real(name, **{**small, **kw}))
    taken = _winograd_everywhere(monkeypatch)
    times = bench_winograd.step_turns("paper", rounds=2, steps=1, settle_s=0.0)
    assert sorted(times) == [False, True] and all(len(v) == 2 and _positive_times(v) for v in times.values())
    assert set(taken) == {True}  # the path is taken with the setting on, and never with it off
    assert winograd.ENABLED  # left as it was


def test_bench_winograd_times_the_layers_with_and_without(monkeypatch):
    bench_winograd = importlib.import_module("bench_winograd")
    taken = _winograd_everywhere(monkeypatch)
    times = bench_winograd.layer_turns(rounds=2, batch=2, layers=[(4, 3, 6)], settle_s=0.0)
    assert list(times) == [(4, 3, 6)] and all(len(v) == 2 and all(_positive_times(t) for t in v)
                                              for v in times[(4, 3, 6)].values())
    assert set(taken) == {True}


def test_bench_winograd_explains_itself():
    script = ROOT / "benchmarks" / "bench_winograd.py"
    shown = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True,
                           timeout=60)
    assert shown.returncode == 0 and "--rounds" in shown.stdout and "layers" in shown.stdout


def test_the_layer_table_spreads_each_layers_rounds_over_the_run(torch, monkeypatch):
    # Round r of every layer before round r + 1 of any: a burst of load elsewhere lands in a round of
    # many layers (which their medians drop), not in all the rounds of one.
    cases = [("a", "ReLU", (), {}, (2, 3, 4, 4)), ("b", "LeakyReLU", (0.2,), {}, (2, 3, 4, 4))]
    seen = []
    real_round = bench_layers.LayerTurns.round

    def recording_round(self, *args, **kwargs):
        seen.append((type(self.ours).__name__, self.rounds))
        return real_round(self, *args, **kwargs)

    monkeypatch.setattr(bench_layers.LayerTurns, "round", recording_round)
    rows = bench_layers.run(torch, repeats=2, progress=lambda _: None, cases=cases, settle_s=0.0, turn_s=0.0)
    assert seen == [(name, r) for r in range(3) for name in ("ReLU", "LeakyReLU")]
    assert [r[0] for r in rows] == ["a", "b"] and all(_positive_times(r[4:]) for r in rows)


def test_the_extra_step_row_is_openblas_own_spin():
    from minigan.train.blas_threads import OPENBLAS_EXPONENT

    assert bench_train.THREAD_TIMEOUT == OPENBLAS_EXPONENT


def test_bench_bn_passes_times_both_backwards_and_one_pass_in_every_round(torch):
    bench_bn_passes = importlib.import_module("bench_bn_passes")
    times = bench_bn_passes.turns(torch, (4, 3, 8, 8), rounds=3, calls=1, settle_s=0.0, warm_s=0.0)
    assert sorted(times) == ["minigan", "one pass", "torch"]
    assert all(len(v) == 3 and _positive_times(v) for v in times.values())
    rows, ratio = bench_bn_passes.summary(times)
    assert rows["one pass"][1] == 1.0  # the unit
    assert ratio == pytest.approx(rows["minigan"][0] / rows["torch"][0])


def test_bench_bn_passes_times_the_same_gradients_on_both_sides(torch):
    # Both timed calls compute batch norm's three gradients of the same input and upstream gradient.
    bench_bn_passes = importlib.import_module("bench_bn_passes")
    calls = bench_bn_passes.sides(torch, (4, 3, 8, 8))
    ours, theirs = calls["minigan"](), calls["torch"]()
    for a, b in zip(ours, theirs):
        assert a.shape == tuple(b.shape)
        assert abs(a - b.numpy()).max() <= 1e-5 * max(1.0, abs(a).max())


def test_bench_bn_passes_explains_itself_and_refuses_a_bad_shape():
    script = ROOT / "benchmarks" / "bench_bn_passes.py"
    shown = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True,
                           timeout=60)
    assert shown.returncode == 0 and "--shape" in shown.stdout and "--rounds" in shown.stdout
    for bad in ("8,16", "8,16,x,8", "0,16,8,8"):
        refused = subprocess.run([sys.executable, str(script), "--shape", bad], capture_output=True,
                                 text=True, timeout=60)
        assert refused.returncode == 2 and "four positive sizes" in refused.stderr, bad


def test_the_batch_norm_section_has_a_row_for_each_batch_norm_of_the_layer_table(torch, monkeypatch):
    bench_bn_passes = importlib.import_module("bench_bn_passes")
    run_script = importlib.import_module("run")
    labels = [label for label, _ in bench_bn_passes.layer_cases()]
    assert labels == [c[0] for c in bench_layers.CASES if c[1] == "BatchNorm2d"] and len(labels) == 5
    monkeypatch.setattr(bench_bn_passes, "layer_cases", lambda: [(label, (2, 3, 4, 4)) for label in labels])
    real_turns = bench_bn_passes.turns
    monkeypatch.setattr(bench_bn_passes, "turns",
                        lambda torch, shape, rounds, calls, settle_s, warm_s:
                        real_turns(torch, shape, rounds, 1, 0.0, 0.0))
    text = run_script.bn_section(torch, repeats=2)
    rows = [line for line in text.splitlines() if line.startswith("| ") and "2x3x4x4" in line]
    assert [row.split(" | ")[0].lstrip("| ") for row in rows] == labels
    assert all(len(row.strip("|").split("|")) == 8 for row in rows)
