"""Where the global reference falls below multi preview: is MultiPreview on the plan's maps?

Takes the scenes of a suite sweep where GlobalReference's mean S (full) is furthest
below MultiPreview's, runs both again, and at each of the plan's stage times compares
MultiPreview's configuration with the stage map's cell at its redundant joints: the
map's S there and the largest joint difference between the cell's configuration and
MultiPreview's. A difference far above the grid step means MultiPreview's arm is on
an inverse-kinematics branch the maps do not hold, which the plan cannot choose. Also
printed: the sum of S at the stage times of the plan, of GlobalReference's run (the arm
tracking the plan; 0 after a stop) and of MultiPreview's run.

Usage: ``python benchmarks/global_gap.py [--results docs/suite-full] [--worst 4]``;
``--list A,B`` only lists, from the sweep's data, the two controllers' means and the
``--worst`` scenes at each end of A's mean S (full) minus B's (no run).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from _common import emit, print_table
from multipreview.preview import GlobalReference
from multipreview.scenario import load_scenario
from multipreview.simulation import SimulationConfig, simulate
from multipreview.suite.report import results_with_labels

#: joint difference [rad] above which a configuration is off the map's branch
OFF_BRANCH = 0.2


def scene_gaps(
    results: Path, first: str = "GlobalReference", second: str = "MultiPreview"
) -> list[tuple[str, Path, float]]:
    """Every feasible scene's mean S (full) of ``first`` minus ``second``'s, smallest first.

    Run from the folder the sweep ran in (``sweep.json``'s paths are relative to it).

    Args:
        results: the sweep's folder (``results.csv``, ``sweep.json``).
        first: a controller of the sweep.
        second: another.

    Returns:
        ``(name, scenario file, difference)`` of each scene both ran.
    """
    rows = results_with_labels(results)  # the labels stored now
    mean = {(r["scenario"], r["controller"]): float(r["mean_S_full"]) for r in rows}
    feasible = {r["scenario"] for r in rows if r["feasible"] == "feasible"}
    files = json.loads((results / "sweep.json").read_text())["scenarios"]
    by_name = {Path(f).stem: Path(f) for f in files}
    gaps = [
        (s, by_name[s], mean[(s, first)] - mean[(s, second)])
        for s in sorted(feasible)
        if (s, first) in mean and (s, second) in mean
    ]
    return sorted(gaps, key=lambda g: g[2])


def worst_scenes(results: Path, worst: int) -> list[tuple[str, Path, float]]:
    """The ``worst`` scenes of :func:`scene_gaps` (GlobalReference below MultiPreview)."""
    return scene_gaps(results)[:worst]


def list_pair(results: Path, pair: str, count: int) -> None:
    """``--list A,B``: the two means and the ``count`` scenes at each end of A - B."""
    first, second = pair.split(",")
    gaps = scene_gaps(results, first, second)
    d = np.array([g for _, _, g in gaps])
    rows = results_with_labels(results)
    scenes = {s for s, _, _ in gaps}
    means = {c: float(np.mean([float(r["mean_S_full"]) for r in rows
                               if r["controller"] == c and r["scenario"] in scenes]))
             for c in (first, second)}  # fmt: skip
    print(f"{first} - {second} on {len(gaps)} scenes: means {means[first]:.6f} and "
          f"{means[second]:.6f}; higher {int((d > 0).sum())}, equal {int((d == 0).sum())}, "
          f"lower {int((d < 0).sum())}, median {np.median(d):+.5f}")  # fmt: skip
    ends = gaps[:count] + gaps[-count:]
    print_table("The scenes at both ends", ["scene", "difference"],
                [[s, f"{g:+.4f}"] for s, _, g in ends])  # fmt: skip
    emit({"bench": "global_gap", "pair": [first, second], "means": means,
          "median": float(np.median(d)), "ends": {s: g for s, _, g in ends}})  # fmt: skip


def stage_rows(path: Path) -> tuple[list[list[str]], dict[str, float | None]]:
    """One scene: a table row per stage time, and its summary."""
    scen = load_scenario(str(path))
    ref = scen.controller("GlobalReference")
    assert isinstance(ref, GlobalReference)
    tracked = simulate(scen, ref, SimulationConfig())  # plans at its reset
    plan = ref.plan
    assert plan is not None
    run = simulate(scen, scen.controller("MultiPreview"), SimulationConfig())
    red = ref.field.redundant_index
    rows: list[list[str]] = []
    off_at: float | None = None
    multi_sum = tracked_sum = 0.0
    for k, t in enumerate(plan.times):
        i = min(int(np.searchsorted(run.t, t - 1e-9)), run.t.size - 1)
        q, m = run.q[i], plan.maps[k]
        a, b = m.cell(q[red])
        apart = float(np.abs(m.Q[a, b] - q).max()) if np.isfinite(m.S[a, b]) else np.inf
        if apart > OFF_BRANCH and off_at is None:
            off_at = float(t)
        j = min(int(np.searchsorted(tracked.t, t - 1e-9)), tracked.t.size - 1)
        multi_sum += float(run.S[i]) if run.t[i] >= t - 1e-9 else 0.0  # 0 after a stop
        tracked_sum += float(tracked.S[j]) if tracked.t[j] >= t - 1e-9 else 0.0
        rows.append([scen.name, f"{t:.1f}", f"{run.S[i]:.3f}", f"{m.S[a, b]:.3f}",
                     f"{apart:.2f}", f"{plan.S[k]:.3f}", f"{tracked.S[j]:.3f}"])  # fmt: skip
    summary = {
        "plan_sum_S": float(plan.S.sum()),
        "tracked_sum_S": tracked_sum,
        "multi_sum_S": multi_sum,
        "off_at_s": off_at,
    }
    return rows, summary


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--results", type=Path, default=Path("docs/suite-full"))
    parser.add_argument("--worst", type=int, default=4)
    parser.add_argument("--list", metavar="A,B", help="only list the mean S (full) gaps A - B")
    args = parser.parse_args()
    if args.list:
        list_pair(args.results, args.list, args.worst)
        return
    table, result = [], {}
    for name, path, gap in worst_scenes(args.results, args.worst):
        rows, summary = stage_rows(path)
        table += rows
        result[name] = {"gap_mean_S_full": gap, **summary}
    print_table(
        "MultiPreview against the global plan's stage maps (S at MultiPreview's redundant "
        "joints; apart: largest joint difference to the map's cell there [rad])",
        ["scene", "t s", "multi S", "map S", "apart", "plan S", "global S"],
        table,
    )
    print_table(
        "Per scene",
        ["scene", "gap (full)", "plan sum S", "global sum S", "multi sum S", "off maps at [s]"],
        [[n, f"{r['gap_mean_S_full']:+.4f}", f"{r['plan_sum_S']:.3f}", f"{r['tracked_sum_S']:.3f}",
          f"{r['multi_sum_S']:.3f}", "never" if r["off_at_s"] is None else f"{r['off_at_s']:.1f}"]
         for n, r in result.items()],
    )  # fmt: skip
    emit({"bench": "global_gap", "off_branch_rad": OFF_BRANCH, "scenes": result})


if __name__ == "__main__":
    main()
