"""The README's results table: one row per claim of the paper, filled from the studies' folders.

A study that has been run at full size wrote `results/<study>/claims.json`; its rows come from
there. A study not run yet (or run only with `--quick`, which measures nothing) keeps its claims
with "pending". `python scripts/update_readme_results.py` rewrites the table in README.md; a test
checks that the README holds what this module makes of the committed results.
"""

import json

from minigan.studies import STUDIES
from minigan.studies.claims import read_claims

HEADER = (
    "| claim | paper figure | measured here (mean ± std) | holds here? | command |",
    "|---|---|---|---|---|",
)
BEGIN = "<!-- results table: written by `python scripts/update_readme_results.py` from results/<study>/ -->"
END = "<!-- end of results table -->"


def full_claims(folder):
    """The claims a full-size study wrote into `folder`, or None (not run, or quick mode only)."""
    identity, path = folder / "study.json", folder / "claims.json"
    if not (identity.is_file() and path.is_file()) or json.loads(identity.read_text()).get("quick", True):
        return None
    return read_claims(path)


def rows(results):
    """Markdown rows of every study's claims, in `minigan study --list` order."""
    lines = list(HEADER)
    for name, study in STUDIES.items():
        found = full_claims(results / name)
        if found is None:
            pending = "pending | pending"
            lines += [f"| {c} | {f} | {pending} | `minigan study {name}` |" for c, f in study.claim_texts]
        else:
            lines += [f"| {c.claim} | {c.figure} | {c.measured} | {c.holds} | `{c.command}` |" for c in found]
    return lines


def replace_table(readme_text, results):
    """`readme_text` with the block between BEGIN and END replaced by the current table."""
    if BEGIN not in readme_text or END not in readme_text:
        raise ValueError(f"README has no results table markers ({BEGIN!r} ... {END!r})")
    head, rest = readme_text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return head + BEGIN + "\n" + "\n".join(rows(results)) + "\n" + END + tail
