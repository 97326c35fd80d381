"""The split with its previewer in a thread, in wall-clock time: control latency, previewer rate.

Issue 12, item 3. On pa10-paper, :class:`~multipreview.preview.threaded.ThreadedSplit`
runs the previewer (MultiPreview's reference) in a background thread while this
script's loop plays the robot at a 1 ms period: each tick it calls the control step
(the compiled law on the last published ``q_ref``), integrates ``q += dq dt`` and
sleeps to the next tick. Reported per variant: the control step's latency (median,
p95, max) and the share of ticks whose step took longer than the period; the time
from the tick's scheduled start to the step's answer (median, p95: the wake-up and
the wait for the GIL before the call are in it); the previewer's rate [Hz], as
answers and as distinct states answered (an answer can start on the state the last
one had); and the age of the ``q_ref`` each step used [s of the loop's clock].
Variants: the control step alone (no previewer thread), and the thread with the
interpreter's switch interval at its default (5 ms) and at 0.1 ms (the control step
waits for the GIL while the previewer's Python runs, up to that interval).
Wall-clock numbers on a shared 2-core machine: compare within one run.

Usage: ``python benchmarks/bench_threaded.py [--quick] [--baseline OLD.json] [--duration S]``
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np

from _common import arguments, finish, print_table
from multipreview.preview import SplitPreview
from multipreview.preview.threaded import ThreadedSplit
from multipreview.scenario import Scenario, load_scenario

PERIOD = 1e-3
VARIANTS = {"control alone": None, "thread, switch 5 ms": 5e-3, "thread, switch 0.1 ms": 1e-4}


def play(ts: ThreadedSplit, scen: Scenario, wall: float) -> dict[str, Any]:
    """Run the 1 ms loop for ``wall`` seconds; latencies [s] and the ages of ``q_ref``.

    ``latency`` is the control call's; ``from_tick`` runs from the tick's scheduled
    time to the call's answer, so it also holds the wake-up and the wait for the GIL
    before the call's first line.
    """
    q, t = scen.initial_configuration.copy(), 0.0
    ts.control(q, t, PERIOD)  # warm: compiles nothing later
    lat, from_tick, age = [], [], []
    start = time.perf_counter()
    tick = start
    while tick - start < wall:
        t0 = time.perf_counter()
        dq, pub = ts.control(q, t, PERIOD)
        t1 = time.perf_counter()
        lat.append(t1 - t0)
        from_tick.append(t1 - tick)
        age.append(t - pub.t_state)
        q, t = q + dq * PERIOD, t + PERIOD
        tick += PERIOD
        time.sleep(max(0.0, tick - time.perf_counter()))
    return {
        "latency": np.array(lat),
        "from_tick": np.array(from_tick),
        "age": np.array(age),
        "wall": time.perf_counter() - start,
    }


def variant(scen: Scenario, interval: float | None, wall: float) -> dict[str, Any]:
    """One variant's numbers (module docstring)."""
    split = scen.controller("SplitPreview")
    assert isinstance(split, SplitPreview)
    ts = ThreadedSplit(split)
    previous = sys.getswitchinterval()
    ts.start(scen.initial_configuration, 0.0)
    if interval is None:
        ts.stop()  # the first answer only: the control step alone
    else:
        sys.setswitchinterval(interval)
    try:
        r = play(ts, scen, wall)
    finally:
        ts.stop()
        sys.setswitchinterval(previous)
    lat, age = r["latency"], r["age"]
    published = ts.publications[1:]  # after the first answer, made before the loop
    states = len({p.t_state for p in published})  # an answer can repeat the same state
    return {
        "control_median_s": float(np.median(lat)),
        "control_p95_s": float(np.percentile(lat, 95)),
        "control_max_s": float(lat.max()),
        "late_share": float(np.mean(lat > PERIOD)),
        "from_tick_median_s": float(np.median(r["from_tick"])),
        "from_tick_p95_s": float(np.percentile(r["from_tick"], 95)),
        "ticks": int(lat.size),
        "previewer_hz": len(published) / r["wall"] if interval is not None else 0.0,
        "previewer_states_hz": states / r["wall"] if interval is not None else 0.0,
        "q_ref_age_median_s": float(np.median(age)),
        "q_ref_age_p95_s": float(np.percentile(age, 95)),
    }


def main() -> None:
    args = arguments(__doc__, "0.3 s per variant (a smoke test)", duration=5.0)
    wall = 0.3 if args.quick else args.duration
    scen = load_scenario("pa10-paper")
    result: dict[str, Any] = {"bench": "threaded", "period_s": PERIOD, "variants": {}}
    rows = []
    for name, interval in VARIANTS.items():
        v = variant(scen, interval, wall)
        result["variants"][name] = v
        rows.append([name, f"{v['control_median_s'] * 1e6:.0f}", f"{v['control_p95_s'] * 1e6:.0f}",
                     f"{v['control_max_s'] * 1e3:.2f}", f"{v['late_share']:.1%}",
                     f"{v['from_tick_median_s'] * 1e6:.0f}", f"{v['from_tick_p95_s'] * 1e6:.0f}",
                     f"{v['previewer_hz']:.1f}", f"{v['previewer_states_hz']:.1f}",
                     f"{v['q_ref_age_median_s'] * 1e3:.0f}",
                     f"{v['q_ref_age_p95_s'] * 1e3:.0f}"])  # fmt: skip
    print_table(
        f"ThreadedSplit on {scen.name}, 1 ms loop, {wall:g} s wall per variant",
        [
            "variant",
            "control us",
            "p95 us",
            "max ms",
            "late",
            "tick us",
            "tick p95 us",
            "previewer Hz",
            "states Hz",
            "age ms",
            "age p95 ms",
        ],
        rows,
    )
    finish(result, args.baseline)


if __name__ == "__main__":
    main()
