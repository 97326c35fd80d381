"""The README's suite tables are what docs/readme_tables.py makes of docs/suite-full."""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs"))

import readme_tables  # noqa: E402


def test_the_readme_tables_come_from_the_committed_sweep():
    sweep = ROOT / "docs" / "suite-full"
    report, rows = readme_tables.load(sweep, sweep / "results_previous_law.csv")
    text = (ROOT / "README.md").read_text()
    for tag, block in readme_tables.blocks(report, rows).items():
        found = re.search(rf"<!-- {tag} -->\n(.*?)\n<!-- /{tag} -->", text, flags=re.S)
        assert found is not None and found.group(1) == block, tag
