"""The control law's two guards of the hand: the secant feed-forward, the joint-limit barrier.

Both were found on the generated PA10 suite, where NoPreview lost the hand (error > 1 mm)
on 4 of 25 feasible scenes that pink and mink completed; the scenes below are two of them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from multipreview.preview import Gains
from multipreview.scenario import load_scenario
from multipreview.simulation import simulate

SUITE = Path(__file__).resolve().parents[1] / "suites" / "generated" / "pa10"


def _run(name: str, controller: str = "NoPreview"):
    scen = load_scenario(str(SUITE / f"{name}.toml"))
    return simulate(scen, scen.controller(controller))


def test_the_hand_turns_a_corner_of_the_path_without_lag():
    """pa10-s0-013: a line then an arc, the tangent jumps at the corner.

    With the tangent as feed-forward the hand lagged |jump| / K_p there (1.10 mm,
    measured); the secant over the period leaves the servo's own error only.
    """
    run = _run("pa10-s0-013")
    assert run.summary()["completed"], run.events
    assert float(np.max(run.hand_error)) < 1e-4


def test_the_joint_limit_barrier_keeps_the_hand_on_the_path():
    """pa10-s0-000: the hand's motion drives S1 into its limit within 0.2 s."""
    run = _run("pa10-s0-000")
    kinds = [e["kind"] for e in run.events]
    assert "joint_limit" not in kinds and run.summary()["completed"], run.events
    limits = load_scenario(str(SUITE / "pa10-s0-000.toml")).robot
    gap = np.minimum(run.q - limits.lower, limits.upper - run.q).min()
    assert gap > 0.0
    off = _run("pa10-s0-000", "NoPreview@controller.K_l=0")
    assert "joint_limit" in [e["kind"] for e in off.events]  # without it: clipped
    assert float(np.max(off.hand_error)) > 1e-3


@pytest.mark.parametrize("bad", [{"K_l": -1.0}, {"limit_margin": 0.6}])
def test_joint_limit_gains_are_checked(bad):
    with pytest.raises(Exception, match=next(iter(bad))):
        Gains(**bad)


@pytest.mark.parametrize("side", ["lower", "upper"])
def test_the_joint_limit_barrier_holds_its_condition_at_either_limit(side):
    """A joint in the band, the hand part driving it into its limit: after the barrier
    its gap closes no faster than ``K_l (g - limit_margin)``."""
    from multipreview.kinematics import Configuration, pinv
    from multipreview.preview import ControlState

    scen = load_scenario("pa10-paper")
    ctrl = scen.controller("NoPreview")
    robot, g = scen.robot, ctrl.gains
    j = int(ctrl.field.redundant_index[0])
    q = scen.initial_configuration.copy()
    gap = 0.3 * g.limit_margin
    q[j] = robot.lower[j] + gap if side == "lower" else robot.upper[j] - gap
    conf = Configuration(robot, q)
    Jn = ctrl.task.select(conf.frame_jacobian(robot.hand))
    P = np.eye(robot.nq) - pinv(Jn) @ Jn
    sign = 1.0 if side == "lower" else -1.0
    dq_task = np.zeros(robot.nq)
    dq_task[j] = -sign * 0.5  # into the limit at 0.5 rad/s
    v = ctrl.joint_limits(ControlState(0.0, conf), np.zeros(robot.nq), P, dq_task)
    rate = sign * (dq_task[j] + P[j] @ v)  # dg/dt
    assert rate >= -g.K_l * (gap - g.limit_margin) - 1e-9
    assert rate > 0  # inside the band it pushes the joint back out
