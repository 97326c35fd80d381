"""Run summaries: the numbers of ``summary.json`` and their markdown table."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from multipreview.simulation.record import Run


def summarize(run: Run) -> dict[str, Any]:
    """The numbers of ``summary.json`` for one run (one controller on one scenario)."""
    collided = run.S < 0
    episodes = int(np.sum(collided[1:] & ~collided[:-1]) + (collided[0] if collided.size else 0))
    stops = [e for e in run.events if e["kind"] == "safe_stop"]
    return {
        "collisions": episodes,
        "collision_steps": int(collided.sum()),
        "safe_stops": len(stops),
        "safe_stop": stops[0] if stops else None,
        "completed": run.completed(),
        "end_time_s": float(run.t[-1]),
        "mean_S_full": run.mean_S_full(),
        "min_potential": float(run.potential.min()),
        "min_S": float(run.S.min()),
        "mean_S": float(run.S.mean()),
        "sum_S_per_s": float(run.S.mean() * (run.t[-1] - run.t[0])) if run.t.size > 1 else 0.0,
        "max_hand_error_m": float(run.hand_error.max()),
        "max_hand_rotation_error_rad": float(run.hand_rotation_error.max()),
        "step_time_median_s": float(np.median(run.step_time)),
        "step_time_p95_s": float(np.percentile(run.step_time, 95)),
        "simulated_s": float(run.t[-1]),
        "steps": int(run.t.size),
        "speed_limited_steps": sum(1 for e in run.events if e["kind"] == "hand_slowed"),
    }


SUMMARY_COLUMNS = (
    ("completed", "completed", "{}"),
    ("end_time_s", "end [s]", "{:.2f}"),
    ("collisions", "collisions", "{:d}"),
    ("safe_stops", "safe stops", "{:d}"),
    ("min_potential", "min Phi", "{:.1f}"),
    ("min_S", "min S", "{:.4f}"),
    ("mean_S", "mean S", "{:.4f}"),
    ("mean_S_full", "mean S (full)", "{:.4f}"),
    ("max_hand_error_m", "max hand error [mm]", "{:.4f}"),
    ("step_time_median_s", "step median [ms]", "{:.3f}"),
    ("step_time_p95_s", "step p95 [ms]", "{:.3f}"),
)


def summary_table(controllers: dict[str, dict[str, Any]]) -> str:
    """The markdown table of ``summary.json``'s controllers."""
    head = "| controller | " + " | ".join(c[1] for c in SUMMARY_COLUMNS) + " |"
    rows = [head, "|" + "---|" * (len(SUMMARY_COLUMNS) + 1)]
    for name, s in controllers.items():
        cells = []
        for key, _, fmt in SUMMARY_COLUMNS:
            v = s[key]
            if key == "max_hand_error_m" or key.startswith("step_time"):
                v *= 1e3
            cells.append(fmt.format(v))
        rows.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(rows)
