"""Single and multi preview (paper Sec. 4-5, Fig. 3; formulation Sec. 5)."""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from multipreview.chart import IKStatus
from multipreview.config import check_fields, require
from multipreview.field import ChartField
from multipreview.ga import GAConfig, GeneticAlgorithm, Peak
from multipreview.path import HandPath
from multipreview.preview.base import (
    Controller,
    ControllerSettings,
    ControlOutput,
    ControlState,
    Gains,
)


@dataclass(frozen=True)
class PreviewConfig:
    """Settings of the preview controllers (the scenario's ``[controller.preview]`` table).

    Attributes:
        previews: p, the number of future times (paper: 3; SinglePreview: 1).
        interval: T, the preview interval [s] (paper: 3 s).
        weights: w_i of Eq. 27, summing to 1 (default 1/p).
        generations: GA generations per control period ("1-step GA": 1).
        candidates: peaks per future time entering the sequence selection.
        reevaluate_every: re-evaluate the living populations every this many periods
            (in between, children only; see :meth:`GeneticAlgorithm.step`).
    """

    previews: int = 3
    interval: float = 3.0
    weights: tuple[float, ...] | None = None
    generations: int = 1
    candidates: int = 6
    reevaluate_every: int = 10

    def __post_init__(self) -> None:
        check_fields(self)
        require(self.previews >= 1, self, "previews", ">= 1", self.previews)
        require(self.interval > 0, self, "interval", "> 0 [s]", self.interval)
        require(self.generations >= 0, self, "generations", ">= 0", self.generations)
        require(self.candidates >= 1, self, "candidates", ">= 1", self.candidates)
        require(self.reevaluate_every >= 1, self, "reevaluate_every", ">= 1", self.reevaluate_every)
        if self.weights is not None:
            w = np.asarray(self.weights, dtype=float)
            ok = w.shape == (self.previews,) and np.all(w >= 0) and abs(w.sum() - 1.0) <= 1e-9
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


class MultiPreview(Controller):
    """p imaginary manipulators at t + i T (i = 1..p), each a living GA population.

    Every control period each GA evolves ``generations`` generations towards its
    moving target r_d(t + i T). The sequence selection of Fig. 3 then runs over
    their peaks: a sequence ``q(t) -> x_1 -> ... -> x_p`` is *reachable* when each
    step moves every joint by at most its speed limit times T, and *safe* when
    every member has S > 0; the best reachable safe sequence (largest sum of S)
    gives ``q_ref = sum_i w_i x_i`` (Eq. 27 with weights). With none, the hand is
    stopped and the reason reported.

    Candidates per future time: the GA's peaks, and the local optimum of the arm's
    own basin there (climbed from the last one, from q(t) at the start), so that
    staying in the current basin is always among the sequences, as S_0's
    continuation is in Fig. 3.

    Two departures from the formulation's reachability, both for the same reason
    (the arm moves towards the members in a straight line of the redundant joints):

    - the speed limit is checked on *all* joints: a peak on another
      inverse-kinematics branch (elbow or wrist flipped) has reachable redundant
      values but cannot be reached by null-space motion;
    - the move itself must be safe: S > 0 at 3 points along the straight line in
      the redundant joints, at the interpolated times. Safe members with a
      collision between them are not a safe sequence (on the PA10 scene the best
      peaks lie on both sides of collision regions).
    """

    name = "MultiPreview"

    def __init__(
        self,
        path: HandPath,
        field: ChartField,
        gains: Gains | None = None,
        config: PreviewConfig | None = None,
        ga: GAConfig | None = None,
    ) -> None:
        """Set up the p GAs.

        Args:
            path: the hand path.
            field: the chart field (shared evaluator).
            gains: control gains.
            config: preview settings (p, T, weights, ...).
            ga: GA parameters (seed i is added for the i-th GA).
        """
        super().__init__(path, field, gains)
        self.config = config or PreviewConfig()
        cfg = ga or GAConfig()
        self.previews, self.interval = self.config.previews, self.config.interval
        self.weights = self.config.weight_vector()
        self.gas = [
            GeneticAlgorithm(field, dataclasses.replace(cfg, seed=cfg.seed + i))
            for i in range(self.previews)
        ]
        self.reach = self.robot.velocity_limit * self.interval
        self._steps = 0
        #: the GAs' Newton cap, for the transition checks and the own-basin climbs
        self._field = field.with_iterations(cfg.ik_iterations)
        self._local: list[Peak | None] = [None] * self.previews

    @classmethod
    def from_settings(
        cls, path: HandPath, field: ChartField, settings: ControllerSettings
    ) -> MultiPreview:
        """Build with the ``[controller.preview]`` and ``[ga]`` settings."""
        return cls(path, field, settings.gains, settings.options.get("preview"), settings.ga)

    def future_times(self, t: float) -> NDArray[np.float64]:
        """``t_i* = t + i T``, i = 1..p."""
        return np.asarray(t + self.interval * np.arange(1, self.previews + 1), dtype=float)

    def prepare(self, state: ControlState) -> None:
        """Converge each GA at its first future time, from a new population."""
        self._steps = 0
        self._local = [None] * self.previews
        for ga, tf in zip(self.gas, self.future_times(state.t), strict=True):
            ga.solve(self.path.target(float(tf)), fresh=True)

    def transition_safe(
        self, q_from: NDArray[np.float64], t_from: float, q_to: NDArray[np.float64], t_to: float
    ) -> bool:
        """Speed-reachable on every joint, and S > 0 at 3 points of the straight move."""
        if np.any(np.abs(q_to - q_from) > self.reach * (t_to - t_from) / self.interval + 1e-12):
            return False
        red = self.field.redundant_index
        f = np.array([0.25, 0.5, 0.75])[:, None]
        Q0 = np.ascontiguousarray(q_from + f * (q_to - q_from))
        targets = [self.path.target(t_from + x * (t_to - t_from)) for x in f[:, 0]]
        res = self._field.solve(Q0[:, red], targets, Q0)
        return bool(np.all(res.status == IKStatus.CONVERGED) and np.all(res.S > 0))

    def select(
        self, t: float, q: NDArray[np.float64], stages: list[list[Peak]]
    ) -> tuple[list[int], float]:
        """Fig. 3: the best reachable safe sequence over the stages' peaks.

        The longest safe reachable sequence wins, then the largest sum of S: when no
        sequence is safe to the last future time, the far previews are advisory and
        the longest safe prefix is used (the hand stops only when no first member is
        safe and reachable).

        Returns:
            The chosen peak index per stage of that prefix (empty if none) and its sum of S.
        """
        times = self.future_times(t)
        cache: dict[tuple[int, int, int], bool] = {}

        def ok(stage: int, i_from: int, i_to: int) -> bool:
            key = (stage, i_from, i_to)
            if key not in cache:
                a = q if stage == 0 else stages[stage - 1][i_from].q
                ta = t if stage == 0 else float(times[stage - 1])
                cache[key] = self.transition_safe(a, ta, stages[stage][i_to].q, float(times[stage]))
            return cache[key]

        # longest first, then best first: the first sequence whose moves are all safe
        # wins, so most transitions are never checked (each check costs chart solves)
        for depth in range(len(stages), 0, -1):
            ranked = sorted(
                itertools.product(*(range(len(s)) for s in stages[:depth])),
                key=lambda seq: -sum(stages[k][i].S for k, i in enumerate(seq)),
            )
            for seq in ranked:
                if all(stages[k][i].S > 0 for k, i in enumerate(seq)) and all(
                    ok(k, seq[k - 1] if k else -1, i) for k, i in enumerate(seq)
                ):
                    return list(seq), float(sum(stages[k][i].S for k, i in enumerate(seq)))
        return [], -np.inf

    def reference(self, state: ControlState) -> ControlOutput:
        """Step the GAs, select the sequence, and form ``q_ref`` (Eq. 27-28)."""
        q = np.asarray(state.conf.q)
        stages = []
        fresh = self._steps % self.config.reevaluate_every == 0
        self._steps += 1
        red = self.field.redundant_index
        prev_own = Peak(q[red].copy(), q.copy(), -np.inf)  # the arm itself
        for i, (ga, tf) in enumerate(zip(self.gas, self.future_times(state.t), strict=True)):
            target = self.path.target(float(tf))
            res = ga.step(target, self.config.generations, reevaluate=fresh)
            # the arm's own basin at t_i*: climbed from the last one if it is still the
            # continuation of the previous stage's (same branch, within reach), else anew
            last = self._local[i]
            near = last is not None and np.all(np.abs(last.q - prev_own.q) <= self.reach)
            local = ga.climb(last if near and last is not None else prev_own, target, h=0.02)
            if not np.isfinite(local.S) and near:  # the last one lost: start from the arm's
                local = ga.climb(prev_own, target, h=0.02)
            self._local[i] = local if np.isfinite(local.S) else None
            if np.isfinite(local.S):
                prev_own = local
            own = [local] if local.S > 0 else []
            stages.append(own + [p for p in res.peaks if p.S > 0][: self.config.candidates])
        seq, _ = self.select(state.t, q, stages)
        imaginary = np.array([s[0].q if s else np.full_like(q, np.nan) for s in stages])
        if not seq:
            return ControlOutput(
                q.copy(),
                imaginary,
                np.full(self.previews, -1),
                np.full(self.previews, np.nan),
                stop=f"no safe reachable sequence of imaginary manipulators at t = {state.t:.2f} s",
            )
        chosen = np.array([stages[i][j].q for i, j in enumerate(seq)])
        w = self.weights[: len(seq)] / self.weights[: len(seq)].sum()
        q_ref = q.copy()
        q_ref[red] = w @ chosen[:, red]
        pad = self.previews - len(seq)
        return ControlOutput(
            q_ref,
            np.vstack([chosen, np.full((pad, q.size), np.nan)]),
            np.array(seq + [-1] * pad),
            np.array([stages[i][j].S for i, j in enumerate(seq)] + [np.nan] * pad),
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
    ) -> None:
        """As :class:`MultiPreview` with p = 1 (``config.previews`` and weights ignored)."""
        cfg = dataclasses.replace(config or PreviewConfig(), previews=1, weights=None)
        super().__init__(path, field, gains, cfg, ga)
