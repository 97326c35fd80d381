"""Where an evaluator row's time goes: the fast kernel's parts, added one at a time.

On a living GA population of pa10-paper (MultiPreview after 0.5 s), one compiled
loop runs the evaluator kernel's parts cumulatively: forward kinematics, then the
task Jacobians of every link tip, the hand's null space, the link volumes (Eq. 24-26,
with the evaluator's own ``closed_form`` setting) and the link-obstacle distances.
Each line is the time per row of the parts so far; the difference is that part's.
It is the evaluator's arithmetic without its outputs (a profile, not the kernel).

Usage: ``python benchmarks/profile_evaluator.py [--quick] [--baseline OLD.json]``
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from _common import arguments, finish, print_table
from multipreview.kernels.amsip import (
    amsip_scratch,
    hand_null_space,
    link_volume,
    task_jacobians,
)
from multipreview.kernels.distance import link_distances
from multipreview.kernels.kinematics import chain_frames
from multipreview.scenario import load_scenario
from multipreview.simulation import SimulationConfig, simulate

PARTS = ("forward kinematics", "+ task Jacobians", "+ null space", "+ link volumes",
         "+ distances")  # fmt: skip


@njit(cache=False, nogil=True)
def _parts(Q, prob, stage, reps):
    """The first ``stage + 1`` parts of the evaluator for every row, ``reps`` times."""
    sc = amsip_scratch(Q.shape[1], prob.rows.shape[0])
    n = Q.shape[1]
    dists = np.empty(n - 1)
    acc = 0.0
    for _ in range(reps):
        for k in range(Q.shape[0]):
            fr = sc.fr
            chain_frames(Q[k], prob, fr)
            if stage >= 1:
                task_jacobians(fr.tips, fr.pw, fr.aw, prob.prismatic, prob.rows, sc.J, sc.col)
            if stage >= 2:
                hand_null_space(sc.J, sc.A, sc.Qm, sc.v)
            if stage >= 3:
                for i in range(n - 1):
                    g = prob.generic[i]
                    acc += link_volume(i, sc.J, sc.Qm, sc.B, sc.sig, g, prob.closed_form)[1]
            if stage >= 4:
                link_distances(prob, fr.Rw, fr.pw, sc.ds, dists)
                acc += dists[0]
            acc += fr.tips[0, 0]
    return acc


def main() -> None:
    args = arguments(__doc__, "fewer repetitions (tests)")
    reps = 2 if args.quick else 200
    scen = load_scenario("pa10-paper")
    ctrl = scen.controller("MultiPreview")
    simulate(scen, ctrl, SimulationConfig(duration=0.5))
    Q = np.ascontiguousarray(ctrl.gas[0].population.Q)
    prob = ctrl.field.evaluator.problem
    per_row = {}
    for stage, name in enumerate(PARTS):
        _parts(Q[:2], prob, stage, 1)  # compile
        t0 = time.perf_counter()
        _parts(Q, prob, stage, reps)
        per_row[name] = (time.perf_counter() - t0) / reps / Q.shape[0]
    rows, before = [], 0.0
    for name, t in per_row.items():
        rows.append([name, f"{t * 1e6:.2f}", f"{(t - before) * 1e6:+.2f}"])
        before = t
    print_table(
        f"Evaluator parts on {scen.name}, {Q.shape[0]} rows x {reps} (closed_form = "
        f"{bool(prob.closed_form)})",
        ["parts", "us / row", "this part"],
        rows,
    )
    finish({"bench": "profile_evaluator", "us_per_row": {k: v * 1e6 for k, v in per_row.items()}},
           args.baseline)  # fmt: skip


if __name__ == "__main__":
    main()
