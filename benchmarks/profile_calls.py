"""The previewer's calls by the rows one call solves: what bounds a sliced period from below.

A sliced previewer (:class:`~multipreview.preview.SlicedPreview`) pauses only between
two changes of the field's work counter, so the largest change bounds a slice. This
runs MultiPreview on pa10-paper (10 ms periods, 1 s by default) with a watcher on
the work counter that records, at each change, its size and the calls that made it
(the four innermost frames of the Python stack: ``set < evaluations < climb <
_climb`` is a fused climb). ``--chunk R`` sets the counter's ``chunk`` to R, as a
sliced previewer does during its slices (``rows = R``).

Usage: ``python benchmarks/profile_calls.py [--quick] [--duration S] [--chunk R]``
"""

from __future__ import annotations

import argparse
import sys
import traceback
from collections import defaultdict

import numpy as np

from _common import emit, print_table
from multipreview.scenario import load_scenario
from multipreview.simulation import SimulationConfig, simulate


def calls(duration: float, chunk: int | None) -> dict[str, list[int]]:
    """Each caller's counter changes [rows] over a closed-loop MultiPreview run."""
    scen = load_scenario("pa10-paper")
    ctrl = scen.controller("MultiPreview")
    work, sizes = ctrl.field.work, defaultdict(list)
    last = [work.rows]

    def watch(count: int) -> None:
        frames = traceback.extract_stack(limit=6)[:-1]
        sizes[" < ".join(f.name for f in reversed(frames[-4:]))].append(count - last[0])
        last[0] = count

    work.watcher, work.chunk = watch, chunk
    simulate(scen, ctrl, SimulationConfig(duration=duration))
    return dict(sizes)


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="0.05 s (a smoke test)")
    parser.add_argument("--duration", type=float, default=1.0, help="simulated time [s]")
    parser.add_argument("--chunk", type=int, default=None, help="the work counter's chunk")
    args = parser.parse_args(sys.argv[1:])
    sizes = calls(0.05 if args.quick else args.duration, args.chunk)
    ranked = sorted(sizes.items(), key=lambda kv: -max(kv[1]))
    rows = [[f"{max(v)}", f"{np.median(v):.0f}", f"{len(v)}", f"{sum(v)}", k] for k, v in ranked]
    print_table(
        f"work counter changes on pa10-paper, MultiPreview (chunk {args.chunk})",
        ["max rows", "median", "calls", "rows", "calls (innermost first)"],
        rows,
    )
    emit({"bench": "calls", "chunk": args.chunk,
          "max_rows": {k: max(v) for k, v in ranked}})  # fmt: skip


if __name__ == "__main__":
    main()
