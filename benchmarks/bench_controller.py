"""One control step of every controller (ours and the installed peers), synchronous and split.

Each controller runs in closed loop from the scenario's initial configuration,
after a warm-up run (imports, numba compilation, first QP); the time of its
``step`` (reference + Eq. 27 + safety term) is recorded at every period, and
median, mean and p95 are reported. The simulation's bookkeeping (recording, the safety
monitor) is not included. Rows per step are the chart rows (chart + S) a step
solves, from the field's work counter, less the rows of the warm-up run (the
reset and the first two steps), over the steps after those.

Scenes: pa10-paper, and a generated Panda scene (the first the global plan labels
feasible, ``panda-s0-002``) for the Panda-to-PA10 ratio.

Split: :class:`~multipreview.preview.SplitPreview` on pa10-paper with ``delay``
set from this run's MultiPreview step p95 (``ceil(p95 / period)``, at least 2, so
that some periods run the control step alone); the control step is the step time
of the periods where the previewer did not run, and the previewer's rate is
``1 / (delay * period)`` (measured: ``1 / median`` of its runs).
The control step is the compiled law (``split``) and, for the A/B, the Python law
(``split_python_law``); each also timed back to back on the run's states (the law
alone, caches warm, as on a core of its own), the compiled law's kernel call
alone (``law_call_back_to_back_median_s``: the path's feed-forward is in it), and
the control step after 1 ms of a busy Python loop each time
(``control_step_after_1ms_python_median_s``: what the interpreter alone does to the
caches between two steps).

Sliced: :class:`~multipreview.preview.SlicedPreview` on pa10-paper at a 1 ms
period, the previewer pausing after ``rows`` chart + S rows a period (64, 16, 1):
the whole step's median, p95 and worst (control step, the previewer's slice), the
periods over 1 ms, the periods a preview spans (the previewer's rate is ``1 /
(span * period)``, in simulated time), the run's step time per preview started
(against the synchronous step: what slicing adds), the age of ``q_ref`` and the
largest slice (a slice ends after the kernel call that reaches ``rows``: the GA's
calls and the transition checks are cut at the slice's rows left). The sliced runs'
warm-up is 0.1 s (at 64 rows a period, whole previews: the chunked calls' first
dispatch; the runs share the process), the others' one period. The A/B of Python's
garbage collector (not with ``--quick``): 64 and 16 rows again with it off
(``gc.disable()``) for the run,
after the runs with it on (one order: a single run does not separate the collector
from the machine's drift).

Usage: ``python benchmarks/bench_controller.py [--quick] [--baseline OLD.json]``
"""

from __future__ import annotations

import gc
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from _common import arguments, finish, print_table
from multipreview.kernels.control import control_step
from multipreview.kinematics import Configuration
from multipreview.peers import missing_peers, peer_controllers
from multipreview.preview import CONTROLLERS, ControlState, SlicedPreview, SplitPreview
from multipreview.scenario import Scenario, load_scenario
from multipreview.simulation import SimulationConfig, simulate

ROOT = Path(__file__).resolve().parents[1]
PANDA = ROOT / "suites" / "generated" / "panda" / "panda-s0-002.toml"
#: The sliced previewer's control period [s] (1 kHz) and its rows a period.
SLICED_PERIOD, SLICED_ROWS = 1e-3, (64, 16, 1)
#: The sliced runs: (rows a period, the garbage collector on); the A/B of the collector.
SLICED_RUNS = [*((r, True) for r in SLICED_ROWS), (64, False), (16, False)]
#: The sliced runs' warm-up [s]: at 64 rows, whole previews (the chunked calls' first dispatch).
SLICED_WARM = 0.1
#: The split's control-step times reported for the Python law too (the A/B).
SPLIT_KEYS = ("control_step_median_s", "control_step_back_to_back_median_s")


def time_controller(
    scen: Scenario, name: str, duration: float, period: float | None = None, warm: float = 0.0
) -> dict[str, Any]:
    """Median and p95 step [s], steps and chart rows per step of one closed-loop run.

    ``period`` [s]: the control period (default the scenario's); ``warm`` [s]: the
    warm-up run's duration (default one period: the reset and two steps).
    """
    period = period or scen.simulation.period
    rows = []
    for d in (max(period, warm), duration):  # a warm-up run, then the timed run
        ctrl = scen.controller(name)
        before = ctrl.field.evaluations
        run = simulate(scen, ctrl, SimulationConfig(period=period, duration=d))
        rows.append((ctrl.field.evaluations - before, run.t.size))
    steps = rows[1][1] - rows[0][1]
    return {
        "median": float(np.median(run.step_time)),
        "p95": float(np.percentile(run.step_time, 95)),
        "mean": float(np.mean(run.step_time)),
        "steps": run.t.size,
        "rows": (rows[1][0] - rows[0][0]) / steps if steps > 0 else 0.0,
        "controller": ctrl,
        "step_time": run.step_time,
        "end": float(run.t[-1]),
        "run": run,
    }


def time_split(scen: Scenario, multi_p95: float, duration: float, law: str) -> dict[str, Any]:
    """The split controller with its delay set from the synchronous step's p95."""
    period = scen.simulation.period
    delay = max(2, math.ceil(multi_p95 / period))  # periods without the previewer
    res = time_controller(scen, f"SplitPreview@split.delay={delay}@split.law={law}", duration)
    ctrl = res["controller"]
    assert isinstance(ctrl, SplitPreview)
    control = np.delete(res["step_time"], ctrl.previewer_periods)
    return {
        "law": law,
        "delay_periods": delay,
        "control_step_median_s": float(np.median(control)),
        "control_step_p95_s": float(np.percentile(control, 95)),
        "control_step_back_to_back_median_s": back_to_back(scen, ctrl, res["run"]),
        "law_call_back_to_back_median_s": law_alone(scen, ctrl, res["run"]),
        "control_step_after_1ms_python_median_s": back_to_back(scen, ctrl, res["run"], 1e-3),
        "previewer_hz": 1.0 / (delay * period),
        "previewer_hz_measured": 1.0 / float(np.median(ctrl.previewer_seconds)),
        "q_ref_age_s": [delay * period, (2 * delay - 1) * period],
        "rows_per_step": res["rows"],
    }


def time_sliced(scen: Scenario, rows: int, duration: float, collect: bool) -> dict[str, Any]:
    """The sliced previewer at a 1 ms period: the whole step's times, the previews' spans.

    ``collect``: Python's cyclic garbage collector on (False: off during both runs).
    """
    name = f"SlicedPreview@sliced.rows={rows}"
    was = gc.isenabled()
    if not collect:
        gc.disable()
    try:
        res = time_controller(scen, name, duration, SLICED_PERIOD, SLICED_WARM)
    finally:
        if was:
            gc.enable()
    ctrl, step = res["controller"], res["step_time"]
    assert isinstance(ctrl, SlicedPreview)
    span = float(np.median(np.diff(ctrl.cycle_starts)))  # periods from one start to the next
    return {
        "rows": rows,
        "gc": collect,
        "period_s": SLICED_PERIOD,
        "step_median_s": float(np.median(step)),
        "step_p95_s": float(np.percentile(step, 95)),
        "step_max_s": float(step.max()),
        "step_mean_s": float(step.mean()),
        # the whole run's step time per preview started (control steps included)
        "seconds_per_preview": float(step.sum()) / len(ctrl.cycle_starts),
        "periods_over_period": int(np.sum(step > SLICED_PERIOD)),
        "steps": int(step.size),
        "preview_periods_median": span,
        "previewer_hz": 1.0 / (span * SLICED_PERIOD),
        "q_ref_age_median_s": float(np.median(ctrl.ages)) * SLICED_PERIOD,
        "q_ref_age_max_s": float(max(ctrl.ages)) * SLICED_PERIOD,
        "slice_rows_max": max(ctrl.slice_rows),
    }


def back_to_back(scen: Scenario, ctrl: SplitPreview, run: Any, idle: float = 0.0) -> float:
    """Median time [s] of the control step's law on the run's states, one after the other.

    As on a core of its own: no previewer and no simulation between two steps to
    evict the law's code and data from the caches (the in-loop median has them).
    With ``idle > 0`` [s], a busy Python loop of that long runs before each step
    (the interpreter's own code and data in the caches, as in a control loop).
    """
    period = scen.simulation.period
    pairs = zip(run.t, run.q, strict=True)
    states = [ControlState(float(t), Configuration(scen.robot, q)) for t, q in pairs]
    times = []
    for state, q_ref in zip(states, run.q_ref, strict=True):
        until = time.perf_counter() + idle
        while time.perf_counter() < until:
            pass
        t0 = time.perf_counter()
        ctrl.velocities(state, q_ref, period)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def law_alone(scen: Scenario, ctrl: SplitPreview, run: Any) -> float | None:
    """Median time [s] of the compiled law's kernel call alone on the run's states, back to back.

    :func:`~multipreview.kernels.control.control_step` with the law's handle, its
    outputs allocated before the clock starts: the rest of :func:`back_to_back`'s
    time is the Python around the call. None: the Python law, or a path without a
    kernel table.
    """
    if ctrl.law is None or ctrl.law.handle is None:
        return None
    period, times = scen.simulation.period, []
    n = scen.robot.nq
    task, null = np.empty(n), np.empty(n)
    for t, q, q_ref in zip(run.t, run.q, run.q_ref, strict=True):
        t0 = time.perf_counter()
        control_step(q, q_ref, float(t), period, ctrl.law.handle, task, null)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _row(scen: Scenario, name: str, r: dict[str, Any]) -> list[str]:
    return [
        scen.name, name, str(r["steps"]), f"{r['median'] * 1e3:.3f}", f"{r['mean'] * 1e3:.3f}",
        f"{r['p95'] * 1e3:.3f}", f"{r['rows']:.0f}",
    ]  # fmt: skip


def _sliced_row(r: dict[str, Any]) -> list[str]:
    return [
        f"{r['rows']}{'' if r['gc'] else ', gc off'}", f"{r['step_median_s'] * 1e3:.3f}",
        f"{r['step_mean_s'] * 1e3:.3f}",
        f"{r['step_p95_s'] * 1e3:.3f}", f"{r['step_max_s'] * 1e3:.3f}",
        f"{r['periods_over_period']}/{r['steps']}", f"{r['preview_periods_median']:g}",
        f"{r['seconds_per_preview'] * 1e3:.2f}", f"{r['previewer_hz']:.0f}",
        f"{r['q_ref_age_median_s'] * 1e3:.0f}/{r['q_ref_age_max_s'] * 1e3:.0f}",
        str(r["slice_rows_max"]),
    ]  # fmt: skip


def main() -> None:
    args = arguments(__doc__, "a short run, no Panda (tests)", duration=3.0)
    duration = 0.2 if args.quick else args.duration
    names = [*CONTROLLERS, *peer_controllers()]
    scenes = [load_scenario("pa10-paper")] + ([] if args.quick else [load_scenario(str(PANDA))])
    timed = {s.name: {n: time_controller(s, n, duration) for n in names} for s in scenes}
    pa10 = timed["pa10-paper"]
    p95, split_duration = pa10["MultiPreview"]["p95"], max(duration, 1.0)
    split = time_split(scenes[0], p95, split_duration, "compiled")
    python_law = time_split(scenes[0], p95, split_duration, "python")
    print_table(
        f"Control step ({duration:g} s at 10 ms, 1 thread, GA population 64, after a warm-up run)",
        ["scene", "controller", "steps", "median ms", "mean ms", "p95 ms", "rows/step"],
        [_row(s, n, timed[s.name][n]) for s in scenes for n in names],
    )
    for key, value in split.items():
        print(f"split: {key} = {value}")
    for key in SPLIT_KEYS:
        print(f"split, Python law: {key} = {python_law[key]}")
    runs = [(r, True) for r in SLICED_ROWS] if args.quick else SLICED_RUNS
    sliced = [time_sliced(scenes[0], rows, split_duration, gc) for rows, gc in runs]
    print_table(
        f"Sliced previewer ({split_duration:g} s at 1 ms on pa10-paper: the whole step)",
        ["rows/period", "median ms", "mean ms", "p95 ms", "max ms", "over 1 ms",
         "preview periods", "ms a preview", "previewer Hz (sim.)", "q_ref age median/max ms",
         "slice rows max"],
        [_sliced_row(r) for r in sliced],
    )  # fmt: skip
    result: dict[str, Any] = {
        "bench": "controller",
        "scenario": "pa10-paper",
        "step_median_s": {n: r["median"] for n, r in pa10.items()},
        "step_p95_s": {n: r["p95"] for n, r in pa10.items()},
        "step_mean_s": {n: r["mean"] for n, r in pa10.items()},
        "rows_per_step": {n: r["rows"] for n, r in pa10.items() if n in CONTROLLERS},
        "split": split,
        "split_python_law": {k: python_law[k] for k in SPLIT_KEYS},
        "sliced": sliced,
        "missing_peers": missing_peers(),
    }
    if not args.quick:
        panda = timed[scenes[1].name]
        result["panda"] = {
            "scenario": scenes[1].name,
            "step_median_s": {n: r["median"] for n, r in panda.items()},
            "to_pa10": {n: panda[n]["median"] / pa10[n]["median"] for n in names},
        }
    finish(result, args.baseline)


if __name__ == "__main__":
    main()
