"""Where a MultiPreview step's time goes: the parts of issue 12's profile table.

Runs MultiPreview (or ``--controller``, a variant name) in closed loop on a scenario
after a warm-up run, with ``cProfile`` on inside each ``step`` only (not the reset),
and splits the steps' time into: the peaks with their hill-valley tests (one kernel
call per GA on the compiled path, so cProfile cannot split them), the GAs' step
without its peaks (re-evaluation of the living population and the generations), the
own-basin climbs, the transition checks (sequence selection,
waypoints and the blend's check), the control law's barrier programme and the rest.
cProfile's overhead inflates the Python-heavy parts.

Usage: ``python benchmarks/profile_step.py [--scenario pa10-paper] [--duration 3]``
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
from typing import Any

from _common import emit, print_table
from multipreview.scenario import load_scenario
from multipreview.simulation import SimulationConfig, simulate

#: part -> (file suffix, function name) whose cumulative time it is
PARTS = {
    "peaks (all)": ("ga/base.py", "peaks"),
    "GA step": ("ga/base.py", "step"),
    "own-basin climbs": ("preview/multi_preview.py", "_own_basin"),
    "transition checks": ("preview/transition.py", "check"),
    "control law barriers": ("preview/base.py", "barriers"),
    "step (all)": ("preview/base.py", "step_state"),
}


def cumulative(stats: pstats.Stats, suffix: str, name: str) -> float:
    """Cumulative seconds of the function ``name`` in a file ending in ``suffix``."""
    table: dict[Any, Any] = stats.stats  # type: ignore[attr-defined]
    return sum(v[3] for (f, _, fn), v in table.items() if fn == name and f.endswith(suffix))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="pa10-paper")
    parser.add_argument("--controller", default="MultiPreview")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time [s]")
    args = parser.parse_args()
    scen = load_scenario(args.scenario)
    period = scen.simulation.period
    simulate(scen, scen.controller(args.controller), SimulationConfig(duration=period))
    ctrl = scen.controller(args.controller)
    prof = cProfile.Profile()
    step = ctrl.step_state

    def profiled(state: Any) -> Any:
        prof.enable()
        try:
            return step(state)
        finally:
            prof.disable()

    ctrl.step_state = profiled  # type: ignore[method-assign]
    run = simulate(scen, ctrl, SimulationConfig(duration=args.duration))
    stats = pstats.Stats(prof)
    t = {k: cumulative(stats, *v) for k, v in PARTS.items()}
    total = t["step (all)"]
    split = {
        "peaks with their hill-valley tests": t["peaks (all)"],
        "GA re-evaluation + generations": t["GA step"] - t["peaks (all)"],
        "own-basin climbs": t["own-basin climbs"],
        "transition checks": t["transition checks"],
        "control law barriers": t["control law barriers"],
    }
    split["the rest"] = total - sum(split.values())
    steps = run.t.size
    print_table(
        f"{args.controller} on {scen.name}, {args.duration:g} s ({steps} steps, under cProfile)",
        ["part", "ms / step", "share"],
        [[k, f"{v / steps * 1e3:.2f}", f"{v / total:.1%}"] for k, v in split.items()],
    )
    emit(
        {
            "bench": "profile_step",
            "scenario": scen.name,
            "controller": args.controller,
            "steps": steps,
            "step_s_under_profile": total / steps,
            "share": {k: v / total for k, v in split.items()},
        }
    )


if __name__ == "__main__":
    main()
