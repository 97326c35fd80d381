"""The transition check of a move: the whole check compiled, its rounds in Python, all Python.

Records the moves a MultiPreview controller checks in the first ``--duration`` s of
closed loop (pa10-paper: a ``LinePath``; panda-s0-000: a ``SegmentPath`` with an
arc), then times ``TransitionCheck.check`` over all of them for three builds of the
check, in one run:

- ``whole``: the default, one kernel call a move (``CompiledMoves``);
- ``rounds``: ``moves=None``, the Python loop over rounds of compiled points
  (``CompiledPoints``, the previous default);
- ``python``: ``points=None``, the Python loop on the field's Python solve.

The three give the same verdicts (checked here; the tests hold them to each other
bit for bit). Reported: median and p95 of one pass over the moves, per move [us],
and the ratios to ``rounds`` measured in the same run.

Usage: ``python benchmarks/bench_transition.py [--quick] [--baseline OLD.json]``
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from _common import arguments, finish, print_table, time_call
from multipreview.preview.transition import TransitionCheck
from multipreview.scenario import Scenario, load_scenario
from multipreview.simulation import SimulationConfig, simulate

ROOT = Path(__file__).resolve().parent.parent
SCENES = ("pa10-paper", str(ROOT / "suites/generated/panda/panda-s0-000.toml"))
BUILDS = ("whole", "rounds", "python")
Move = tuple[np.ndarray, float, np.ndarray, float]


def recorded_moves(scen: Scenario, duration: float) -> tuple[Any, list[Move]]:
    """A MultiPreview controller after a short run, and the moves its check received."""
    ctrl = scen.controller("MultiPreview")
    moves: list[Move] = []
    check = ctrl.transitions.check

    def record(q_a: np.ndarray, t_a: float, q_b: np.ndarray, t_b: float) -> Any:
        moves.append((q_a.copy(), t_a, q_b.copy(), t_b))
        return check(q_a, t_a, q_b, t_b)

    ctrl.transitions.check = record  # type: ignore[method-assign]
    simulate(scen, ctrl, SimulationConfig(duration=duration))
    return ctrl, moves


def builds(ctrl: Any) -> dict[str, TransitionCheck]:
    """The three builds of the controller's check (same field, path, gain, resolution)."""
    tc = ctrl.transitions
    args = (tc.field, tc.path, tc.K_v, tc.config)
    return {
        "whole": TransitionCheck(*args),
        "rounds": TransitionCheck(*args, moves=None),
        "python": TransitionCheck(*args, points=None),
    }


def measure(name: str, duration: float, min_time: float) -> dict[str, Any]:
    """Per-move times [s] of each build over the scene's recorded moves."""
    ctrl, moves = recorded_moves(load_scenario(name), duration)
    checks = builds(ctrl)
    verdicts = {k: [c.check(*m).safe for m in moves] for k, c in checks.items()}
    assert len({tuple(v) for v in verdicts.values()}) == 1, f"{name}: the builds disagree"
    out: dict[str, Any] = {"moves": len(moves), "unsafe": int(len(moves) - sum(verdicts["whole"]))}
    for key, tc in checks.items():
        t = time_call(lambda tc=tc: [tc.check(*m) for m in moves], warmup=1, min_time=min_time)
        out[key] = {"median": t["median"] / len(moves), "p95": t["p95"] / len(moves)}
    return out


def main() -> None:
    args = arguments(__doc__, "a 0.2 s recording, one scene, short timing", duration=1.0)
    scenes = SCENES[:1] if args.quick else SCENES
    duration = 0.2 if args.quick else args.duration
    results = {name: measure(name, duration, 0.2 if args.quick else 2.0) for name in scenes}
    rows = []
    for name, r in results.items():
        for key in BUILDS:
            ratio = r[key]["median"] / r["rounds"]["median"]
            rows.append([name.split("/")[-1], key, str(r["moves"]), f"{r[key]['median'] * 1e6:.1f}",
                         f"{r[key]['p95'] * 1e6:.1f}", f"x{ratio:.2f}"])  # fmt: skip
    print_table(
        "TransitionCheck.check per move (recorded MultiPreview moves)",
        ["scene", "build", "moves", "median us", "p95 us", "vs rounds"],
        rows,
    )
    short = {name.split("/")[-1].removesuffix(".toml"): r for name, r in results.items()}
    result = {
        "bench": "transition",
        "check_median_s": {n: {k: r[k]["median"] for k in BUILDS} for n, r in short.items()},
        "moves": {n: r["moves"] for n, r in short.items()},
    }
    finish(result, args.baseline)


if __name__ == "__main__":
    main()
