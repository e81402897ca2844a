"""The README's gradient-check example runs as written, its quickstart names real commands, and its
options section gives the tiny preset's value of every option beyond the paper."""
import pathlib
import re

from preset_checks import tiny_options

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



def _option_bullets():
    """{flag: its bullet} of the README's section on what the tiny preset adds to the paper."""
    section = README.read_text().split("### What the `tiny` preset adds")[1].split("\n### ")[0]
    bullet = r"^- `(--[a-z0-9-]+)[^\n]*(?:\n  [^\n]*)*"  # its first line and the indented ones after it
    return {m.group(1): m.group(0) for m in re.finditer(bullet, section, re.M)}


def test_the_tiny_presets_options_are_off_in_the_paper_preset_and_the_readme_gives_their_values():
    options = tiny_options()  # every field where tiny is not the paper (off), sizes aside
    bullets = _option_bullets()
    for name, value in sorted(options.items()):
        if name == "g_noise_from":  # said in --g-noise's bullet
            assert f"from step {value} " in bullets["--g-noise"]
            continue
        flag = "--" + name.replace("_", "-")
        head = bullets[flag].split(")")[0]  # "- `--flag [VALUE]` (tiny: ..."
        if isinstance(value, bool):
            assert "(tiny: on" in head, head
        elif isinstance(value, str):
            assert f"`{flag} {value}`" in head, head
        else:  # a weight: written as the flag's value ("--d-r1 0.02") or in the parenthesis ("tiny: 0.05")
            assert f"tiny: {value:g}" in head or f"`{flag} {value:g}` (tiny: on" in head, head
