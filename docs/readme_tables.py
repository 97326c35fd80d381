"""Fill the README's suite tables from a sweep's files (the tables between markers).

Rewrites, in README.md, the blocks between ``<!-- TAG -->`` and ``<!-- /TAG -->``:

- ``DESIGNED``: the designed scenes' runs (``results.csv``), one row per controller;
- ``SUITE``: ours per robot and all robots (``report.json``);
- ``PEERS``: ours against pink and mink, the same columns;
- ``PAIRS``: wins / ties / losses on the same scene (``multipreview.suite.report.paired``),
  including each controller against its run in a previous sweep's ``results.csv``;
- ``DEADEND``: the dead-end suite's runs (``docs/suite-deadend``), per scene.

and prints how many feasible scenes do not last a whole number of seconds (the global
reference's end stage, README "Multi preview, step by step").

Usage: ``python docs/readme_tables.py docs/suite-full [PREVIOUS_RESULTS.csv]``
"""

from __future__ import annotations

import csv
import json
import re
import sys
from pathlib import Path
from typing import Any

from multipreview.scenario import load_scenario
from multipreview.suite.report import paired, results_with_labels

ROOT = Path(__file__).resolve().parents[1]
#: the dead-end suite's sweep (``multipreview sweep suites/deadend/list.txt``)
DEADEND_SWEEP = ROOT / "docs" / "suite-deadend"
BUDGETS = "MultiPreview@preview.rotate=true@ga.hill_cache=10"
#: the row budget, the real-time split's simulation, the global reference's closed loop
ROWS = "MultiPreview@preview.rows=450"
SPLIT = "SplitPreview@split.delay=2"
#: multi preview sliced into 1 ms periods (64 rows a period, the default), on one core
SLICED = "SlicedPreview@simulation.period=0.001"
SLICED_FEW = "SlicedPreview@sliced.rows=16@simulation.period=0.001"
REPLAN = "GlobalReference@global.replan=true"
#: the global reference's variants (its defaults since 2026-12-15: local = 1, 20 starts)
GLOBAL_NO_LOCAL = "GlobalReference@global.local=0"
GLOBAL_ONE_START = "GlobalReference@global.branch_starts=1"
GLOBAL_PLAN = "GlobalReference@global.local=0@global.branch_starts=1"
LABEL = {
    "GlobalReference": "GlobalReference (default: local = 1, 20 flood starts)",
    GLOBAL_NO_LOCAL: "GlobalReference, local = 0",
    GLOBAL_ONE_START: "GlobalReference, one flood start",
    GLOBAL_PLAN: "GlobalReference, plan alone, one start (the previous default)",
    "SinglePreview@preview.local=0": "SinglePreview, Eq. 27 (local = 0)",
    "MultiPreview@preview.local=0": "MultiPreview, Eq. 27 (local = 0)",
    BUDGETS: "MultiPreview, rotate + hill cache",
    ROWS: "MultiPreview, 450 rows a period",
    SPLIT: "SplitPreview, q_ref 2 periods late",
    SLICED: "SlicedPreview at 1 ms, 64 rows a period",
    SLICED_FEW: "SlicedPreview at 1 ms, 16 rows a period",
    REPLAN: "GlobalReference, replanned at each stage",
}
OURS = ["NoPreview", "SinglePreview", "MultiPreview", "SinglePreview@preview.local=0",
        "MultiPreview@preview.local=0", BUDGETS, ROWS, SPLIT, SLICED, SLICED_FEW, "GlobalReference",
        REPLAN,
        GLOBAL_NO_LOCAL, GLOBAL_ONE_START, GLOBAL_PLAN]  # fmt: skip
PEERS = ["NoPreview", "MultiPreview", "GlobalReference", "PinkBarrier", "MinkAvoid"]
DESIGNED = ["pa10-paper", "planar4", "pa10-trap", "planar4-trap"]
#: a previous sweep's controllers, renamed for the pairs (its defaults had local = 1)
PREVIOUS = {"NoPreview": "NoPreview (previous law)",
            "MultiPreview@preview.local=1": "MultiPreview (previous law)",
            "SinglePreview@preview.local=1": "SinglePreview (previous law)",
            "GlobalReference": "GlobalReference (previous planner)"}  # fmt: skip
PAIRS = [("MultiPreview", "SinglePreview"), ("MultiPreview", "NoPreview"),
         ("SinglePreview", "NoPreview"), ("GlobalReference", "MultiPreview"),
         ("MultiPreview", "MultiPreview@preview.local=0"),
         ("SinglePreview", "SinglePreview@preview.local=0"), (BUDGETS, "MultiPreview"),
         (ROWS, "MultiPreview"), (SPLIT, "MultiPreview"), (SLICED, "MultiPreview"),
         (SLICED_FEW, "MultiPreview"),
         (REPLAN, "GlobalReference"),
         (REPLAN, "MultiPreview"),
         ("GlobalReference", GLOBAL_NO_LOCAL), ("GlobalReference", GLOBAL_ONE_START),
         (GLOBAL_PLAN, "MultiPreview"),
         *((old.split(" ")[0], old) for old in PREVIOUS.values())]  # fmt: skip
HEADER = ("| robot | controller | completed (feasible) | rate | 95 % CI | mean S (full) | "
          "runs with a collision | min Phi | hand error [mm] | step [ms] |\n"
          + "|---" * 10 + "|")  # fmt: skip


def _f(x: float | None, spec: str = ".3f", scale: float = 1.0) -> str:
    return "-" if x is None else format(x * scale, spec)


def _stats_row(robot: str, name: str, st: dict[str, Any]) -> str:
    return (f"| {robot} | {LABEL.get(name, name)} | {st['completed']} / {st['feasible_runs']} | "
            f"{_f(st['completion_rate'])} | [{_f(st['ci_low'])}, {_f(st['ci_high'])}] | "
            f"{_f(st['mean_S_full'], '.4f')} | {st['runs_with_collision']} | "
            f"{_f(st['min_potential'], '.1f')} | {_f(st['max_hand_error_median_m'], '.3f', 1e3)} | "
            f"{_f(st['step_median_s'], '.2f', 1e3)} |")  # fmt: skip


def stats_table(report: dict[str, Any], names: list[str]) -> str:
    """Per robot, then all robots: one row per controller that ran."""
    rows = [HEADER]
    for robot, by in report["by_robot"].items():
        rows += [_stats_row(robot, n, by[n]) for n in names if n in by]
    rows += [_stats_row("all", n, report["controllers"][n]) for n in names
             if n in report["controllers"]]  # fmt: skip
    return "\n".join(rows)


def pairs_table(rows: list[dict[str, str]]) -> str:
    """Wins / ties / losses of each pair, all robots then each robot."""
    out = ["Paired on the same scene (wins / ties / losses of the first):", "",
           "| robot | pair | pairs | completion (feasible) | mean S (full) |",
           "|---" * 5 + "|"]  # fmt: skip
    for robot in ("all", "pa10", "panda", "planar4"):
        mine = [r for r in rows if robot == "all" or r["robot"] == robot]
        for a, b in PAIRS:
            p = paired(mine, a, b)
            if p["pairs"]:
                c, m = p["completion"], p["mean_S_full"]
                out.append(f"| {robot} | {LABEL.get(a, a)} vs {LABEL.get(b, b)} | {p['pairs']} | "
                           f"{c['wins']} / {c['ties']} / {c['losses']} | "
                           f"{m['wins']} / {m['ties']} / {m['losses']} |")  # fmt: skip
    return "\n".join(out)


def designed_table(rows: list[dict[str, str]]) -> str:
    """The designed scenes' runs, ours and the peers."""
    label = {"SinglePreview": "SinglePreview (default)", "MultiPreview": "MultiPreview (default)",
             **LABEL}  # fmt: skip
    out = ["| scenario | controller | completed | end [s] | mean S (full) | min Phi | "
           "max hand error [mm] | step median [ms] |", "|---" * 8 + "|"]  # fmt: skip
    by = {(r["scenario"], r["controller"]): r for r in rows}
    for scene in DESIGNED:
        for c in OURS + ["PinkBarrier", "MinkAvoid"]:
            if (r := by.get((scene, c))) is not None:
                out.append(f"| {scene} | {label.get(c, c)} | {r['completed']} | "
                           f"{float(r['end_time_s']):.2f} | {float(r['mean_S_full']):.4f} | "
                           f"{float(r['min_potential']):.1f} | "
                           f"{float(r['max_hand_error_m']) * 1e3:.3f} | "
                           f"{float(r['step_time_median_s']) * 1e3:.2f} |")  # fmt: skip
    return "\n".join(out)


def fractional_durations(sweep: Path) -> tuple[int, int]:
    """(feasible scenes that do not last a whole number of seconds, feasible scenes)."""
    files = json.loads((sweep / "sweep.json").read_text())["scenarios"]
    feasible = {r["scenario"] for r in _read(sweep / "results.csv") if r["feasible"] == "feasible"}
    durations = [load_scenario(str(ROOT / f)).duration for f in files if Path(f).stem in feasible]
    return sum(abs(d - round(d)) > 1e-9 for d in durations), len(durations)


def deadend_table(rows: list[dict[str, str]]) -> str:
    """The dead-end suite's runs: per scene and controller, completed / end / mean S (full)."""
    names = ["NoPreview", "SinglePreview", "MultiPreview", "GlobalReference", REPLAN]
    by = {(r["scenario"], r["controller"]): r for r in rows}
    scenes = sorted({r["scenario"] for r in rows})
    out = ["| scene | label | " + " | ".join(names) + " |", "|---" * (len(names) + 2) + "|"]
    for sc in scenes:
        cells = [by[(sc, c)] for c in names]
        out.append(f"| {sc.removeprefix('planar4-deadend-')} | {cells[0]['feasible']} | "
                   + " | ".join(f"{'yes' if r['completed'] == 'True' else 'no'}, "
                                f"{float(r['end_time_s']):.2f} s, {float(r['mean_S_full']):.4f}"
                                for r in cells) + " |")  # fmt: skip
    done = [sum(by[(sc, c)]["completed"] == "True" for sc in scenes) for c in names]
    mean = [sum(float(by[(sc, c)]["mean_S_full"]) for sc in scenes) / len(scenes) for c in names]
    totals = [f"{d} completed, mean {m:.4f}" for d, m in zip(done, mean, strict=True)]
    out.append(f"| all {len(scenes)} | | " + " | ".join(totals) + " |")
    return "\n".join(out)


def blocks(report: dict[str, Any], rows: list[dict[str, str]]) -> dict[str, str]:
    """Each marked README block, by tag (``DEADEND`` from :data:`DEADEND_SWEEP`)."""
    deadend = results_with_labels(DEADEND_SWEEP)
    return {"DESIGNED": designed_table(rows), "SUITE": stats_table(report, OURS),
            "PEERS": stats_table(report, PEERS), "PAIRS": pairs_table(rows),
            "DEADEND": deadend_table(deadend)}  # fmt: skip


def load(sweep: Path, previous: Path | None) -> tuple[dict[str, Any], list[dict[str, str]]]:
    """``report.json`` and ``results.csv`` of a sweep, and a previous sweep's rows renamed.

    The sweep's rows carry the labels stored now (as in the report).
    """
    rows = results_with_labels(sweep)
    if previous is not None:
        rows += [{**r, "controller": PREVIOUS[r["controller"]]}
                 for r in _read(previous) if r["controller"] in PREVIOUS]  # fmt: skip
    return json.loads((sweep / "report.json").read_text()), rows


def _read(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def _put(text: str, tag: str, block: str) -> str:
    pattern = rf"<!-- {tag} -->.*?<!-- /{tag} -->"
    if not re.search(pattern, text, flags=re.S):
        raise SystemExit(f"README.md has no <!-- {tag} --> block")
    return re.sub(pattern, lambda _: f"<!-- {tag} -->\n{block}\n<!-- /{tag} -->", text, flags=re.S)


def main() -> None:
    """Fill README.md from ``sys.argv[1]`` (and a previous ``results.csv``, ``sys.argv[2]``)."""
    sweep = Path(sys.argv[1])
    report, rows = load(sweep, Path(sys.argv[2]) if len(sys.argv) > 2 else None)
    readme = ROOT / "README.md"
    text = readme.read_text()
    for tag, block in blocks(report, rows).items():
        text = _put(text, tag, block)
    readme.write_text(text)
    frac, total = fractional_durations(sweep)
    print(f"filled README.md; feasible scenes not a whole number of seconds: {frac} of {total}")


if __name__ == "__main__":
    main()
