"""The real-time 1-step GA over the redundant joints (paper Sec. 4-5, formulation Sec. 5).

Genes are the redundant joint values; the other joints come from the redundancy
chart (compiled Newton, warm-started from each individual's last solution);
fitness is S from the evaluator. The population is an object that lives on
between calls: :meth:`GeneticAlgorithm.step` evolves a few generations towards a
target that moves between calls (the real-time use of the paper's "1-Step GA"),
:meth:`GeneticAlgorithm.solve` runs to convergence. Clearing keeps several
niches alive, so that :meth:`GeneticAlgorithm.peaks` reports distinct local
optima, best first.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from multipreview._arrays import kernel_array
from multipreview.chart import HandTarget
from multipreview.errors import MultipreviewError
from multipreview.field import ChartField
from multipreview.ga import fused
from multipreview.ga.operators import (
    BlendCrossover,
    Crossover,
    GaussianMutation,
    Mutation,
    Selection,
    TournamentSelection,
    clearing,
)

#: peaks() evaluates the hill tests of this many candidates per peak still to find at once
HILL_WINDOW = 2


@dataclass(frozen=True)
class GAConfig:
    """GA parameters.

    Attributes:
        population: number of individuals P (every niche winner of parents and
            children survives; the rest are filled by fitness).
        niche_radius: clearing radius in gene space [rad] (max norm).
        immigrants: fraction of each generation drawn anew, uniformly (exploration).
        ik_iterations: Newton iterations per chart solve; a child that does not
            converge from its parent's warm start in as many is infeasible.
        mating_radius: parents further apart than this [rad] (max norm) are not
            crossed: the child is a mutated copy of the first (mating restriction,
            so that children do not land in the gaps between peaks).
        seed: random seed; the same seed gives the same run.
        fused: run a generation, the climbs and the peaks in compiled kernels when the
            GA uses the default operators on a fast evaluator (bit for bit the Python
            path, except that the compiled peaks solve fewer hill-test rows: the work
            counters differ; see :mod:`multipreview.ga.fused`); False forces the
            Python path.
        child_iterations: Newton cap for the chart solves of a generation's children
            and immigrants (None: ``ik_iterations``). A lower cap makes hopeless
            rows cheaper but can turn a slow convergence into an infeasible child,
            so it changes runs: off by default.
        hill_cache: a work budget: keep each hill-valley verdict of :meth:`peaks`
            for this many generations and reuse it while both peaks keep their genes
            exactly (the verdict was found at the target of then; 0: off). On, the
            peaks take the Python loop (the compiled peaks keep no cache).
    """

    population: int = 64
    niche_radius: float = 0.2
    immigrants: float = 0.1
    ik_iterations: int = 15
    mating_radius: float = 0.4
    seed: int = 0
    fused: bool = True
    child_iterations: int | None = None
    hill_cache: int = 0

    def __post_init__(self) -> None:
        """Check every field; ints must be ints, floats finite numbers, each in its range.

        Raises:
            MultipreviewError: the first bad field, named with its valid range.
        """
        ints = {
            "population": (4, 100_000),
            "ik_iterations": (1, 1000),
            "seed": (0, None),
            "hill_cache": (0, None),
        }
        for name, (low, high) in ints.items():
            value = getattr(self, name)
            valid = f"an int >= {low}" + (f" and <= {high}" if high is not None else "")
            if isinstance(value, bool) or not isinstance(value, int | np.integer):
                raise MultipreviewError(
                    f"GAConfig.{name}: expected {valid}, got {type(value).__name__} {value!r}"
                )
            if value < low or (high is not None and value > high):
                raise MultipreviewError(f"GAConfig.{name}: expected {valid}, got {value!r}")
            object.__setattr__(self, name, int(value))
        floats = {
            "niche_radius": ("> 0", lambda x: x > 0.0),
            "mating_radius": ("> 0", lambda x: x > 0.0),
            "immigrants": ("in [0, 1)", lambda x: 0.0 <= x < 1.0),
        }
        for name, (valid, ok) in floats.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float | np.number):
                raise MultipreviewError(
                    f"GAConfig.{name}: need a finite number, {name} {valid}; got "
                    f"{type(value).__name__} {value!r}"
                )
            if not (np.isfinite(value) and ok(float(value))):
                raise MultipreviewError(
                    f"GAConfig.{name}: need a finite number, {name} {valid}; got {value!r}"
                )
            object.__setattr__(self, name, float(value))
        child = self.child_iterations
        if child is not None and (
            isinstance(child, bool) or not isinstance(child, int | np.integer) or child < 1
        ):
            raise MultipreviewError(
                f"GAConfig.child_iterations: expected None or an int >= 1, got {child!r}"
            )
        if not isinstance(self.fused, bool):
            raise MultipreviewError(f"GAConfig.fused: expected true or false, got {self.fused!r}")


class Peak(NamedTuple):
    """A local optimum found by the GA.

    Attributes:
        z: ``(k,)`` redundant joint values [rad].
        q: ``(nq,)`` the full configuration [rad].
        S: its evaluation value.
    """

    z: NDArray[np.float64]
    q: NDArray[np.float64]
    S: float


class GAResult(NamedTuple):
    """Outcome of :meth:`GeneticAlgorithm.step` or :meth:`GeneticAlgorithm.solve`.

    Attributes:
        peaks: distinct local optima, best first (empty when none is feasible).
        feasible: whether any individual is feasible.
        message: ``"ok"`` or why there is no result (``"no feasible configuration ..."``).
        evaluations: individuals evaluated (IK + S) since the GA was created.
        generations: generations run since the GA was created.
    """

    peaks: list[Peak]
    feasible: bool
    message: str
    evaluations: int
    generations: int

    @property
    def best(self) -> Peak | None:
        """The best peak, or None."""
        return self.peaks[0] if self.peaks else None


class Candidates(NamedTuple):
    """Candidate peaks, best first (the clearing winners, maybe climbed).

    Attributes:
        Z: ``(W, k)`` genes [rad].
        Q: ``(W, nq)`` configurations [rad].
        S: ``(W,)`` their S, non-increasing.
    """

    Z: NDArray[np.float64]
    Q: NDArray[np.float64]
    S: NDArray[np.float64]

    def peak(self, i: int) -> Peak:
        """Candidate i as a :class:`Peak` (its own copies of the arrays)."""
        return Peak(self.Z[i].copy(), self.Q[i].copy(), float(self.S[i]))


class Population(NamedTuple):
    """The living population.

    Attributes:
        Z: ``(P, k)`` genes [rad].
        Q: ``(P, nq)`` each individual's last chart solution [rad] (warm start).
        S: ``(P,)`` fitness; -inf where infeasible.
        status: ``(P,)`` int8 :class:`~multipreview.chart.IKStatus` values.
    """

    Z: NDArray[np.float64]
    Q: NDArray[np.float64]
    S: NDArray[np.float64]
    status: NDArray[np.int8]


class GeneticAlgorithm:
    """A population over the redundant joints that follows a moving hand target."""

    def __init__(
        self,
        field: ChartField,
        config: GAConfig | None = None,
        selection: Selection | None = None,
        crossover: Crossover | None = None,
        mutation: Mutation | None = None,
    ) -> None:
        """Set up the GA (no population until the first call).

        Args:
            field: the chart field (chart + evaluator); the GA solves it with its own
                Newton cap (``config.ik_iterations``).
            config: parameters.
            selection: parent selection (default binary tournament).
            crossover: default BLX-0.3.
            mutation: default Gaussian, 3 % of the range.
        """
        self.config = config or GAConfig()
        self.field = field.with_iterations(self.config.ik_iterations)
        cap = self.config.child_iterations
        #: the field of a generation's new rows (the children's Newton cap)
        self.child_field = self.field if cap is None else field.with_iterations(cap)
        self.chart = field.chart
        self.selection = selection or TournamentSelection(2)
        self.crossover = crossover or BlendCrossover()
        self.mutation = mutation or GaussianMutation()
        self.rng = np.random.default_rng(self.config.seed)
        self.lower = self.chart.robot.lower[self.chart.redundant_index].copy()
        self.upper = self.chart.robot.upper[self.chart.redundant_index].copy()
        self.population: Population | None = None
        self._target: HandTarget | None = None
        self._winners: tuple[Population, NDArray[np.bool_]] | None = None
        self.evaluations = 0
        self.generations = 0
        self._fused: bool | None = None
        #: hill-valley verdicts by the genes of (better, worse): (verdict, generation)
        self._hill_cache: dict[tuple[bytes, bytes], tuple[bool, int]] = {}

    @property
    def fused(self) -> bool:
        """Whether generations and climbs run compiled (:func:`multipreview.ga.fused.eligible`)."""
        if self._fused is None:
            self._fused = fused.eligible(self)
        return self._fused

    # -- fitness -------------------------------------------------------------------

    def fitness(
        self,
        Z: NDArray[np.float64],
        Q0: NDArray[np.float64],
        target: HandTarget,
        field: ChartField | None = None,
    ) -> Population:
        """Chart solve from the warm starts ``Q0`` and S, for genes ``Z: (N, k)``.

        ``field`` defaults to :attr:`field` (the GA's Newton cap).
        """
        Zc = kernel_array(Z)
        res = (field or self.field).solve(Zc, target, Q0)
        self.evaluations += Zc.shape[0]
        return Population(Zc, res.Q, res.S, res.status)

    def _random_genes(self, count: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Uniform genes and their warm starts.

        The inverse kinematics has several branches; half of the newcomers start from
        a random configuration (any branch), the others from the nearest feasible
        individual's solution (the same branch nearby), or from the chart's home.
        """
        Z = self.rng.uniform(self.lower, self.upper, size=(count, self.lower.size))
        Q0 = np.repeat(self.chart.home[None, :], count, axis=0)
        P = self.population
        if P is not None and np.isfinite(P.S).any():
            d = np.max(np.abs(Z[:, None, :] - P.Z[None, :, :]), axis=2)
            d[:, ~np.isfinite(P.S)] = np.inf
            Q0 = P.Q[np.argmin(d, axis=1)]
        anywhere = self.rng.random(count) < 0.5
        Q0[anywhere] = self.chart.robot.random_configurations(int(anywhere.sum()), self.rng)
        return Z, np.ascontiguousarray(Q0)

    # -- the GA ----------------------------------------------------------------------

    def restart(self) -> None:
        """Back to the state of construction: the seed's random stream, no population.

        The hill-valley cache, the clearing winners and the counters go too, so that
        a run after a restart repeats the run of a new GA with the same seed.
        """
        self.rng = np.random.default_rng(self.config.seed)
        self.population = None
        self._target = None
        self._winners = None
        self._hill_cache.clear()
        self.evaluations = 0
        self.generations = 0

    def reset(self, target: HandTarget) -> None:
        """A new random population at ``target`` (uniform genes, IK from the chart's home)."""
        self.population = None
        self._target = target
        self.population = self.fitness(*self._random_genes(self.config.population), target)

    def _generation(self, target: HandTarget) -> None:
        """One generation: children and immigrants solved and evaluated, then survivors."""
        P = self.population
        assert P is not None
        cfg = self.config
        n_imm = round(cfg.immigrants * cfg.population)
        n_child = cfg.population - n_imm
        winners = self._winner_mask()
        shared = np.where(winners, P.S, np.where(np.isfinite(P.S), P.S - 1e6, -np.inf))
        if self.fused:
            children = Population(*fused.offspring(self, target, shared, n_child, n_imm))
        else:
            children = self._offspring(target, shared, n_child, n_imm)
        pool = Population(
            np.concatenate([P.Z, children.Z]),
            np.concatenate([P.Q, children.Q]),
            np.concatenate([P.S, children.S]),
            np.concatenate([P.status, children.status]),
        )
        self.population = self._survivors(pool)
        self.generations += 1

    def _offspring(
        self, target: HandTarget, shared: NDArray[np.float64], n_child: int, n_imm: int
    ) -> Population:
        """Children (selection, crossover, mutation) and immigrants, solved: the Python path."""
        P = self.population
        assert P is not None
        a = self.selection.select(shared, n_child, self.rng)
        b = self.selection.select(shared, n_child, self.rng)
        far = np.max(np.abs(P.Z[a] - P.Z[b]), axis=1) > self.config.mating_radius
        b[far] = a[far]  # mating restriction: no child between distant niches
        Zc = self.mutation.mutate(
            self.crossover.cross(P.Z[a], P.Z[b], self.rng), self.lower, self.upper, self.rng
        )
        nearer_b = np.max(np.abs(Zc - P.Z[b]), axis=1) < np.max(np.abs(Zc - P.Z[a]), axis=1)
        warm = P.Q[np.where(nearer_b, b, a)]
        if n_imm:
            Zi, Qi = self._random_genes(n_imm)
            Zc, warm = np.concatenate([Zc, Zi]), np.concatenate([warm, Qi])
        if self.child_field is self.field:  # a subclass's fitness may take three arguments
            return self.fitness(Zc, warm, target)
        return self.fitness(Zc, warm, target, self.child_field)

    def _survivors(self, pool: Population) -> Population:
        """Niche winners first (best first), then the rest by fitness, P in all."""
        cfg = self.config
        winners = clearing(pool.Z, pool.S, cfg.niche_radius)
        rank = np.where(winners, pool.S + 1e12, pool.S)  # winners before the cleared
        rank[~np.isfinite(pool.S)] = -np.inf
        order = np.argsort(-rank, kind="stable")[: cfg.population]
        survivors = Population(pool.Z[order], pool.Q[order], pool.S[order], pool.status[order])
        # when every winner survives, the pool's winners are the survivors' (a cleared
        # individual clears no one); otherwise let _winner_mask recompute them
        self._winners = (survivors, winners[order]) if winners.sum() <= cfg.population else None
        return survivors

    def _winner_mask(self) -> NDArray[np.bool_]:
        """The clearing winners of the living population, computed once per population."""
        P = self.population
        assert P is not None
        if self._winners is None or self._winners[0] is not P:
            self._winners = (P, clearing(P.Z, P.S, self.config.niche_radius))
        return self._winners[1]

    def step(self, target: HandTarget, generations: int = 1, reevaluate: bool = True) -> GAResult:
        """Follow a (moving) target: re-evaluate the living population there, then evolve.

        The first call creates the population. Each individual keeps its genes and is
        warm-started from its own last solution, so a target that moved a little
        costs a few Newton iterations, not a new search. With ``reevaluate=False``
        the parents keep the S of the previous target (stale by the little the
        target moved) and only the children are evaluated at the new one: half the
        cost, for a controller that re-evaluates every few periods.
        """
        if generations < 0:
            raise MultipreviewError(f"generations must be >= 0, got {generations}")
        self._target = target
        if self.population is None:
            self.reset(target)
        elif reevaluate:
            P = self.population
            self.population = self._survivors(self.fitness(P.Z, P.Q, target))
        for _ in range(generations):
            self._generation(target)
        return self.result(target)

    def solve(
        self,
        target: HandTarget,
        max_generations: int = 200,
        patience: int = 20,
    ) -> GAResult:
        """Evolve at a fixed target until the best S stalls for ``patience`` generations.

        The peaks returned are polished to local optima (:meth:`peaks`). It goes on
        from the living population, if any (:meth:`restart` drops it and the seed's
        stream starts again).
        """
        self.step(target, 0)
        assert self.population is not None
        best, stale = float(np.max(self.population.S)), 0
        for _ in range(max_generations):
            self._generation(target)
            now = float(np.max(self.population.S))
            if now > best + 1e-12 * max(1.0, abs(best)):
                best, stale = now, 0
            else:
                stale += 1
                if stale >= patience:
                    break
        return self.result(target, polish=True)

    def peaks(self, max_peaks: int = 8, polish: bool = False, merge: bool = True) -> list[Peak]:
        """Distinct local optima of the living population, best first.

        The clearing winners, less those on a better peak's hill: by the hill-valley
        test (Ursem 1999), a winner is dropped when S at 3 points on the segment to a
        better accepted peak nearby (within 3 niche radii) never falls below its own.
        Candidates are taken best first against the peaks accepted so far. On the
        compiled path (:attr:`fused`, no ``hill_cache``) the whole loop is one kernel
        call (:mod:`multipreview.kernels.peaks`) that evaluates each test when it is
        read. Otherwise, when a candidate needs a test, the tests of it and of every
        later candidate against the peaks accepted so far are evaluated in one field
        call (a field call per accepted peak that has a later candidate nearby, not
        one per test). The peaks are the same; the compiled path solves fewer rows.

        Args:
            max_peaks: at most this many (an int >= 0).
            polish: climb each winner to its local optimum first (pattern search on
                the genes, a few dozen evaluations each) and merge those that meet.
                Without it (the real-time use) the lesser niches are representatives,
                not yet optima.
            merge: run the hill-valley test (3 evaluations per pair of nearby winners; 1-3
                on the compiled path, which stops at the first point below).
                Without it, points on the slopes of one peak crowd the list (a preview
                controller then misses the reachable peaks further down).
        """
        if (
            isinstance(max_peaks, bool)
            or not isinstance(max_peaks, int | np.integer)
            or max_peaks < 0
        ):
            raise MultipreviewError(f"peaks: max_peaks must be an int >= 0, got {max_peaks!r}")
        P, target = self.population, self._target
        if P is None or target is None or max_peaks == 0:
            return []
        cands = self._candidates(P, target, polish)
        accepted: Sequence[int] | None = None
        if self.fused and not self.config.hill_cache:
            accepted = fused.peaks(self, cands, target, max_peaks, merge)
        if accepted is None:
            accepted = self._accept(cands, max_peaks, merge)
        return [cands.peak(int(i)) for i in accepted]

    def _candidates(self, P: Population, target: HandTarget, polish: bool) -> Candidates:
        """The clearing winners (climbed with ``polish``), best first (a stable sort)."""
        winners = np.flatnonzero(self._winner_mask())
        Z, Q, S = P.Z[winners], P.Q[winners], P.S[winners]
        if polish:
            climbed = [self._climb(Peak(Z[i], Q[i], float(S[i])), target) for i in range(S.size)]
            Z = np.array([p.z for p in climbed]).reshape(Z.shape)
            Q = np.array([p.q for p in climbed]).reshape(Q.shape)
            S = np.array([p.S for p in climbed], dtype=float)
        order = np.argsort(-S, kind="stable")
        return Candidates(Z[order], Q[order], S[order])

    def _accept(self, C: Candidates, max_peaks: int, merge: bool) -> list[int]:
        """The acceptance loop in Python (hill-valley tests batched, verdicts cached)."""
        cands = [C.peak(i) for i in range(C.S.size)]
        accepted: list[int] = []
        hill: dict[tuple[int, int], bool] = {}
        keep, now = self.config.hill_cache, self.generations
        self._hill_cache = {k: v for k, v in self._hill_cache.items() if now - v[1] <= keep}
        j = 0
        while j < len(cands) and len(accepted) < max_peaks:
            decided = self._on_accepted_hill(cands, j, accepted, hill, merge)
            if decided is None:  # tests against the accepted peaks are missing: one batch
                stop = j + HILL_WINDOW * (max_peaks - len(accepted))
                hill.update(self._hill_tests(cands, accepted, range(j, stop), hill))
                continue
            if not decided:
                accepted.append(j)
            j += 1
        return accepted

    def _on_accepted_hill(
        self,
        cands: list[Peak],
        j: int,
        accepted: list[int],
        hill: dict[tuple[int, int], bool],
        merge: bool,
    ) -> bool | None:
        """Whether ``cands[j]`` is on an accepted peak's hill (None: a needed test is missing).

        True when an accepted peak within 3 niche radii is within 1e-2 rad, or passes
        the hill-valley test with it (``hill[(i, j)]``).
        """
        r = self.config.niche_radius
        missing = False
        for i in accepted:
            d = float(np.max(np.abs(cands[i].z - cands[j].z)))
            if d >= 3 * r:
                continue
            if d < 1e-2 or hill.get((i, j), False):
                return True
            missing = missing or (merge and (i, j) not in hill)
        return None if missing else False

    def _hill_tests(
        self,
        cands: list[Peak],
        accepted: list[int],
        todo: range,
        known: dict[tuple[int, int], bool],
    ) -> dict[tuple[int, int], bool]:
        """Hill-valley tests of the candidates ``todo`` against the accepted peaks, one field call.

        ``(i, j)`` is True when S at 3 points of the segment from ``cands[j]`` to the
        better ``cands[i]`` (warm-started from ``cands[j].q``) never falls below
        ``cands[j].S``: they are on one hill. Only pairs within 3 niche radii and
        1e-2 rad or more apart and not ``known`` are tested. Every such test is needed
        by the sequential acceptance unless a candidate is dropped by another first.
        """
        r = self.config.niche_radius
        pairs = [
            (i, j)
            for j in todo
            if j < len(cands)
            for i in accepted
            if (i, j) not in known and 1e-2 <= np.max(np.abs(cands[i].z - cands[j].z)) < 3 * r
        ]
        key = {p: (cands[p[0]].z.tobytes(), cands[p[1]].z.tobytes()) for p in pairs}
        out = {p: self._hill_cache[key[p]][0] for p in pairs if key[p] in self._hill_cache}
        pairs = [p for p in pairs if p not in out]
        assert self._target is not None and (pairs or out)
        if pairs:
            frac = np.array([0.25, 0.5, 0.75])[:, None]
            Z = np.concatenate([cands[j].z + frac * (cands[i].z - cands[j].z) for i, j in pairs])
            Q0 = np.repeat(np.array([cands[j].q for _, j in pairs]), 3, axis=0)
            S = self.fitness(Z, np.ascontiguousarray(Q0), self._target).S.reshape(-1, 3)
            # an infeasible gap (-inf) is a valley
            for n, p in enumerate(pairs):
                out[p] = bool(np.all(S[n] >= cands[p[1]].S))
                if self.config.hill_cache:
                    self._hill_cache[key[p]] = (out[p], self.generations)
        return out

    def _same_hill(self, better: Peak, worse: Peak) -> bool:
        """Hill-valley test between two peaks at the current target."""
        frac = np.array([0.25, 0.5, 0.75])[:, None]
        assert self._target is not None
        _, S = self._solve_S(worse.z + frac * (better.z - worse.z), worse.q, self._target)
        return bool(np.all(S >= worse.S))  # an infeasible gap (-inf) is a valley

    def _solve_S(
        self, Z: NDArray[np.float64], q0: NDArray[np.float64], target: HandTarget
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`fitness` of genes ``Z`` from one warm start: configurations and S."""
        Q0 = np.ascontiguousarray(np.repeat(q0[None, :], Z.shape[0], axis=0))
        pop = self.fitness(np.ascontiguousarray(Z), Q0, target)
        return pop.Q, pop.S

    def climb(self, p: Peak, target: HandTarget, h: float | None = None) -> Peak:
        """Pattern search from ``p`` at ``target`` (its S is recomputed there).

        Args:
            p: the start.
            target: where (the living population's target is left as it is).
            h: first step [rad] (default a quarter of the niche radius).
        """
        Q, S = self._solve_S(p.z[None, :], p.q, target)
        return self._climb(Peak(p.z, Q[0], float(S[0])), target, h)

    def _climb(self, p: Peak, target: HandTarget, h: float | None = None) -> Peak:
        """Pattern search from ``p``: steps of h along each gene, h halved to 1e-3 rad.

        Each trial is warm-started from the current configuration, so the climb stays
        on its inverse-kinematics branch.
        """
        h = self.config.niche_radius / 4 if h is None else h
        if self.fused:
            done = fused.climb(self, p, target, h)
            if done is not None:
                return done
        k = p.z.size
        dirs = np.vstack([np.eye(k), -np.eye(k)])
        while h >= 1e-3:
            Z = np.clip(p.z + h * dirs, self.lower, self.upper)
            Q, S = self._solve_S(Z, p.q, target)
            i = int(np.argmax(S))
            if S[i] > p.S:
                p = Peak(Z[i], Q[i], float(S[i]))
            else:
                h /= 2
        return p

    def result(self, target: HandTarget, polish: bool = False, merge: bool = True) -> GAResult:
        """The current peaks (see :meth:`peaks`), or a clear "no feasible configuration"."""
        peaks = self.peaks(polish=polish, merge=merge)
        if peaks:
            return GAResult(peaks, True, "ok", self.evaluations, self.generations)
        P = self.population
        n = 0 if P is None else P.S.size
        return GAResult(
            [],
            False,
            f"no feasible configuration: none of {n} individuals reaches the hand target "
            f"{target.position.tolist()} within the joint limits",
            self.evaluations,
            self.generations,
        )
