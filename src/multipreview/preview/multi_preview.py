"""Single and multi preview (paper Sec. 4-5, Fig. 3; formulation Sec. 5)."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from multipreview.errors import MultipreviewError
from multipreview.evaluator import make_evaluator
from multipreview.fastkin import CONVERGED
from multipreview.ga import GAConfig, GeneticAlgorithm, Peak
from multipreview.preview.base import Controller, ControlOutput, ControlState, Gains
from multipreview.scenario import Scenario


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
        scenario: Scenario,
        gains: Gains | None = None,
        previews: int = 3,
        interval: float = 3.0,
        weights: Sequence[float] | None = None,
        ga: GAConfig | None = None,
        generations: int = 1,
        candidates: int = 6,
        reevaluate_every: int = 10,
    ) -> None:
        """Set up the p GAs.

        Args:
            scenario: robot, task, path and scene.
            gains: control gains.
            previews: p, the number of future times (paper: 3).
            interval: T, the preview interval [s] (paper: 3 s).
            weights: w_i, summing to 1 (default 1/p).
            ga: GA parameters (seed i is added for the i-th GA).
            generations: GA generations per control period ("1-step GA": 1).
            candidates: peaks per future time entering the sequence selection.
            reevaluate_every: re-evaluate the living populations every this many
                periods (in between, children only; see :meth:`GeneticAlgorithm.step`).
        """
        super().__init__(scenario, gains)
        if previews < 1 or interval <= 0 or generations < 0 or candidates < 1:
            raise MultipreviewError(
                f"need previews >= 1, interval > 0, generations >= 0, candidates >= 1; got "
                f"{previews}, {interval}, {generations}, {candidates}"
            )
        w = np.full(previews, 1.0 / previews) if weights is None else np.asarray(weights, float)
        if w.shape != (previews,) or np.any(w < 0) or abs(w.sum() - 1.0) > 1e-9:
            raise MultipreviewError(f"weights must be {previews} values >= 0 summing to 1, got {w}")
        self.previews, self.interval, self.weights = previews, float(interval), w
        self.generations, self.candidates = generations, candidates
        cfg = ga or GAConfig()
        self.evaluator = make_evaluator(self.robot, self.task, scenario.scene, "fast")
        self.gas = [
            GeneticAlgorithm(
                self.chart, self.evaluator, GAConfig(**{**cfg.__dict__, "seed": cfg.seed + i})
            )
            for i in range(previews)
        ]
        self.reach = self.robot.velocity_limit * self.interval
        self.reevaluate_every = max(1, int(reevaluate_every))
        self._steps = 0
        self._fast = self.gas[0].fast_chart
        self._local: list[Peak | None] = [None] * previews

    def future_times(self, t: float) -> NDArray[np.float64]:
        """``t_i* = t + i T``, i = 1..p."""
        return np.asarray(t + self.interval * np.arange(1, self.previews + 1), dtype=float)

    def reset(self, state: ControlState) -> None:
        """Converge each GA at its first future time."""
        self._steps = 0
        self._local = [None] * self.previews
        for ga, tf in zip(self.gas, self.future_times(state.t), strict=True):
            ga.population = None
            ga.solve(self.scenario.path.target(float(tf)))

    def transition_safe(
        self, q_from: NDArray[np.float64], t_from: float, q_to: NDArray[np.float64], t_to: float
    ) -> bool:
        """Speed-reachable on every joint, and S > 0 at 3 points of the straight move."""
        if np.any(np.abs(q_to - q_from) > self.reach * (t_to - t_from) / self.interval + 1e-12):
            return False
        red = self.chart.redundant_index
        f = np.array([0.25, 0.5, 0.75])[:, None]
        Q0 = np.ascontiguousarray(q_from + f * (q_to - q_from))
        targets = [self.scenario.path.target(t_from + x * (t_to - t_from)) for x in f[:, 0]]
        Q, status, _ = self._fast.solve_raw(np.ascontiguousarray(Q0[:, red]), targets, Q0)
        return bool(np.all(status == CONVERGED) and np.all(self.evaluator(Q) > 0))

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
        fresh = self._steps % self.reevaluate_every == 0
        self._steps += 1
        red = self.chart.redundant_index
        prev_own = Peak(q[red].copy(), q.copy(), -np.inf)  # the arm itself
        for i, (ga, tf) in enumerate(zip(self.gas, self.future_times(state.t), strict=True)):
            target = self.scenario.path.target(float(tf))
            res = ga.step(target, self.generations, reevaluate=fresh)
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
            stages.append(own + [p for p in res.peaks if p.S > 0][: self.candidates])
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
    """One imaginary manipulator at t + 3 s (the authors' earlier method [5])."""

    name = "SinglePreview"

    def __init__(
        self,
        scenario: Scenario,
        gains: Gains | None = None,
        interval: float = 3.0,
        ga: GAConfig | None = None,
        generations: int = 1,
        candidates: int = 6,
    ) -> None:
        """As :class:`MultiPreview` with p = 1."""
        super().__init__(scenario, gains, 1, interval, None, ga, generations, candidates)
