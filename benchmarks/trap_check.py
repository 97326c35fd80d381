"""Check the Fig. 3 trap scenarios: basin A best early, closed later; basin B open throughout.

A *trap* (paper Fig. 3, issue 10 item 7) is a scene where, at the early times, the
best configuration 3 s ahead lies in a basin A of the AMSIP map that later has no
safe configuration (no cell with S > 0), while another basin B, worse at first,
has safe cells at every time to the end of the path.

The basins are told apart by a physical side, the same at every time:

- ``planar4-trap``: the side of the wrist (joint 3, the tip of link 2) with respect
  to the line from the base to the hand: A above it (links 3-4 come down onto the
  hand), B below it (links 3-4 come up onto the hand).
- ``pa10-trap``: the side of the elbow (the tip of link 3, at E1) with respect to the
  vertical plane through the shoulder and the hand: A on the left (counter-clockwise)
  side seen from above, looking from the shoulder to the hand, B on the right.

For each time the script prints, per basin, the best S and the number of cells with
S > 0, on two maps:

- ``own``: the maps of the arm's own inverse-kinematics branch, followed from q(0)
  in 1 s stages (``branch_maps`` of :mod:`multipreview.preview.global_reference`),
  the maps the global reference plans on. Each cell keeps one solution of the
  flood, so these maps can miss the sheet the arm is on (they do on pa10-trap).
- ``all``: the map of :func:`multipreview.distribution.amsip_map` with random
  full-IK seeds (every branch it finds, as ``multipreview map`` draws it), the
  best S per cell over the branches, including ones the chart cannot reach from
  q(0) (the planar arm's mirror J4 > 0). A basin is closed only if it is closed
  here.

Then the global reference's plan (``plan_global``): where it ends, its smallest S
and the basin of each 1 s stage.

Usage::

    python benchmarks/trap_check.py [planar4-trap|pa10-trap ...] [--step DEG]
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from multipreview.distribution import AMSIPMap, amsip_map
from multipreview.preview.global_reference import (
    GlobalPlan,
    branch_maps,
    plan_global,
    stage_times,
)
from multipreview.robot import Robot
from multipreview.scenario import Scenario, load_scenario

ROOT = Path(__file__).resolve().parent.parent

#: ``side(robot, tips (N, n, 3), hand (3,))`` -> ``(N,)`` True where the configuration is in A.
SideFunction = Callable[[Robot, NDArray[np.float64], NDArray[np.float64]], NDArray[np.bool_]]


def planar_side(
    robot: Robot, tips: NDArray[np.float64], hand: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """Basin A of the planar arm: the elbow (tip of link 1) above the base-to-hand line.

    "Above" is the counter-clockwise side, looking from the base to the hand.
    """
    base = robot_base(robot)
    d = hand[:2] - base[:2]
    e = tips[:, 0, :2] - base[:2]
    return np.asarray(d[0] * e[:, 1] - d[1] * e[:, 0] > 0.0)


def pa10_side(
    robot: Robot, tips: NDArray[np.float64], hand: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """Basin A of the PA10: the elbow (tip of link 3, at E1) left of the shoulder-hand plane.

    The plane is vertical and holds the shoulder (tip of link 1) and the hand; "left"
    is the counter-clockwise side seen from above, looking from the shoulder to the hand.
    """
    d = hand[None, :2] - tips[:, 0, :2]
    e = tips[:, 2, :2] - tips[:, 0, :2]
    return np.asarray(d[:, 0] * e[:, 1] - d[:, 1] * e[:, 0] > 0.0)


def tip_positions(robot: Robot, Q: NDArray[np.float64]) -> NDArray[np.float64]:
    """World positions ``(N, n, 3)`` [m] of every link tip for configurations ``Q: (N, nq)``."""
    data = robot.model.createData()
    fids = robot.tip_frame_ids
    tips = np.empty((Q.shape[0], len(fids), 3))
    for k, q in enumerate(Q):
        pin.framesForwardKinematics(robot.model, data, q)
        tips[k] = [data.oMf[f].translation for f in fids]
    return tips


def in_basin_A(trap: Trap, scen: Scenario, q: NDArray[np.float64], t: float) -> bool:
    """Whether configuration ``q`` is in basin A with the hand at its time-t target."""
    side = trap.side(scen.robot, tip_positions(scen.robot, q[None]), scen.path.position(t))
    return bool(side[0])


def robot_base(robot: Robot) -> NDArray[np.float64]:
    """World position of the first joint [m]."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, robot.neutral())
    return np.array(data.oMi[1].translation)


@dataclass(frozen=True)
class Trap:
    """A trap scenario and how its basins are told apart.

    Attributes:
        name: the scenario's file stem in ``scenarios/``.
        side: the basin-A test.
        times: the map times [s].
        early: the times at which A must be best.
        closed: the time from which A must have no cell with S > 0.
    """

    name: str
    side: SideFunction
    times: tuple[float, ...]
    early: tuple[float, ...]
    closed: float

    @property
    def path(self) -> Path:
        """The scenario file."""
        return ROOT / "scenarios" / f"{self.name}.toml"


TRAPS: dict[str, Trap] = {
    "planar4-trap": Trap("planar4-trap", planar_side, (0, 3, 6, 9, 12, 14, 16), (0, 3, 6), 16.0),
    "pa10-trap": Trap("pa10-trap", pa10_side, (0, 3, 6, 9, 11, 13, 15), (0, 3, 6), 11.0),
}


@dataclass(frozen=True)
class BasinRow:
    """Both basins at one time on one map.

    Attributes:
        t: time [s].
        best_A: best S of basin A (-inf when it has no feasible cell).
        best_B: best S of basin B.
        safe_A: cells of A with S > 0.
        safe_B: cells of B with S > 0.
    """

    t: float
    best_A: float
    best_B: float
    safe_A: int
    safe_B: int


def basin_row(robot: Robot, side: SideFunction, m: AMSIPMap, t: float) -> BasinRow:
    """Best S and safe-cell counts of the two basins of map ``m``."""
    ok = np.isfinite(m.S)
    in_A = side(robot, tip_positions(robot, m.Q[ok]), np.asarray(m.target.position))
    S = m.S[ok]

    def best(mask: NDArray[np.bool_]) -> float:
        return float(S[mask].max()) if mask.any() else float("-inf")

    safe_A, safe_B = int(np.sum(S[in_A] > 0)), int(np.sum(S[~in_A] > 0))
    return BasinRow(t, best(in_A), best(~in_A), safe_A, safe_B)


@dataclass(frozen=True)
class TrapReport:
    """What :func:`check` measured.

    Attributes:
        all_rows: basins on the all-branch maps, one row per time.
        own_rows: basins on the maps of the arm's own branch.
        plan: the global reference's plan.
        plan_in_A: ``(K,)`` True where a plan stage is in basin A.
        start_in_A: q(0) is in basin A.
        start_S: S at q(0).
        duration: the path's length [s].
    """

    all_rows: list[BasinRow]
    own_rows: list[BasinRow]
    plan: GlobalPlan | None
    plan_in_A: NDArray[np.bool_]
    start_in_A: bool
    start_S: float
    duration: float


def check(
    trap: Trap,
    step_deg: float = 3.0,
    plan: bool = True,
    scenario: Scenario | None = None,
    seeds: int = 24,
) -> TrapReport:
    """Maps at the trap's times, both basins on each, and the global plan.

    Args:
        trap: the trap.
        step_deg: map grid step [deg] (the plan uses 2 degrees, as the controller).
        plan: also compute the global reference's plan.
        scenario: the loaded scenario (else loaded from ``trap.path``).
        seeds: random full-IK seeds of the all-branch maps (the map command uses 8;
            more find the branches more reliably).
    """
    scen = scenario or load_scenario(trap.path)
    field = scen.field()
    ev = field.evaluator
    times = np.array(trap.times, dtype=float)
    step = np.radians(step_deg)
    all_rows = [
        basin_row(
            scen.robot,
            trap.side,
            amsip_map(field, scen.path.target(t), step=step, seeds=seeds),
            t,
        )
        for t in times
    ]
    # the arm's own branch is followed in 1 s stages (as the global reference does), so
    # that each map is flooded from a configuration of the one before
    stages = stage_times(scen.duration, 1.0)
    own = branch_maps(field, scen.path, stages, scen.initial_configuration, step)
    pick = [int(np.argmin(np.abs(stages - t))) for t in times]
    own_rows = [basin_row(scen.robot, trap.side, own[k], float(stages[k])) for k in pick]
    gp = None
    in_A = np.zeros(0, dtype=bool)
    if plan:
        gp = plan_global(field, scen.path, scen.initial_configuration)
        in_A = np.array(
            [in_basin_A(trap, scen, q, float(t)) for q, t in zip(gp.Q, gp.times, strict=True)]
        )
    q0 = scen.initial_configuration
    return TrapReport(
        all_rows,
        own_rows,
        gp,
        in_A,
        in_basin_A(trap, scen, q0, 0.0),
        float(ev(q0[None])[0]),
        scen.duration,
    )


def _fmt(v: float) -> str:
    return "   none" if not np.isfinite(v) else f"{v:7.4f}"


def _cells(r: BasinRow) -> str:
    return f"{_fmt(r.best_A)} ({r.safe_A:4d})  {_fmt(r.best_B)} ({r.safe_B:4d})"


def main(argv: Sequence[str] | None = None) -> int:
    """Print the basin table and the global plan of each trap."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("traps", nargs="*", help=f"traps to check (default: all of {list(TRAPS)})")
    parser.add_argument("--step", type=float, default=3.0, help="map grid step [deg]")
    args = parser.parse_args(argv)
    unknown = [n for n in args.traps if n not in TRAPS]
    if unknown:
        parser.error(f"unknown trap(s) {unknown}; traps are: {list(TRAPS)}")
    for name in args.traps or list(TRAPS):
        trap = TRAPS[name]
        rep = check(trap, args.step)
        print(f"{name} (grid {args.step:g} deg): best S per basin, cells with S > 0 in ()")
        print("  t [s] |   all: A          B          |   own: A          B")
        for ra, ro in zip(rep.all_rows, rep.own_rows, strict=True):
            print(f"  {ra.t:5.1f} | {_cells(ra)} | {_cells(ro)}")
        if rep.plan is not None:
            p = rep.plan
            basins = "".join("A" if a else "B" for a in rep.plan_in_A)
            print(
                f"  global plan: stages 0..{p.times[-1]:g} s of {rep.duration:g} s, "
                f"min S {p.S.min():.4f}, mean S {p.S.mean():.4f}, basin per second {basins}"
            )
        print(f"  q(0) in basin {'A' if rep.start_in_A else 'B'}, S(q(0)) = {rep.start_S:.4f}")
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
