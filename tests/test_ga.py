from __future__ import annotations

import numpy as np
import pytest

from multipreview.chart import HandTarget
from multipreview.distribution import amsip_map
from multipreview.evaluator import make_evaluator
from multipreview.field import ChartField
from multipreview.ga import (
    BlendCrossover,
    GAConfig,
    GaussianMutation,
    GeneticAlgorithm,
    Population,
    TournamentSelection,
    clearing,
)
from multipreview.scenario import load_scenario

CENTRES = np.array([[-2.0, -1.5], [-1.0, 2.0], [1.5, -2.0], [2.2, 1.2]])
HEIGHTS = np.array([1.0, 0.9, 0.8, 0.7])


def bumps(Z):
    """Four Gaussian peaks on [-pi, pi]^2 (a known multi-modal function)."""
    d2 = ((Z[:, None, :] - CENTRES[None]) ** 2).sum(axis=2)
    return (HEIGHTS * np.exp(-d2 / 0.3)).sum(axis=1)


class BumpsGA(GeneticAlgorithm):
    """The GA machinery on a plain function of the genes (no chart, no S)."""

    def fitness(self, Z, Q0, target):
        self.evaluations += Z.shape[0]
        return Population(Z, Q0, bumps(Z), np.zeros(Z.shape[0], dtype=np.int8))


@pytest.fixture(scope="module")
def pa10_setup():
    scen = load_scenario("pa10-paper")
    chart = scen.chart()
    return scen, chart, make_evaluator(scen.robot, scen.task, scen.scene, "fast")


@pytest.fixture(scope="module")
def planar_setup():
    scen = load_scenario("planar4")
    chart = scen.chart()
    return scen, chart, make_evaluator(scen.robot, scen.task, scen.scene, "fast")


def test_ga_on_a_known_multimodal_function(planar_setup):
    _, chart, ev = planar_setup
    ga = BumpsGA(ChartField(chart, ev), GAConfig(population=64, niche_radius=0.6, seed=3))
    res = ga.solve(HandTarget([0, 0, 0]), max_generations=150, patience=30)
    # brute-force grid of the same function
    g = np.linspace(-np.pi, np.pi, 601)
    grid = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    best_grid = bumps(grid).max()
    assert res.best.S >= 0.99 * best_grid
    found = np.array([p.z for p in res.peaks])
    for c in CENTRES:  # every peak has a GA peak near it
        assert np.min(np.max(np.abs(found - c), axis=1)) < 0.15, c


def test_pa10_best_and_peaks_match_the_grid(pa10_setup):
    scen, chart, ev = pa10_setup
    target = scen.path.target(0.0)
    m = amsip_map(ChartField(chart, ev), target, step=np.radians(1.0))
    grid_best, _ = m.optimum()
    res = GeneticAlgorithm(ChartField(chart, ev), GAConfig(seed=0)).solve(target)
    assert res.feasible and res.best.S >= 0.99 * grid_best
    cells = m.local_maxima(min_S=0.5 * grid_best)
    maxima = np.stack([m.q1[cells[:, 0]], m.q2[cells[:, 1]]], axis=1)
    strong = [p for p in res.peaks if p.S >= 0.8 * grid_best]
    assert len(strong) >= 2  # several local optima, not one
    matched = []
    for p in strong:
        d = np.max(np.abs(maxima - p.z), axis=1)
        assert d.min() < np.radians(8.0), np.degrees(p.z)  # a grid local maximum nearby
        matched.append(int(np.argmin(d)))
    assert len(set(matched)) >= 2  # and they are distinct maxima
    for p in res.peaks:  # each peak is a real configuration on the target with that S
        assert ev(p.q)[0] == pytest.approx(p.S, abs=1e-12)
        assert np.allclose(p.q[chart.redundant_index], p.z)


def test_step_follows_a_moving_target(pa10_setup):
    scen, chart, ev = pa10_setup
    ga = GeneticAlgorithm(ChartField(chart, ev), GAConfig(seed=1))
    ga.solve(scen.path.target(0.0))
    for t in np.arange(0.05, 3.001, 0.05):
        res = ga.step(scen.path.target(float(t)), generations=2)
        assert res.feasible
    best_map = amsip_map(
        ChartField(chart, ev), scen.path.target(3.0), step=np.radians(1.0)
    ).optimum()[0]
    assert res.best.S >= 0.97 * best_map
    hand = ev.robot  # the best individual's hand is on the moved target
    from multipreview.kinematics import Configuration

    pos = Configuration(hand, res.best.q).hand_placement().translation
    assert np.allclose(pos, scen.path.position(3.0), atol=1e-9)


def test_same_seed_same_result(planar_setup):
    scen, chart, ev = planar_setup
    runs = []
    for _ in range(2):
        ga = GeneticAlgorithm(ChartField(chart, ev), GAConfig(seed=7))
        res = ga.solve(scen.path.target(4.0), max_generations=20)
        runs.append(np.array([p.z for p in res.peaks]))
    assert np.array_equal(runs[0], runs[1])
    other = GeneticAlgorithm(ChartField(chart, ev), GAConfig(seed=8)).solve(
        scen.path.target(4.0), max_generations=20
    )
    assert not np.array_equal(runs[0], np.array([p.z for p in other.peaks]))


def test_no_feasible_configuration_is_a_clear_result(planar_setup):
    _, chart, ev = planar_setup
    res = GeneticAlgorithm(ChartField(chart, ev), GAConfig(seed=0)).solve(
        HandTarget([5.0, 0.0, 0.0]), max_generations=5
    )
    assert not res.feasible and res.best is None and res.peaks == []
    assert res.message.startswith("no feasible configuration")


def test_operators_and_clearing():
    rng = np.random.default_rng(0)
    fit = np.array([0.0, 5.0, -np.inf, 3.0])
    picks = TournamentSelection(2).select(fit, 4000, rng)
    assert np.mean(picks == 1) > 0.4  # the best wins whenever it is drawn
    assert np.mean(picks == 2) < 0.1  # -inf wins only when drawn against itself (1/16)
    a, b = np.zeros((500, 2)), np.ones((500, 2))
    child = BlendCrossover(alpha=0.0, rate=1.0).cross(a, b, rng)
    assert np.all((child >= 0) & (child <= 1))
    lo, hi = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    mut = GaussianMutation(scale=0.5, rate=1.0).mutate(np.zeros((500, 2)), lo, hi, rng)
    assert np.all((mut >= lo) & (mut <= hi)) and mut.std() > 0.2
    Z = np.array([[0.0, 0.0], [0.05, 0.0], [1.0, 1.0], [1.02, 1.0], [3.0, 3.0]])
    keep = clearing(Z, np.array([1.0, 2.0, 0.5, 0.4, -np.inf]), radius=0.2)
    assert keep.tolist() == [False, True, True, False, False]


def test_config_validation():
    from multipreview import MultipreviewError

    with pytest.raises(MultipreviewError, match="population"):
        GAConfig(population=2)
    with pytest.raises(MultipreviewError, match="niche_radius > 0"):
        GAConfig(niche_radius=0.0)


def test_cached_winners_equal_a_fresh_clearing(pa10_setup):
    scen, chart, ev = pa10_setup
    ga = GeneticAlgorithm(ChartField(chart, ev), GAConfig(seed=4))
    ga.step(scen.path.target(0.0), 0)
    for t in (0.0, 0.5, 1.0):
        ga.step(scen.path.target(t), generations=3)
        P = ga.population
        fresh = clearing(P.Z, P.S, ga.config.niche_radius)
        assert np.array_equal(ga._winner_mask(), fresh)
    # the recomputation (when more winners than survivors left no cached mask)
    ga._winners = None
    assert np.array_equal(ga._winner_mask(), clearing(P.Z, P.S, ga.config.niche_radius))


def test_the_work_counter_counts_every_chart_row_of_a_ga(planar_setup):
    """The fused generation, the Python path and the capped child field share one counter."""
    scen, chart, ev = planar_setup
    target = scen.path.target(0.0)
    for fused in (True, False):
        field = ChartField(chart, ev)
        ga = GeneticAlgorithm(field, GAConfig(seed=0, fused=fused))
        ga.step(target, 3)
        assert field.evaluations == ga.evaluations > 0, fused
        capped = field.with_iterations(2)
        capped.configurations(np.zeros((5, 2)), target, np.zeros((5, scen.robot.nq)))
        assert field.evaluations == ga.evaluations + 5
