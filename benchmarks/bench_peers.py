"""One control step of the peer controllers (pink, mink) and of NoPreview, in one run.

Each controller runs in closed loop on the PA10 paper scenario from its initial
configuration, after a warm-up run (imports, numba compilation, first QP); the
time of its ``step`` is recorded at every period, and median and p95 are reported.
The simulation's own bookkeeping (recording, the safety monitor) is not included.
Without the ``peers`` extra, only NoPreview is timed and the missing peers named.

Usage: ``python benchmarks/bench_peers.py [--quick] [--baseline OLD.json]``
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from _common import compare_with_baseline, emit, print_table
from multipreview.peers import missing_peers, peer_controllers
from multipreview.scenario import load_scenario
from multipreview.simulation import SimulationConfig, simulate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a short run (tests)")
    parser.add_argument("--baseline", type=Path, help="A/B: a JSON line saved from an earlier run")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time [s]")
    args = parser.parse_args()
    duration = 0.2 if args.quick else args.duration
    scen = load_scenario("pa10-paper")
    names = ["NoPreview", *peer_controllers()]
    median, p95, rows = {}, {}, []
    for name in names:
        simulate(scen, scen.controller(name), SimulationConfig(duration=0.05))  # warm-up
        run = simulate(scen, scen.controller(name), SimulationConfig(duration=duration))
        median[name] = float(np.median(run.step_time))
        p95[name] = float(np.percentile(run.step_time, 95))
        rows.append([name, str(run.t.size), f"{median[name] * 1e3:.3f}", f"{p95[name] * 1e3:.3f}"])
    print_table(
        f"Control step on {scen.name} ({duration:g} s at 10 ms, after a warm-up run)",
        ["controller", "steps", "median ms", "p95 ms"],
        rows,
    )
    result = {
        "bench": "peers",
        "scenario": scen.name,
        "step_median_s": median,
        "step_p95_s": p95,
        "missing": missing_peers(),
    }
    if args.baseline:
        compare_with_baseline(result, args.baseline)
    emit(result)


if __name__ == "__main__":
    main()
