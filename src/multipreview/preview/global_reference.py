"""The global reference: offline dynamic programming over the whole known path.

The "global method" the paper puts above multi preview (Sec. 1, 4): with the
whole path known in advance, choose the redundant-joint values at stage times
``t_k = k * stage`` (and the path's end) to maximise the sum of S, under the same
reachability (each redundant joint moves at most its speed limit times the stage
interval), on a grid of the redundant joints. It is the optimum of the sum of S at
the stage cells only; the arm tracks the plan's interpolation plus, by default, the
local method's gradient step (``local``), as the preview controllers do. On the
suite of 2026-12-15 (101 scenes) its mean S (full) was above multi preview's on 65
and below on 36, and 0.0028 below on the mean; with the plan alone (``local = 0``)
below on 93. A reference for feasibility (it labels the suite), not an upper bound on S.

The stage maps are maps of the arm's own inverse-kinematics branch: each is
flooded from a configuration of the previous one, so that the plan is one that
null-space motion can follow.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from multipreview.config import check_fields, require
from multipreview.distribution import AMSIPMap, amsip_map
from multipreview.errors import MultipreviewError
from multipreview.field import ChartField
from multipreview.kernels.planning import dp_step
from multipreview.path import HandPath
from multipreview.preview.base import (
    Controller,
    ControllerSettings,
    ControlOutput,
    ControlState,
    Gains,
)
from multipreview.preview.no_preview import NoPreviewConfig, with_local_step


@dataclass(frozen=True)
class GlobalConfig:
    """Settings of :class:`GlobalReference` (the scenario's ``[controller.global]`` table).

    Attributes:
        stage: DP stage interval [s].
        step_deg: grid step [deg].
        lead: the plan is followed this far ahead of the current time [s].
        local: as ``[controller.preview].local`` (the same default, 1): add this many
            times the local method's step ``gain * grad S`` at the present
            configuration (NoPreview's, ``[controller.no_preview]``) to ``q_ref``, so
            that the plan chooses where to go and the gradient climbs where the arm
            is, as in the preview controllers (0: track the plan alone, the
            default before 2026-12-15).
        branch_starts: floods per stage map (:func:`branch_maps`' ``starts``; 20:
            with one, the maps lose the arm's branch at narrow passages, on
            pa10-paper at 15 s; 1 was the default before 2026-12-15). The suite's
            feasibility labels are planned with this default.
        replan: close the loop on the plan: at each stage time, the rest of the plan
            becomes the best way on (:func:`plan_policy`, the DP run backwards over
            the same maps and moves) from the arm's own cell there, where that cell
            has one (else the plan is kept). The plan alone is open loop: an arm that
            the control law's barriers hold back keeps being pulled towards a plan
            that has gone on without it (``benchmarks/global_gap.py``).
    """

    stage: float = 1.0
    step_deg: float = 2.0
    lead: float = 0.5
    local: float = 1.0
    branch_starts: int = 20
    replan: bool = False

    def __post_init__(self) -> None:
        check_fields(self)
        require(self.stage > 0, self, "stage", "> 0 [s]", self.stage)
        require(0 < self.step_deg <= 30, self, "step_deg", "in (0, 30] [deg]", self.step_deg)
        require(self.lead >= 0, self, "lead", ">= 0 [s]", self.lead)
        require(self.local >= 0, self, "local", ">= 0", self.local)
        ok = isinstance(self.branch_starts, int) and self.branch_starts >= 1
        require(ok, self, "branch_starts", "an int >= 1", self.branch_starts)


class GlobalPlan(NamedTuple):
    """The DP's result.

    Attributes:
        times: ``(K,)`` stage times [s].
        cells: ``(K, 2)`` chosen grid cells.
        Z: ``(K, 2)`` their redundant joint values [rad].
        Q: ``(K, nq)`` their configurations [rad].
        S: ``(K,)`` their S.
        value: the sum of S (the DP optimum; after a ``replan`` the sum of the
            plan's S as it now stands: the cells before the stage it was closed at,
            then the best way on from the arm's cell there).
        maps: the stage maps.
        window: ``(2,)`` reachable cells per whole stage along each redundant joint (a
            shorter last stage has a smaller one).
        complete: the plan reaches the end of the path (else the scene is infeasible
            for this branch from this start, on this grid).
    """

    times: NDArray[np.float64]
    cells: NDArray[np.intp]
    Z: NDArray[np.float64]
    Q: NDArray[np.float64]
    S: NDArray[np.float64]
    value: float
    maps: list[AMSIPMap]
    window: NDArray[np.intp]
    complete: bool


def branch_maps(
    field: ChartField,
    path: HandPath,
    times: NDArray[np.float64],
    q0: NDArray[np.float64],
    step: float,
    starts: int = 1,
) -> list[AMSIPMap]:
    """Maps of the arm's IK branch at each time, each flooded from the previous map's cells.

    With ``starts = 1`` each map is flooded from the first of the previous map's 10 best
    cells whose configuration the chart continues at the new time. With more, from up
    to ``starts`` of the previous map's safe cells, spread over them best first (one
    flood per start that lands on a branch not flooded yet): a narrow safe passage on
    the best cells' side no longer loses the rest of the branch (pa10-paper at 15 s).
    """
    maps: list[AMSIPMap] = []
    seeds = q0[None, :]
    red = field.redundant_index
    for t in times:
        target = path.target(float(t))
        sol = field.configurations(seeds[:, red], target, seeds)
        ok = np.flatnonzero(sol.converged)
        pick = ok[:: max(1, ok.size // starts)][:starts]
        m = amsip_map(field, target, step=step, starts=[sol.Q[i] for i in pick] or [seeds[0]])
        maps.append(m)
        if np.isfinite(m.S).any():
            seeds = _next_seeds(m, starts)
    return maps


def _next_seeds(m: AMSIPMap, starts: int) -> NDArray[np.float64]:
    """The cells the next map's floods start from, best first (see :func:`branch_maps`).

    With several starts, the safe cells (every finite one if none is safe). What
    keeps the branch on pa10-paper is the spread over many cells: seeding from every
    finite cell instead passes the same test (a flood covers converged cells, safe
    or not), and was not swept on the suite, so the swept rule stays.
    """
    order = np.argsort(-m.S, axis=None)
    cells = np.stack(np.unravel_index(order[:10] if starts == 1 else order, m.S.shape), axis=1)
    S = m.S[cells[:, 0], cells[:, 1]]
    keep = np.isfinite(S) if starts == 1 or not (S > 0).any() else S > 0
    cells = cells[keep]
    return np.ascontiguousarray(m.Q[cells[:, 0], cells[:, 1]])


class PlanInfeasible(MultipreviewError):
    """The arm's branch has no safe cell at the start: there is no global plan at all."""


def _start_values(m0: AMSIPMap, z0: NDArray[np.float64]) -> NDArray[np.float64]:
    """Stage 0: only the arm's own cell, valued at its S (-inf elsewhere)."""
    a0, b0 = m0.cell(z0)
    V = np.full(m0.S.shape, -np.inf)
    if m0.S[a0, b0] > 0:
        V[a0, b0] = m0.S[a0, b0]
    return V


def _backtrack(
    values: list[NDArray[np.float64]], backs: list[NDArray[np.intp]]
) -> NDArray[np.intp]:
    """``(K, 2)`` the chosen cells, from the best last one through the back pointers."""
    V = values[-1]
    last = np.unravel_index(int(np.argmax(V)), V.shape)
    cells = [(int(last[0]), int(last[1]))]
    for back in reversed(backs):
        a, b = cells[-1]
        cells.append((int(back[a, b, 0]), int(back[a, b, 1])))
    return np.array(cells[::-1], dtype=np.intp)


def stage_times(duration: float, stage: float) -> NDArray[np.float64]:
    """``(K,)`` the DP's stage times [s]: every ``stage`` from 0, and the path's end.

    The end is a stage of its own when the duration is not a whole number of stages
    (a shorter last stage): a plan that stopped at the last whole stage left the rest
    of the path unplanned, and the controller stopped there. A whole stage within
    ``1e-6 stage`` of the end is snapped to it.
    """
    n = int(np.floor(duration / stage + 1e-6))
    times = stage * np.arange(n + 1, dtype=float)
    if duration - times[-1] <= 1e-6 * stage:
        times[-1] = duration
    else:
        times = np.append(times, duration)
    return times


def _window(vmax: NDArray[np.float64], interval: float, step: float) -> NDArray[np.intp]:
    """Cells each redundant joint may move over ``interval`` [s] (one more: grid snapping)."""
    return np.asarray(np.ceil(vmax * interval / step).astype(np.intp) + 1)


def plan_global(
    field: ChartField,
    path: HandPath,
    q0: NDArray[np.float64],
    stage: float = 1.0,
    step: float = np.radians(2.0),
    maps: list[AMSIPMap] | None = None,
    starts: int = 1,
) -> GlobalPlan:
    """Dynamic programming over stage maps: the safe reachable grid sequence of largest sum of S.

    Stage cells must be safe (S > 0), and so must every move between consecutive
    stages: within the speed limit, and through safe cells of both stages' maps
    (:func:`multipreview.kernels.planning.dp_step`). The plan ends early, with
    ``complete`` False, at the last stage that a safe sequence reaches.

    Args:
        field: the chart field.
        path: the hand path (its whole length is planned).
        q0: the initial configuration; stage 0 is its cell.
        stage: stage interval [s].
        step: grid step [rad].
        maps: precomputed stage maps (from :func:`branch_maps`), else computed here.
        starts: :func:`branch_maps`' floods per stage map (when it computes them; 1
            here, the function's own default, kept so that earlier maps and tables
            repeat; the :class:`GlobalReference` controller and the suite's labels use
            ``GlobalConfig.branch_starts``, 20).

    Raises:
        PlanInfeasible: the arm's own cell at t = 0 is not safe.
    """
    all_times = stage_times(path.duration, stage)
    maps = maps or branch_maps(field, path, all_times, q0, step, starts)
    vmax = field.robot.velocity_limit[field.redundant_index]
    window = _window(vmax, stage, step)
    V = _start_values(maps[0], q0[field.redundant_index])
    if not np.isfinite(V).any():
        raise PlanInfeasible("the arm's own cell at t = 0 is not safe (S <= 0): no global plan")
    values, backs = [V], []
    for k, (m_prev, m) in enumerate(itertools.pairwise(maps)):
        w = _window(vmax, float(all_times[k + 1] - all_times[k]), step)
        V_next = np.empty_like(V)
        back = np.empty((*V.shape, 2), dtype=np.intp)
        dp_step(V, m.S, m_prev.S > 0, m.S > 0, int(w[0]), int(w[1]), V_next, back)
        if not np.isfinite(V_next).any():
            break
        V = V_next
        values.append(V)
        backs.append(back)
    cells = _backtrack(values, backs)
    K = len(values)
    Z, Q, S = _cell_values(maps[:K], cells)
    return GlobalPlan(
        all_times[:K], cells, Z, Q, S, float(values[-1][tuple(cells[-1])]), maps[:K], window,
        K == len(all_times),
    )  # fmt: skip


def _cell_values(
    maps: list[AMSIPMap], cells: NDArray[np.intp]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``Z (K, 2)``, ``Q (K, nq)`` and ``S (K,)`` of one cell of each stage's map."""
    Z = np.array([[m.q1[a], m.q2[b]] for m, (a, b) in zip(maps, cells, strict=True)])
    Q = np.array([m.Q[a, b] for m, (a, b) in zip(maps, cells, strict=True)])
    S = np.array([m.S[a, b] for m, (a, b) in zip(maps, cells, strict=True)])
    return Z, Q, S


class PlanPolicy(NamedTuple):
    """The DP's value-to-go over a plan's stage maps: the best way on from every cell.

    Attributes:
        values: ``(K, A, B)`` the largest sum of S from each stage's cell to the plan's
            last stage, over the same moves as the plan's (-inf: no safe way on).
        ahead: ``(K - 1, A, B, 2)`` each cell's best next cell (-1: none).
    """

    values: NDArray[np.float64]
    ahead: NDArray[np.intp]


def plan_policy(plan: GlobalPlan, vmax: NDArray[np.float64], step: float) -> PlanPolicy:
    """The DP run backwards over ``plan.maps``: :func:`dp_step` from stage k + 1 to k.

    The move rule is symmetric (:mod:`multipreview.kernels.planning`), so these are the
    plan's own moves, each stage with its own window (a shorter last stage has a
    smaller one).

    Args:
        plan: a plan of :func:`plan_global` (its maps and stage times).
        vmax: ``(2,)`` the redundant joints' speed limits [rad/s].
        step: the maps' grid step [rad].

    Returns:
        The value-to-go of every cell of every stage, and each cell's best next cell.
    """
    maps, times = plan.maps, plan.times
    last = maps[-1].S
    values = np.empty((len(maps), *last.shape))
    ahead = np.empty((len(maps) - 1, *last.shape, 2), dtype=np.intp)
    values[-1] = np.where(last > 0, last, -np.inf)
    for k in range(len(maps) - 2, -1, -1):
        w = _window(vmax, float(times[k + 1] - times[k]), step)
        here, nxt = maps[k].S, maps[k + 1].S
        dp_step(values[k + 1], here, nxt > 0, here > 0, int(w[0]), int(w[1]), values[k],
                ahead[k])  # fmt: skip
    return PlanPolicy(values, ahead)


def rollout(policy: PlanPolicy, k: int, cell: tuple[int, int]) -> NDArray[np.intp] | None:
    """The best cells from ``cell`` of stage k to the last stage.

    Args:
        policy: the value-to-go (:func:`plan_policy`).
        k: the stage index.
        cell: ``(a, b)`` grid indices in stage k's map.

    Returns:
        ``(K - k, 2)`` the cells, ``cell`` first, whose S sum to ``policy.values[k][cell]``;
        None when the cell has no safe way on (its value is -inf).
    """
    if not np.isfinite(policy.values[k][cell]):
        return None
    cells = [cell]
    for ahead in policy.ahead[k:]:
        a, b = cells[-1]
        cells.append((int(ahead[a, b, 0]), int(ahead[a, b, 1])))
    return np.array(cells, dtype=np.intp)


class GlobalReference(Controller):
    """Tracks the offline DP plan: ``q_ref`` is the plan, interpolated, ``lead`` s ahead."""

    name = "GlobalReference"

    def __init__(
        self,
        path: HandPath,
        field: ChartField,
        gains: Gains | None = None,
        config: GlobalConfig | None = None,
        local: NoPreviewConfig | None = None,
    ) -> None:
        """Set up.

        Args:
            path: the hand path (see :class:`Controller`).
            field: the chart field.
            gains: the control law's gains.
            config: stage, grid, lead and local.
            local: the local method's gradient step (for ``config.local``).
        """
        super().__init__(path, field, gains)
        self.config = config or GlobalConfig()
        self.local = local or NoPreviewConfig()
        self.plan: GlobalPlan | None = None
        self.policy: PlanPolicy | None = None
        self._stage = 0  # the last stage the plan was closed at

    @classmethod
    def from_settings(
        cls, path: HandPath, field: ChartField, settings: ControllerSettings
    ) -> GlobalReference:
        """Build with the ``[controller.global]`` settings."""
        options = settings.options
        return cls(path, field, settings.gains, options.get("global"), options.get("no_preview"))

    def prepare(self, state: ControlState) -> None:
        """Plan the whole path from the current configuration."""
        self.plan = plan_global(
            self.field,
            self.path,
            np.asarray(state.conf.q),
            self.config.stage,
            np.radians(self.config.step_deg),
            starts=self.config.branch_starts,
        )
        vmax = self.field.robot.velocity_limit[self.field.redundant_index]
        step = np.radians(self.config.step_deg)
        self.policy = plan_policy(self.plan, vmax, step) if self.config.replan else None
        self._stage = 0

    def _close_loop(self, state: ControlState) -> None:
        """``replan``: at a stage time, the rest of the plan from the arm's own cell."""
        plan, policy = self.plan, self.policy
        if plan is None or policy is None:
            return
        k = int(np.searchsorted(plan.times, state.t + 1e-9, side="right")) - 1
        if k <= self._stage or k >= len(plan.times) - 1:
            return
        self._stage = k
        cell = plan.maps[k].cell(np.asarray(state.conf.q)[self.field.redundant_index])
        ahead = rollout(policy, k, cell)
        if ahead is None:
            return
        cells = np.vstack([plan.cells[:k], ahead])
        Z, Q, S = _cell_values(plan.maps, cells)
        self.plan = plan._replace(cells=cells, Z=Z, Q=Q, S=S, value=float(S.sum()))

    def reference(self, state: ControlState) -> ControlOutput:
        """The plan's redundant values at ``t + lead`` (plus the local step, ``config.local``)."""
        if self.plan is None:
            self.prepare(state)
        self._close_loop(state)
        assert self.plan is not None
        q = np.asarray(state.conf.q)
        if state.t > self.plan.times[-1] + 1e-9 and state.t < self.path.duration:
            return ControlOutput(
                q.copy(),
                stop=f"infeasible: the global plan ends at t = {self.plan.times[-1]:.2f} s; no "
                "safe cell reached by a safe move on the arm's branch after it",
            )  # fmt: skip
        tt = min(state.t + self.config.lead, float(self.plan.times[-1]))
        z = np.array([np.interp(tt, self.plan.times, self.plan.Z[:, k]) for k in range(2)])
        q_ref = q.copy()
        q_ref[self.field.redundant_index] = z
        q_ref = with_local_step(q_ref, self.config.local, self.field, self.path, state, self.local)
        k = int(np.searchsorted(self.plan.times, tt))
        k = min(k, len(self.plan.times) - 1)
        return ControlOutput(q_ref, self.plan.Q[k : k + 1], np.array([k]), self.plan.S[k : k + 1])
