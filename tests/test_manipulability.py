from __future__ import annotations

import numpy as np

from helpers import EXACT_TOL, assert_close
from multipreview.kinematics import Configuration, TaskSpace
from multipreview.manipulability import (
    avoidance_ellipsoids,
    avoidance_matrices,
    ellipsoid_kind,
    link_volumes,
    link_volumes_null_basis,
    manipulability_ellipsoids,
    volumes_from_singular_values,
)


def _task(robot):
    return TaskSpace("x y") if robot.name == "planar4" else TaskSpace("x y z wy wz")


def _direct_volumes(J):
    """Eq. 24 written out: M_i = J_i (I - J_n^+ J_n), V_i = product of its non-zero sigmas."""
    Jn = J[-1]
    P = np.eye(Jn.shape[1]) - np.linalg.pinv(Jn) @ Jn
    out = []
    for Ji in J[:-1]:
        s = np.linalg.svd(Ji @ P, compute_uv=False)
        nz = s[s > 1e-9 * max(1.0, s.max())]
        out.append(np.prod(nz) if nz.size else 0.0)
    return np.array(out)


def test_volumes_equal_direct_svd_of_avoidance_matrix(any_robot):
    task = _task(any_robot)
    rng = np.random.default_rng(10)
    for q in any_robot.random_configurations(20, rng):
        J = task.select(Configuration(any_robot, q).link_jacobians())
        expected = _direct_volumes(J)
        vols, ranks = link_volumes(J)
        assert_close(vols, expected, EXACT_TOL, f"{any_robot.name} V_i")
        vols_n, ranks_n = link_volumes_null_basis(J)
        assert_close(vols_n, expected, EXACT_TOL, "null-basis form")
        assert ranks.tolist() == ranks_n.tolist()
        # with full rank k, V_i is also sqrt(det(N^T J_i^T J_i N)) (Gram determinant)
        from multipreview.kinematics import null_space

        N = null_space(J[-1]).basis
        for i in np.flatnonzero(ranks == N.shape[1]):
            B = J[i] @ N
            assert abs(np.sqrt(np.linalg.det(B.T @ B)) - vols[i]) <= 1e-9 * max(1, vols[i])


def test_ranks_and_kinds(pa10, planar4):
    rng = np.random.default_rng(11)
    for robot in (pa10, planar4):
        task = _task(robot)
        k = robot.nq - task.m
        for q in robot.random_configurations(10, rng):
            J = task.select(Configuration(robot, q).link_jacobians())
            _, ranks = link_volumes(J)
            assert ranks[0] == 1  # link 1 has one column: a line, never more
            assert np.all(ranks <= min(k, task.m))
    # k = 2 < m = 5: the PA10's ellipsoids are partial at best (paper Sec. 3)
    assert ellipsoid_kind(np.array([0, 1, 2, 5]), 5).tolist() == [0, 1, 1, 2]


def test_volume_of_no_axes_is_zero():
    vol, rank = volumes_from_singular_values(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 3.0]]))
    assert vol.tolist() == [0.0, 2.0, 6.0] and rank.tolist() == [0, 1, 2]


def test_hand_avoidance_matrix_is_zero(pa10):
    """M_n = J_n P = 0: the hand does not move in the null space, so AMSI skips it."""
    task = _task(pa10)
    J = task.select(Configuration(pa10, np.linspace(-1, 1, 7)).link_jacobians())
    Jn = J[-1]
    P = np.eye(7) - np.linalg.pinv(Jn) @ Jn
    assert np.max(np.abs(Jn @ P)) < 1e-12
    assert avoidance_matrices(J).shape == (6, 5, 7)


def test_ellipsoids(pa10):
    task = _task(pa10)
    conf = Configuration(pa10, np.linspace(-1, 1, 7))
    J = task.select(conf.link_jacobians())
    vols, ranks = link_volumes(J)
    tips = conf.tip_positions()
    for i, e in enumerate(avoidance_ellipsoids(conf, task)):
        assert_close(e.center, tips[i], 0.0, "centre at the link tip")
        assert_close(e.axes.T @ e.axes, np.eye(task.m), 1e-12, "orthonormal axes")
        assert e.rank == ranks[i]
        assert abs(np.prod(e.radii[: e.rank]) - vols[i]) < 1e-12
        assert e.kind == "partial"
        assert e.position_axes().shape == (3, task.m)
    man = manipulability_ellipsoids(conf, task)
    assert len(man) == 7
    s = np.linalg.svd(J[-1], compute_uv=False)
    assert_close(man[-1].radii, s, 1e-12, "Eq. 20 semi-axes")
    assert man[-1].kind == "complete"
