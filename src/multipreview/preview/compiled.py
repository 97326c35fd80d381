"""Compiled calls of the controllers: the control law, and the transition check's points.

**The control law** (issue 12, item 3: the split's control step).

:class:`CompiledLaw` computes what :meth:`Controller.velocities
<multipreview.preview.base.Controller.velocities>` computes (Eqs. 27-28 with the
barriers; the module docstring of :mod:`multipreview.preview.base` gives the
equations) in one call of :func:`multipreview.kernels.control.control_law`: the
hand part, the attraction scaled onto the speed limits and its least change under
the speed limits and the barriers. Tests hold the two to each other. It needs
every link-obstacle distance in closed form (the fast evaluator's capsules against
boxes, spheres, capsules, cylinders): the potential's gradient is taken on the
kernel's distances, with no Coal call.

**The transition check** (issue 12, item 1): :class:`CompiledPoints` solves the
points of a move as ``TransitionCheck._solve`` does, in one call of
:func:`multipreview.kernels.transition.move_points`, on the same condition;
:class:`CompiledMoves` makes the whole ``TransitionCheck.check`` of a move (its
rounds of points and their certification) in one call of
:func:`multipreview.kernels.transition.check_move`, where the hand path has a
kernel table (:meth:`multipreview.path.HandPath.table`), or in resumable calls of
about the work counter's ``chunk`` rows when it has one (the sliced previewer).
:func:`move_times` is the check's timing of a move, for both.
"""

from __future__ import annotations

from enum import IntFlag
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from multipreview._arrays import kernel_array
from multipreview.errors import MultipreviewError, ShapeError
from multipreview.evaluator.fast import FastEvaluator
from multipreview.field import ChartField
from multipreview.kernels import control as K
from multipreview.kernels import transition as KT
from multipreview.kernels.path import PathTable
from multipreview.preview.base import Gains, rows_error, task_error


class LawStatus(IntFlag):
    """What :func:`~multipreview.kernels.control.control_law` found wrong (bits)."""

    OK = K.LAW_OK
    TASK = K.LAW_TASK
    SPEED = K.LAW_SPEED
    POTENTIAL = K.LAW_POTENTIAL
    JOINT_LIMIT = K.LAW_LIMIT
    OVERFLOW = K.LAW_OVERFLOW


#: Prefixes of the evaluator problem's fields the law takes: link capsules, hulls, obstacles.
SHAPE_FIELDS = ("cap_", "hull_", "obs_")

#: The row sources of the status bits, named as ``Controller.barriers`` names them.
_SOURCES = {
    LawStatus.SPEED: "speed",
    LawStatus.POTENTIAL: "potential",
    LawStatus.JOINT_LIMIT: "joint limit",
}


def closed_form_evaluator(field: ChartField, what: str, instead: str) -> FastEvaluator:
    """The field's evaluator, if it is the fast one with every pair in closed form.

    Raises:
        MultipreviewError: it is not (the message names ``what`` needs it, the first
            pair left to Coal, and the alternative ``instead``).
    """
    ev = field.evaluator
    if not isinstance(ev, FastEvaluator):
        raise MultipreviewError(
            f"{what} needs the 'fast' evaluator backend, got {type(ev).__name__}; "
            f"choose backend 'fast', or {instead}"
        )
    if ev.coal_pairs:
        a, b = ev.coal_pairs[0]
        raise MultipreviewError(
            f"{what} needs closed-form distances; link shape {ev.shapes[a].name!r} "
            f"against obstacle {ev.scene.shapes[b].name!r} is left to Coal "
            f"({len(ev.coal_pairs)} such pairs): use {instead}"
        )
    return ev


class MovePoints(NamedTuple):
    """The points of a move, solved (:meth:`CompiledPoints.solve`).

    Attributes:
        Q: ``(N, nq)`` configurations [rad] (where a point failed, its last iterate).
        d: ``(N,)`` min link distances [m]; -inf where the chart failed or q is out
            of the limits.
        retries: points solved a second time, from the nearer end of the move.
    """

    Q: NDArray[np.float64]
    d: NDArray[np.float64]
    retries: int


class CompiledPoints:
    """The transition check's points in one kernel call (``TransitionCheck._solve``).

    Attributes:
        limits: ``(lower, upper)`` the joint limits, ``(n,)`` each [rad].
    """

    def __init__(self, field: ChartField) -> None:
        """Args: field: the chart field (fast evaluator, every pair in closed form).

        Raises:
            MultipreviewError: the evaluator is not ``fast``, or leaves pairs to Coal.
        """
        ev = closed_form_evaluator(field, "the compiled transition check", "the Python check")
        self.field, self.evaluator = field, ev
        robot = field.robot
        self.limits = (kernel_array(robot.lower), kernel_array(robot.upper))

    def solve(
        self,
        Q0: NDArray[np.float64],
        f: NDArray[np.float64],
        ends: tuple[NDArray[np.float64], NDArray[np.float64]],
        P: NDArray[np.float64],
        R: NDArray[np.float64],
    ) -> MovePoints:
        """Configurations, min link distances [m] and retries of the points ``f (N,)``.

        Args:
            Q0: ``(N, nq)`` warm starts [rad] (not modified).
            f: ``(N,)`` fractions of the move.
            ends: ``q_a, q_b (nq,)`` the move's ends (the retries' starts).
            P: ``(N, 3)`` hand positions [m].
            R: ``(N, 3, 3)`` hand rotations.
        """
        Q = np.array(Q0, dtype=float, order="C")
        Z = np.ascontiguousarray(Q[:, self.field.redundant_index])
        d = np.empty(Q.shape[0])
        retries = KT.move_points(
            Q, Z, kernel_array(f),
            kernel_array(ends[0]), kernel_array(ends[1]),
            self.field.fast.problem, kernel_array(P),
            kernel_array(R), self.evaluator.problem, *self.limits, d,
        )  # fmt: skip
        self.field.evaluations += Q.shape[0] + retries
        return MovePoints(Q, d, int(retries))


class CompiledMoves:
    """``TransitionCheck.check`` of a move in one kernel call or resumable ones (same answers).

    Attributes:
        problem: the kernel's fixed inputs (:class:`~multipreview.kernels.transition.MoveProblem`).
    """

    def __init__(
        self,
        points: CompiledPoints,
        path: PathTable,
        radii: NDArray[np.float64],
        K_v: float,
        steps: tuple[float, float, float],
    ) -> None:
        """The kernel's inputs: the compiled points', the path's table and the check's.

        Args:
            points: the compiled points (field, evaluator, joint limits).
            path: the hand path's kernel table.
            radii: ``(n,)`` the Lipschitz radii r_j [m].
            K_v: the null-space gain [1/s].
            steps: ``(max_step, min_step [rad], min_fraction)`` of the check.
        """
        self.field = points.field
        self.problem = KT.MoveProblem(
            points.field.fast.problem, points.evaluator.problem, path, *points.limits,
            kernel_array(points.field.robot.velocity_limit),
            kernel_array(radii), float(K_v), *map(float, steps),
        )  # fmt: skip

    def check(
        self, q_a: NDArray[np.float64], t_a: float, q_b: NDArray[np.float64], t_b: float
    ) -> tuple[bool, bool, int, float]:
        """``(safe, reachable, rows, min_distance [m])`` of a move.

        The move is ``q_a`` at ``t_a`` -> ``q_b`` at ``t_b`` (configurations [rad], [s]).
        One kernel call, or, when the field's work counter has a ``chunk`` (the sliced
        previewer's rows left in its period), calls of at most the counter's budget + 1
        rows, the budget read before each and the rows counted as each returns: the
        same points in the same order, so the same answer and rows.
        """
        move = (kernel_array(q_a), float(t_a),
                kernel_array(q_b), float(t_b))  # fmt: skip
        if self.field.work.chunk is not None:
            return self._chunked(move)
        safe, reachable, rows, d = KT.check_move(*move, self.problem)
        self.field.evaluations += rows
        return bool(safe), bool(reachable), int(rows), float(d)

    def _chunked(
        self, move: tuple[NDArray[np.float64], float, NDArray[np.float64], float]
    ) -> tuple[bool, bool, int, float]:
        """:meth:`check` in calls of the counter's budget (``kernels.transition.move_step``)."""
        reachable, run = KT.move_begin(*move, self.problem)
        if not reachable:
            return False, False, 0, float("inf")
        verdict = KT.PENDING
        while verdict == KT.PENDING:
            verdict, run, spent = KT.move_step(*move, self.problem, run, self.field.work.budget())
            self.field.evaluations += spent  # the sliced previewer may pause, or lower the chunk
        return verdict == KT.SAFE, True, int(run.counts[1]), float(run.d.min())


def move_times(
    f: NDArray[np.float64], T_v: float, K_v: float, t_a: float, t_b: float
) -> NDArray[np.float64]:
    """When the arm is at fractions ``f (N,)`` of a move [s] (``kernels.transition.move_times``)."""
    out = np.empty(np.size(f))
    KT.move_times(kernel_array(f).ravel(), float(T_v), float(K_v),
                  float(t_a), float(t_b), out)  # fmt: skip
    return out


class CompiledLaw:
    """Eq. 27-28 with the barriers, compiled (the same law as ``Controller.velocities``).

    Attributes:
        problem: the kernel's fixed inputs (:class:`~multipreview.kernels.control.LawProblem`).
        path: the hand path's kernel table, or None.
        handle: the problem and the path behind one pointer
            (:class:`~multipreview.kernels.control.LawHandle`; None without a path).
    """

    def __init__(self, field: ChartField, gains: Gains, path: PathTable | None = None) -> None:
        """The kernel's inputs: the field's chart problem's, the evaluator's, and the gains.

        Args:
            field: the chart field (robot, task, redundant joints); its evaluator must
                be the fast one with every link-obstacle pair in closed form.
            gains: the control law's gains.
            path: the hand path's kernel table, for :meth:`step` (None: the path has
                none, :meth:`step` is not available).

        Raises:
            MultipreviewError: the evaluator is not ``fast``, or leaves pairs to Coal.
        """
        ev = closed_form_evaluator(field, "the compiled control law", "the Python law")
        chart, robot = field.fast.problem, field.robot
        fields = K.LawProblem._fields
        self.problem = K.LawProblem(
            **{f: getattr(chart, f) for f in fields if f in chart._fields},  # chain, joints
            **{f: getattr(ev.problem, f) for f in fields if f.startswith(SHAPE_FIELDS)},
            n_links=int(ev.n_links),
            vmax=kernel_array(robot.velocity_limit),
            d_s=float(ev.scene.safety_distance),
            K_p=gains.K_p, K_v=gains.K_v, K_s=gains.K_s, phi_m=gains.barrier_potential(),
            h=gains.h, K_l=gains.K_l, limit_margin=gains.limit_margin,
        )  # fmt: skip
        self.path = path
        self.handle = None if path is None else K.law_handle(self.problem, path)

    def velocities(
        self,
        q: NDArray[np.float64],
        q_ref: NDArray[np.float64],
        pose: tuple[NDArray[np.float64], NDArray[np.float64]],
        linear: NDArray[np.float64],
        where: tuple[str, float] = ("CompiledLaw", 0.0),
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(dq_task, dq_null)`` [rad/s] at ``q`` towards ``q_ref`` [rad].

        Args:
            q: ``(nq,)`` the configuration [rad].
            q_ref: ``(nq,)`` the reference [rad].
            pose: the hand target now, ``p_d (3,)`` [m] and ``R_d (3, 3)``.
            linear: ``(3,)`` the path's linear feed-forward ``dr_d`` [m/s].
            where: the controller's name and the time [s], for the messages.

        Raises:
            ShapeError: the hand part or a barrier's rows are not finite (as
                ``Controller.velocities``), or the rows' bounds overflow.
        """
        arrays = (q, q_ref, linear, pose[0], pose[1])
        return _solved(K.control_law, (*map(kernel_array, arrays), self.problem), where)

    def __getstate__(self) -> dict[str, object]:
        """Pickled without the handle (a numba structref); :meth:`__setstate__` rebuilds it."""
        return {**self.__dict__, "handle": None}

    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore, and build the handle again from the problem and the path's table."""
        self.__dict__.update(state)
        if self.path is not None:
            self.handle = K.law_handle(self.problem, self.path)

    def step(
        self,
        q: NDArray[np.float64],
        q_ref: NDArray[np.float64],
        t: float,
        dt: float,
        name: str = "CompiledLaw",
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`velocities` with the path's feed-forward in the same kernel call.

        The hand target at ``t`` [s] and the secant over the period ``dt`` [s], as
        ``Controller.feed_forward`` gives them, bit for bit
        (:func:`~multipreview.kernels.control.control_step`).

        Args:
            q: ``(nq,)`` the configuration [rad].
            q_ref: ``(nq,)`` the reference [rad].
            t: the time now [s].
            dt: the period [s], > 0.
            name: the controller's name, for the messages.

        Raises:
            MultipreviewError: the law was built without a path table.
            ShapeError: as :meth:`velocities`.
        """
        if self.handle is None:
            raise MultipreviewError(
                "CompiledLaw.step needs the path's kernel table (a line or segment path "
                "with a constant orientation); use velocities() with the feed-forward"
            )
        args = (kernel_array(q), kernel_array(q_ref), float(t), float(dt), self.handle)
        return _solved(K.control_step, args, (name, t))


def _solved(
    kernel: Any, args: tuple[Any, ...], where: tuple[str, float]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(dq_task, dq_null)`` [rad/s] of a law kernel called with ``args`` then its outputs.

    Raises:
        ShapeError: the kernel's status bits (:func:`_law_error`, at ``where``).
    """
    n = args[0].size
    dq_task, dq_null = np.empty(n), np.empty(n)
    status = kernel(*args, dq_task, dq_null)
    if status:
        raise _law_error(LawStatus(status), where, dq_task)
    return dq_task, dq_null


def _law_error(
    status: LawStatus, where: tuple[str, float], dq_task: NDArray[np.float64]
) -> ShapeError:
    """The error ``Controller.velocities`` raises for the same trouble."""
    if status & LawStatus.TASK:
        return task_error(*where, dq_task)
    bad = [name for bit, name in _SOURCES.items() if status & bit]
    if bad:
        return rows_error(*where, bad, dq_task)
    return ShapeError(f"{where[0]} at t = {where[1]:.3f} s: the barrier rows' bounds overflow")
