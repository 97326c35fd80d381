"""The sweep report: completion rates with Wilson intervals, S distributions, paired comparisons.

``OUT/report.json``, ``OUT/report.md`` and ``OUT/mean_S_full_ROBOT.png`` from
``OUT/results.csv``. Completion rates count runs on scenes labelled ``feasible``
only (the label stored beside the scenario now, else the one in the row);
``mean_S_full`` is averaged over every run without an error. Paired comparisons take
the runs of two controllers on the same scenario and seed: on completion (feasible
scenes), a win is completing where the other does not; on ``mean_S_full``, a
difference within 1e-9 is a tie. Generation reports (``generation.json``) found beside
the scenarios (``OUT/sweep.json`` lists them) are summarised with their rejection
counts, and each scenario's feasibility label with its reason.
"""

from __future__ import annotations

import json
import math
import statistics
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

from multipreview.suite import SuiteError
from multipreview.suite.feasibility import label_path, read_label
from multipreview.suite.sweep import read_results, sweep_inputs

PAIRS = (("MultiPreview", "SinglePreview"), ("MultiPreview", "NoPreview"))


class Interval(NamedTuple):
    """A proportion's confidence interval.

    Attributes:
        low: lower bound.
        high: upper bound.
    """

    low: float
    high: float


def wilson(successes: int, n: int, z: float = 1.959963984540054) -> Interval:
    """Wilson score interval of ``successes`` in ``n`` (95 % by default); (nan, nan) for n = 0."""
    if n == 0:
        return Interval(float("nan"), float("nan"))
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    return Interval(low, 1.0 if successes == n else min(1.0, centre + half))


def _float(text: str) -> float:
    return float(text) if text not in ("", None) else float("nan")


def _finite(rows: Sequence[dict[str, str]], key: str) -> list[float]:
    """The finite values of column ``key`` over the runs without an error."""
    values = [_float(r[key]) for r in rows if not r["error"]]
    return [x for x in values if math.isfinite(x)]


def _median(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


def controller_stats(rows: Sequence[dict[str, str]]) -> dict[str, Any]:
    """Runs, feasible runs, completed (of the feasible), rate, Wilson 95 %, mean of mean_S_full.

    Also: runs with a collision, the worst potential of any run (min Phi; -1000 is
    contact), the median over runs of the max hand error [m] and of the step median [s].
    """
    feasible = [r for r in rows if r["feasible"] == "feasible"]
    done = sum(r["completed"] == "True" for r in feasible)
    ci = wilson(done, len(feasible))
    s = _finite(rows, "mean_S_full")
    phi = _finite(rows, "min_potential")
    return {
        "runs": len(rows),
        "feasible_runs": len(feasible),
        "completed": done,
        "completion_rate": done / len(feasible) if feasible else None,
        "ci_low": None if math.isnan(ci.low) else ci.low,
        "ci_high": None if math.isnan(ci.high) else ci.high,
        "mean_S_full": sum(s) / len(s) if s else None,
        "errors": sum(bool(r["error"]) for r in rows),
        "runs_with_collision": sum(x > 0 for x in _finite(rows, "collisions")),
        "min_potential": min(phi) if phi else None,
        "max_hand_error_median_m": _median(_finite(rows, "max_hand_error_m")),
        "step_median_s": _median(_finite(rows, "step_time_median_s")),
    }


def paired(rows: Sequence[dict[str, str]], a: str, b: str) -> dict[str, Any]:
    """Wins, ties and losses of ``a`` against ``b`` on the same scenario and seed."""
    by = {(r["scenario"], r["seed"], r["controller"]): r for r in rows if not r["error"]}
    keys = sorted({(s, seed) for s, seed, c in by if c == a} & {(s, seed) for s, seed, c in by
                                                                 if c == b})  # fmt: skip
    comp, score = (
        Counter({"wins": 0, "ties": 0, "losses": 0}),
        Counter({"wins": 0, "ties": 0, "losses": 0}),
    )
    for k in keys:
        ra, rb = by[(*k, a)], by[(*k, b)]
        if ra["feasible"] == "feasible":
            ca, cb = ra["completed"] == "True", rb["completed"] == "True"
            comp["wins" if ca > cb else "losses" if ca < cb else "ties"] += 1
        d = _float(ra["mean_S_full"]) - _float(rb["mean_S_full"])
        if math.isfinite(d):
            score["wins" if d > 1e-9 else "losses" if d < -1e-9 else "ties"] += 1
    return {"pairs": len(keys), "completion": dict(comp), "mean_S_full": dict(score)}


def _relative(folder: Path) -> str:
    """``folder`` relative to the working directory when it lies under it."""
    try:
        return str(folder.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(folder)


def generation_summaries(scenario_files: Sequence[str]) -> dict[str, Any]:
    """``generation.json`` (rejection counts) of each folder holding a swept scenario."""
    out: dict[str, Any] = {}
    for folder in sorted({str(Path(f).parent) for f in scenario_files}):
        gen = Path(folder) / "generation.json"
        if gen.is_file():
            doc = json.loads(gen.read_text())
            keys = ("robot", "seed", "candidates", "rejected")
            shown = _relative(Path(folder))
            out[shown] = {k: doc.get(k) for k in keys} | {"scenes": len(doc.get("scenes", []))}
    return out


def label_reasons(scenario_files: Sequence[str]) -> dict[str, dict[str, str]]:
    """Each labelled scenario's label and reason, by scenario name."""
    out = {}
    for f in sorted(scenario_files):
        path = label_path(f)
        if path.is_file():
            doc = json.loads(path.read_text())
            out[Path(f).stem] = {"label": doc.get("label", ""), "reason": doc.get("reason", "")}
    return out


def _pairs(rows: Sequence[dict[str, str]], names: Sequence[str]) -> dict[str, Any]:
    """:data:`PAIRS`, and each controller variant ``BASE@...`` against its base and NoPreview."""
    pairs = [(a, b) for a, b in PAIRS if a in names and b in names]
    for n in (n for n in names if "@" in n):
        pairs += [(n, b) for b in (n.split("@")[0], "NoPreview") if b in names and b != n]
    found = {f"{a} vs {b}": paired(rows, a, b) for a, b in pairs}
    return {k: v for k, v in found.items() if v["pairs"]}


def _robot_stats(
    rows: Sequence[dict[str, str]], robot: str, names: Sequence[str]
) -> dict[str, Any]:
    """:func:`controller_stats` of each controller that ran on ``robot``."""
    mine = [r for r in rows if (r["robot"] or "(not loaded)") == robot]
    return {
        c: controller_stats(runs)
        for c in names
        if (runs := [r for r in mine if r["controller"] == c])
    }


def results_with_labels(out: Path) -> list[dict[str, str]]:
    """The rows of ``out/results.csv``, each with its scene's label as stored now.

    A scene labelled (or relabelled) after its runs gets the label now stored beside
    its file (one of the sweep's recorded inputs); a scene with none keeps the row's.

    Raises:
        SuiteError: a recorded scenario file is not found (``sweep.json`` spells
            files relative to the folder the sweep ran in), so its label could not
            be read.
    """
    rows = read_results(out / "results.csv")
    files = [f for f in sweep_inputs(out).get("scenarios", []) if Path(f).suffix == ".toml"]
    missing = [f for f in files if not Path(f).is_file()]
    if missing:
        raise SuiteError(
            f"{out / 'sweep.json'}: {len(missing)} scenario file(s) not found from "
            f"{Path.cwd()}, e.g. {missing[0]!r}: run the report from the folder the sweep "
            "ran in (its paths are relative to it)"
        )
    current = {Path(f).stem: read_label(f) for f in files}
    for r in rows:
        r["feasible"] = current.get(r["scenario"]) or r["feasible"]
    return rows


def build_report(out: Path) -> dict[str, Any]:
    """The ``report.json`` document of ``out/results.csv``.

    Raises:
        SuiteError: no results.
    """
    rows = results_with_labels(out)
    files = sweep_inputs(out).get("scenarios", [])
    if not rows:
        raise SuiteError(f"{out / 'results.csv'}: no results to report (run a sweep first)")
    names = sorted({r["controller"] for r in rows})
    robots = sorted({r["robot"] or "(not loaded)" for r in rows})
    by_scene = {r["scenario"]: r["feasible"] or "unlabelled" for r in rows}
    doc: dict[str, Any] = {
        "runs": len(rows),
        "scenarios": len(by_scene),
        "labels": dict(sorted(Counter(by_scene.values()).items())),
        "controllers": {c: controller_stats([r for r in rows if r["controller"] == c])
                        for c in names},
        "by_robot": {rb: _robot_stats(rows, rb, names) for rb in robots},
        "paired": _pairs(rows, names),
        "paired_by_robot": {rb: _pairs([r for r in rows if r["robot"] == rb], names)
                            for rb in robots if rb != "(not loaded)"},
        "generation": generation_summaries(files),
        "label_reasons": label_reasons(files),
    }  # fmt: skip
    return doc


def _fmt(x: Any, spec: str = ".3f") -> str:
    return "-" if x is None else format(x, spec)


def _scaled(x: float | None, k: float, spec: str) -> str:
    return "-" if x is None else format(x * k, spec)


def _stats_row(robot: str, name: str, s: dict[str, Any]) -> str:
    """One row of the per-robot table."""
    return (
        f"| {robot} | {name} | {s['runs']} | {s['feasible_runs']} | {s['completed']} | "
        f"{_fmt(s['completion_rate'])} | [{_fmt(s['ci_low'])}, {_fmt(s['ci_high'])}] | "
        f"{_fmt(s['mean_S_full'], '.4f')} | {s['runs_with_collision']} | "
        f"{_scaled(s['min_potential'], 1.0, '.1f')} | "
        f"{_scaled(s['max_hand_error_median_m'], 1e3, '.3f')} | "
        f"{_scaled(s['step_median_s'], 1e3, '.2f')} | {s['errors']} |"
    )


def report_markdown(doc: dict[str, Any], figures: Sequence[str]) -> str:
    """``report.md``: per robot and controller, paired comparisons, labels, generation."""
    labels = ", ".join(f"{k} {v}" for k, v in doc["labels"].items())
    lines = [
        "# Sweep report",
        "",
        f"{doc['runs']} runs on {doc['scenarios']} scenarios; feasibility labels: {labels}",
        "",
        "Completion counts runs on `feasible` scenes only (Wilson 95 % interval).",
        "",
        "Min Phi: the worst potential of any run (-1000: contact); hand error and step: "
        "medians over the runs of each run's max and median.",
        "",
        "| robot | controller | runs | feasible runs | completed | completion rate "
        "| 95 % CI | mean S (full) | collisions | min Phi | hand error [mm] | step [ms] "
        "| errors |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for robot, ctrls in doc["by_robot"].items():
        for name, s in ctrls.items():
            lines.append(_stats_row(robot, name, s))
    if doc["paired"]:
        lines += [
            "",
            "## Paired comparisons (same scenario and seed): wins / ties / losses",
            "",
            "| robot | pair | pairs | completion (feasible) | mean S (full) |",
            "|---|---|---|---|---|",
        ]
        groups = {"all": doc["paired"], **doc["paired_by_robot"]}
        for robot, pairs in groups.items():
            for pair, p in pairs.items():
                c, s = p["completion"], p["mean_S_full"]
                lines.append(
                    f"| {robot} | {pair} | {p['pairs']} | {c['wins']} / {c['ties']} / "
                    f"{c['losses']} | {s['wins']} / {s['ties']} / {s['losses']} |"
                )
    if doc["generation"]:
        lines += ["", "## Generated scenes: candidates rejected, by reason", ""]
        for folder, g in doc["generation"].items():
            rej = ", ".join(f"{k} {v}" for k, v in (g["rejected"] or {}).items())
            lines.append(f"- `{folder}` ({g['robot']}, seed {g['seed']}): {g['scenes']} scenes "
                         f"from {g['candidates']} candidates; rejected: {rej}")  # fmt: skip
    if doc["label_reasons"]:
        lines += ["", "## Feasibility labels (global reference)", "",
                  "| scenario | label | reason |", "|---|---|---|"]  # fmt: skip
        for name, lab in doc["label_reasons"].items():
            lines.append(f"| {name} | {lab['label']} | {lab['reason']} |")
    lines += ["", *(f"![{f}]({f})" for f in figures)]
    return "\n".join(lines) + "\n"


def box_plots(out: Path) -> list[str]:
    """``mean_S_full_ROBOT.png``: mean_S_full per controller (runs without an error)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in read_results(out / "results.csv") if not r["error"]]
    names = []
    for robot in sorted({r["robot"] for r in rows}):
        ctrls = sorted({r["controller"] for r in rows if r["robot"] == robot})
        data = [[_float(r["mean_S_full"]) for r in rows
                 if r["robot"] == robot and r["controller"] == c] for c in ctrls]  # fmt: skip
        fig, ax = plt.subplots(figsize=(1.6 + 1.4 * len(ctrls), 3.6))
        ax.boxplot(data, tick_labels=ctrls)
        ax.set_ylabel("mean S over the whole path (0 after an early end)")
        ax.set_title(f"{robot}: {len(data[0]) if data else 0} runs per controller")
        fig.tight_layout()
        name = f"mean_S_full_{robot}.png"
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        names.append(name)
    return names


def write_report(out: Path) -> dict[str, Any]:
    """Write ``report.json``, ``report.md`` and the box plots into ``out``; return the doc."""
    doc = build_report(out)
    figures = box_plots(out)
    (out / "report.json").write_text(json.dumps(doc, indent=2) + "\n")
    (out / "report.md").write_text(report_markdown(doc, figures))
    return doc
