from __future__ import annotations

import numpy as np
import pytest

from helpers import EXACT_TOL, assert_close
from multipreview.kinematics import Configuration, TaskSpace
from multipreview.manipulability import (
    avoidance_ellipsoids,
    avoidance_matrices,
    ellipsoid_kind,
    generic_ranks,
    link_volumes,
    link_volumes_null_basis,
    manipulability_ellipsoids,
    volumes_from_singular_values,
)


def _task(robot):
    return TaskSpace("x y") if robot.name == "planar4" else TaskSpace("x y z wy wz")


def _direct_volumes(J, generic):
    """Eq. 24 written out: M_i = J_i (I - J_n^+ J_n); V_i = product of its top g_i sigmas."""
    Jn = J[-1]
    P = np.eye(Jn.shape[1]) - np.linalg.pinv(Jn) @ Jn
    out = []
    for Ji, g in zip(J[:-1], generic, strict=True):
        s = np.sort(np.linalg.svd(Ji @ P, compute_uv=False))[::-1]
        out.append(np.prod(s[:g]) if g else 0.0)
    return np.array(out)


def test_volumes_equal_direct_svd_of_avoidance_matrix(any_robot):
    task = _task(any_robot)
    generic = generic_ranks(any_robot, task)
    rng = np.random.default_rng(10)
    for q in any_robot.random_configurations(20, rng):
        J = task.select(Configuration(any_robot, q).link_jacobians())
        expected = _direct_volumes(J, generic)
        vols, ranks = link_volumes(J, generic)
        assert_close(vols, expected, EXACT_TOL, f"{any_robot.name} V_i")
        # where the rank is generic this is the formulation's product of non-zero sigmas
        M = avoidance_matrices(J)
        for i in np.flatnonzero(ranks == generic):
            s = np.linalg.svd(M[i], compute_uv=False)
            assert abs(np.prod(s[s > 1e-9 * max(1, s.max())]) - vols[i]) <= 1e-12 * max(1, vols[i])
        vols_n, ranks_n = link_volumes_null_basis(J, generic)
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
            _, ranks = link_volumes(J, generic_ranks(robot, task))
            assert ranks[0] == 1  # link 1 has one column: a line, never more
            assert np.all(ranks <= min(k, task.m))
    # k = 2 < m = 5: the PA10's ellipsoids are partial at best (paper Sec. 3)
    assert ellipsoid_kind(np.array([0, 1, 2, 5]), 5).tolist() == [0, 1, 1, 2]


def test_volume_is_continuous_at_a_rank_drop():
    """A collapsing axis takes the volume to 0 (not up to the product of the others)."""
    sigma = np.array([[3.0, 2.0], [3.0, 1e-20], [3.0, 0.0], [0.0, 0.0]])
    vol, rank = volumes_from_singular_values(sigma[:, None, :], np.array([2]))
    assert vol.ravel() == pytest.approx([6.0, 3e-20, 0.0, 0.0], rel=1e-12, abs=0)
    assert rank.ravel().tolist() == [2, 1, 1, 0]
    vol1, _ = volumes_from_singular_values(np.array([[3.0, 0.0]]), np.array([1]))
    assert vol1.tolist() == [3.0]  # generic rank 1: one axis


def _nonzero_product_amsi(J):
    """AMSI by the formulation's letter: sum over links of the product of non-zero sigmas."""
    total = 0.0
    for M in avoidance_matrices(J):
        s = np.linalg.svd(M, compute_uv=False)
        total += np.prod(s[s > 1e-9 * max(1.0, s.max())])
    return total


def test_pa10_no_spike_where_s1_and_s3_align(pa10):
    """At S2 = 0 the S1 and S3 axes align; the volumes there match their neighbourhood."""
    task = _task(pa10)
    generic = generic_ranks(pa10, task)
    q = np.radians([-41.0, 0.0, 20.0, 80.0, 10.0, 70.0, 0.0])
    J0 = task.select(Configuration(pa10, q).link_jacobians())
    q[1] = np.radians(0.5)
    J1 = task.select(Configuration(pa10, q).link_jacobians())
    v0, _ = link_volumes(J0, generic)
    v1, _ = link_volumes(J1, generic)
    assert v0.sum() <= v1.sum() + 1e-9  # continuous: no jump up on the singular line
    assert v0.sum() == pytest.approx(v1.sum(), rel=0.01)
    # the formulation's product of the non-zero sigmas jumps 2.6x there (README)
    formulation = [_nonzero_product_amsi(J) for J in (J0, J1)]
    assert formulation[0] / formulation[1] == pytest.approx(2.63, abs=0.01)


def test_generic_ranks(pa10, planar4):
    assert generic_ranks(pa10, _task(pa10)).tolist() == [1, 2, 2, 2, 2, 2]
    # link 3's tip can only circle the fixed hand at radius l4: generic rank 1
    assert generic_ranks(planar4, _task(planar4)).tolist() == [1, 2, 1]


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
    vols, ranks = link_volumes(J, generic_ranks(pa10, task))
    tips = conf.tip_positions()
    for i, e in enumerate(avoidance_ellipsoids(conf, task)):
        assert_close(e.center, tips[i], 0.0, "centre at the link tip")
        assert_close(e.axes.T @ e.axes, np.eye(task.m), 1e-12, "orthonormal axes")
        assert e.rank == ranks[i]
        g = generic_ranks(pa10, task)[i]
        assert abs(np.prod(np.sort(e.radii)[::-1][:g]) - vols[i]) < 1e-12
        assert e.kind == "partial"
        assert e.position_axes().shape == (3, task.m)
    man = manipulability_ellipsoids(conf, task)
    assert len(man) == 7
    s = np.linalg.svd(J[-1], compute_uv=False)
    assert_close(man[-1].radii, s, 1e-12, "Eq. 20 semi-axes")
    assert man[-1].kind == "complete"
