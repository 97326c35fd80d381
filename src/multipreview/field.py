"""The chart field: S over the redundant joints, for a hand target (formulation Sec. 3-4).

Redundant-joint values ``z`` fix the self-motion; the compiled redundancy chart
solves the other joints for the hand target, and the evaluator gives S where the
chart converged. "Solve the chart, then evaluate where it converged" lives here
once: the GA, the maps, the controllers, transition checks, climbs and the global
reference all go through :class:`ChartField`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from multipreview._arrays import kernel_array
from multipreview.chart import (
    FastChart,
    HandTarget,
    IKStatus,
    RedundancyChart,
    TargetBatch,
    max_threads,
)
from multipreview.errors import MultipreviewError
from multipreview.evaluator import Evaluator
from multipreview.evaluator.fast import FastEvaluator, analytic_distances
from multipreview.kernels import NO_BUDGET
from multipreview.kernels import field as kf
from multipreview.kinematics import TaskSpace
from multipreview.robot import Robot

#: What a field solve accepts as hand targets: one for all rows, or one per row.
Targets = HandTarget | TargetBatch | Sequence[HandTarget]


def fused_rows(evaluator: Evaluator) -> bool:
    """Whether a field with ``evaluator`` solves its rows in the fused kernel.

    The fast evaluator with every distance in closed form, and fewer than 8
    intermediate links (the kernel sums the link volumes in numpy's order only
    for those), as the GA's compiled paths (:func:`multipreview.ga.fused.eligible`).
    """
    return (
        analytic_distances(evaluator)
        and isinstance(evaluator, FastEvaluator)
        and evaluator.n_links < 8
    )


class WorkCounter:
    """Chart + S rows solved, shared by a field and the fields made from it.

    Attributes:
        rows: the rows solved so far.
        watcher: called with the new count after every change (None: nobody
            watches); the sliced previewer pauses in it (:class:`SlicedPreview`).
        chunk: rows after which a fused GA kernel call (climb, peaks, generation),
            a fused solve on one chart thread or a compiled transition check returns
            and counts them (a climb after its round, the peaks after the
            candidate's tests, a check after a point's retry; None: one call). The
            sliced previewer sets it to the rows left in its period (read before
            each call), so that those pause between such calls at about its rows;
            the decisions are the same (``ga/fused.py``, ``CompiledMoves``; not
            chunked: parallel solves, ``configurations``, the Coal path).
    """

    def __init__(self) -> None:
        self.rows = 0
        self.watcher: Callable[[int], None] | None = None
        self.chunk: int | None = None

    def budget(self) -> int:
        """Rows the next chunked call may solve: ``chunk``, at least 1; no limit without one."""
        return NO_BUDGET if self.chunk is None else max(int(self.chunk), 1)

    def set(self, rows: int) -> None:
        """Record the new count, then tell the watcher."""
        self.rows = int(rows)
        if self.watcher is not None:
            self.watcher(self.rows)


class ChartSolution(NamedTuple):
    """The chart's configurations for a batch (no S).

    Attributes:
        Q: ``(N, nq)`` configurations [rad] (meaningful where converged).
        status: ``(N,)`` int8 :class:`~multipreview.chart.IKStatus` values.
        residual: ``(N,)`` task residual norms [m, rad].
        iterations: ``(N,)`` Newton iterations each row's solve used.
    """

    Q: NDArray[np.float64]
    status: NDArray[np.int8]
    residual: NDArray[np.float64]
    iterations: NDArray[np.int64]

    @property
    def converged(self) -> NDArray[np.bool_]:
        """``(N,)`` rows whose chart solve converged."""
        return np.asarray(self.status == IKStatus.CONVERGED)


class FieldResult(NamedTuple):
    """The field at a batch of redundant values.

    Attributes:
        Q: ``(N, nq)`` configurations [rad].
        S: ``(N,)`` AMSIP; ``-inf`` where the chart did not converge or a limit bars.
        status: ``(N,)`` int8 :class:`~multipreview.chart.IKStatus` values.
        residual: ``(N,)`` task residual norms [m, rad].
        iterations: ``(N,)`` Newton iterations each row's solve used.
    """

    Q: NDArray[np.float64]
    S: NDArray[np.float64]
    status: NDArray[np.int8]
    residual: NDArray[np.float64]
    iterations: NDArray[np.int64]


class ChartField:
    """S as a function of the redundant joints, through the compiled chart and an evaluator.

    Attributes:
        chart: the redundancy chart (redundant joints, task, home).
        evaluator: gives S (shared by everything in a run).
        fast: the compiled chart (its Newton iteration cap).
        evaluations: chart rows solved so far, by this field and by every field made
            from it with :meth:`with_iterations` or :meth:`unfused` (one shared work
            counter).
        work: that shared counter (:class:`WorkCounter`).
        fused: whether :meth:`solve` may take the fused kernel pass (see there).
    """

    def __init__(
        self,
        chart: RedundancyChart,
        evaluator: Evaluator,
        ik_iterations: int | None = None,
        threads: int = 1,
    ) -> None:
        """Set up the field.

        Args:
            chart: the redundancy chart.
            evaluator: the evaluator (its robot must be the chart's).
            ik_iterations: Newton iterations per solve (default the chart's).
            threads: numba threads for the chart.

        Raises:
            MultipreviewError: chart and evaluator are for different robots or tasks.
        """
        if chart.robot is not evaluator.robot:
            raise MultipreviewError("chart and evaluator must share one Robot")
        if not np.array_equal(chart.task.rows, evaluator.task.rows):
            raise MultipreviewError(
                f"chart task {str(chart.task)!r} differs from the evaluator's "
                f"{str(evaluator.task)!r}"
            )
        self.chart = chart
        self.evaluator = evaluator
        self.fast = FastChart(chart, threads=threads, max_iterations=ik_iterations)
        self.fused = True
        #: shared with the fields of with_iterations and unfused
        self.work = WorkCounter()

    @property
    def evaluations(self) -> int:
        """Chart rows solved so far (this field's and its :meth:`with_iterations` fields')."""
        return self.work.rows

    @evaluations.setter
    def evaluations(self, value: int) -> None:
        self.work.set(value)

    @property
    def robot(self) -> Robot:
        """The arm."""
        return self.chart.robot

    @property
    def task(self) -> TaskSpace:
        """The hand's task rows."""
        return self.chart.task

    @property
    def redundant_index(self) -> NDArray[np.intp]:
        """``(k,)`` indices of the redundant joints in q."""
        return self.chart.redundant_index

    def with_iterations(self, ik_iterations: int) -> ChartField:
        """The same field (same evaluator and work counter) with another Newton cap."""
        other = ChartField(self.chart, self.evaluator, ik_iterations, self.fast.threads)
        other.work, other.fused = self.work, self.fused
        return other

    def unfused(self) -> ChartField:
        """The same field whose :meth:`solve` is always the chart's call, then the evaluator's.

        The path the fused kernel pass is held to (tests, and the GA's Python path
        in them); the same evaluator, Newton cap and work counter.
        """
        other = self.with_iterations(self.fast.max_iterations)
        other.fused = False
        return other

    def configurations(
        self, Z: NDArray[np.float64], target: Targets, Q0: NDArray[np.float64]
    ) -> ChartSolution:
        """Chart solves for redundant values ``Z: (N, k)`` from warm starts ``Q0: (N, nq)``."""
        Q, status, residual, iterations = self.fast.solve_raw(
            kernel_array(Z), target, kernel_array(Q0)
        )
        self.evaluations += Q.shape[0]
        return ChartSolution(Q, status, residual, iterations)

    def solve(
        self, Z: NDArray[np.float64], target: Targets, Q0: NDArray[np.float64]
    ) -> FieldResult:
        """Configurations and S for ``Z: (N, k)``; S = -inf where the chart failed.

        With the fast evaluator and every distance in closed form, the chart solve and
        S of each row are one kernel pass (:meth:`_solve_fused`: the same results, bit
        for bit); otherwise the chart's call, then the evaluator's.
        """
        if self.fused and fused_rows(self.evaluator):
            return self._solve_fused(Z, target, Q0)
        sol = self.configurations(Z, target, Q0)
        S = np.full(sol.Q.shape[0], -np.inf)
        ok = sol.converged
        if ok.any():
            S[ok] = self.evaluator(sol.Q[ok])
        return FieldResult(sol.Q, S, sol.status, sol.residual, sol.iterations)

    def kernel_rows(
        self, target: Targets, N: int, cap: int | None = None
    ) -> tuple[Any, NDArray[np.float64], NDArray[np.float64], int, Any, float]:
        """The fused row kernels' inputs for N rows (``kernels/field``, fast evaluator).

        Returns ``(chart problem, positions (N, 3) [m], rotations (N, 3, 3), Newton
        cap, AMSIP problem, d_s [m])``; the cap is the field's unless ``cap`` is given
        (a GA's children may have their own).
        """
        ev = self.evaluator
        assert isinstance(ev, FastEvaluator)
        P, R = self.fast.row_targets(target, N)
        cap = self.fast.max_iterations if cap is None else cap
        return self.fast.problem, P, R, cap, ev.problem, ev.scene.safety_distance

    def solve_rows(
        self,
        Q: NDArray[np.float64],
        Z: NDArray[np.float64],
        args: tuple[Any, ...],
        known: NDArray[np.float64],
        out: tuple[NDArray[Any], ...],
    ) -> None:
        """The fused row kernel on ``Q (N, nq)``, in place (the warm starts), into ``out``.

        On this field's chart threads: ``kernels/field.field_range`` on one thread, in
        calls of the work counter's budget (one call without a ``chunk``; the budget
        read before each), or ``field_rows_parallel`` in chunks when there are several
        (rows are independent: the same results). The rows are counted here, after
        each call.

        Args:
            Q: ``(N, nq)`` warm starts [rad], overwritten by the solutions.
            Z: ``(N, k)`` redundant values [rad].
            args: :meth:`kernel_rows`' tuple.
            known: ``(N,)`` S of each warm start where it is a configuration already
                evaluated, else NaN.
            out: ``(S, status, residual, iterations, flags)``, each ``(N,)``.
        """
        N, threads = Q.shape[0], self.fast.threads
        cp, P, R, cap, ap, safety = args
        if threads == 1 or N == 1:
            a = 0
            while a < N:  # the chunk read before each call: a sliced previewer lowers it
                b = min(a + self.work.budget(), N)
                kf.field_range(a, b, Q, Z, cp, P, R, cap, ap, safety, known, out)
                self.evaluations += b - a
                a = b
            return
        previous = numba.get_num_threads()
        numba.set_num_threads(min(threads, max_threads()))
        try:
            chunks = min(N, 4 * threads)
            S, status, residual, iterations, flags = out
            kf.field_rows_parallel(
                Q, Z, cp, P, R, cap, ap, safety, known, S, status, residual, iterations, flags,
                chunks,
            )  # fmt: skip
        finally:
            numba.set_num_threads(previous)
        self.evaluations += N

    def _solve_fused(
        self, Z: NDArray[np.float64], target: Targets, Q0: NDArray[np.float64]
    ) -> FieldResult:
        """:meth:`solve` in one pass of the fused row kernel (:meth:`solve_rows`).

        Rows the evaluator kernel flags (it wants the reference backend for them) are
        evaluated again by the evaluator, as the GA's fused generation does.
        """
        Q = np.array(Q0, dtype=float, order="C")
        N = Q.shape[0]
        S, status, flags = np.empty(N), np.empty(N, dtype=np.int8), np.empty(N, dtype=np.bool_)
        residual, iterations = np.empty(N), np.empty(N, dtype=np.int64)
        self.solve_rows(
            Q, kernel_array(Z), self.kernel_rows(target, N),
            np.full(N, np.nan), (S, status, residual, iterations, flags),
        )  # fmt: skip
        if flags.any():
            S[flags] = self.evaluator(Q[flags])
        return FieldResult(Q, S, status, residual, iterations)

    def solve_from(
        self, Z: NDArray[np.float64], target: Targets, q0: NDArray[np.float64]
    ) -> FieldResult:
        """:meth:`solve` with every row warm-started from one configuration ``q0: (nq,)``."""
        Z = np.atleast_2d(Z)
        return self.solve(Z, target, np.repeat(np.asarray(q0, float)[None, :], Z.shape[0], axis=0))
