"""AMSIP distributions: S over a grid of the two redundant joints (paper Figs. 12-18).

For a hand target, every cell (q1, q2) of the grid is solved by the compiled
redundancy chart and evaluated by the batched evaluator.

The other joints are not a function of (q1, q2): the inverse kinematics has
several branches (elbow, wrist). The grid is flooded from seeds (the chart's home
and full-IK solutions from random starts), each cell warm-started from a solved
neighbour, so that one flood follows one continuous branch (a solution that jumps
more than :data:`MAX_JUMP` from its neighbour's is left to another flood). A seed whose cell
lands on a branch already flooded is skipped; each other seed floods anew, and
the map keeps, per cell, the best S over the branches found. Infeasible cells
are kept apart by cause.
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from multipreview.chart import HandTarget, IKStatus, RedundancyChart, solve_task
from multipreview.errors import MultipreviewError
from multipreview.field import ChartField

CONVERGED, JOINT_LIMIT, NO_CONVERGENCE = (
    IKStatus.CONVERGED,
    IKStatus.JOINT_LIMIT,
    IKStatus.NO_CONVERGENCE,
)

#: Largest joint change [rad] from a neighbour's solution to a cell's within one flood;
#: beyond it the solve jumped to another IK branch (near a singularity of the chart).
MAX_JUMP = 0.5

#: Largest number of grid cells a map may have (a smaller step is refused before any work).
MAX_CELLS = 1_000_000


class CellCause(IntEnum):
    """Why a map cell is what it is (``AMSIPMap.cause``)."""

    FEASIBLE = 0
    IK_FAILED = 1
    JOINT_LIMIT = 2
    COLLISION = 3


FEASIBLE, IK_FAILED, JOINT_LIMIT_CELL, COLLISION = tuple(CellCause)
CAUSE_NAMES = tuple(c.name.lower() for c in CellCause)


class AMSIPMap(NamedTuple):
    """S over a grid of the redundant joints.

    Attributes:
        q1: ``(A,)`` first redundant joint values [rad].
        q2: ``(B,)`` second redundant joint values [rad].
        S: ``(A, B)`` evaluation values; -inf where the chart failed or a limit bars.
        cause: ``(A, B)`` int8: 0 feasible, 1 IK failed, 2 joint limit, 3 collision (S < 0).
        Q: ``(A, B, nq)`` the configurations [rad] (meaningful where S > -inf).
        target: the hand target.
        joints: the names of the two redundant joints.
        branches: number of IK branches flooded.
    """

    q1: NDArray[np.float64]
    q2: NDArray[np.float64]
    S: NDArray[np.float64]
    cause: NDArray[np.int8]
    Q: NDArray[np.float64]
    target: HandTarget
    joints: tuple[str, str]
    branches: int = 1

    def optimum(self) -> tuple[float, NDArray[np.float64]]:
        """The grid's best S and its (q1, q2) [rad].

        Raises:
            MultipreviewError: no cell has a finite S; the message counts the cells by cause.
        """
        if not np.isfinite(self.S).any():
            raise MultipreviewError(
                f"no feasible cell in the map at {self._where()}: {self._counts()}"
            )
        S = np.where(np.isfinite(self.S), self.S, -np.inf)
        a, b = np.unravel_index(int(np.argmax(S)), S.shape)
        return float(S[a, b]), np.array([self.q1[a], self.q2[b]])

    def cell(self, z: NDArray[np.float64]) -> tuple[int, int]:
        """The grid cell ``(a, b)`` nearest the redundant values ``z (2,)`` [rad]."""
        return int(np.argmin(np.abs(self.q1 - z[0]))), int(np.argmin(np.abs(self.q2 - z[1])))

    def cause_counts(self) -> dict[str, int]:
        """Number of cells per cause, by name (:data:`CAUSE_NAMES`)."""
        return {name: int(np.count_nonzero(self.cause == k)) for k, name in enumerate(CAUSE_NAMES)}

    def _counts(self) -> str:
        counts = ", ".join(f"{n} {name}" for name, n in self.cause_counts().items() if n)
        return f"{counts} of {self.S.size} cells"

    def _where(self) -> str:
        return f"hand target {np.round(self.target.position, 4).tolist()} m"

    def describe_optimum(self) -> str:
        """One line for a report: the best S and where, or why there is none.

        ``"best S 0.1234 at S1 = -10.0 deg, S2 = 5.0 deg"`` (``"(in collision)"``
        appended when even the best cell penetrates), or
        ``"no feasible cell: 120 ik_failed, 30 joint_limit of 150 cells"``. Never NaN.
        """
        if not np.isfinite(self.S).any():
            return f"no feasible cell: {self._counts()}"
        best, z = self.optimum()
        j1, j2 = self.joints
        text = (
            f"best S {best:.4f} at {j1} = {np.degrees(z[0]):.1f} deg, "
            f"{j2} = {np.degrees(z[1]):.1f} deg"
        )
        return text + (" (in collision)" if best < 0 else "")

    def local_maxima(self, min_S: float = 0.0) -> NDArray[np.intp]:
        """Cells ``(K, 2)``, best first, with S >= min_S, >= all 8 neighbours, > one of them."""
        S = self.S
        pad = np.pad(S, 1, constant_values=-np.inf)
        neigh = np.stack(
            [pad[1 + da : 1 + da + S.shape[0], 1 + db : 1 + db + S.shape[1]]
             for da in (-1, 0, 1) for db in (-1, 0, 1) if (da, db) != (0, 0)]
        )  # fmt: skip
        is_max = (
            np.isfinite(S) & (S >= min_S) & np.all(S >= neigh, axis=0) & np.any(S > neigh, axis=0)
        )
        cells = np.argwhere(is_max)
        return cells[np.argsort(-S[is_max], kind="stable")]


def check_step(step: object) -> float:
    """A grid step [rad]: a finite number > 0 (call it before any work, e.g. on CLI input).

    Raises:
        MultipreviewError: not a number, not finite, or <= 0.
    """
    if isinstance(step, bool) or not isinstance(step, int | float | np.number):
        raise MultipreviewError(f"grid step must be a number [rad], got {step!r}")
    if not (np.isfinite(step) and step > 0):
        raise MultipreviewError(f"grid step must be finite and > 0 [rad], got {step}")
    return float(step)


def grid_axes(
    chart: RedundancyChart, step: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Grid values of the two redundant joints within their limits, ``step`` [rad] apart."""
    if chart.k != 2:
        raise MultipreviewError(f"maps need 2 redundant joints, the chart has {chart.k}")
    step = check_step(step)
    lo = chart.robot.lower[chart.redundant_index]
    hi = chart.robot.upper[chart.redundant_index]
    cells = np.prod(np.floor((hi - lo) / step) + 1)
    if cells > MAX_CELLS:
        raise MultipreviewError(
            f"grid step {step:.3g} rad ({np.degrees(step):.3g} deg) gives {cells:.3g} cells; "
            f"the limit is {MAX_CELLS}: take a step >= "
            f"{np.degrees(np.sqrt(np.prod(hi - lo) / MAX_CELLS)):.3g} deg"
        )
    return (
        np.arange(lo[0], hi[0] + 1e-12, step),
        np.arange(lo[1], hi[1] + 1e-12, step),
    )


def amsip_map(
    field: ChartField,
    target: HandTarget,
    step: float = np.radians(0.5),
    seeds: int = 8,
    seed: int = 0,
    starts: list[NDArray[np.float64]] | None = None,
) -> AMSIPMap:
    """Compute the AMSIP distribution at ``target`` on a grid of ``step`` [rad].

    Args:
        field: the chart field (a chart with two redundant joints, and the evaluator).
        target: the hand target.
        step: grid spacing [rad].
        seeds: full-IK solutions from random starts added to the chart's home as
            flood seeds (so that feasible islands not connected to home are found).
        seed: random seed of those starts.
        starts: flood from these configurations only (e.g. one, for the map of one
            branch); overrides the home and the random seeds.

    Raises:
        MultipreviewError: a bad step (see :func:`check_step`, :data:`MAX_CELLS`), seeds
            or seed; a chart without two redundant joints.
    """
    chart = field.chart
    for name, value in (("seeds", seeds), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
            raise MultipreviewError(f"amsip_map {name} must be an int >= 0, got {value!r}")
    q1, q2 = grid_axes(chart, step)
    A, B = q1.size, q2.size
    nq = chart.robot.nq
    Q = np.zeros((A, B, nq))
    status = np.full((A, B), -1, dtype=np.int8)
    # seeds: home and random full-IK solutions, snapped to their cells
    rng = np.random.default_rng(seed)
    if starts is None:
        starts = [chart.home] + [
            r.q
            for r in (
                solve_task(chart.robot, chart.task, target, q0)
                for q0 in chart.robot.random_configurations(seeds, rng)
            )
            if r.success
        ]
    zi = chart.redundant_index
    S = np.full((A, B), -np.inf)
    floods: list[tuple[NDArray[np.float64], NDArray[np.int8]]] = []
    for q0 in starts:
        a = int(np.clip(np.rint((q0[zi[0]] - q1[0]) / step), 0, A - 1))
        b = int(np.clip(np.rint((q0[zi[1]] - q2[0]) / step), 0, B - 1))
        cell = field.configurations(np.array([[q1[a], q2[b]]]), target, q0[None, :])
        if cell.status[0] != CONVERGED:
            continue
        if any(st[a, b] == CONVERGED and np.allclose(Qf[a, b], cell.Q[0], atol=1e-6)
               for Qf, st in floods):  # fmt: skip
            continue  # a branch already flooded
        Qf = np.zeros((A, B, nq))
        st = np.full((A, B), -1, dtype=np.int8)  # -1: not attempted
        _flood(field, target, q1, q2, Qf, st, a, b, cell.Q[0])
        floods.append((Qf, st))
        ok = st == CONVERGED
        Sf = np.full((A, B), -np.inf)
        if ok.any():
            Sf[ok] = field.evaluator(Qf[ok])
        better = Sf > S
        S[better], Q[better], status[better] = Sf[better], Qf[better], CONVERGED
        lim = (st == JOINT_LIMIT) & (status != CONVERGED)
        status[lim] = JOINT_LIMIT
    ok = status == CONVERGED
    cause = np.full((A, B), IK_FAILED, dtype=np.int8)
    cause[status == JOINT_LIMIT] = JOINT_LIMIT_CELL
    cause[ok] = FEASIBLE
    cause[ok & (S < 0)] = COLLISION
    names = tuple(chart.robot.joint_names[i] for i in zi)
    return AMSIPMap(q1, q2, S, cause, Q, target, (names[0], names[1]), len(floods))


def _flood(
    field: ChartField,
    target: HandTarget,
    q1: NDArray[np.float64],
    q2: NDArray[np.float64],
    Q: NDArray[np.float64],
    status: NDArray[np.int8],
    a0: int,
    b0: int,
    q0: NDArray[np.float64],
) -> None:
    """Solve outward from cell (a0, b0), ring by ring, each cell from a solved neighbour."""
    A, B = status.shape
    frontier_a, frontier_b = np.array([a0]), np.array([b0])
    warm = q0[None, :]
    while frontier_a.size:
        Z = np.stack([q1[frontier_a], q2[frontier_b]], axis=1)
        sol = field.configurations(Z, target, warm)
        Qs, st = sol.Q, sol.status
        # a solution far from its warm start jumped to another branch: not this flood's
        jumped = np.max(np.abs(Qs - warm), axis=1) > MAX_JUMP
        st = np.where((st == CONVERGED) & jumped, np.int8(NO_CONVERGENCE), st).astype(np.int8)
        status[frontier_a, frontier_b] = st
        Q[frontier_a, frontier_b] = Qs
        solved = st == CONVERGED
        # next ring: the unattempted 4-neighbours of the cells just solved
        na, nb, src = [], [], []
        for da, db in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            a = frontier_a[solved] + da
            b = frontier_b[solved] + db
            inside = (a >= 0) & (a < A) & (b >= 0) & (b < B)
            na.append(a[inside])
            nb.append(b[inside])
            src.append(np.flatnonzero(solved)[inside])
        a_all, b_all, s_all = np.concatenate(na), np.concatenate(nb), np.concatenate(src)
        fresh = status[a_all, b_all] == -1
        a_all, b_all, s_all = a_all[fresh], b_all[fresh], s_all[fresh]
        _, first = np.unique(a_all * B + b_all, return_index=True)
        frontier_a, frontier_b = a_all[first], b_all[first]
        warm = Qs[s_all[first]]
        status[frontier_a, frontier_b] = -2  # queued
