"""Per-link kinematics: Jacobians of every link tip, the task selection, null spaces.

Paper Sec. 2.1 (Eqs. 1-19); formulation Sec. 1. ``J_i`` is the 6 x n Jacobian of
the tip of link i (linear rows first, then angular), in the world frame
(Pinocchio's ``LOCAL_WORLD_ALIGNED``); its columns j > i are zero (Eq. 5). A
:class:`TaskSpace` selects the task rows (``U_m``, Eq. 16-17).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from multipreview.errors import ShapeError, TaskError, choices
from multipreview.robot import Robot

#: The six task-space coordinates, in the row order of a Jacobian.
AXES: tuple[str, ...] = ("x", "y", "z", "wx", "wy", "wz")

#: Relative tolerance of every numerical rank: ``sigma > RANK_RTOL * max(1, sigma_max)``.
RANK_RTOL = 1e-9


def rank_tolerance(sigma_max: float | NDArray[np.float64]) -> float | NDArray[np.float64]:
    """Absolute tolerance below which a singular value counts as zero (formulation Sec. 2)."""
    return RANK_RTOL * np.maximum(1.0, sigma_max)


def _float_array(J: ArrayLike, name: str) -> NDArray[np.float64]:
    """``J`` as a float array, or ShapeError naming it (strings, ragged lists...)."""
    try:
        return np.asarray(J, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name} must be an array of numbers, got {J!r:.80}: {exc}") from exc


def _finite_matrix(J: ArrayLike, name: str = "J") -> NDArray[np.float64]:
    """``J`` as a finite float array of at least 2 dimensions, or ShapeError."""
    A = _float_array(J, name)
    if A.ndim < 2:
        raise ShapeError(f"{name} must be a matrix (m, n) or a batch (..., m, n), got {A.shape}")
    if not np.all(np.isfinite(A)):
        bad = np.argwhere(~np.isfinite(A))[:3].tolist()
        raise ShapeError(f"{name} {A.shape} holds NaN or inf, at indices {bad}")
    return A


@dataclass(frozen=True, init=False)
class TaskSpace:
    """The hand's task space: a selection ``U_m`` of rows of (x, y, z, wx, wy, wz).

    Eq. 16-17. ``TaskSpace("x y z wy wz")`` is the PA10 task of the paper (m = 5);
    ``TaskSpace("x y")`` the planar arm's (m = 2).

    Attributes:
        axes: the selected coordinates, in row order.
    """

    axes: tuple[str, ...]

    def __init__(self, spec: str | Sequence[str] | TaskSpace) -> None:
        """Parse ``spec``: axis names separated by spaces or commas, or a sequence of them.

        Raises:
            TaskError: not a string or a sequence of strings, empty, unknown or
                repeated axes (the message lists the valid ones).
        """
        if isinstance(spec, TaskSpace):
            names: tuple[str, ...] = spec.axes
        elif isinstance(spec, str):
            names = tuple(spec.replace(",", " ").split())
        elif isinstance(spec, Sequence) and all(isinstance(a, str) for a in spec):
            names = tuple(spec)
        else:
            raise TaskError(
                f"task space must be a string such as 'x y z wy wz' or a sequence of axis "
                f"names, got {type(spec).__name__} {spec!r}; axes are: {choices(AXES)}"
            )
        if not names:
            raise TaskError(f"empty task space; choose among {choices(AXES)}")
        unknown = [a for a in names if a not in AXES]
        if unknown:
            raise TaskError(f"unknown task axis {choices(unknown)}; axes are: {choices(AXES)}")
        if len(set(names)) != len(names):
            raise TaskError(f"task axes repeat: {names}")
        object.__setattr__(self, "axes", tuple(sorted(names, key=AXES.index)))

    @property
    def m(self) -> int:
        """Task dimension m."""
        return len(self.axes)

    @property
    def rows(self) -> NDArray[np.intp]:
        """Indices of the selected rows in a 6-row Jacobian: ``(m,)``."""
        return np.array([AXES.index(a) for a in self.axes], dtype=np.intp)

    @property
    def position_rows(self) -> NDArray[np.intp]:
        """Selected rows among x, y, z."""
        return self.rows[self.rows < 3]

    @property
    def rotation_rows(self) -> NDArray[np.intp]:
        """Selected rows among wx, wy, wz, numbered 0..2."""
        return self.rows[self.rows >= 3] - 3

    @property
    def matrix(self) -> NDArray[np.float64]:
        """The selection matrix ``U_m``: ``(m, 6)`` (Eq. 17)."""
        return np.eye(6)[self.rows]

    def select(self, J: NDArray[np.float64]) -> NDArray[np.float64]:
        """Apply ``U_m`` to 6-row Jacobians: ``(..., 6, nq) -> (..., m, nq)`` (Eq. 16).

        Raises:
            ShapeError: not an array of shape ``(..., 6, nq)``.
        """
        J = _float_array(J, "J")
        if J.ndim < 2 or J.shape[-2] != 6:
            raise ShapeError(f"expected Jacobians of shape (..., 6, nq), got {J.shape}")
        return J[..., self.rows, :]

    def __str__(self) -> str:
        return " ".join(self.axes)


class Configuration:
    """The kinematic state of a robot at one configuration q (q is read-only).

    Forward kinematics and every joint Jacobian are computed once, on construction.
    It is the object passed first through the control loop.
    """

    def __init__(self, robot: Robot, q: ArrayLike) -> None:
        """Compute the kinematics of ``robot`` at ``q`` ``(nq,)`` [rad].

        Raises:
            ShapeError: q has the wrong shape, NaN or inf.
        """
        self.robot = robot
        qq = robot.check_q(q).copy()
        qq.flags.writeable = False
        self._q = qq
        self.data = robot.model.createData()
        pin.computeJointJacobians(robot.model, self.data, qq)
        pin.updateFramePlacements(robot.model, self.data)

    @property
    def q(self) -> NDArray[np.float64]:
        """The configuration ``(nq,)`` [rad], read-only."""
        return self._q

    def frame_jacobian(self, frame: str) -> NDArray[np.float64]:
        """World-aligned 6 x nq Jacobian of a frame's origin (linear rows first)."""
        fid = self.robot.frame_id(frame)
        return np.asarray(
            pin.getFrameJacobian(
                self.robot.model, self.data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            )
        )

    def link_jacobians(self) -> NDArray[np.float64]:
        """Jacobians ``J_i`` of every link tip, ``(n, 6, nq)`` (Eqs. 5, 12, 15)."""
        model, data = self.robot.model, self.data
        frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        return np.stack(
            [pin.getFrameJacobian(model, data, f, frame) for f in self.robot.tip_frame_ids]
        )

    def tip_positions(self) -> NDArray[np.float64]:
        """World positions of every link tip, ``(n, 3)`` [m] (Eq. 3)."""
        return np.stack([self.data.oMf[f].translation for f in self.robot.tip_frame_ids])

    def hand_placement(self) -> pin.SE3:
        """World placement of the hand frame (a copy)."""
        return pin.SE3(self.data.oMf[self.robot.tip_frame_ids[-1]])


class LinkKinematics(NamedTuple):
    """Kinematics of a batch of configurations.

    Attributes:
        jacobians: ``(N, n, 6, nq)`` world-aligned link-tip Jacobians.
        tips: ``(N, n, 3)`` link-tip positions [m]; the last is the hand.
        hand_rotation: ``(N, 3, 3)`` hand orientation in the world frame.
    """

    jacobians: NDArray[np.float64]
    tips: NDArray[np.float64]
    hand_rotation: NDArray[np.float64]


def tip_positions(robot: Robot, Q: ArrayLike, data: pin.Data | None = None) -> NDArray[np.float64]:
    """World positions of every link tip for a batch ``Q: (N, nq)``: ``(N, n, 3)`` [m] (Eq. 3).

    :meth:`Configuration.tip_positions` of each row (the same numbers: Pinocchio's
    joint placements, then only the tip frames' placements), with no Jacobians.

    Args:
        robot: the arm.
        Q: ``(N, nq)`` configurations [rad].
        data: Pinocchio workspace of ``robot.model`` to reuse (None: a new one, 36 us on
            the PA10); the caller owns it, one per thread.

    Raises:
        ShapeError: Q has the wrong shape, NaN or inf; ``data`` is not a workspace of
            ``robot.model`` (its joint and frame counts differ).
    """
    Q = robot.check_batch(Q)
    ids, model = robot.tip_frame_ids, robot.model
    data = model.createData() if data is None else data
    if len(data.oMi) != model.njoints or len(data.oMf) != model.nframes:
        raise ShapeError(
            f"tip_positions: data has {len(data.oMi)} joints and {len(data.oMf)} frames, "
            f"robot {robot.name!r} has {model.njoints} and {model.nframes}: pass "
            "robot.model.createData() or None"
        )
    rows = []
    for q in Q:
        pin.forwardKinematics(model, data, q)
        rows.append([pin.updateFramePlacement(model, data, f).translation for f in ids])
    return np.array(rows, dtype=float).reshape(Q.shape[0], len(ids), 3)


def link_kinematics(robot: Robot, Q: ArrayLike) -> LinkKinematics:
    """Link-tip Jacobians, tip positions and hand orientations for a batch ``Q: (N, nq)``.

    Raises:
        ShapeError: Q has the wrong shape, NaN or inf.
    """
    Q = robot.check_batch(Q)
    N, n = Q.shape[0], robot.nq
    jac = np.empty((N, n, 6, n))
    tips = np.empty((N, n, 3))
    rot = np.empty((N, 3, 3))
    for k, q in enumerate(Q):
        conf = Configuration(robot, q)
        jac[k] = conf.link_jacobians()
        tips[k] = conf.tip_positions()
        rot[k] = conf.data.oMf[robot.tip_frame_ids[-1]].rotation
    return LinkKinematics(jac, tips, rot)


class NullSpace(NamedTuple):
    """Null space of a hand Jacobian ``J_n`` (m x n).

    Attributes:
        basis: ``(n, n - r)`` orthonormal basis N of ker(J_n).
        projector: ``(n, n)`` the projector ``I_n - J_n^+ J_n = N N^T`` (Eq. 21).
        rank: r, the numerical rank of J_n.
    """

    basis: NDArray[np.float64]
    projector: NDArray[np.float64]
    rank: int


def null_space(J: ArrayLike) -> NullSpace:
    """Null space of one Jacobian ``(m, n)``, rank by :func:`rank_tolerance`.

    Raises:
        ShapeError: J is not a finite 2-D array.
    """
    A = _finite_matrix(J)
    if A.ndim != 2:
        raise ShapeError(f"expected a finite (m, n) Jacobian, got shape {A.shape}")
    _, s, vt = np.linalg.svd(A, full_matrices=True)
    rank = int(np.sum(s > rank_tolerance(s.max(initial=0.0))))
    basis = vt[rank:].T.copy()
    return NullSpace(basis, basis @ basis.T, rank)


def pinv(J: ArrayLike) -> NDArray[np.float64]:
    """Moore-Penrose pseudo-inverse ``J^+`` with the rank tolerance of :func:`rank_tolerance`.

    Works on one ``(m, n)`` matrix or a batch ``(..., m, n)``.

    Raises:
        ShapeError: J is not a finite array of at least 2 dimensions.
    """
    A = _finite_matrix(J)
    s_max = np.linalg.norm(A, ord=2, axis=(-2, -1)) if A.size else 0.0
    rcond = RANK_RTOL * np.maximum(1.0, s_max) / np.maximum(s_max, 1e-300)
    return np.asarray(np.linalg.pinv(A, rcond=rcond))


def damped_pinv(J: ArrayLike, damping: float = 1e-3) -> NDArray[np.float64]:
    """Damped least-squares inverse ``J^T (J J^T + lambda^2 I)^-1`` for use near singularities.

    Args:
        J: ``(m, n)`` or a batch ``(..., m, n)``.
        damping: lambda, in the units of J's singular values; must be finite and > 0.

    Raises:
        ShapeError: J is not a finite array of at least 2 dimensions, or a bad damping.
    """
    if (
        isinstance(damping, bool)
        or not isinstance(damping, int | float | np.floating)
        or not (np.isfinite(damping) and damping > 0.0)
    ):
        raise ShapeError(f"damping must be a finite number > 0, got {damping!r}")
    A = _finite_matrix(J)
    m = A.shape[-2]
    gram = A @ np.swapaxes(A, -1, -2) + damping**2 * np.eye(m)
    return np.asarray(np.swapaxes(np.linalg.solve(gram, A), -1, -2))
