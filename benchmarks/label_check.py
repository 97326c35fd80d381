"""How the suite's feasibility labels would change with another number of flood starts.

The stored labels (``NAME.label.json``) come from the global planner with its
default flood starts per stage map (20 since 2026-12-15; 1 before, when this script
found the 16 scenes that 20 starts relabel). This script plans every scenario of the
given lists again with ``--starts`` starts
(:func:`multipreview.preview.global_reference.branch_maps`), writes no label, and
prints the scenarios whose label would change, with the planner's reasons. Runs in
this process, one scenario at a time (no time-out).

Usage: ``python benchmarks/label_check.py [LIST.txt ...] [--starts 1]``
(default: the designed list and the generated suite's interleaved list, one start).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from _common import emit
from multipreview.suite.feasibility import plan_outcome, read_label

ROOT = Path(__file__).resolve().parents[1]
LISTS = [
    ROOT / "suites" / "designed" / "list.txt",
    ROOT / "suites" / "generated" / "interleaved.txt",
]


def scenario_files(lists: list[Path]) -> list[Path]:
    """The scenario files named in the lists (paths relative to each list)."""
    out = []
    for lst in lists:
        for line in lst.read_text().splitlines():
            line = line.strip()
            if line and not line.startswith("#"):
                out.append((lst.parent / line).resolve())
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("lists", nargs="*", type=Path, default=LISTS)
    parser.add_argument("--starts", type=int, default=1, help="flood starts per stage map")
    args = parser.parse_args()
    files = scenario_files(args.lists)
    flips, t0 = [], time.perf_counter()
    for f in files:
        stored = read_label(f)
        label, reason = plan_outcome(str(f), starts=args.starts)
        if label != stored:
            flips.append({"scenario": f.stem, "stored": stored, "new": label, "reason": reason})
            print(f"{f.stem}: {stored} -> {label} ({reason})", flush=True)
    print(f"{len(flips)} of {len(files)} labels would change with {args.starts} starts "
          f"({time.perf_counter() - t0:.0f} s)")  # fmt: skip
    emit({"bench": "label_check", "starts": args.starts, "scenarios": len(files), "flips": flips})


if __name__ == "__main__":
    main()
