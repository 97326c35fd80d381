"""Every compiled kernel against its Python or library counterpart."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from multipreview import kernels
from multipreview.chart import FastChart, HandTarget, IKStatus, RedundancyChart, _newton
from multipreview.ga.operators import clearing
from multipreview.kernels import kinematics as kk
from multipreview.kernels.clearing import clearing_kernel
from multipreview.kernels.model import model_arrays
from multipreview.kinematics import Configuration
from multipreview.paper import PA10_PAPER


def test_status_codes_equal_ikstatus():
    assert kernels.CONVERGED == IKStatus.CONVERGED
    assert kernels.JOINT_LIMIT == IKStatus.JOINT_LIMIT
    assert kernels.NO_CONVERGENCE == IKStatus.NO_CONVERGENCE


def _frames(robot, q):
    chain = model_arrays(robot)
    fr = kk.frames_scratch(robot.nq)
    kk.chain_frames(q, chain, fr)
    return chain, fr


def test_forward_kinematics_and_jacobians_match_pinocchio(any_robot):
    robot = any_robot
    n = robot.nq
    col = np.empty(6)
    for q in robot.random_configurations(20, np.random.default_rng(1)):
        chain, fr = _frames(robot, q)
        conf = Configuration(robot, q)
        np.testing.assert_allclose(fr.tips, conf.tip_positions(), atol=1e-12)
        R_hand = fr.Rw[n - 1] @ chain.hand_rotation
        np.testing.assert_allclose(R_hand, conf.hand_placement().rotation, atol=1e-12)
        J = conf.link_jacobians()
        for i in range(n):
            for j in range(n):
                kk.jacobian_column(fr.tips, fr.pw, fr.aw, chain.prismatic, i, j, col)
                expected = J[i, :, j] if j <= i else np.zeros(6)
                if j <= i:
                    np.testing.assert_allclose(col, expected, atol=1e-12)
                else:  # beyond the link: Pinocchio's column is zero (Eq. 5)
                    assert np.allclose(J[i, :, j], 0.0)


@pytest.mark.parametrize("eps", [0.0, 1e-12, 1e-8, 1e-6, 1e-5, 1e-4, 2e-4, 1e-3, 0.1])
def test_log3_near_pi_matches_pinocchio(eps):
    rng = np.random.default_rng(2)
    w = np.empty(3)
    for _ in range(50):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = np.pi - eps
        E = pin.exp3(angle * axis)
        theta = kk.log3(E, w)
        expected = pin.log3(E)
        # acos near -1 is ill-conditioned: theta is good to ~sqrt(machine eps) there
        assert theta == pytest.approx(np.linalg.norm(expected), abs=1e-7)
        # at exactly pi, w and -w are the same rotation
        if eps == 0.0 and np.allclose(w, -expected, atol=1e-6):
            continue
        np.testing.assert_allclose(w, expected, atol=1e-6)
        np.testing.assert_allclose(pin.exp3(w), E, atol=1e-7)


def test_log3_and_jlog3_small_and_generic_angles():
    rng = np.random.default_rng(3)
    w, out = np.empty(3), np.empty((3, 3))
    for angle in (0.0, 1e-9, 1e-7, 1e-5, 0.3, 1.5, 3.0):
        axis = rng.normal(size=3)
        E = pin.exp3(angle * axis / np.linalg.norm(axis))
        theta = kk.log3(E, w)
        np.testing.assert_allclose(w, pin.log3(E), atol=1e-12)
        kk.jlog3(theta, w, out)
        np.testing.assert_allclose(out, pin.Jlog3(E), atol=1e-9)


@pytest.fixture(scope="module")
def paper_chart():
    return PA10_PAPER.chart()


def _chart_cases(chart, count, seed):
    """Redundant values near home and warm starts (some near, some anywhere)."""
    rng = np.random.default_rng(seed)
    robot = chart.robot
    Z = chart.home[chart.redundant_index] + rng.uniform(-0.6, 0.6, size=(count, chart.k))
    Q0 = np.repeat(chart.home[None, :], count, axis=0)
    Q0[count // 2 :] = robot.random_configurations(count - count // 2, rng)
    Z[-3:] = [[0.0, np.radians(95)], [4.0, 0.0], [0.0, -2.0]]  # outside the limits
    return np.ascontiguousarray(Z), np.ascontiguousarray(Q0)


def test_fast_chart_equals_redundancy_chart(paper_chart):
    """Same algorithm from the same warm start: same status and configuration."""
    chart = paper_chart
    fast = FastChart(chart)
    target = PA10_PAPER.target(4.0)
    Z, Q0 = _chart_cases(chart, 60, 4)
    Q, status, residual, iterations = fast.solve_raw(Z, target, Q0)
    lo, hi = chart.robot.lower[chart.redundant_index], chart.robot.upper[chart.redundant_index]
    agree = 0
    for k in range(Z.shape[0]):
        if np.any(Z[k] < lo) or np.any(Z[k] > hi):
            assert status[k] == IKStatus.JOINT_LIMIT and iterations[k] == 0
            continue
        start = Q0[k].copy()
        start[chart.redundant_index] = Z[k]
        ref = _newton(
            chart.robot, chart.task, target, start, chart.free_index, chart.max_iterations,
            chart.tolerance,
        )  # fmt: skip
        assert status[k] == ref.status, k
        if ref.status == IKStatus.CONVERGED:
            np.testing.assert_allclose(Q[k], ref.q, atol=1e-8)
            assert residual[k] <= chart.tolerance
            assert iterations[k] == ref.iterations
            agree += 1
    assert agree >= 20


def test_fast_chart_threads_compile_and_equal_serial(paper_chart):
    target = PA10_PAPER.target(2.0)
    Z, Q0 = _chart_cases(paper_chart, 41, 5)
    one = FastChart(paper_chart, threads=1).solve_raw(Z, target, Q0)
    two = FastChart(paper_chart, threads=2).solve_raw(Z, target, Q0)
    for a, b in zip(one, two, strict=True):
        assert np.array_equal(a, b)


def test_fast_chart_iteration_cap_and_counts(paper_chart):
    target = PA10_PAPER.target(0.0)
    Z, Q0 = _chart_cases(paper_chart, 30, 6)
    _, status, _, iterations = FastChart(paper_chart, max_iterations=3).solve_raw(Z, target, Q0)
    assert np.all((iterations >= 0) & (iterations <= 3))
    _, status50, _, it50 = FastChart(paper_chart).solve_raw(Z, target, Q0)
    # a row converged within 3 steps converges the same way with a higher cap
    quick = status == IKStatus.CONVERGED
    assert np.array_equal(it50[quick], iterations[quick])
    assert np.all(status50[quick] == IKStatus.CONVERGED)


def test_planar_fast_chart_equals_redundancy_chart(planar4):
    chart = RedundancyChart(planar4, "x y", ["J1", "J2"], home=[0.0, 0.0, 0.5, 0.5])
    target = HandTarget([0.7, 0.5, 0.0])
    rng = np.random.default_rng(7)
    Z = rng.uniform(-1.0, 1.5, size=(40, 2))
    Q0 = np.repeat(chart.home[None, :], 40, axis=0)
    Q, status, _, _ = FastChart(chart).solve_raw(Z, target, Q0)
    same = 0
    for k in range(40):
        start = Q0[k].copy()
        start[:2] = Z[k]
        ref = _newton(planar4, chart.task, target, start, chart.free_index, 50, chart.tolerance)
        assert (status[k] == IKStatus.CONVERGED) == ref.success, k
        same += int(status[k] == ref.status)
        if ref.success:
            np.testing.assert_allclose(Q[k], ref.q, atol=1e-8)
    # 50 iterations that stall out of reach end where rounding takes them (LU here,
    # pinv there): on a limit or not can differ for such rows
    assert same >= 36, same


def python_clearing(Z, fitness, radius, capacity=1):
    """Plain-Python clearing: best first; join the first winner nearby, else win."""
    order = sorted(range(len(fitness)), key=lambda i: -fitness[i])  # stable, like argsort
    keep = [False] * len(fitness)
    winners, counts = [], []
    for i in order:
        if not np.isfinite(fitness[i]):
            break
        for w, c in enumerate(winners):
            if max(abs(Z[c][g] - Z[i][g]) for g in range(len(Z[i]))) < radius:
                if counts[w] < capacity:
                    counts[w] += 1
                    keep[i] = True
                break
        else:
            winners.append(i)
            counts.append(1)
            keep[i] = True
    return np.array(keep)


@pytest.mark.parametrize("capacity", [1, 2, 3])
def test_clearing_equals_plain_python(capacity):
    rng = np.random.default_rng(8)
    for _ in range(30):
        P = int(rng.integers(5, 80))
        Z = rng.uniform(-1, 1, size=(P, 2))
        fit = np.round(rng.normal(size=P), 1)  # ties exercise the stable order
        fit[rng.random(P) < 0.2] = -np.inf
        radius = float(rng.uniform(0.05, 0.6))
        got = clearing(Z, fit, radius, capacity)
        assert np.array_equal(got, python_clearing(Z, fit, radius, capacity))
        keep = np.zeros(P, dtype=np.bool_)
        nw = clearing_kernel(Z, fit, np.argsort(-fit, kind="stable"), radius, capacity, keep)
        assert nw == python_clearing(Z, fit, radius, 1).sum()
