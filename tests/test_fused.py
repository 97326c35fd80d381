"""The GA's compiled paths repeat the Python paths they replace, bit for bit."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from multipreview.evaluator import make_evaluator
from multipreview.field import ChartField
from multipreview.ga import GAConfig, GeneticAlgorithm, Peak
from multipreview.scenario import load_scenario


@pytest.fixture(scope="module", params=["pa10-paper", "planar4"])
def setup(request):
    scen = load_scenario(request.param)
    chart = scen.chart()
    ev = make_evaluator(scen.robot, scen.task, scen.scene, "fast")
    return scen, ChartField(chart, ev)


def _pair(field, **cfg):
    """A compiled GA, and a Python one whose field solves are the Python path too."""
    fast = GeneticAlgorithm(field, GAConfig(fused=True, **cfg))
    slow = GeneticAlgorithm(field.unfused(), GAConfig(fused=False, **cfg))
    assert fast.fused and not slow.fused
    return fast, slow


def _same_population(a, b):
    for x, y in zip(a.population, b.population, strict=True):
        assert np.array_equal(x, y, equal_nan=True)


def _count_peak_rows(monkeypatch):
    """Record the rows each GA spends in ``peaks`` (the compiled loop solves fewer)."""
    spent: dict[int, int] = {}
    peaks = GeneticAlgorithm.peaks

    def counted(self, *args, **kwargs):
        before = self.evaluations
        try:
            return peaks(self, *args, **kwargs)
        finally:
            spent[id(self)] = spent.get(id(self), 0) + self.evaluations - before

    monkeypatch.setattr(GeneticAlgorithm, "peaks", counted)
    return spent


@pytest.mark.parametrize("seed", [0, 3])
def test_fused_generations_equal_python(setup, seed, monkeypatch):
    scen, field = setup
    spent = _count_peak_rows(monkeypatch)
    fast, slow = _pair(field, seed=seed)
    for t in np.linspace(0.0, 1.0, 6):
        target = scen.path.target(float(t))
        for ga in (fast, slow):
            ga.step(target, generations=3)
        _same_population(fast, slow)
        # the generations' rows are the same; the peaks' fewer on the compiled path
        assert fast.evaluations - spent[id(fast)] == slow.evaluations - spent[id(slow)]
        assert spent[id(fast)] <= spent[id(slow)]
        assert fast.rng.bit_generator.state == slow.rng.bit_generator.state


def test_fused_generation_with_a_child_cap_equals_python(setup):
    scen, field = setup
    fast, slow = _pair(field, seed=5, child_iterations=4)
    target = scen.path.target(0.0)
    for ga in (fast, slow):
        ga.step(target, generations=8)
    _same_population(fast, slow)


def test_fused_climb_equals_python(setup):
    scen, field = setup
    fast, slow = _pair(field, seed=1)
    target = scen.path.target(0.0)
    fast.step(target, generations=5)
    P = fast.population
    for i in np.flatnonzero(np.isfinite(P.S))[:6]:
        p = Peak(P.Z[i].copy(), P.Q[i].copy(), float(P.S[i]))
        for h in (None, 0.02):
            a, b = fast.climb(p, target, h=h), slow.climb(p, target, h=h)
            assert np.array_equal(a.z, b.z) and np.array_equal(a.q, b.q) and a.S == b.S


def lazy_peaks_rows(ga, max_peaks=8):
    """The rows a lazy acceptance solves: near copies first, then each test against the
    accepted peaks in order, one point at a time, stopping at the first point below."""
    P, r = ga.population, ga.config.niche_radius
    idx = np.flatnonzero(ga._winner_mask())
    cands = sorted((Peak(P.Z[i], P.Q[i], float(P.S[i])) for i in idx), key=lambda p: -p.S)
    accepted, rows = [], 0
    for c in cands:
        if len(accepted) >= max_peaks:
            break
        dist = [float(np.max(np.abs(a.z - c.z))) for a in accepted]
        if any(d < 3 * r and d < 1e-2 for d in dist):
            continue
        hill = False
        for a, d in zip(accepted, dist, strict=True):
            if hill or d >= 3 * r or d < 1e-2:
                continue
            hill = True
            for f in (0.25, 0.5, 0.75):
                _, S = ga._solve_S((c.z + f * (a.z - c.z))[None, :], c.q, ga._target)
                rows += 1
                if not S[0] >= c.S:
                    hill = False
                    break
        if not hill:
            accepted.append(c)
    return rows


def sequential_peaks(ga, max_peaks=8):
    """The peaks as the loop before batching found them: one hill test at a time."""
    P, r = ga.population, ga.config.niche_radius
    cands = [Peak(P.Z[i].copy(), P.Q[i].copy(), float(P.S[i])) for i in np.flatnonzero(
        ga._winner_mask())]  # fmt: skip
    cands.sort(key=lambda p: -p.S)
    accepted = []
    for c in cands:
        if len(accepted) >= max_peaks:
            break
        near = [a for a in accepted if np.max(np.abs(a.z - c.z)) < 3 * r]
        if any(np.max(np.abs(a.z - c.z)) < 1e-2 or ga._same_hill(a, c) for a in near):
            continue
        accepted.append(c)
    return accepted


@pytest.mark.parametrize("fused", [True, False])
def test_batched_hill_tests_give_the_sequential_peaks(setup, fused):
    scen, field = setup
    ga = GeneticAlgorithm(field, GAConfig(seed=2, fused=fused))
    for t in (0.0, 0.3, 0.6):
        ga.step(scen.path.target(t), generations=4)
        for max_peaks in (8, 2):
            got, want = ga.peaks(max_peaks), sequential_peaks(ga, max_peaks)
            assert len(got) == len(want)
            for a, b in zip(got, want, strict=True):
                assert np.array_equal(a.z, b.z) and np.array_equal(a.q, b.q) and a.S == b.S


def _peaks_and_rows(ga, max_peaks, merge=True):
    before = ga.evaluations
    got = ga.peaks(max_peaks, merge=merge)
    return got, ga.evaluations - before


@pytest.mark.parametrize("seed", [0, 7])
def test_compiled_peaks_equal_the_python_loop(setup, seed):
    """One kernel call gives the Python loop's peaks, solving no more rows (often fewer)."""
    scen, field = setup
    fast, slow = _pair(field, seed=seed)
    fewer = tests = 0
    for t in (0.0, 0.5, 1.0, 2.0):
        for ga in (fast, slow):
            ga.step(scen.path.target(t), generations=4)
        _same_population(fast, slow)
        for max_peaks, merge in ((8, True), (3, True), (8, False)):
            (a, ra), (b, rb) = (
                _peaks_and_rows(fast, max_peaks, merge),
                _peaks_and_rows(slow, max_peaks, merge),
            )
            assert len(a) == len(b) and ra <= rb
            assert ra == (lazy_peaks_rows(fast, max_peaks) if merge else 0)
            for x, y in zip(a, b, strict=True):
                assert np.array_equal(x.z, y.z) and np.array_equal(x.q, y.q) and x.S == y.S
            fewer += ra < rb
            tests += rb > 0
    assert tests >= 4 and fewer >= 1  # the hill tests decided something, and lazily


def test_compiled_peaks_equal_the_python_loop_on_the_panda():
    path = Path(__file__).resolve().parents[1] / "suites/generated/panda/panda-s0-002.toml"
    scen = load_scenario(str(path))
    field = ChartField(scen.chart(), make_evaluator(scen.robot, scen.task, scen.scene, "fast"))
    fast, slow = _pair(field, seed=0)
    for t in (0.0, 1.0):
        for ga in (fast, slow):
            ga.step(scen.path.target(t), generations=4)
        (a, ra), (b, rb) = _peaks_and_rows(fast, 8), _peaks_and_rows(slow, 8)
        assert len(a) == len(b) > 1 and ra == lazy_peaks_rows(fast) and ra <= rb
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x.z, y.z) and np.array_equal(x.q, y.q) and x.S == y.S


def test_compiled_hill_test_is_the_python_one_at_its_boundary(setup):
    """The kernel's verdict is ``all(S >= S_j)`` over the 3 points: ties are one hill."""
    from multipreview.ga import fused
    from multipreview.kernels import field as kf
    from multipreview.kernels import peaks as kp

    scen, field = setup
    ga = GeneticAlgorithm(field, GAConfig(seed=3))
    target = scen.path.target(0.0)
    ga.step(target, generations=3)
    P = ga.population
    rp = fused.row_problem(ga, target)
    n, k = P.Q.shape[1], P.Z.shape[1]
    sc = kf.row_scratch(n, rp.chart.rows.shape[0], rp.amsip.rows.shape[0])
    frac = np.array(kp.FRACTIONS)[:, None]
    live = np.flatnonzero(np.isfinite(P.S))[:5]
    for i, j in itertools.combinations(live, 2):
        _, S = ga._solve_S(P.Z[j] + frac * (P.Z[i] - P.Z[j]), P.Q[j], target)
        low = float(S.min())
        for S_j in (low, np.nextafter(low, np.inf), np.nextafter(low, -np.inf), -np.inf):
            hill, rows, flag = kp.same_hill(
                P.Z[i], P.Z[j], P.Q[j], S_j, rp, sc, np.empty(k), np.empty(n)
            )
            assert not flag and hill == bool(np.all(S >= S_j)), (i, j, S_j)
            below = np.flatnonzero(~(S >= S_j))
            assert rows == (3 if hill else int(below[0]) + 1)


def test_a_flagged_hill_test_hands_the_peaks_to_the_python_loop(setup, monkeypatch):
    """A test point that needs the reference backend: the Python loop decides, and
    only its rows are counted."""
    from multipreview.ga import fused

    scen, field = setup
    fast, slow = _pair(field, seed=2)
    for ga in (fast, slow):
        ga.step(scen.path.target(0.0), generations=4)
    monkeypatch.setattr(fused.kp, "hill_peaks", lambda *args: (2, 5, False, 0))
    (a, ra), (b, rb) = _peaks_and_rows(fast, 8), _peaks_and_rows(slow, 8)
    assert ra == rb > 0 and len(a) == len(b) > 0
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x.z, y.z) and x.S == y.S


def test_peaks_take_a_count(setup):
    from multipreview.errors import MultipreviewError

    scen, field = setup
    ga = GeneticAlgorithm(field, GAConfig(seed=1))
    ga.step(scen.path.target(0.0))
    assert ga.peaks(0) == [] and len(ga.peaks(1)) == 1
    for bad in (-1, 2.5, True):
        with pytest.raises(MultipreviewError, match="max_peaks"):
            ga.peaks(bad)


def test_compiled_peaks_take_the_python_loop_with_a_hill_cache(setup, monkeypatch):
    from multipreview.ga import fused

    scen, field = setup
    ga = GeneticAlgorithm(field, GAConfig(seed=1, hill_cache=5))
    called = []
    monkeypatch.setattr(fused, "peaks", lambda *a: called.append(a))
    ga.step(scen.path.target(0.0), generations=2)
    assert ga.fused and not called and ga.peaks()


def test_solve_with_polish_equals_python(setup):
    scen, field = setup
    fast, slow = _pair(field, seed=4)
    a = fast.solve(scen.path.target(0.0), max_generations=15)
    b = slow.solve(scen.path.target(0.0), max_generations=15)
    assert len(a.peaks) == len(b.peaks) and a.evaluations <= b.evaluations
    for x, y in zip(a.peaks, b.peaks, strict=True):
        assert np.array_equal(x.z, y.z) and x.S == y.S


def test_custom_operators_or_fitness_take_the_python_path(setup):
    from multipreview.ga import BlendCrossover

    class MyCross(BlendCrossover):
        pass

    _, field = setup
    assert not GeneticAlgorithm(field, crossover=MyCross()).fused

    class MyGA(GeneticAlgorithm):
        def fitness(self, Z, Q0, target, field=None):
            return super().fitness(Z, Q0, target, field)

    assert not MyGA(field).fused


def test_fused_generation_on_two_threads_equals_one(setup):
    scen, field = setup
    two = ChartField(field.chart, field.evaluator, threads=2)
    a = GeneticAlgorithm(field, GAConfig(seed=6))
    b = GeneticAlgorithm(two, GAConfig(seed=6))
    assert b.field.fast.threads == 2 and b.fused
    for t in (0.0, 0.4):
        for ga in (a, b):
            ga.step(scen.path.target(t), generations=4)
        _same_population(a, b)


def _python_solve(field, Z, target, Q0):
    """``ChartField.solve``'s Python path: the chart's call, then the evaluator's."""
    sol = field.configurations(Z, target, Q0)
    S = np.full(sol.Q.shape[0], -np.inf)
    ok = sol.converged
    S[ok] = field.evaluator(sol.Q[ok])
    got = field.unfused().solve(Z, target, Q0)
    assert all(np.array_equal(a, b) for a, b in zip(got, (sol.Q, S), strict=False))
    return sol.Q, S, sol.status, sol.residual, sol.iterations


def test_a_field_solve_is_one_kernel_pass_with_the_python_paths_results(setup):
    """Rows near the start, far from it (charts that do not converge) and beyond the
    joint limits: configurations, S, statuses, residuals and iterations, bit for bit;
    the work counter counts every row once."""
    from multipreview.chart import IKStatus

    scen, field = setup
    rng = np.random.default_rng(12)
    red, q0 = field.redundant_index, scen.initial_configuration
    lo, hi = field.robot.lower[red], field.robot.upper[red]
    seen = dict.fromkeys(IKStatus, 0)
    for t in np.linspace(0.0, scen.path.duration, 5):
        target = scen.path.target(float(t))
        Z = np.vstack([q0[red] + rng.normal(0, s, (20, red.size)) for s in (0.05, 0.8, 3.0)])
        Z[::7] = np.where(rng.random((Z[::7].shape[0], red.size)) < 0.5, lo - 0.1, hi + 0.1)
        Q0 = np.repeat(q0[None], Z.shape[0], axis=0)
        before = field.evaluations
        got = field.solve(Z, target, Q0)
        assert field.evaluations - before == Z.shape[0]
        for a, b in zip(got, _python_solve(field, Z, target, Q0), strict=True):
            assert np.array_equal(a, b)
        for status in IKStatus:
            seen[status] += int(np.count_nonzero(got.status == status))
        assert np.all(np.isfinite(got.S) == (got.status == IKStatus.CONVERGED))
    assert min(seen.values()) > 0, seen


def test_a_flagged_field_row_is_evaluated_again_by_the_evaluator(setup, monkeypatch):
    """A row the kernel flags (it wants the reference backend) takes the evaluator's S."""
    from multipreview import field as field_module

    scen, field = setup
    rows, flagged = field_module.kf.field_range, []

    def flagging(start, stop, *args):  # the kernel ``ChartField.solve_rows`` calls
        rows(start, stop, *args)
        S, _, _, _, flags = args[-1]
        if start == 0:
            S[0], flags[0] = np.nan, True  # the kernel's S of a flagged row is not used
            flagged.append(start)

    monkeypatch.setattr(field_module.kf, "field_range", flagging)
    q0, red = scen.initial_configuration, field.redundant_index
    Z = q0[red] + np.random.default_rng(13).normal(0, 0.05, (4, red.size))
    Q0, target = np.repeat(q0[None], 4, axis=0), scen.path.target(0.2)
    got = field.solve(Z, target, Q0)
    assert flagged == [0]  # the patch reached the solve (it patched a kernel no longer called)
    assert np.array_equal(got.S, _python_solve(field, Z, target, Q0)[1])


def test_a_field_solve_on_two_threads_is_the_python_paths_and_one_threads(setup):
    """The fused pass in parallel chunks (``ChartField.solve_rows``): the same rows as
    the Python path on two threads and as the fused pass on one, bit for bit."""
    scen, field = setup
    two = ChartField(field.chart, field.evaluator, threads=2)
    rng = np.random.default_rng(14)
    red, q0 = field.redundant_index, scen.initial_configuration
    Z = q0[red] + rng.normal(0, 0.5, (40, red.size))
    Q0, target = np.repeat(q0[None], 40, axis=0), scen.path.target(0.4)
    got = two.solve(Z, target, Q0)
    for want in (two.unfused().solve(Z, target, Q0), field.solve(Z, target, Q0)):
        assert all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))


def test_chunked_kernel_calls_decide_as_one_call(setup):
    """With the work counter's ``chunk`` (a sliced previewer's), the generations, climbs
    and peaks run in calls of about that many rows: the same populations, peaks and
    rows; each count is at most a chunk plus one climb round or one candidate's tests."""
    scen, _ = setup
    chart, ev = scen.chart(), make_evaluator(scen.robot, scen.task, scen.scene, "fast")
    whole, chunked = ChartField(chart, ev), ChartField(chart, ev)
    chunked.work.chunk, steps = 3, []
    chunked.work.watcher = lambda rows: steps.append(rows)
    a, b = (GeneticAlgorithm(f, GAConfig(seed=4, fused=True)) for f in (whole, chunked))
    target = scen.path.target(0.0)
    for ga in (a, b):
        ga.step(target, generations=4)
    _same_population(a, b)
    P = a.population
    for i in np.flatnonzero(np.isfinite(P.S))[:4]:
        p = Peak(P.Z[i].copy(), P.Q[i].copy(), float(P.S[i]))
        x, y = a.climb(p, target, h=0.02), b.climb(p, target, h=0.02)
        assert np.array_equal(x.z, y.z) and np.array_equal(x.q, y.q) and x.S == y.S
    pa, pb = a.peaks(8), b.peaks(8)
    assert len(pa) == len(pb) > 1 and all(x.S == y.S for x, y in zip(pa, pb, strict=True))
    assert a.evaluations == b.evaluations and whole.evaluations == chunked.evaluations
    sizes = np.diff([0, *steps])
    k = a.lower.size
    assert sizes.max() <= 3 - 1 + max(2 * k, 3 * 8) and sizes.size > 3 * a.config.population
