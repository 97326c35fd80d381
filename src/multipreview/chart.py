"""The redundancy chart: redundant joint values + hand target -> full configuration.

Formulation Sec. 4 and 7. The redundant joints (PA10: S1, S2) are given; the other
``m`` joints are solved by Newton's method on the task rows of the hand error, with
backtracking, within the joint limits. The chart is valid only where the m x m
Jacobian of the task with respect to the solved joints has full rank;
:func:`check_chart` says so before any IK is attempted in earnest.

The hand error of a target ``(p_d, R_d)``: position rows ``p(q) - p_d`` and
rotation rows of ``log3(R(q) R_d^T)`` (world frame), selected by the task. With
task ``"x y z wy wz"`` its zero set is ``R = Rx(theta) R_d``: rotation about the
world x axis is free.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum
from typing import NamedTuple

import numba
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from multipreview._arrays import as_batch, as_vector, kernel_array, readonly
from multipreview.errors import ChartError, IKError, ShapeError
from multipreview.kinematics import Configuration, TaskSpace, pinv, rank_tolerance
from multipreview.robot import Robot

#: Norm of the task residual accepted as solved [m, rad] (issue: <= 1e-9).
IK_TOLERANCE = 1e-10


class IKStatus(IntEnum):
    """Outcome of one chart solve, shared by :class:`RedundancyChart` and :class:`FastChart`.

    ``CONVERGED``: residual within tolerance inside the limits; ``JOINT_LIMIT``: the
    redundant values are outside the limits, or Newton stalled with a solved joint on
    a limit; ``NO_CONVERGENCE``: out of reach, or a singular task Jacobian.
    """

    CONVERGED = 0
    JOINT_LIMIT = 1
    NO_CONVERGENCE = 2

    @property
    def label(self) -> str:
        """Lower-case name (``"converged"``, ``"joint_limit"``, ``"no_convergence"``)."""
        return self.name.lower()

    def __str__(self) -> str:
        return self.label


_EYE3 = np.eye(3)
#: ``np.allclose(R R^T, I, atol=1e-9)``'s test, written out (allclose is slow on 3 x 3)
_ORTHO_TOL = 1e-9 + 1e-5 * _EYE3


@dataclass(frozen=True, init=False)
class HandTarget:
    """A desired hand pose in the world frame; only the task rows are enforced.

    Attributes:
        position: ``(3,)`` [m].
        rotation: ``(3, 3)`` rotation matrix.
    """

    position: NDArray[np.float64]
    rotation: NDArray[np.float64]

    def __init__(self, position: ArrayLike, rotation: ArrayLike | None = None) -> None:
        pos = as_vector(position, 3, "target position")
        rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
        if rot.shape != (3, 3) or not np.all(np.isfinite(rot)):
            raise ShapeError(f"target rotation must be a finite (3, 3) matrix, got {rot.shape}")
        if not (np.abs(rot @ rot.T - _EYE3) <= _ORTHO_TOL).all() or np.linalg.det(rot) < 0:
            raise ShapeError(f"target rotation is not a rotation matrix: {rot.tolist()}")
        object.__setattr__(self, "position", readonly(pos))
        object.__setattr__(self, "rotation", readonly(rot))


class TargetBatch(NamedTuple):
    """One hand target per row, as arrays (no per-row validation: the hot path).

    Attributes:
        positions: ``(N, 3)`` [m].
        rotations: ``(N, 3, 3)`` rotation matrices.
    """

    positions: NDArray[np.float64]
    rotations: NDArray[np.float64]


def task_residual(conf: Configuration, task: TaskSpace, target: HandTarget) -> NDArray[np.float64]:
    """Hand error in the task rows ``(m,)`` [m, rad] (see module docstring)."""
    return pose_residual(conf, task, target.position, target.rotation)


def pose_residual(
    conf: Configuration,
    task: TaskSpace,
    position: NDArray[np.float64],
    rotation: NDArray[np.float64],
) -> NDArray[np.float64]:
    """:func:`task_residual` to a pose given as arrays (``(3,)`` [m], ``(3, 3)``), unchecked."""
    oMh = conf.data.oMf[conf.robot.tip_frame_ids[-1]]
    err = np.concatenate([oMh.translation - position, pin.log3(oMh.rotation @ rotation.T)])
    return err[task.rows]


def task_residual_jacobian(
    conf: Configuration, task: TaskSpace, target: HandTarget
) -> NDArray[np.float64]:
    """Jacobian of :func:`task_residual` with respect to q, ``(m, nq)``.

    Position rows are the hand Jacobian's; rotation rows are
    ``Jlog3(E) E^T J_w`` with ``E = R R_d^T`` (a left perturbation of E).
    """
    oMh = conf.data.oMf[conf.robot.tip_frame_ids[-1]]
    J = conf.frame_jacobian(conf.robot.hand)
    E = oMh.rotation @ target.rotation.T
    rows = np.vstack([J[:3], pin.Jlog3(E) @ E.T @ J[3:]])
    return rows[task.rows]


class IKResult(NamedTuple):
    """Outcome of one chart solve.

    Attributes:
        q: ``(nq,)`` the configuration reached [rad] (meaningful only on success).
        success: residual <= tolerance within the joint limits.
        residual: norm of the task residual [m, rad].
        iterations: Newton iterations used.
        status: the :class:`IKStatus`.
    """

    q: NDArray[np.float64]
    success: bool
    residual: float
    iterations: int
    status: IKStatus


class IKBatch(NamedTuple):
    """Outcome of a batch of chart solves.

    Attributes:
        Q: ``(N, nq)`` configurations [rad].
        success: ``(N,)``.
        residual: ``(N,)`` [m, rad].
        status: ``(N,)`` int8 :class:`IKStatus` values.
    """

    Q: NDArray[np.float64]
    success: NDArray[np.bool_]
    residual: NDArray[np.float64]
    status: NDArray[np.int8]


def _newton(
    robot: Robot,
    task: TaskSpace,
    target: HandTarget,
    q0: NDArray[np.float64],
    free: NDArray[np.intp],
    max_iterations: int,
    tolerance: float,
) -> IKResult:
    """Damped Newton with backtracking on the joints ``free``; the others stay fixed."""
    lower, upper = robot.lower[free], robot.upper[free]
    q = q0.copy()
    q[free] = np.clip(q[free], lower, upper)
    conf = Configuration(robot, q)
    r = task_residual(conf, task, target)
    norm = float(np.linalg.norm(r))
    for it in range(max_iterations):
        if norm <= tolerance:
            return IKResult(q, True, norm, it, IKStatus.CONVERGED)
        Jr = task_residual_jacobian(conf, task, target)[:, free]
        step = -pinv(Jr) @ r
        big = float(np.linalg.norm(step))
        if big > 0.5:  # limit one step to 0.5 rad: stays in the basin near far starts
            step *= 0.5 / big
        alpha = 1.0
        while alpha > 1e-4:
            trial = q.copy()
            trial[free] = np.clip(q[free] + alpha * step, lower, upper)
            trial_conf = Configuration(robot, trial)
            r_trial = task_residual(trial_conf, task, target)
            n_trial = float(np.linalg.norm(r_trial))
            if n_trial < norm:
                q, conf, r, norm = trial, trial_conf, r_trial, n_trial
                break
            alpha *= 0.5
        else:
            break
    if norm <= tolerance:
        return IKResult(q, True, norm, max_iterations, IKStatus.CONVERGED)
    stuck = np.any((q[free] <= lower) | (q[free] >= upper))
    status = IKStatus.JOINT_LIMIT if stuck else IKStatus.NO_CONVERGENCE
    return IKResult(q, False, norm, max_iterations, status)


class RedundancyChart:
    """Solve the non-redundant joints for given redundant-joint values and a hand target.

    Formulation Sec. 4: the redundant joints parametrise the self-motion; the other
    ``n - k = m`` joints follow from the task rows by inverse kinematics.
    """

    def __init__(
        self,
        robot: Robot,
        task: TaskSpace | str,
        redundant: Sequence[str],
        home: ArrayLike | None = None,
        max_iterations: int = 50,
        tolerance: float = IK_TOLERANCE,
        restarts: int = 4,
        seed: int = 0,
    ) -> None:
        """Set up the chart.

        Args:
            robot: the arm.
            task: the task rows (``U_m``).
            redundant: names of the k redundant joints; ``n - k`` must equal m.
            home: ``(nq,)`` warm start used when a solve gets none [rad]; default zero.
            max_iterations: Newton iterations per solve.
            tolerance: residual norm accepted as solved [m, rad].
            restarts: further starts tried when the warm start fails (Newton can stall
                on a joint limit): ``home``, then ones drawn within the limits.
            seed: seed of the restart draws (fixed per chart: results are reproducible).

        Raises:
            FrameError: unknown joint name.
            ChartError: ``m >= n`` (too many task rows), ``n - k != m``, or a joint named twice.
        """
        self.robot = robot
        self.task = task if isinstance(task, TaskSpace) else TaskSpace(task)
        self.redundant = tuple(redundant)
        idx = [robot.joint_index(j) for j in self.redundant]
        if len(set(idx)) != len(idx):
            raise ChartError(f"redundant joints repeat: {self.redundant}")
        self.redundant_index = np.array(idx, dtype=np.intp)
        if self.task.m >= robot.nq:
            fewer = " ".join(self.task.axes[: robot.nq - 1])
            raise ChartError(
                f"task {str(self.task)!r} has m = {self.task.m} rows but robot {robot.name!r} "
                f"has only n = {robot.nq} joints: no self-motion is left (a chart needs m < n); "
                f"use at most {robot.nq - 1} task rows, e.g. {fewer!r}"
            )
        self.free_index = np.array([i for i in range(robot.nq) if i not in idx], dtype=np.intp)
        if self.free_index.size != self.task.m:
            raise ChartError(
                f"task {str(self.task)!r} has m = {self.task.m} rows but {self.free_index.size} "
                f"joints remain besides the redundant {self.redundant}; "
                f"name {robot.nq - self.task.m} redundant joints of {robot.joint_names}"
            )
        self.home = robot.neutral() if home is None else robot.check_q(home)
        if not max_iterations >= 1 or not tolerance > 0:
            raise IKError(
                f"max_iterations >= 1 and tolerance > 0 needed, got {max_iterations}, {tolerance}"
            )
        self.max_iterations = int(max_iterations)
        self.tolerance = float(tolerance)
        rng = np.random.default_rng(seed)
        self._restarts = robot.random_configurations(max(0, int(restarts) - 1), rng)

    @property
    def k(self) -> int:
        """Number of redundant joints."""
        return int(self.redundant_index.size)

    def solve(self, z: ArrayLike, target: HandTarget, q0: ArrayLike | None = None) -> IKResult:
        """Configuration with redundant joints ``z`` ``(k,)`` [rad] and the hand on ``target``.

        Args:
            z: redundant joint values, in the order of ``redundant``.
            target: the hand target.
            q0: warm start ``(nq,)``; its redundant entries are replaced by z.
        """
        zz = as_vector(z, self.k, "redundant joint values")
        q = (self.home if q0 is None else self.robot.check_q(q0)).copy()
        q[self.redundant_index] = zz
        lo, hi = self.robot.lower[self.redundant_index], self.robot.upper[self.redundant_index]
        if np.any(zz < lo) or np.any(zz > hi):
            return IKResult(q, False, float("inf"), 0, IKStatus.JOINT_LIMIT)
        best: IKResult | None = None
        for start in (q, self.home, *self._restarts):
            start = start.copy()
            start[self.redundant_index] = zz
            res = _newton(
                self.robot,
                self.task,
                target,
                start,
                self.free_index,
                self.max_iterations,
                self.tolerance,
            )
            if res.success:
                return res
            best = res if best is None or res.residual < best.residual else best
        assert best is not None
        return best

    def solve_batch(self, Z: ArrayLike, target: HandTarget, Q0: ArrayLike | None = None) -> IKBatch:
        """:meth:`solve` for many redundant values ``Z: (N, k)``, warm starts ``Q0: (N, nq)``."""
        ZZ = as_batch(Z, self.k, "Z")
        starts = None if Q0 is None else self.robot.check_batch(Q0)
        if starts is not None and starts.shape[0] != ZZ.shape[0]:
            raise ShapeError(f"Q0 has {starts.shape[0]} rows for {ZZ.shape[0]} rows of Z")
        results = [
            self.solve(z, target, None if starts is None else starts[i]) for i, z in enumerate(ZZ)
        ]
        return IKBatch(
            np.stack([r.q for r in results]),
            np.array([r.success for r in results]),
            np.array([r.residual for r in results]),
            np.array([r.status for r in results], dtype=np.int8),
        )


def solve_task(
    robot: Robot,
    task: TaskSpace | str,
    target: HandTarget,
    q0: ArrayLike,
    max_iterations: int = 100,
) -> IKResult:
    """Inverse kinematics with every joint free (minimum-norm Newton steps)."""
    return _newton(
        robot,
        task if isinstance(task, TaskSpace) else TaskSpace(task),
        target,
        robot.check_q(q0),
        np.arange(robot.nq),
        max_iterations,
        IK_TOLERANCE,
    )


class ChartReport(NamedTuple):
    """What :func:`check_chart` found.

    Attributes:
        solutions: ``(K, nq)`` configurations on the target found from random starts.
        singular_values: ``(K, m)`` singular values of the m x m Jacobian of the task
            with respect to the non-redundant joints at each solution.
        condition: ``(K,)`` their condition numbers (inf where singular).
    """

    solutions: NDArray[np.float64]
    singular_values: NDArray[np.float64]
    condition: NDArray[np.float64]


def check_chart(
    robot: Robot,
    task: TaskSpace | str,
    redundant: Sequence[str],
    target: HandTarget,
    samples: int = 12,
    seed: int = 0,
) -> ChartReport:
    """Check that the redundant joints parametrise the self-motion at a hand target.

    Finds configurations on the target from ``samples`` random starts (all joints
    free), then tests the rank of the task Jacobian with respect to the joints the
    chart would solve. If it is rank-deficient at every solution, the chart can
    never converge there (formulation Sec. 7: the PA10 with its tool along x).

    Raises:
        ChartError: rank-deficient at every solution, or wrong number of joints.
        IKError: no start reached the target (out of reach).
    """
    chart = RedundancyChart(robot, task, redundant)
    rng = np.random.default_rng(seed)
    starts = robot.random_configurations(samples, rng)
    found = [solve_task(robot, chart.task, target, q0) for q0 in starts]
    sols = np.array([r.q for r in found if r.success])
    if sols.size == 0:
        raise IKError(
            f"hand target {target.position.tolist()} is not reachable for task "
            f"{str(chart.task)!r}: none of {samples} starts converged"
        )
    svals = np.array(
        [
            np.linalg.svd(
                task_residual_jacobian(Configuration(robot, q), chart.task, target)[
                    :, chart.free_index
                ],
                compute_uv=False,
            )
            for q in sols
        ]
    )
    tol = rank_tolerance(svals[:, :1]) * 1e3  # 1e-6 relative: numerically singular
    ranks = np.sum(svals > tol, axis=1)
    with np.errstate(divide="ignore"):
        cond = np.where(ranks == chart.task.m, svals[:, 0] / svals[:, -1], np.inf)
    if np.all(ranks < chart.task.m):
        free = [robot.joint_names[i] for i in chart.free_index]
        raise ChartError(
            f"joints {chart.redundant} do not parametrise the self-motion of task "
            f"{str(chart.task)!r} at target {target.position.tolist()}: the "
            f"{chart.task.m}x{chart.task.m} Jacobian of the task with respect to {free} has "
            f"rank {int(ranks.max())} < {chart.task.m} at all {len(sols)} solutions found; "
            "choose other redundant joints or another task (or hand orientation)"
        )
    return ChartReport(sols, svals, cond)


def max_threads() -> int:
    """The number of numba threads (the most a parallel batch can use)."""
    return int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]


class FastChart:
    """The same chart compiled: one Newton solve per row, batched (GA and maps).

    It runs exactly :class:`RedundancyChart`'s algorithm (Newton steps on the task
    residual, 0.5 rad step cap, backtracking, clipping to the limits) from the
    warm starts given, without the restarts: a row that does not converge from its
    warm start is reported as such.
    """

    def __init__(
        self, chart: RedundancyChart, threads: int = 1, max_iterations: int | None = None
    ) -> None:
        """Compile-ready arrays for ``chart``.

        Args:
            chart: the chart to run.
            threads: numba threads for a batch.
            max_iterations: Newton iterations per solve (default: the chart's).
        """
        from multipreview.kernels.chart import ChartProblem
        from multipreview.kernels.model import model_arrays

        self.chart = chart
        self.robot = chart.robot
        self.threads = int(threads)
        self.max_iterations = int(max_iterations or chart.max_iterations)
        if self.max_iterations < 1:
            raise IKError(f"max_iterations must be >= 1, got {max_iterations}")
        #: the kernel's fixed inputs (a flat NamedTuple: it enters parallel loops)
        self.problem = ChartProblem(
            *model_arrays(chart.robot),
            red=chart.redundant_index.astype(np.int64),
            free=chart.free_index.astype(np.int64),
            lower=kernel_array(chart.robot.lower),
            upper=kernel_array(chart.robot.upper),
            rows=chart.task.rows.astype(np.int64),
            tol=float(chart.tolerance),
            max_iter=self.max_iterations,
        )

    def solve_raw(
        self,
        Z: NDArray[np.float64],
        target: HandTarget | TargetBatch | Sequence[HandTarget],
        Q0: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.int8], NDArray[np.float64], NDArray[np.int64]]:
        """Hot path: ``Z (N, k)``, warm starts ``Q0 (N, nq)`` -> Q, status, residual, iterations.

        ``target`` is one hand target for all rows, or one per row (a
        :class:`TargetBatch` or a sequence). The arrays must be C-contiguous float64
        of the right shapes (not checked). Status codes are :class:`IKStatus` values;
        ``iterations (N,)`` counts each row's Newton steps.
        """
        from multipreview.kernels import chart as kc

        Q = np.array(Q0, dtype=float, order="C")
        N = Q.shape[0]
        P, R = self.row_targets(target, N)
        status = np.empty(N, dtype=np.int8)
        residual = np.empty(N)
        iterations = np.empty(N, dtype=np.int64)
        args = (Q, kernel_array(Z), self.problem, P, R)
        if self.threads > 1 and N > 1:
            previous = numba.get_num_threads()
            numba.set_num_threads(min(self.threads, max_threads()))
            try:
                kc.chart_batch_parallel(
                    *args, status, residual, iterations, min(N, 4 * self.threads)
                )
            finally:
                numba.set_num_threads(previous)
        else:
            kc.chart_batch_serial(*args, status, residual, iterations)
        return Q, status, residual, iterations

    @staticmethod
    def row_targets(
        target: HandTarget | TargetBatch | Sequence[HandTarget], N: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Each row's hand target as C-contiguous ``(N, 3)`` positions, ``(N, 3, 3)`` rotations."""
        if isinstance(target, HandTarget):  # filled row by row: no broadcast view to copy
            P, R = np.empty((N, 3)), np.empty((N, 3, 3))
            P[:], R[:] = target.position, target.rotation
        elif isinstance(target, TargetBatch):
            P = kernel_array(target.positions)
            R = kernel_array(target.rotations)
        else:
            P = kernel_array([t.position for t in target])
            R = kernel_array([t.rotation for t in target])
        return P, R

    def solve_batch(self, Z: ArrayLike, target: HandTarget, Q0: ArrayLike | None = None) -> IKBatch:
        """As :meth:`RedundancyChart.solve_batch` (without restarts), checked and labelled."""
        ZZ = as_batch(Z, self.chart.k, "Z")
        if Q0 is None:
            starts = np.repeat(self.chart.home[None, :], ZZ.shape[0], axis=0)
        else:
            starts = self.robot.check_batch(Q0)
            if starts.shape[0] != ZZ.shape[0]:
                raise ShapeError(f"Q0 has {starts.shape[0]} rows for {ZZ.shape[0]} rows of Z")
        Q, status, residual, _ = self.solve_raw(ZZ, target, starts)
        return IKBatch(Q, status == IKStatus.CONVERGED, residual, status)
