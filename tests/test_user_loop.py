"""The README's user-loop example runs as printed (the README embeds docs/user_loop.py)."""

from __future__ import annotations

import re
import runpy
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_shows_the_user_loop_verbatim():
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"<!-- user-loop -->\n```python\n(.*?)```", readme, re.S)
    assert block is not None, "README lacks the user-loop block"
    assert block.group(1) == (ROOT / "docs" / "user_loop.py").read_text()


def test_user_loop_runs(capsys):
    runpy.run_path(str(ROOT / "docs" / "user_loop.py"), run_name="__main__")
    S = float(capsys.readouterr().out.strip().splitlines()[-1])
    assert S > 0.5  # the arm stays clear and manipulable over the first 0.2 s
