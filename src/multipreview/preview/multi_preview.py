"""Single and multi preview (paper Sec. 4-5, Fig. 3; formulation Sec. 5).

Each control period:

1. every imaginary manipulator (a living GA population at ``t + i T``) evolves
   towards its moving target;
2. each future time gets its candidates: the local optimum of the arm's own basin
   (climbed from the last one), then the GA's peaks, all with S > 0, one per arm
   *shape* (link-tip positions), not per joint vector;
3. the sequence selection of Fig. 3 (:mod:`.sequence`) picks the best safe
   sequence, each move checked along the motion the arm will make
   (:mod:`.transition`); a move to another basin that fails in a straight line is
   tried through one waypoint of the living population (basin switching);
4. the reference ``q_ref`` is the first member of the chosen sequence (``blend =
   "first"``, Fig. 3's narrative) or the weighted mean of its members (``"mean"``,
   Eq. 27 with weights), the mean used only where it is itself safe to reach.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from multipreview.chart import HandTarget
from multipreview.config import check_fields, require
from multipreview.field import ChartField
from multipreview.ga import GAConfig, GeneticAlgorithm, Peak
from multipreview.kinematics import tip_positions
from multipreview.path import HandPath
from multipreview.preview.base import (
    Controller,
    ControllerSettings,
    ControlOutput,
    ControlState,
    Gains,
)
from multipreview.preview.budget import budget_turns
from multipreview.preview.no_preview import NoPreviewConfig, gradient_reference, with_local_step
from multipreview.preview.sequence import SequenceChoice, select_sequence
from multipreview.preview.transition import TransitionCheck, TransitionConfig

#: Reference blends: the first member of the chosen sequence, or the weighted mean.
BLENDS = ("first", "mean")

#: With no safe sequence: fall back to the local method for the period, or stop the hand.
NO_SEQUENCE = ("local", "stop")
#: How the future times are spaced (:meth:`MultiPreview.future_times`).
HORIZONS = ("fixed", "path")


@dataclass(frozen=True)
class PreviewConfig:
    """Settings of the preview controllers (the scenario's ``[controller.preview]`` table).

    Attributes:
        previews: p, the number of future times (paper: 3; SinglePreview: 1).
        interval: T, the preview interval [s] (paper: 3 s).
        weights: w_i of Eq. 27, summing to 1 (default 1/p; used by ``blend = "mean"``).
        generations: GA generations per control period ("1-step GA": 1).
        candidates: candidates per future time entering the sequence selection.
        reevaluate_every: re-evaluate the living populations every this many periods
            (in between, children only; see :meth:`GeneticAlgorithm.step`).
        blend: ``"first"`` or ``"mean"`` (see the module docstring).
        shape_tolerance: candidates whose link tips all lie within this of a better
            one's are the same arm shape [m].
        waypoints: waypoints of the living population tried for a basin switch
            (0: straight moves only).
        max_step_deg: transition check, first spacing [deg] (:class:`TransitionConfig`).
        min_step_deg: transition check, finest spacing [deg].
        on_no_sequence: ``"local"``: with no safe sequence, steer this period as the
            local method does (NoPreview's gradient, the safety term and the monitor
            still acting) and record a ``fallback`` event; ``"stop"``: stop the hand.
        horizon: ``"fixed"``: ``t_i = t + i T`` (the paper); ``"path"``: the interval
            is ``min(T, (duration - t) / p)``, so that the previews span at most the
            rest of the path (on a path shorter than ``p T`` every fixed preview past
            its end looks at the end's target).
        local: a departure from Eq. 27 (0: the paper's law): add this many times the
            local method's step ``gain * grad S`` at the present configuration
            (NoPreview's, ``[controller.no_preview]``) to ``q_ref``, so that the
            preview chooses where to go and the local gradient climbs where the arm
            is (alone, the attraction holds an arm that starts inside ``d_s`` at the
            safety term's barrier). Default 1: on the suite of 2026-12-15 it raised
            mean S (full) over ``local = 0`` on 99 of 101 scenes, for single and for
            multi preview (README, "Reproducing the paper").
        rotate: a work budget: each period only one GA steps (GA ``n mod p`` at period
            n), and the others' peaks are those of their last step (found at a target
            at most ``p - 1`` periods old; the transition checks re-solve every
            checked point at its own time). Cuts the GAs' work per period by p; each GA
            re-evaluates every ``reevaluate_every`` of its own steps.
        rows: a work budget (0: off): the chart + S rows a period may spend. The
            GAs step in turn while the period's estimated rows (each GA's at its
            last step of the same kind, re-evaluating or not; the rest at the last
            period's) stay within it, at least one a period (:mod:`.budget`); the
            others keep their last peaks, as with ``rotate``. The climbs, the held
            joints and the transition checks are never cut, so a period spends more
            when they alone exceed the budget, and the estimate can be exceeded.
    """

    previews: int = 3
    interval: float = 3.0
    weights: tuple[float, ...] | None = None
    generations: int = 1
    candidates: int = 6
    reevaluate_every: int = 10
    blend: str = "first"
    shape_tolerance: float = 0.02
    waypoints: int = 4
    max_step_deg: float = 5.0
    min_step_deg: float = 0.25
    on_no_sequence: str = "local"
    horizon: str = "fixed"
    local: float = 1.0
    rotate: bool = False
    rows: int = 0

    def __post_init__(self) -> None:
        check_fields(self)
        require(self.previews >= 1, self, "previews", ">= 1", self.previews)
        require(self.interval > 0, self, "interval", "> 0 [s]", self.interval)
        require(self.generations >= 0, self, "generations", ">= 0", self.generations)
        require(self.candidates >= 1, self, "candidates", ">= 1", self.candidates)
        require(self.reevaluate_every >= 1, self, "reevaluate_every", ">= 1", self.reevaluate_every)
        require(self.blend in BLENDS, self, "blend", f"one of {BLENDS}", self.blend)
        require(self.local >= 0, self, "local", ">= 0", self.local)
        require(self.horizon in HORIZONS, self, "horizon", f"one of {HORIZONS}", self.horizon)
        ok = self.on_no_sequence in NO_SEQUENCE
        require(ok, self, "on_no_sequence", f"one of {NO_SEQUENCE}", self.on_no_sequence)
        require(
            self.shape_tolerance >= 0, self, "shape_tolerance", ">= 0 [m]", self.shape_tolerance
        )
        require(self.waypoints >= 0, self, "waypoints", ">= 0", self.waypoints)
        require(self.rows >= 0, self, "rows", ">= 0 (0: no budget)", self.rows)
        both = self.rotate and self.rows > 0
        require(not both, self, "rows", "0 with rotate = true (one budget or the other)", self.rows)
        self.transition_config()  # validates the check's resolution
        if self.weights is not None:
            w = np.asarray(self.weights, dtype=float)
            ok = bool(w.shape == (self.previews,) and np.all(w >= 0) and abs(w.sum() - 1) <= 1e-9)
            require(
                bool(ok),
                self,
                "weights",
                f"{self.previews} numbers >= 0 summing to 1",
                self.weights,
            )

    def weight_vector(self) -> NDArray[np.float64]:
        """``(p,)`` the weights (1/p each by default)."""
        if self.weights is None:
            return np.full(self.previews, 1.0 / self.previews)
        return np.asarray(self.weights, dtype=float)

    def transition_config(self) -> TransitionConfig:
        """The transition check's resolution."""
        return TransitionConfig(self.max_step_deg, self.min_step_deg)


class PeriodRows(NamedTuple):
    """The chart + S rows of the last period (the field's work counter).

    Attributes:
        ga: rows of the GAs' steps (their generations and hill-valley tests).
        other: the rest: climbs, held joints, transition checks, waypoints, blend.
    """

    ga: int
    other: int


class Stage(NamedTuple):
    """The candidates at one future time.

    Attributes:
        t: the future time [s].
        candidates: the arm's own basin (``"own"``), the arm's redundant joints held
            (``"hold"``), then the GA's peaks (``"peak"``); those with S > 0, one
            per arm shape.
        kinds: ``"own"``, ``"hold"`` or ``"peak"`` for each candidate.
    """

    t: float
    candidates: list[Peak]
    kinds: list[str]


def unique_shapes(tips: NDArray[np.float64], tolerance: float) -> list[int]:
    """Indices of the first configuration of each distinct arm shape.

    Two configurations have one shape when all their link tips lie within
    ``tolerance`` [m] of each other (joint-space copies: aligned axes, 2 pi turns).

    Args:
        tips: ``(N, n, 3)`` each configuration's link tips [m] (:func:`tip_positions`).
        tolerance: [m].
    """
    apart = np.linalg.norm(tips[:, None] - tips[None, :], axis=-1).max(axis=-1) > tolerance
    kept: list[int] = []
    for i in range(tips.shape[0]):
        if apart[i, kept].all():
            kept.append(i)
    return kept


class MultiPreview(Controller):
    """p imaginary manipulators at t + i T (i = 1..p), each a living GA population.

    See the module docstring for one period's work. Reachability is checked on all
    joints (a peak on another inverse-kinematics branch cannot be reached by
    null-space motion) and safety along the modelled motion, not only at the
    members; the arm's own basin is always a candidate, so that staying is one of
    the sequences, as S_0's continuation is in Fig. 3.
    """

    name = "MultiPreview"

    def __init__(
        self,
        path: HandPath,
        field: ChartField,
        gains: Gains | None = None,
        config: PreviewConfig | None = None,
        ga: GAConfig | None = None,
        local: NoPreviewConfig | None = None,
    ) -> None:
        """Set up the p GAs.

        Args:
            path: the hand path.
            field: the chart field (shared evaluator).
            gains: control gains.
            config: preview settings (p, T, weights, blend, ...).
            ga: GA parameters (seed i is added for the i-th GA).
            local: the local method's settings, for the fallback.
        """
        super().__init__(path, field, gains)
        self.config = config or PreviewConfig()
        self.local = local or NoPreviewConfig()
        cfg = ga or GAConfig()
        self.previews, self.interval = self.config.previews, self.config.interval
        self.weights = self.config.weight_vector()
        self.gas = [
            GeneticAlgorithm(field, dataclasses.replace(cfg, seed=cfg.seed + i))
            for i in range(self.previews)
        ]
        self.reach = self.robot.velocity_limit * self.interval
        #: the GAs' Newton cap, for the transition checks and the waypoints
        self._field = field.with_iterations(cfg.ik_iterations)
        self.transitions = TransitionCheck(
            self._field, path, self.gains.K_v, self.config.transition_config()
        )
        self._local: list[Peak | None] = [None] * self.previews
        self._via: dict[int, NDArray[np.float64]] = {}
        self._peaks: list[list[Peak] | None] = [None] * self.previews
        self._ga_steps = [0] * self.previews
        self._reset_budget()
        self._tip_data = self.robot.model.createData()  # the shapes' kinematics

    @classmethod
    def from_settings(
        cls, path: HandPath, field: ChartField, settings: ControllerSettings
    ) -> MultiPreview:
        """Build with the ``[controller.preview]``, ``[ga]``, ``[controller.no_preview]`` tables."""
        opts = settings.options
        return cls(
            path, field, settings.gains, opts.get("preview"), settings.ga, opts.get("no_preview")
        )

    def future_times(self, t: float) -> NDArray[np.float64]:
        """``t_i* = t + i T``, i = 1..p (``horizon = "path"``: T capped by the rest / p)."""
        T = self.interval
        if self.config.horizon == "path":
            T = min(T, max(self.path.duration - t, 0.0) / self.previews)
        return np.asarray(t + T * np.arange(1, self.previews + 1), dtype=float)

    def prepare(self, state: ControlState) -> None:
        """Converge each GA at its first future time, restarted from its seed.

        A controller reset for a second run repeats the run of a new one.
        """
        self._local = [None] * self.previews
        self._peaks = [None] * self.previews
        self._ga_steps = [0] * self.previews
        self._reset_budget()
        for ga, tf in zip(self.gas, self.future_times(state.t), strict=True):
            ga.restart()
            ga.solve(self.path.target(float(tf)))

    @property
    def period_rows(self) -> PeriodRows:
        """The last :meth:`reference`'s rows, in the GAs and outside them.

        Measured by :meth:`reference` (a period); :meth:`stages` called alone adds its
        GA rows to the next measurement.
        """
        return PeriodRows(self._period_ga_rows, self._other_rows)

    def _reset_budget(self) -> None:
        """The work budget's state: the GA first in turn and the last measured rows."""
        self._turn = 0
        #: each GA's rows at its last step that did not / did re-evaluate its population
        self._ga_rows = [[0, 0] for _ in range(self.previews)]
        self._other_rows = 0  # the last period's rows outside the GAs' steps
        self._period_ga_rows = 0

    def _fresh(self, i: int) -> bool:
        """Whether GA i's next step re-evaluates its population (every ``reevaluate_every``)."""
        return self._ga_steps[i] % self.config.reevaluate_every == 0

    def ga_estimates(self) -> list[int]:
        """``(p,)`` each GA's rows at its next step, as its last step of the same kind.

        A step that re-evaluates the population costs a population more; a kind not
        seen yet takes the other kind's rows.
        """
        out = []
        for i, (plain, fresh) in enumerate(self._ga_rows):
            same, other = (fresh, plain) if self._fresh(i) else (plain, fresh)
            out.append(same or other)
        return out

    def _due(self) -> frozenset[int]:
        """The GAs that step this period (all, or in turn under ``rotate`` / ``rows``)."""
        every = frozenset(range(self.previews))
        if not (self.config.rotate or self.config.rows):
            return every
        turn = self._turn
        if any(peaks is None for peaks in self._peaks):  # the first period: all step
            self._turn = (turn + 1) % self.previews
            return every
        budget = -math.inf if self.config.rotate else self.config.rows  # rotate: one GA
        turns = budget_turns(turn, self.ga_estimates(), self._other_rows, budget)
        self._turn = turns.next_turn
        return frozenset(turns.due)

    def _own_basin(self, i: int, prev: Peak, target: HandTarget) -> Peak:
        """The local optimum of the arm's own basin at ``t_i*``, climbed from the last one.

        The last one is used if it still continues the previous stage's (within
        reach on every joint), else the climb starts from the previous stage's.
        ``target`` is the hand target at ``t_i*``.
        """
        ga = self.gas[i]
        last = self._local[i]
        near = last is not None and bool(np.all(np.abs(last.q - prev.q) <= self.reach))
        local = ga.climb(last if near and last is not None else prev, target, h=0.02)
        if not np.isfinite(local.S) and near:  # the last one lost: start from the previous
            local = ga.climb(prev, target, h=0.02)
        self._local[i] = local if np.isfinite(local.S) else None
        return local

    def stages(self, state: ControlState) -> list[Stage]:
        """Step the GAs and gather each future time's candidates (module docstring, 2)."""
        q = np.asarray(state.conf.q)
        prev = Peak(q[self.field.redundant_index].copy(), q.copy(), -np.inf)  # the arm itself
        hold = prev
        out = []
        due = self._due()
        for i, tf in enumerate(self.future_times(state.t)):
            target = self.path.target(float(tf))
            peaks = self._ga_peaks(i, target, due)
            local = self._own_basin(i, prev, target)
            if np.isfinite(local.S):
                prev = local
            held = self._field.solve_from(hold.z, target, hold.q)
            if np.isfinite(held.S[0]):
                hold = Peak(hold.z, held.Q[0], float(held.S[0]))
            pool = [(local, "own"), (hold, "hold")] + [(p, "peak") for p in peaks]
            pool = [(c, k) for c, k in pool if c.S > 0]
            keep: list[int] = []
            if pool:
                Q = np.array([c.q for c, _ in pool])
                tips = tip_positions(self.robot, Q, self._tip_data)
                keep = unique_shapes(tips, self.config.shape_tolerance)[: self.config.candidates]
            out.append(Stage(float(tf), [pool[j][0] for j in keep], [pool[j][1] for j in keep]))
        return out

    def _ga_peaks(self, i: int, target: HandTarget, due: frozenset[int]) -> list[Peak]:
        """GA i's peaks: stepped at ``target`` if due (or it has none yet), else its last."""
        last = self._peaks[i]
        if last is not None and i not in due:
            return last
        # re-evaluate every reevaluate_every of this GA's own steps (= periods unbudgeted)
        fresh = self._fresh(i)
        self._ga_steps[i] += 1
        before = self.field.evaluations
        self._peaks[i] = self.gas[i].step(target, self.config.generations, fresh).peaks
        rows = self.field.evaluations - before
        self._ga_rows[i][int(fresh)] = rows
        self._period_ga_rows += rows
        return self._peaks[i] or []

    def _move_safe(self, state: ControlState, stages: list[Stage], k: int, a: int, b: int) -> bool:
        """The transition predicate of the selection: stage k-1's candidate a -> stage k's b."""
        q_b, t_b = stages[k].candidates[b].q, stages[k].t
        if k == 0:
            q = np.asarray(state.conf.q)
            if self.transitions.safe(q, state.t, q_b, t_b):
                return True
            via = self._waypoint(state, q_b, t_b)
            if via is not None:
                self._via[b] = via
            return via is not None
        prev = stages[k - 1]
        return self.transitions.safe(prev.candidates[a].q, prev.t, q_b, t_b)

    def _waypoint(
        self, state: ControlState, q_b: NDArray[np.float64], t_b: float
    ) -> NDArray[np.float64] | None:
        """Basin switching: a configuration of the living population to pass through.

        The first GA's feasible individuals, nearest first (joint distance q -> w -> q_b
        in the redundant joints), solved at the halfway time; the first one with both
        moves safe is returned, or None.
        """
        P = self.gas[0].population
        if self.config.waypoints == 0 or P is None:
            return None
        q, red = np.asarray(state.conf.q), self.field.redundant_index
        t_w = 0.5 * (state.t + t_b)
        ok = np.flatnonzero(P.S > 0)
        cost = np.abs(P.Z[ok] - q[red]).sum(axis=1) + np.abs(P.Z[ok] - q_b[red]).sum(axis=1)
        for i in ok[np.argsort(cost, kind="stable")][: self.config.waypoints]:
            w = self._field.solve_from(P.Z[i], self.path.target(t_w), P.Q[i])
            if not w.S[0] > 0:
                continue
            q_w = w.Q[0]
            if self.transitions.safe(q, state.t, q_w, t_w) and self.transitions.safe(
                q_w, t_w, q_b, t_b
            ):
                return np.asarray(q_w)
        return None

    def select(self, state: ControlState, stages: list[Stage]) -> SequenceChoice:
        """Fig. 3: the best safe sequence over the stages' candidates."""
        self._via = {}
        stage_S = [[c.S for c in s.candidates] for s in stages]
        return select_sequence(stage_S, lambda k, a, b: self._move_safe(state, stages, k, a, b))

    def blend(
        self,
        state: ControlState,
        chosen: NDArray[np.float64],
        first_via: NDArray[np.float64] | None,
    ) -> NDArray[np.float64]:
        """``q_ref``: the first member (or its waypoint), or the weighted mean where safe."""
        q, red = np.asarray(state.conf.q), self.field.redundant_index
        q_ref = q.copy()
        q_ref[red] = (chosen[0] if first_via is None else first_via)[red]
        if self.config.blend == "mean" and first_via is None and len(chosen) > 1:
            w = self.weights[: len(chosen)] / self.weights[: len(chosen)].sum()
            z = w @ chosen[:, red]
            t1 = float(self.future_times(state.t)[0])
            m = self._field.solve_from(z, self.path.target(t1), chosen[0])
            if m.S[0] > 0 and self.transitions.safe(q, state.t, m.Q[0], t1):
                q_ref[red] = z
        return q_ref

    def reference(self, state: ControlState) -> ControlOutput:
        """Step the GAs, select the sequence, and form ``q_ref`` (Eq. 27-28).

        Also measures the period's chart + S rows outside the GAs' steps, for the
        work budget's next estimate.
        """
        before = self.field.evaluations
        self._period_ga_rows = 0
        out = self._preview(state)
        self._other_rows = self.field.evaluations - before - self._period_ga_rows
        return out

    def _preview(self, state: ControlState) -> ControlOutput:
        """:meth:`reference` without the work budget's measurement."""
        q = np.asarray(state.conf.q)
        stages = self.stages(state)
        choice = self.select(state, stages)
        if not choice.found:
            imaginary = np.array(
                [s.candidates[0].q if s.candidates else q * np.nan for s in stages]
            )
            reason = f"no safe reachable sequence of imaginary manipulators at t = {state.t:.2f} s"
            local = self.config.on_no_sequence == "local"
            q_ref = gradient_reference(self.field, self.path, state, self.local) if local else q
            return ControlOutput(
                q_ref.copy(),
                imaginary,
                np.full(self.previews, -1),
                np.full(self.previews, np.nan),
                stop="" if local else reason,
                fallback=reason if local else "",
            )
        seq = list(choice.indices)
        chosen = np.array([stages[i].candidates[j].q for i, j in enumerate(seq)])
        q_ref = self.blend(state, chosen, self._via.get(seq[0]))
        q_ref = with_local_step(q_ref, self.config.local, self.field, self.path, state, self.local)
        pad = self.previews - len(seq)
        return ControlOutput(
            q_ref,
            np.vstack([chosen, np.full((pad, q.size), np.nan)]),
            np.array(seq + [-1] * pad),
            np.array([stages[i].candidates[j].S for i, j in enumerate(seq)] + [np.nan] * pad),
        )


class SinglePreview(MultiPreview):
    """One imaginary manipulator at t + T (the authors' earlier method [5])."""

    name = "SinglePreview"

    def __init__(
        self,
        path: HandPath,
        field: ChartField,
        gains: Gains | None = None,
        config: PreviewConfig | None = None,
        ga: GAConfig | None = None,
        local: NoPreviewConfig | None = None,
    ) -> None:
        """As :class:`MultiPreview` with p = 1 (``config.previews`` and weights ignored)."""
        cfg = dataclasses.replace(config or PreviewConfig(), previews=1, weights=None)
        super().__init__(path, field, gains, cfg, ga, local)
