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


def _slsqp_least_change(A, b, z):
    """The nearest point to z with A x >= b, by scipy's SLSQP (a general NLP solver)."""
    from scipy.optimize import minimize

    res = minimize(
        lambda y: 0.5 * np.sum((y - z) ** 2), z, jac=lambda y: y - z, method="SLSQP",
        constraints=[{"type": "ineq", "fun": lambda y: A @ y - b, "jac": lambda y: A}],
        options={"ftol": 1e-14, "maxiter": 500},
    )  # fmt: skip
    return res.x


def test_least_change_is_the_nearest_point_that_meets_every_row():
    """The least-distance correction against SLSQP, on feasible random rows."""
    from multipreview.preview.base import least_change

    rng = np.random.default_rng(4)
    for _ in range(200):
        k, r = int(rng.integers(1, 4)), int(rng.integers(1, 5))
        A, z = rng.normal(size=(r, k)), rng.normal(size=k)
        b = A @ rng.normal(size=k) - rng.uniform(0, 0.5, r)  # feasible: a point meets all
        x = least_change(A, b, z)
        assert np.all(A @ x >= b - 1e-8)
        assert np.allclose(x, _slsqp_least_change(A, b, z), atol=1e-6)


def test_two_joints_near_their_limits_both_keep_their_condition():
    """Two joints in the band, the hand part driving both into their limits (random PA10
    cases): one correction for both holds both conditions. Corrected one after the other
    (the law before 2026-12-14), the second undid the first in about a third of cases;
    on the Panda (panda-s0-017) that drove joint 3 into its limit and lost the hand."""
    from multipreview.kinematics import Configuration, pinv
    from multipreview.preview import ControlState

    scen = load_scenario("pa10-paper")
    ctrl = scen.controller("NoPreview")
    robot, g = scen.robot, ctrl.gains
    rng = np.random.default_rng(0)
    held = 0
    for _ in range(60):
        q = rng.uniform(robot.lower + 0.3, robot.upper - 0.3)
        pair = rng.choice(robot.nq, 2, replace=False)
        side = rng.choice([-1.0, 1.0], 2)  # +1: at the lower limit
        gap = rng.uniform(0.2, 0.9, 2) * g.limit_margin
        q[pair] = np.where(side > 0, robot.lower[pair] + gap, robot.upper[pair] - gap)
        conf = Configuration(robot, q)
        Jn = ctrl.task.select(conf.frame_jacobian(robot.hand))
        P = np.eye(robot.nq) - pinv(Jn) @ Jn
        dq_task = np.zeros(robot.nq)
        dq_task[pair] = -side * rng.uniform(0.1, 0.5, 2)
        sign = np.where(q - robot.lower <= robot.upper - q, 1.0, -1.0)  # every joint's
        need = -g.K_l * (np.minimum(q - robot.lower, robot.upper - q) - g.limit_margin)
        A = sign[:, None] * P[:, ctrl.field.redundant_index]
        z = _slsqp_least_change(A, need - sign * dq_task, np.zeros(A.shape[1]))
        if np.any(A @ z < need - sign * dq_task - 1e-7):
            continue  # no null-space motion meets them all (a joint it hardly moves)
        v = ctrl.joint_limits(ControlState(0.0, conf), np.zeros(robot.nq), P, dq_task)
        rate = sign * (dq_task + P @ v)
        assert np.all(rate >= need - 1e-7), (pair, rate, need)
        held += 1
    assert held >= 20


def test_prioritized_change_keeps_the_first_level_and_meets_what_it_can():
    """Random levels: the first (holding at 0) always holds; all hold whenever they can;
    where they cannot, the later rows are no worse than at the first level's own point."""
    from multipreview.preview.base import least_change, prioritized_change

    rng = np.random.default_rng(7)
    for _ in range(200):
        k = int(rng.integers(1, 4))
        box = np.vstack([np.eye(k), -np.eye(k)]), -np.ones(2 * k)  # |x_i| <= 1
        rows = rng.normal(size=(int(rng.integers(1, 4)), k))
        later = rows, rng.normal(size=len(rows)) * 3
        z = rng.normal(size=k)
        x = prioritized_change([box, later], z)
        assert np.all(box[0] @ x >= box[1] - 1e-8)
        full = least_change(np.vstack([box[0], later[0]]), np.concatenate([box[1], later[1]]), z)
        if full is not None:
            assert np.allclose(x, full)
        else:  # the best effort: each later row no worse than at the first level's point
            start = least_change(*box, z)
            assert np.all(later[0] @ x >= np.minimum(later[1], later[0] @ start) - 1e-8)


def test_the_null_space_part_never_needs_the_speed_limiter():
    """Random PA10 states near the pa10-paper workpiece and near joint limits, random
    attractions: hand part + corrected null-space part stay within the speed limits
    (two nearly opposite barrier rows once asked for 5e5 rad/s, pa10-s0-044)."""
    from multipreview.kinematics import Configuration, pinv
    from multipreview.preview import ControlState

    scen = load_scenario("pa10-paper")
    ctrl = scen.controller("NoPreview")
    robot, red = scen.robot, ctrl.field.redundant_index
    rng = np.random.default_rng(1)
    q0 = scen.initial_configuration
    for _ in range(40):
        q = np.clip(q0 + rng.normal(scale=0.3, size=robot.nq), robot.lower, robot.upper)
        conf = Configuration(robot, q)
        Jn = ctrl.task.select(conf.frame_jacobian(robot.hand))
        P = np.eye(robot.nq) - pinv(Jn) @ Jn
        dq_task = rng.normal(scale=0.3, size=robot.nq)
        v = np.zeros(robot.nq)
        v[red] = rng.normal(scale=3.0, size=red.size)
        out = ctrl.barriers(ControlState(0.0, conf), v, P, dq_task)
        limit = np.maximum(robot.velocity_limit, np.abs(dq_task))
        assert np.all(np.abs(dq_task + P @ out) <= limit + 1e-7)


def test_links_near_the_scene_each_keep_their_barrier():
    """planar4-s0-037: links 2 and 3 both within d_s, near a straight pair of solved
    links (the chart singular). A barrier on the worst link alone pushed the other in
    (the worst alternated each period), and the chart's gradient flipped sign there;
    rows per link on the evaluator's gradient complete the scene."""
    run = _run_generated("planar4", "planar4-s0-037")
    assert run.summary()["completed"], run.events
    assert float(np.min(run.distances)) > 0.0


def _run_generated(robot: str, name: str, controller: str = "NoPreview"):
    path = SUITE.parent / robot / f"{name}.toml"
    scen = load_scenario(str(path))
    return simulate(scen, scen.controller(controller))
