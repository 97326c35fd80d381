"""The work budgets of multi preview against the unbudgeted controller, in one run.

Each variant (``NAME@table.key=value``) runs in closed loop on pa10-paper after a
warm-up run; reported: the step's median and p95, its ratio to MultiPreview's
median, the chart rows per step (the field's work counter over the run, the reset
included), a period's mean GA steps and rows in the GAs' steps and outside them
(``MultiPreview.period_rows``, the reset not included) and the run's mean S (which a
budget may change).

Usage: ``python benchmarks/bench_budgets.py [--quick] [--duration 3] [--baseline OLD.json]``
"""

from __future__ import annotations

import numpy as np

from _common import arguments, finish, print_table
from multipreview.preview import ControlOutput, ControlState, MultiPreview
from multipreview.scenario import load_scenario
from multipreview.simulation import SimulationConfig, simulate

VARIANTS = (
    "MultiPreview",
    "MultiPreview@preview.rotate=true",
    "MultiPreview@ga.hill_cache=10",
    "MultiPreview@ga.hill_cache=10@preview.rotate=true",
    "MultiPreview@ga.child_iterations=5",
    "MultiPreview@preview.rows=450",
    "MultiPreview@preview.rows=600",
)


def recorded(ctrl: MultiPreview) -> list[tuple[int, int, int]]:
    """Each period's GA steps and rows of ``ctrl`` (in the GAs, outside them), as it runs."""
    periods: list[tuple[int, int, int]] = []
    reference = ctrl.reference

    def wrapped(state: ControlState) -> ControlOutput:
        before = sum(ga.generations for ga in ctrl.gas)
        out = reference(state)
        steps = (sum(ga.generations for ga in ctrl.gas) - before) // ctrl.config.generations
        periods.append((steps, *ctrl.period_rows))
        return out

    ctrl.reference = wrapped  # type: ignore[method-assign]
    return periods


def main() -> None:
    args = arguments(__doc__, "a short run (tests)", duration=3.0)
    duration = 0.1 if args.quick else args.duration
    scen = load_scenario("pa10-paper")
    for name in VARIANTS:  # warm-up: compilation, first calls
        simulate(scen, scen.controller(name), SimulationConfig(duration=0.02))
    median, p95, rows, mean_S, split = {}, {}, {}, {}, {}
    for name in VARIANTS:
        ctrl = scen.controller(name)
        assert isinstance(ctrl, MultiPreview)
        before = ctrl.field.evaluations
        periods = recorded(ctrl)
        run = simulate(scen, ctrl, SimulationConfig(duration=duration))
        median[name] = float(np.median(run.step_time))
        p95[name] = float(np.percentile(run.step_time, 95))
        rows[name] = (ctrl.field.evaluations - before) / run.t.size
        split[name] = np.mean(periods, axis=0).tolist()
        mean_S[name] = float(np.mean(run.S))
    base = median[VARIANTS[0]]
    print_table(
        f"Work budgets on {scen.name} ({duration:g} s at 10 ms, 1 thread, after a warm-up)",
        ["variant", "median ms", "p95 ms", "ratio", "rows/step", "GA steps", "GA rows",
         "other rows", "mean S"],
        [
            [n, f"{median[n] * 1e3:.2f}", f"{p95[n] * 1e3:.2f}", f"{median[n] / base:.2f}",
             f"{rows[n]:.0f}", f"{split[n][0]:.2f}", f"{split[n][1]:.0f}", f"{split[n][2]:.0f}",
             f"{mean_S[n]:.4f}"]
            for n in VARIANTS
        ],
    )  # fmt: skip
    result = {
        "bench": "budgets",
        "scenario": scen.name,
        "step_median_s": median,
        "step_p95_s": p95,
        "ratio": {n: median[n] / base for n in VARIANTS},
        "rows_per_step": rows,
        "period_mean": {
            n: dict(zip(("ga_steps", "ga_rows", "other_rows"), split[n], strict=True))
            for n in VARIANTS
        },
        "mean_S": mean_S,
    }
    finish(result, args.baseline)


if __name__ == "__main__":
    main()
