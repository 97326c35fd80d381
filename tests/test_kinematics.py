from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import EXACT_TOL, FD_STEP, FD_TOL, assert_close
from multipreview import ShapeError, TaskError
from multipreview.kinematics import (
    Configuration,
    TaskSpace,
    damped_pinv,
    link_kinematics,
    null_space,
    pinv,
    tip_positions,
)

unit = st.lists(st.floats(0.02, 0.98), min_size=7, max_size=7)


def _q(robot, u):
    u = np.asarray(u[: robot.nq])
    return robot.lower + u * (robot.upper - robot.lower)


def _tip_poses(robot, q):
    conf = Configuration(robot, q)
    return [conf.data.oMf[f] for f in robot.tip_frame_ids]


@settings(max_examples=20, deadline=None)
@given(u=unit)
def test_link_jacobians_match_finite_differences(any_robot, u):
    robot = any_robot
    q = _q(robot, u)
    jac = Configuration(robot, q).link_jacobians()
    assert jac.shape == (robot.nq, 6, robot.nq)
    for j in range(robot.nq):
        dq = np.zeros(robot.nq)
        dq[j] = FD_STEP
        plus, minus = _tip_poses(robot, q + dq), _tip_poses(robot, q - dq)
        for i in range(robot.nq):
            lin = (plus[i].translation - minus[i].translation) / (2 * FD_STEP)
            ang = pin.log3(plus[i].rotation @ minus[i].rotation.T) / (2 * FD_STEP)
            assert_close(jac[i, :3, j], lin, FD_TOL, f"{robot.name} J_{i + 1} linear col {j}")
            assert_close(jac[i, 3:, j], ang, FD_TOL, f"{robot.name} J_{i + 1} angular col {j}")


def test_columns_beyond_the_link_are_zero(any_robot):
    rng = np.random.default_rng(3)
    for q in any_robot.random_configurations(5, rng):
        jac = Configuration(any_robot, q).link_jacobians()
        for i in range(any_robot.nq):
            assert np.all(jac[i, :, i + 1 :] == 0.0), f"J_{i + 1} has columns beyond joint {i + 1}"


def test_batch_equals_single(pa10):
    rng = np.random.default_rng(4)
    Q = pa10.random_configurations(6, rng)
    batch = link_kinematics(pa10, Q)
    for k, q in enumerate(Q):
        conf = Configuration(pa10, q)
        assert_close(batch.jacobians[k], conf.link_jacobians(), 0.0, "jacobians")
        assert_close(batch.tips[k], conf.tip_positions(), 0.0, "tips")
        assert_close(batch.hand_rotation[k], conf.hand_placement().rotation, 0.0, "hand")


def test_tip_positions_equal_the_configurations_with_a_reused_workspace(any_robot):
    rng = np.random.default_rng(5)
    Q = any_robot.random_configurations(5, rng)
    data = any_robot.model.createData()
    tip_positions(any_robot, Q[::-1], data)  # the workspace holds other placements
    for tips in (tip_positions(any_robot, Q), tip_positions(any_robot, Q, data)):
        for k, q in enumerate(Q):
            assert np.array_equal(tips[k], Configuration(any_robot, q).tip_positions()), k
    hand = any_robot.tip_frame_ids[-1]
    assert np.array_equal(data.oMf[hand].translation, tips[-1, -1])  # the caller's workspace


def test_tip_positions_refuse_another_models_workspace(pa10, planar4):
    with pytest.raises(ShapeError, match="tip_positions: data has"):
        tip_positions(pa10, pa10.random_configurations(1, np.random.default_rng(0)),
                      planar4.model.createData())  # fmt: skip


def test_configuration_q_is_read_only(pa10):
    q = np.zeros(7)
    conf = Configuration(pa10, q)
    q[0] = 1.0  # the caller's array is copied
    assert conf.q[0] == 0.0
    with pytest.raises(ValueError):
        conf.q[0] = 1.0


def test_task_space_parsing():
    t = TaskSpace("x y z wy wz")
    assert t.m == 5 and t.axes == ("x", "y", "z", "wy", "wz")
    assert_close(t.matrix, np.eye(6)[[0, 1, 2, 4, 5]], 0.0, "U_m")
    planar = TaskSpace("y,x")
    assert planar.axes == ("x", "y") and str(planar) == "x y"
    assert TaskSpace("x y wz").matrix.tolist() == [
        [1, 0, 0, 0, 0, 0],
        [0, 1, 0, 0, 0, 0],
        [0, 0, 0, 0, 0, 1],
    ]  # Eq. 17


@pytest.mark.parametrize(
    ("spec", "match"), [("x q", r"unknown task axis 'q'.*'wz'"), ("", "empty"), ("x x", "repeat")]
)
def test_task_space_errors(spec, match):
    with pytest.raises(TaskError, match=match):
        TaskSpace(spec)


def test_select_checks_shape():
    with pytest.raises(ShapeError):
        TaskSpace("x").select(np.zeros((5, 7)))


def test_hand_null_space(any_robot):
    task = TaskSpace("x y") if any_robot.name == "planar4" else TaskSpace("x y z wy wz")
    rng = np.random.default_rng(5)
    for q in any_robot.random_configurations(5, rng):
        Jn = task.select(Configuration(any_robot, q).link_jacobians()[-1])
        ns = null_space(Jn)
        assert ns.rank == task.m
        assert ns.basis.shape == (any_robot.nq, any_robot.nq - task.m)
        assert_close(Jn @ ns.basis, np.zeros((task.m, ns.basis.shape[1])), 1e-12, "J_n N")
        assert_close(ns.basis.T @ ns.basis, np.eye(ns.basis.shape[1]), 1e-12, "N^T N")
        assert_close(ns.projector, np.eye(any_robot.nq) - pinv(Jn) @ Jn, 1e-12, "P")
        assert_close(ns.projector @ ns.projector, ns.projector, 1e-12, "P idempotent")


def test_null_space_of_rank_deficient_matrix():
    J = np.array([[1.0, 0, 0], [2.0, 0, 0]])
    ns = null_space(J)
    assert ns.rank == 1 and ns.basis.shape == (3, 2)


def test_damped_pinv_tends_to_pinv():
    rng = np.random.default_rng(6)
    J = rng.normal(size=(5, 7))
    assert_close(damped_pinv(J, 1e-8), pinv(J), 1e-7, "damped -> pinv")
    batch = rng.normal(size=(3, 2, 4))
    assert damped_pinv(batch, 0.1).shape == (3, 4, 2)
    near = np.array([[1.0, 0.0], [1.0, 1e-12]])
    assert np.all(np.isfinite(damped_pinv(near, 1e-2)))
    with pytest.raises(ShapeError):
        damped_pinv(J, 0.0)


def test_null_space_rejects_nan():
    with pytest.raises(ShapeError):
        null_space(np.array([[np.nan, 0.0]]))


def test_tip_positions_against_exact_planar_geometry(planar4):
    q = np.array([0.3, -0.5, 0.7, 0.2])
    lengths = np.array([0.4, 0.4, 0.3, 0.2])
    angles = np.cumsum(q)
    expected = np.cumsum(lengths[:, None] * np.c_[np.cos(angles), np.sin(angles)], axis=0)
    tips = Configuration(planar4, q).tip_positions()
    assert_close(tips[:, :2], expected, EXACT_TOL, "planar tips")


def test_batch_tip_positions_are_the_configurations(any_robot):
    rng = np.random.default_rng(2)
    Q = any_robot.random_configurations(7, rng)
    want = np.stack([Configuration(any_robot, q).tip_positions() for q in Q])
    assert np.array_equal(tip_positions(any_robot, Q), want)
    with pytest.raises(ShapeError):
        tip_positions(any_robot, Q[:, :-1])
