"""Every notebook in nbs/ runs top to bottom, shrunk by its parameters cell, and shows its figures.

A notebook's first code cell is tagged `parameters`; the overrides below are appended to it, so CI
runs each notebook small. The executed notebook must hold at least MIN_IMAGES[name] `image/png`
outputs, so a notebook whose figures do not display fails. Notebooks are committed without outputs,
and each has a current rendered page in docs/ (scripts/render_docs.py), both checked here too.
"""
import importlib.util
import json
import os
import pathlib
import re

import pytest

from minigan.cli import main

ROOT = pathlib.Path(__file__).resolve().parent.parent
NBS = ROOT / "nbs"
DOCS = ROOT / "docs"

# Appended to each notebook's parameters cell (one entry per notebook).
OVERRIDES = {
    "01_tssi.ipynb": "N_PER_CLASS = 4",
    "02_layers.ipynb": "",
    "02b_transposed_conv.ipynb": "N_DRAWS = 4; G_WIDTH = 16; N_SAMPLES = 4",
    "03_training.ipynb": "EPOCHS = 1; N_PER_CLASS = 4; WIDTH = 8; D_WIDTH = 2; DIM_Z = 8; BATCH_SIZE = 8",
    "04_evaluation.ipynb": "N_PER_CLASS = 40\nGAN_EPOCHS = 1\nN_GENERATED = 20",
    # 05 trains nothing: it reads a results folder, here one quick-mode study made for the test.
    "05_experiments.ipynb": 'import os; RESULTS = os.environ["MINIGAN_STUDY_RESULTS"]',
}

# The fewest `image/png` outputs each notebook shows when run at its small size.
MIN_IMAGES = {
    "01_tssi.ipynb": 7,
    "02_layers.ipynb": 3,
    "02b_transposed_conv.ipynb": 2,
    "03_training.ipynb": 8,
    "04_evaluation.ipynb": 5,
    "05_experiments.ipynb": 3,
}

NOTEBOOKS = sorted(p.name for p in NBS.glob("*.ipynb"))


def _render_docs():
    spec = importlib.util.spec_from_file_location("render_docs", ROOT / "scripts" / "render_docs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_notebook_has_overrides_and_a_minimum():
    assert NOTEBOOKS, "no notebooks found in nbs/"
    missing = [n for n in NOTEBOOKS if n not in OVERRIDES]
    assert not missing, f"add the small-run parameters of {missing} to OVERRIDES"
    missing = [n for n in NOTEBOOKS if n not in MIN_IMAGES]
    assert not missing, f"add the number of figures {missing} show to MIN_IMAGES"


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_committed_clean(name):
    nb = json.loads((NBS / name).read_text())
    for i, cell in enumerate(nb["cells"]):
        if cell["cell_type"] == "code":
            assert cell.get("outputs") == [], f"{name}: cell {i} has outputs; clear them before committing"
            assert cell.get("execution_count") is None, f"{name}: cell {i} has an execution count"
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert code and "parameters" in code[0].get("metadata", {}).get("tags", []), (
        f"{name}: the first code cell must be tagged 'parameters'"
    )


def test_figures_stay_open():
    # A library that closes its figures or switches the backend leaves a notebook nothing to show.
    banned = re.compile(r"\bplt\.close\(|matplotlib\.use\(|\bimport matplotlib\.pyplot|\.close\(fig")
    offenders = [str(p.relative_to(ROOT)) for p in (ROOT / "minigan").rglob("*.py")
                 if banned.search(p.read_text())]
    assert not offenders, f"these modules close figures or switch the matplotlib backend: {offenders}"


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_rendered_page_is_current(name):
    render_docs = _render_docs()
    page = DOCS / f"{pathlib.Path(name).stem}.md"
    assert page.exists(), f"docs/{page.name} is missing: run python scripts/render_docs.py {page.stem}"
    recorded = render_docs.recorded_hash(page)
    assert recorded is not None, f"docs/{page.name} records no source hash: re-render it"
    assert recorded[0] == name and recorded[1] == render_docs.source_hash(NBS / name), (
        f"docs/{page.name} was rendered from an older {name}: run python scripts/render_docs.py {page.stem}"
    )
    for link in re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", page.read_text()):
        assert (DOCS / link).exists(), f"docs/{page.name} shows {link}, which is not in docs/"
    readme = (ROOT / "README.md").read_text()
    assert f"(docs/{page.name})" in readme, f"README.md does not link docs/{page.name}"


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_first_cell_states_the_measured_time(name):
    """The time a reader should expect, in the first cell, agrees with the rendered page's measurement."""
    first = "".join(json.loads((NBS / name).read_text())["cells"][0]["source"])
    stated = re.search(r"\*Time at full size: about (\d+) (s|min) ", first)
    assert stated, f"{name}: the first cell does not state '*Time at full size: about N s|min ...*'"
    stated_s = int(stated.group(1)) * (60 if stated.group(2) == "min" else 1)
    measured = re.search(r"size full seconds (\d+)", (DOCS / f"{pathlib.Path(name).stem}.md").read_text())
    assert measured, f"docs page of {name} records no full-size time"
    measured_s = max(1, int(measured.group(1)))
    # Within a factor of 2, or 10 s for the short ones, whose time is mostly the kernel's start.
    close = 0.5 <= stated_s / measured_s <= 2 or abs(stated_s - measured_s) <= 10
    assert close, f"{name}: states {stated_s} s, the render measured {measured_s} s"


def test_source_hash_ignores_outputs_and_sees_sources(tmp_path):
    render_docs = _render_docs()
    nb = json.loads((NBS / NOTEBOOKS[0]).read_text())
    code = next(c for c in nb["cells"] if c["cell_type"] == "code")
    before = tmp_path / "a.ipynb"
    before.write_text(json.dumps(nb))
    code["outputs"] = [{"output_type": "stream", "name": "stdout", "text": ["ran\n"]}]
    code["execution_count"] = 3
    ran = tmp_path / "b.ipynb"
    ran.write_text(json.dumps(nb))
    assert render_docs.source_hash(before) == render_docs.source_hash(ran)
    code["source"] = "".join(code["source"]) + "\n# edited"
    edited = tmp_path / "c.ipynb"
    edited.write_text(json.dumps(nb))
    assert render_docs.source_hash(edited) != render_docs.source_hash(before)


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs_and_shows_its_figures(name, tmp_path, monkeypatch):
    if os.environ.get("MINIGAN_REQUIRE_TORCH") != "1":  # in CI the notebook stack is required
        pytest.importorskip("nbclient")
    # Figures the notebook writes go to a temporary folder, so the run leaves the tree untouched.
    monkeypatch.setenv("MINIGAN_NB_OUT", str(tmp_path))
    if name == "05_experiments.ipynb":
        monkeypatch.setenv("MINIGAN_STUDY_RESULTS", str(_quick_results(tmp_path / "results")))
    nb = _render_docs().execute(NBS / name, OVERRIDES.get(name, ""), timeout=600)
    images = sum("image/png" in out.get("data", {}) for cell in nb.cells if cell.cell_type == "code"
                 for out in cell.outputs)
    assert images >= MIN_IMAGES[name], (
        f"{name} shows {images} figures, expected at least {MIN_IMAGES[name]}: does every figure display?"
    )


def _quick_results(root):
    """A results folder holding one study's quick-mode output, as `minigan study lr --quick` writes it."""
    assert main(["study", "lr", "--quick", "--out", str(root / "quick" / "lr"), "--no-progress"]) == 0
    return root
