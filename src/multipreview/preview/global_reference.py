"""The global reference: offline dynamic programming over the whole known path.

The "global method" the paper puts above multi preview (Sec. 1, 4): with the
whole path known in advance, choose the redundant-joint values at stage times
``t_k = k * stage`` to maximise the sum of S, under the same reachability (each
redundant joint moves at most its speed limit times the stage interval), on a
grid of the redundant joints. It bounds what an on-line controller can reach on
the same grid.

The stage maps are maps of the arm's own inverse-kinematics branch: each is
flooded from a configuration of the previous one, so that the plan is one that
null-space motion can follow.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import NDArray

from multipreview.config import check_fields, require
from multipreview.distribution import AMSIPMap, amsip_map
from multipreview.errors import MultipreviewError
from multipreview.field import ChartField
from multipreview.path import HandPath
from multipreview.preview.base import (
    Controller,
    ControllerSettings,
    ControlOutput,
    ControlState,
    Gains,
)


@dataclass(frozen=True)
class GlobalConfig:
    """Settings of :class:`GlobalReference` (the scenario's ``[controller.global]`` table).

    Attributes:
        stage: DP stage interval [s].
        step_deg: grid step [deg].
        lead: the plan is followed this far ahead of the current time [s].
    """

    stage: float = 1.0
    step_deg: float = 2.0
    lead: float = 0.5

    def __post_init__(self) -> None:
        check_fields(self)
        require(self.stage > 0, self, "stage", "> 0 [s]", self.stage)
        require(0 < self.step_deg <= 30, self, "step_deg", "in (0, 30] [deg]", self.step_deg)
        require(self.lead >= 0, self, "lead", ">= 0 [s]", self.lead)


class GlobalPlan(NamedTuple):
    """The DP's result.

    Attributes:
        times: ``(K,)`` stage times [s].
        cells: ``(K, 2)`` chosen grid cells.
        Z: ``(K, 2)`` their redundant joint values [rad].
        Q: ``(K, nq)`` their configurations [rad].
        S: ``(K,)`` their S.
        value: the sum of S (the DP optimum).
        maps: the stage maps.
        window: ``(2,)`` reachable cells per stage along each redundant joint.
    """

    times: NDArray[np.float64]
    cells: NDArray[np.intp]
    Z: NDArray[np.float64]
    Q: NDArray[np.float64]
    S: NDArray[np.float64]
    value: float
    maps: list[AMSIPMap]
    window: NDArray[np.intp]


def _box_max(V: NDArray[np.float64], wa: int, wb: int) -> NDArray[np.float64]:
    """Max of V over the box of half-widths (wa, wb) around each cell (-inf outside)."""
    P = np.pad(V, ((wa, wa), (wb, wb)), constant_values=-np.inf)
    M = sliding_window_view(P, 2 * wa + 1, axis=0).max(axis=-1)
    return np.asarray(sliding_window_view(M, 2 * wb + 1, axis=1).max(axis=-1))


def branch_maps(
    field: ChartField,
    path: HandPath,
    times: NDArray[np.float64],
    q0: NDArray[np.float64],
    step: float,
) -> list[AMSIPMap]:
    """Maps of one IK branch at each time, each flooded from the previous map's best cell."""
    maps: list[AMSIPMap] = []
    seeds = q0[None, :]
    red = field.redundant_index
    for t in times:
        target = path.target(float(t))
        # the first of the previous map's best cells whose configuration continues here
        sol = field.configurations(seeds[:, red], target, seeds)
        ok = np.flatnonzero(sol.converged)
        m = amsip_map(field, target, step=step, starts=[sol.Q[ok[0]] if ok.size else seeds[0]])
        maps.append(m)
        if np.isfinite(m.S).any():
            flat = np.argsort(-m.S, axis=None)[:10]
            cells = np.stack(np.unravel_index(flat, m.S.shape), axis=1)
            cells = cells[np.isfinite(m.S[cells[:, 0], cells[:, 1]])]
            seeds = np.ascontiguousarray(m.Q[cells[:, 0], cells[:, 1]])
    return maps


def plan_global(
    field: ChartField,
    path: HandPath,
    q0: NDArray[np.float64],
    stage: float = 1.0,
    step: float = np.radians(2.0),
    maps: list[AMSIPMap] | None = None,
) -> GlobalPlan:
    """Dynamic programming over stage maps: the reachable grid sequence of largest sum of S.

    Args:
        field: the chart field.
        path: the hand path (its whole length is planned).
        q0: the initial configuration; stage 0 is its cell.
        stage: stage interval [s].
        step: grid step [rad].
        maps: precomputed stage maps (from :func:`branch_maps`), else computed here.

    Raises:
        MultipreviewError: no sequence of feasible cells exists.
    """
    times = np.arange(0.0, path.duration + 1e-9, stage)
    maps = maps or branch_maps(field, path, times, q0, step)
    chart = field.chart
    empty = [k for k, m in enumerate(maps) if not np.isfinite(m.S).any()]
    if empty:  # the branch ends: plan up to the last stage with a feasible cell
        times, maps = times[: empty[0]], maps[: empty[0]]
    if len(maps) == 0:
        raise MultipreviewError("no feasible cell at t = 0 on the arm's branch: no global plan")
    vmax = chart.robot.velocity_limit[chart.redundant_index]
    # the speed limit over one stage, plus one cell for snapping to the grid
    window = np.ceil(vmax * stage / step).astype(np.intp) + 1
    m0 = maps[0]
    z0 = q0[chart.redundant_index]
    a0 = int(np.argmin(np.abs(m0.q1 - z0[0])))
    b0 = int(np.argmin(np.abs(m0.q2 - z0[1])))
    V = np.full(m0.S.shape, -np.inf)
    V[a0, b0] = m0.S[a0, b0] if np.isfinite(m0.S[a0, b0]) else 0.0
    values = [V]
    for m in maps[1:]:
        V = m.S + _box_max(V, int(window[0]), int(window[1]))
        values.append(V)
    if not np.isfinite(V).any():
        raise MultipreviewError("no sequence of feasible cells along the path: no global plan")
    last = np.unravel_index(int(np.argmax(V)), V.shape)
    cells: list[tuple[int, int]] = [(int(last[0]), int(last[1]))]
    for V_prev in reversed(values[:-1]):
        a, b = cells[-1]
        wa, wb = int(window[0]), int(window[1])
        lo_a, lo_b = max(0, a - wa), max(0, b - wb)
        box = V_prev[lo_a : a + wa + 1, lo_b : b + wb + 1]
        i, j = np.unravel_index(int(np.argmax(box)), box.shape)
        cells.append((lo_a + int(i), lo_b + int(j)))
    cells = cells[::-1]
    C = np.array(cells, dtype=np.intp)
    Z = np.array([[m.q1[a], m.q2[b]] for m, (a, b) in zip(maps, cells, strict=True)])
    Q = np.array([m.Q[a, b] for m, (a, b) in zip(maps, cells, strict=True)])
    S = np.array([m.S[a, b] for m, (a, b) in zip(maps, cells, strict=True)])
    return GlobalPlan(times, C, Z, Q, S, float(values[-1][cells[-1]]), maps, window)


class GlobalReference(Controller):
    """Tracks the offline DP plan: ``q_ref`` is the plan, interpolated, ``lead`` s ahead."""

    name = "GlobalReference"

    def __init__(
        self,
        path: HandPath,
        field: ChartField,
        gains: Gains | None = None,
        config: GlobalConfig | None = None,
    ) -> None:
        """Args: path, field, gains: see :class:`Controller`; config: stage, grid, lead."""
        super().__init__(path, field, gains)
        self.config = config or GlobalConfig()
        self.plan: GlobalPlan | None = None

    @classmethod
    def from_settings(
        cls, path: HandPath, field: ChartField, settings: ControllerSettings
    ) -> GlobalReference:
        """Build with the ``[controller.global]`` settings."""
        return cls(path, field, settings.gains, settings.options.get("global"))

    def prepare(self, state: ControlState) -> None:
        """Plan the whole path from the current configuration."""
        self.plan = plan_global(
            self.field,
            self.path,
            np.asarray(state.conf.q),
            self.config.stage,
            np.radians(self.config.step_deg),
        )

    def reference(self, state: ControlState) -> ControlOutput:
        """The plan's redundant values at ``t + lead``."""
        if self.plan is None:
            self.prepare(state)
        assert self.plan is not None
        q = np.asarray(state.conf.q)
        if state.t > self.plan.times[-1] + 1e-9 and state.t < self.path.duration:
            return ControlOutput(
                q.copy(),
                stop=f"the global plan ends at t = {self.plan.times[-1]:.2f} s: no feasible cell "
                "on the arm's branch after it",
            )  # fmt: skip
        tt = min(state.t + self.config.lead, float(self.plan.times[-1]))
        z = np.array([np.interp(tt, self.plan.times, self.plan.Z[:, k]) for k in range(2)])
        q_ref = q.copy()
        q_ref[self.field.redundant_index] = z
        k = int(np.searchsorted(self.plan.times, tt))
        k = min(k, len(self.plan.times) - 1)
        return ControlOutput(q_ref, self.plan.Q[k : k + 1], np.array([k]), self.plan.S[k : k + 1])
