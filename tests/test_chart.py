from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from helpers import FD_STEP, FD_TOL, assert_close
from multipreview import ChartError, FrameError, ShapeError
from multipreview.chart import (
    HandTarget,
    IKStatus,
    RedundancyChart,
    check_chart,
    solve_task,
    task_residual,
    task_residual_jacobian,
)
from multipreview.kinematics import Configuration, TaskSpace
from multipreview.paper import PA10_PAPER, TOOL_DOWN, PaperPA10


@pytest.fixture(scope="module")
def paper_chart():
    return PA10_PAPER.chart()


def _assert_on_target(robot, q, target, task):
    conf = Configuration(robot, q)
    oMh = conf.hand_placement()
    if "x" in task.axes:
        assert np.max(np.abs(oMh.translation - target.position)) <= 1e-9
    # the rotation error lies entirely in the free (unselected) rotation axes
    rot_err = pin.log3(oMh.rotation @ target.rotation.T)
    assert np.max(np.abs(rot_err[task.rotation_rows])) <= 1e-9 if task.rotation_rows.size else True
    assert np.all(q >= robot.lower) and np.all(q <= robot.upper)


def test_paper_chart_solves_a_grid(paper_chart):
    robot, task = paper_chart.robot, paper_chart.task
    target = PA10_PAPER.target(0.0)
    z0 = paper_chart.home[:2]
    Z = z0 + np.array([[dx, dy] for dx in (-0.1, 0.0, 0.1) for dy in (-0.1, 0.0, 0.1)])
    out = paper_chart.solve_batch(Z, target)
    assert out.success.all(), out.status
    assert np.all(out.residual <= 1e-9)
    for q, z in zip(out.Q, Z, strict=True):
        assert_close(q[:2], z, 0.0, "redundant joints are kept")
        _assert_on_target(robot, q, target, task)
        # rotation about world x is the free axis: R R_d^T = Rx(theta)
        E = Configuration(robot, q).hand_placement().rotation @ target.rotation.T
        assert abs(E[0, 0] - 1.0) <= 1e-9


def test_chart_warm_start_follows_the_path(paper_chart):
    """Along a reference path (full IK), the chart reproduces each configuration from the last."""
    robot, task = paper_chart.robot, paper_chart.task
    q_ref, q_chart = paper_chart.home, paper_chart.home
    for t in np.arange(1.0, 18.01, 1.0):
        target = PA10_PAPER.target(float(t))
        q_ref = solve_task(robot, task, target, q_ref).q
        res = paper_chart.solve(q_ref[:2], target, q0=q_chart)
        assert res.success, (t, res.status, res.residual)
        assert res.iterations <= 10
        assert_close(res.q, q_ref, 1e-6, f"chart vs reference at t = {t}")
        q_chart = res.q


def test_redundant_values_outside_limits(paper_chart):
    res = paper_chart.solve([0.0, np.radians(95)], PA10_PAPER.target(0.0))
    assert not res.success and res.status is IKStatus.JOINT_LIMIT


def test_planar_chart(planar4):
    chart = RedundancyChart(planar4, "x y", ["J1", "J2"], home=[0.0, 0.0, 0.5, 0.5])
    target = HandTarget([0.7, 0.5, 0.0])
    # redundant values whose J3 lies within reach (l3 + l4 = 0.5 m) of the target
    Z = np.array([[a, b] for a in np.linspace(-0.5, 1.5, 9) for b in np.linspace(-1, 1, 9)])
    p3 = 0.4 * np.c_[np.cos(Z[:, 0]), np.sin(Z[:, 0])]
    p3 += 0.4 * np.c_[np.cos(Z.sum(1)), np.sin(Z.sum(1))]
    gap = np.linalg.norm(p3 - target.position[:2], axis=1)
    reachable = (gap < 0.45) & (gap > 0.15)
    assert reachable.sum() >= 3
    out = chart.solve_batch(Z[reachable], target)
    assert out.success.all(), out.status
    assert not chart.solve_batch(Z[gap > 0.55], target).success.any()
    for q in out.Q:
        _assert_on_target(planar4, q, target, chart.task)


def test_unreachable_target_fails_cleanly(planar4):
    chart = RedundancyChart(planar4, "x y", ["J1", "J2"])
    res = chart.solve([0.0, 0.0], HandTarget([5.0, 0.0, 0.0]))
    assert not res.success and res.status is IKStatus.NO_CONVERGENCE
    assert np.isfinite(res.residual) and np.all(np.isfinite(res.q))


def test_residual_jacobian_matches_finite_differences(pa10):
    task = TaskSpace("x y z wy wz")
    target = HandTarget([-0.5, 0.2, 0.6], TOOL_DOWN)
    rng = np.random.default_rng(7)
    for q in pa10.random_configurations(5, rng):
        Jr = task_residual_jacobian(Configuration(pa10, q), task, target)
        for j in range(7):
            dq = np.zeros(7)
            dq[j] = FD_STEP
            fd = (
                task_residual(Configuration(pa10, q + dq), task, target)
                - task_residual(Configuration(pa10, q - dq), task, target)
            ) / (2 * FD_STEP)
            assert_close(Jr[:, j], fd, FD_TOL, f"residual Jacobian column {j}")


def test_check_chart_accepts_the_paper_setup():
    robot = PA10_PAPER.robot()
    report = check_chart(robot, PA10_PAPER.task, PA10_PAPER.redundant, PA10_PAPER.target(0.0))
    assert np.all(np.isfinite(report.condition) | (report.condition == np.inf))
    assert np.min(report.condition) < 1e3


def test_check_chart_rejects_tool_along_x():
    """Formulation Sec. 7: tool axis along the free x axis fixes the wrist centre."""
    robot = PA10_PAPER.robot()
    along_x = pin.utils.rotate("y", np.pi / 2)  # tool z axis -> world x
    target = HandTarget(PA10_PAPER.hand_position(0.0), along_x)
    with pytest.raises(ChartError, match=r"\('S1', 'S2'\) do not parametrise.*rank 4 < 5"):
        check_chart(robot, PA10_PAPER.task, PA10_PAPER.redundant, target)


def test_chart_dimension_mismatch(pa10):
    with pytest.raises(ChartError, match="m = 5 rows but 6 joints remain"):
        RedundancyChart(pa10, "x y z wy wz", ["S1"])


def test_chart_unknown_joint(pa10):
    with pytest.raises(FrameError, match="unknown joint 'S0'"):
        RedundancyChart(pa10, "x y z wy wz", ["S0", "S1"])


def test_hand_target_validation():
    with pytest.raises(ShapeError, match="not a rotation"):
        HandTarget([0, 0, 0], np.ones((3, 3)))
    with pytest.raises(ShapeError, match="NaN"):
        HandTarget([0, np.nan, 0])


def test_hand_target_accepts_exactly_what_allclose_calls_a_rotation():
    """The written-out check against ``np.allclose(R R^T, I, atol=1e-9)`` and det > 0,
    on rotations perturbed by 1e-12 .. 1e-4 (both sides of the tolerance) and reflections."""
    import pinocchio as pin

    rng = np.random.default_rng(9)
    verdicts = set()
    for scale in (1e-12, 1e-10, 3e-10, 1e-9, 3e-9, 1e-8, 1e-6, 1e-4):
        for _ in range(40):
            R = pin.exp3(rng.normal(size=3)) + scale * rng.normal(size=(3, 3))
            if rng.random() < 0.2:
                R = -R  # a reflection
            want = np.allclose(R @ R.T, np.eye(3), atol=1e-9) and np.linalg.det(R) >= 0
            try:
                HandTarget([0, 0, 0], R)
                got = True
            except ShapeError:
                got = False
            assert got == want, (scale, R)
            verdicts.add(want)
    assert verdicts == {True, False}


def test_paper_reach_margin():
    """The README's numbers: 68-83 % of reach with our base, 80-97 % with x = -0.3 m."""
    T = np.linspace(0, 18, 181)
    frac = PA10_PAPER.reach_fraction(T)
    assert frac.min() > 0.6 and frac.max() < 0.85
    assert round(frac.min(), 2) == 0.68 and round(frac.max(), 2) == 0.83
    suggested = PaperPA10(base_xyz=(-0.3, 0.0, 0.0)).reach_fraction(T)
    assert round(suggested.min(), 2) == 0.80 and round(suggested.max(), 2) == 0.97


def test_the_fast_charts_row_targets_are_the_target_repeated(paper_chart):
    """One target for N rows: C-contiguous float64 copies, each row the target's own."""
    from multipreview.chart import FastChart, TargetBatch

    fast = FastChart(paper_chart)
    R = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])  # not symmetric
    target = HandTarget([0.3, -0.4, 0.5], R)
    P, RR = fast.row_targets(target, 4)
    assert np.array_equal(P, np.broadcast_to(target.position, (4, 3)))
    assert np.array_equal(RR, np.broadcast_to(target.rotation, (4, 3, 3)))
    assert P.flags.c_contiguous and RR.flags.c_contiguous and P.dtype == RR.dtype == float
    batch = TargetBatch(np.array([[0.1, 0.2, 0.3]]), R[None])
    assert np.array_equal(fast.row_targets(batch, 1)[1], R[None])
    P[0, 0] = 9.0  # a copy: the target is not written
    assert target.position[0] == 0.3
