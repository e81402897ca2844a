"""The README's gradient-check example runs as written, and its quickstart names real commands."""
import pathlib
import re

README = pathlib.Path(__file__).resolve().parent.parent / "README.md"


def test_readme_gradcheck_example_runs(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "README has no python example"
    namespace = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    errors = namespace["nn"].gradcheck(namespace["layer"], namespace["x"])
    assert set(errors) == {"input", "weight"} and max(errors.values()) < 1e-6
    # The same check catches a wrong backward: drop the weight gradient's x factor.
    layer = namespace["layer"]
    layer.backward = lambda dout: (layer._take_cache(), layer.weight.grad.__iadd__(dout.sum(axis=(0, 2, 3))),
                                   layer.weight.data[None, :, None, None] * dout)[2]
    try:
        namespace["nn"].gradcheck(layer, namespace["x"])
    except AssertionError as exc:
        assert "weight" in str(exc)
    else:
        raise AssertionError("gradcheck accepted a wrong weight gradient")


def test_quickstart_commands_exist():
    from minigan.cli import COMMANDS

    text = README.read_text()
    quick = text[text.index("## Quickstart"):text.index("## Commands")]
    assert 'pip install -e ".[test]"' in quick and "python -m pytest" in quick and "minigan demo" in quick
    names = {n for n, _, _ in COMMANDS}
    for cmd in re.findall(r"`minigan ([a-z-]+)", text):
        assert cmd in names, cmd


# What makes the tiny preset other than the paper's model without being an option: its sizes.
SIZES = {"preset", "dim_z", "width", "d_width", "batch_size", "lr", "epochs", "n_per_class", "sample_every"}


def _option_bullets():
    """{flag: its bullet} of the README's section on what the tiny preset adds to the paper."""
    section = README.read_text().split("### What the `tiny` preset adds")[1].split("\n### ")[0]
    bullet = r"^- `(--[a-z0-9-]+)[^\n]*(?:\n  [^\n]*)*"  # its first line and the indented ones after it
    return {m.group(1): m.group(0) for m in re.finditer(bullet, section, re.M)}


def test_the_tiny_presets_options_are_off_in_the_paper_preset_and_the_readme_gives_their_values():
    import dataclasses

    from minigan.train.presets import TrainConfig, get_preset

    paper, tiny = get_preset("paper"), get_preset("tiny")
    assert paper == TrainConfig(preset="paper")  # the paper preset is the defaults: every option off
    beyond = {f.name for f in dataclasses.fields(TrainConfig)
              if getattr(tiny, f.name) != getattr(paper, f.name)} - SIZES
    assert beyond == {"d_projection", "ema", "g_labels", "d_mismatch", "g_mode_seeking", "g_kinematic",
                      "d_r1", "upsample", "g_noise", "g_noise_from"}
    bullets = _option_bullets()
    for name in sorted(beyond - {"g_noise_from"}):
        flag, value = "--" + name.replace("_", "-"), getattr(tiny, name)
        head = bullets[flag].split(")")[0]  # "- `--flag [VALUE]` (tiny: ..."
        if isinstance(value, bool):
            assert "(tiny: on" in head, head
        elif isinstance(value, str):
            assert f"`{flag} {value}`" in head, head
        else:  # a weight: written as the flag's value ("--d-r1 0.02") or in the parenthesis ("tiny: 0.05")
            assert f"tiny: {value:g}" in head or f"`{flag} {value:g}` (tiny: on" in head, head
    assert f"from step {tiny.g_noise_from} " in bullets["--g-noise"]
