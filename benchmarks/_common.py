"""Shared timing and reporting for the benchmarks: warm-up, median, p95, one JSON line."""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np


def time_call(
    func: Callable[[], object], warmup: int = 3, min_time: float = 0.3, min_reps: int = 5
) -> dict[str, float]:
    """Median and p95 wall time [s] of ``func()`` after ``warmup`` calls."""
    for _ in range(warmup):
        func()
    times: list[float] = []
    start = time.perf_counter()
    while len(times) < min_reps or time.perf_counter() - start < min_time:
        t0 = time.perf_counter()
        func()
        times.append(time.perf_counter() - t0)
        if len(times) >= 10_000:
            break
    return {
        "median": statistics.median(times),
        "p95": float(np.percentile(times, 95)),
        "reps": float(len(times)),
    }


def arguments(doc: str | None, quick: str, duration: float | None = None) -> argparse.Namespace:
    """The benchmarks' flags, parsed: ``--quick``, ``--baseline`` and ``--duration``.

    Args:
        doc: the script's docstring (its first line is the description).
        quick: what ``--quick`` does, for its help.
        duration: the default of ``--duration`` [s]; None: no such flag.
    """
    parser = argparse.ArgumentParser(description=(doc or "").splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=quick)
    parser.add_argument("--baseline", type=Path, help="A/B: a JSON line saved from an earlier run")
    if duration is not None:
        parser.add_argument("--duration", type=float, default=duration, help="simulated time [s]")
    return parser.parse_args()


def print_table(title: str, header: list[str], rows: list[list[str]]) -> None:
    """Print an aligned text table."""
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    print(title)
    print("  ".join(h.rjust(w) for h, w in zip(header, widths, strict=True)))
    for r in rows:
        print("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))
    print()


def compare_with_baseline(result: dict[str, Any], baseline: Path) -> None:
    """A/B: print the ratio of every number in ``result`` to the same key in a saved JSON line."""
    old = json.loads(baseline.read_text().strip().splitlines()[-1])

    def walk(new: Any, ref: Any, key: str) -> None:
        if isinstance(new, dict) and isinstance(ref, dict):
            for k in new:
                if k in ref:
                    walk(new[k], ref[k], f"{key}.{k}" if key else k)
        elif isinstance(new, int | float) and isinstance(ref, int | float) and ref:
            print(f"  {key:<40} {ref:>14.4g} -> {new:>14.4g}   x{new / ref:.3f}")

    print(f"A/B against {baseline} (new / old):")
    walk(result, old, "")
    print()


def emit(result: dict[str, Any]) -> None:
    """The last line of every benchmark: one JSON object."""
    sys.stdout.flush()
    print(json.dumps(result))


def finish(result: dict[str, Any], baseline: Path | None) -> None:
    """A benchmark's end: the A/B ratios against ``baseline`` (if given), then the JSON line."""
    if baseline:
        compare_with_baseline(result, baseline)
    emit(result)
