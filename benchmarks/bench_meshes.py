"""The Panda's collision models compared: primitives, convex hulls of the meshes, the meshes.

Issue 12, item 4. The scene and path are ``panda-s0-002`` (a generated suite scene);
the robot is example-robot-data's Panda loaded three ways: from ``panda_collision``
(spheres and cylinders, what ``load_robot("panda")`` takes), and from ``panda.urdf``
(meshes) with ``meshes="hulls"`` (the default for a robot with no primitive model:
the hulls' distances are in the kernels, :mod:`multipreview.kernels.hull`) and
``meshes="meshes"`` (Coal pairs, one Python call each). For each: the fast
evaluator's time per configuration (batches of 64, one thread), the NoPreview and
MultiPreview step medians over a short closed-loop run and MultiPreview's chart rows
per step, beside the PA10's (pa10-paper) in the same run.

Usage: ``python benchmarks/bench_meshes.py [--quick] [--baseline OLD.json] [--duration S]``
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from _common import arguments, finish, print_table, time_call
from bench_controller import time_controller
from multipreview.evaluator import make_evaluator
from multipreview.robot import erd_robot_names
from multipreview.scenario import Scenario, load_scenario

ROOT = Path(__file__).resolve().parents[1]
PANDA = ROOT / "suites" / "generated" / "panda" / "panda-s0-002.toml"
CONTROLLERS = ("NoPreview", "MultiPreview")


def variants() -> dict[str, Scenario]:
    """The PA10's scene and the Panda's three collision models (module docstring)."""
    panda = load_scenario(str(PANDA))
    urdf = str(erd_robot_names()["panda"])
    return {
        "pa10 (primitives)": load_scenario("pa10-paper"),
        "panda primitives": panda,
        "panda hulls": dataclasses.replace(panda, robot_spec=urdf, meshes="hulls"),
        "panda meshes": dataclasses.replace(panda, robot_spec=urdf, meshes="meshes"),
    }


def evaluator_row_s(scen: Scenario) -> float:
    """Median time per configuration [s] of the fast evaluator on batches of 64."""
    ev = make_evaluator(scen.robot, scen.task, scen.scene, "fast")
    Q = scen.robot.random_configurations(64, np.random.default_rng(0))
    return time_call(lambda: ev.evaluate(Q), min_time=0.5)["median"] / Q.shape[0]


def main() -> None:
    args = arguments(__doc__, "NoPreview only, 0.05 s runs (a smoke test)", duration=0.3)
    duration = 0.05 if args.quick else args.duration
    controllers = CONTROLLERS[:1] if args.quick else CONTROLLERS
    rows: list[list[str]] = []
    result: dict = {"bench": "meshes", "evaluator_row_s": {}, "step_median_s": {}}
    result["rows_per_step"] = {}
    for label, scen in variants().items():
        per_row = evaluator_row_s(scen)
        timed = {c: time_controller(scen, c, duration) for c in controllers}
        steps = {c: timed[c]["median"] for c in controllers}
        result["evaluator_row_s"][label] = per_row
        result["step_median_s"][label] = steps
        result["rows_per_step"][label] = timed[controllers[-1]]["rows"]
        rows.append(
            [label, f"{per_row * 1e6:.1f}"]
            + [f"{steps[c] * 1e3:.2f}" for c in controllers]
            + [f"{timed[controllers[-1]]['rows']:.0f}"]
        )
    pa10 = result["step_median_s"]["pa10 (primitives)"]
    result["to_pa10"] = {
        k: {c: v[c] / pa10[c] for c in controllers} for k, v in result["step_median_s"].items()
    }
    print_table(
        f"collision models ({duration:g} s runs, one thread)",
        [
            "model",
            "evaluator us/row",
            *(f"{c} ms" for c in controllers),
            f"{controllers[-1]} rows/step",
        ],
        rows,
    )
    finish(result, args.baseline)


if __name__ == "__main__":
    main()
