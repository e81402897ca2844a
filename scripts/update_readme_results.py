"""Rewrite README.md's table of the paper's claims from results/<study>/claims.json.

Usage: python scripts/update_readme_results.py   (from the repository's root)
"""
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from minigan.studies.readme_table import replace_table  # noqa: E402

if __name__ == "__main__":
    readme = ROOT / "README.md"
    readme.write_text(replace_table(readme.read_text(), ROOT / "results"))
    print(f"wrote the results table of {readme}")
