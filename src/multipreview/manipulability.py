"""Avoidance manipulability: avoidance matrices, ellipsoids and their volumes.

Paper Sec. 2.2-3 (Eqs. 20-26), formulation Sec. 2. With the hand's null-space
projector ``P = I_n - J_n^+ J_n``, the first avoidance matrix of link i is
``M_i = J_i P`` (Eq. 24). Its singular values are the semi-axes of the avoidance
manipulability ellipsoid (Eq. 26), and ``AMSI = sum_{i<n} V_i``.

Rank and kind (formulation Sec. 2): ``r_i = rank(M_i)`` with the tolerance
``1e-9 max(1, sigma_max)``; rank m -> complete, 0 < rank < m -> partial, 0 -> none.

**Volume: a departure from the formulation.** The formulation takes ``V_i`` as the
product of the *non-zero* singular values. That product jumps up wherever an
axis collapses: when ``M_i`` loses rank, the smallest factor (say 0.1) leaves the
product. On the PA10 with S1, S2 redundant, the S1 and S3 axes align at S2 = 0 and
S there is three times its value half a degree away: a spike on a line no
controller can hold. multipreview takes instead the product of the top ``g_i``
singular values, ``g_i`` the link's *generic* rank (its rank at random
configurations, :func:`generic_ranks`). It equals the formulation's volume wherever
the rank is generic, and falls continuously to 0 at a rank drop, as Yoshikawa's
manipulability does.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from multipreview.kinematics import Configuration, TaskSpace, null_space, pinv, rank_tolerance
from multipreview.robot import Robot

#: Codes of the ellipsoid kinds, and their names.
NONE, PARTIAL, COMPLETE = 0, 1, 2
KIND_NAMES = ("none", "partial", "complete")


def ellipsoid_kind(rank: NDArray[np.int_] | int, m: int) -> NDArray[np.int_]:
    """Kind code of each avoidance ellipsoid from its rank and the task dimension m."""
    r = np.asarray(rank)
    return np.where(r == 0, NONE, np.where(r >= m, COMPLETE, PARTIAL))


def avoidance_matrices(J_sel: NDArray[np.float64]) -> NDArray[np.float64]:
    """``M_i = J_i (I - J_n^+ J_n)`` for the intermediate links (Eq. 24).

    Args:
        J_sel: ``(n, m, nq)`` task-selected link Jacobians, the hand last.

    Returns:
        ``(n - 1, m, nq)``.
    """
    Jn = J_sel[-1]
    P = np.eye(Jn.shape[1]) - pinv(Jn) @ Jn
    return np.asarray(J_sel[:-1] @ P)


def ranks_from_singular_values(sigma: NDArray[np.float64]) -> NDArray[np.int_]:
    """Numerical rank along the last axis, by :func:`~multipreview.kinematics.rank_tolerance`."""
    tol = rank_tolerance(np.max(sigma, axis=-1, initial=0.0))
    return np.asarray(np.sum(sigma > np.asarray(tol)[..., None], axis=-1))


def volumes_from_singular_values(
    sigma: NDArray[np.float64], generic: NDArray[np.int_]
) -> tuple[NDArray[np.float64], NDArray[np.int_]]:
    """Volumes (product of the top ``generic`` values; 0 if that is 0) and ranks.

    Args:
        sigma: ``(..., L, s)`` singular values, sorted in decreasing order.
        generic: ``(L,)`` generic ranks g_i.
    """
    s = np.asarray(sigma)
    g = np.asarray(generic)
    take = np.arange(s.shape[-1]) < g[:, None]
    vol = np.where(g > 0, np.prod(np.where(take, s, 1.0), axis=-1), 0.0)
    return np.asarray(vol), ranks_from_singular_values(s)


def generic_ranks(
    robot: Robot, task: TaskSpace, samples: int = 16, seed: int = 0
) -> NDArray[np.int_]:
    """Generic rank g_i of each intermediate link's avoidance matrix: ``(n - 1,)``.

    The largest rank of ``J_i N`` over ``samples`` random configurations within the
    limits (seeded: the same robot and task always give the same ranks).
    """
    rng = np.random.default_rng(seed)
    best = np.zeros(robot.nq - 1, dtype=np.int64)
    for q in robot.random_configurations(samples, rng):
        J = task.select(Configuration(robot, q).link_jacobians())
        sigma = np.linalg.svd(J[:-1] @ null_space(J[-1]).basis, compute_uv=False)
        best = np.maximum(best, ranks_from_singular_values(np.asarray(sigma, dtype=float)))
    return best


def link_volumes(
    J_sel: NDArray[np.float64], generic: NDArray[np.int_]
) -> tuple[NDArray[np.float64], NDArray[np.int_]]:
    """Volumes ``V_i`` and ranks of the intermediate links, by SVD of ``M_i`` (Eq. 24-26).

    Args:
        J_sel: ``(n, m, nq)`` task-selected link Jacobians, the hand last.
        generic: ``(n - 1,)`` generic ranks (:func:`generic_ranks`).

    Returns:
        ``(n - 1,)`` volumes and ``(n - 1,)`` ranks.
    """
    sigma = np.linalg.svd(avoidance_matrices(J_sel), compute_uv=False)
    return volumes_from_singular_values(np.asarray(sigma, dtype=float), generic)


def link_volumes_null_basis(
    J_sel: NDArray[np.float64], generic: NDArray[np.int_]
) -> tuple[NDArray[np.float64], NDArray[np.int_]]:
    """The same volumes from ``J_i N``, N an orthonormal basis of ker(J_n) (formulation Sec. 2)."""
    N = null_space(J_sel[-1]).basis
    sigma = np.linalg.svd(J_sel[:-1] @ N, compute_uv=False)
    return volumes_from_singular_values(np.asarray(sigma, dtype=float), generic)


class Ellipsoid(NamedTuple):
    """An ellipsoid in task space, for drawing.

    Attributes:
        center: ``(3,)`` world position of the link tip [m].
        axes: ``(m, m)`` unit axis directions in task coordinates (columns).
        radii: ``(m,)`` semi-axes (0 for the degenerate directions).
        rank: number of non-zero semi-axes.
        kind: ``"complete"``, ``"partial"`` or ``"none"``.
        task: the task coordinates of the rows of ``axes``.
    """

    center: NDArray[np.float64]
    axes: NDArray[np.float64]
    radii: NDArray[np.float64]
    rank: int
    kind: str
    task: tuple[str, ...]

    def position_axes(self) -> NDArray[np.float64]:
        """``(3, m)`` semi-axis vectors in world x, y, z [m/s] (rotation rows dropped)."""
        full = np.zeros((6, self.axes.shape[1]))
        rows = [("x", "y", "z", "wx", "wy", "wz").index(a) for a in self.task]
        full[rows] = self.axes * self.radii
        return full[:3]


def _ellipsoid(center: NDArray[np.float64], A: NDArray[np.float64], task: TaskSpace) -> Ellipsoid:
    U, s, _ = np.linalg.svd(A, full_matrices=True)
    radii = np.zeros(task.m)
    radii[: s.size] = s
    rank = ranks_from_singular_values(s)
    kind = KIND_NAMES[int(ellipsoid_kind(int(rank), task.m))]
    radii[s.size :] = 0.0
    radii[radii <= rank_tolerance(s.max(initial=0.0))] = 0.0
    return Ellipsoid(center.copy(), U, radii, int(rank), kind, task.axes)


def manipulability_ellipsoids(conf: Configuration, task: TaskSpace) -> list[Ellipsoid]:
    """Manipulability ellipsoid of every link tip, from ``J_i`` (Eq. 20)."""
    J = task.select(conf.link_jacobians())
    tips = conf.tip_positions()
    return [_ellipsoid(tips[i], J[i], task) for i in range(J.shape[0])]


def avoidance_ellipsoids(conf: Configuration, task: TaskSpace) -> list[Ellipsoid]:
    """First avoidance manipulability ellipsoid of each intermediate link, from ``M_i`` (Eq. 26)."""
    J = task.select(conf.link_jacobians())
    M = avoidance_matrices(J)
    tips = conf.tip_positions()
    return [_ellipsoid(tips[i], M[i], task) for i in range(M.shape[0])]
