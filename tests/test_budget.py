"""Work budgets of the preview controllers: what each one skips, and that it skips only that."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from multipreview.kinematics import Configuration
from multipreview.preview import ControlState, MultiPreview
from multipreview.scenario import load_scenario


def _prepared(name: str) -> tuple[MultiPreview, ControlState]:
    """A controller of planar4 by variant name, prepared at the start state."""
    scen = load_scenario("planar4")
    ctrl = scen.controller(name)
    assert isinstance(ctrl, MultiPreview)
    state = ControlState(0.0, Configuration(scen.robot, scen.initial_configuration))
    ctrl.prepare(state)
    return ctrl, state


def _spy_steps(ctrl: MultiPreview) -> list[list[tuple[bool, int]]]:
    """From now on, each GA's steps as ``(re-evaluated, rows)``, in order."""
    calls: list[list[tuple[bool, int]]] = [[] for _ in ctrl.gas]
    for i, ga in enumerate(ctrl.gas):

        def spy(target, generations=1, reevaluate=True, _i=i, _step=ga.step):
            before = ctrl.field.evaluations
            out = _step(target, generations, reevaluate)
            calls[_i].append((reevaluate, ctrl.field.evaluations - before))
            return out

        ga.step = spy  # type: ignore[method-assign]
    return calls


def _stage_calls(name: str, periods: int) -> list[list[tuple[bool, int]]]:
    """Each GA's steps (:func:`_spy_steps`) over ``periods`` periods of ``stages``."""
    ctrl, state = _prepared(name)
    calls = _spy_steps(ctrl)
    for n in range(periods):
        ctrl.stages(ControlState(0.01 * n, state.conf))
    return calls


def test_rotate_steps_one_ga_a_period_and_keeps_the_others_peaks():
    scen = load_scenario("planar4")
    ctrl = scen.controller("MultiPreview@preview.rotate=true")
    plain = scen.controller("MultiPreview")
    assert isinstance(ctrl, MultiPreview) and isinstance(plain, MultiPreview)
    state = ControlState(0.0, Configuration(scen.robot, scen.initial_configuration))
    ctrl.prepare(state)
    plain.prepare(state)
    p = ctrl.previews
    gens0 = [ga.generations for ga in ctrl.gas]
    rows0 = ctrl.field.evaluations
    ctrl.stages(state)  # period 0: every GA steps once (no peaks yet)
    assert [ga.generations for ga in ctrl.gas] == [g + 1 for g in gens0]
    for n in range(1, 2 * p + 1):
        before = [ga.generations for ga in ctrl.gas]
        kept = list(ctrl._peaks)
        ctrl.stages(ControlState(0.01 * n, state.conf))
        stepped = [a != b for a, b in zip(before, [ga.generations for ga in ctrl.gas], strict=True)]
        assert stepped == [i == n % p for i in range(p)], n
        for i in range(p):
            if i != n % p:
                assert ctrl._peaks[i] is kept[i]
    # the budget's point: fewer chart rows than stepping every GA every period
    rows_rotate = ctrl.field.evaluations - rows0
    rows1 = plain.field.evaluations
    for n in range(2 * p + 1):
        plain.stages(ControlState(0.01 * n, state.conf))
    assert rows_rotate < 0.8 * (plain.field.evaluations - rows1)
    assert np.all([ga.generations for ga in plain.gas] == np.array(gens0) + 2 * p + 1)


def test_hill_cache_reuses_verdicts_while_the_genes_stay_and_forgets_them_after():
    from multipreview.field import ChartField
    from multipreview.ga import GAConfig, GeneticAlgorithm

    scen = load_scenario("planar4")
    target = scen.path.target(3.0)
    rows = {}
    for keep in (0, 5):
        field = scen.field("fast")
        config = GAConfig(seed=2, hill_cache=keep)
        ga = GeneticAlgorithm(ChartField(field.chart, field.evaluator), config)
        ga.solve(target, max_generations=30)
        n0 = ga.field.evaluations
        first = ga.peaks()
        n1 = ga.field.evaluations
        again = ga.peaks()
        n2 = ga.field.evaluations
        assert n1 > n0  # the first call tests hills
        assert [p.z.tolist() for p in again] == [p.z.tolist() for p in first]
        rows[keep] = n2 - n1
        if keep:
            ga.generations += keep + 1  # the verdicts are now too old
            ga.peaks()
            assert ga.field.evaluations > n2
    assert rows[0] > 0  # without the cache: tested again
    assert rows[5] == 0  # with it: no hill-valley row


def test_rotate_re_evaluates_each_ga_every_reevaluate_every_of_its_own_steps():
    """p = 2 and reevaluate_every = 2 share a factor: counted in periods, GA 1 never would."""
    name = "MultiPreview@preview.rotate=true@preview.previews=2@preview.reevaluate_every=2"
    calls = _stage_calls(name, 12)
    flags = [[f for f, _ in c] for c in calls]
    assert flags[0] == [True, False] * 3  # steps at periods 0, 2, ..., 10
    assert flags[1] == [True] + [False, True] * 3  # at 0 (no peaks yet), then 1, 3, ..., 11


def test_the_path_horizon_keeps_the_previews_within_the_path():
    scen = load_scenario("planar4")  # a 16 s path, p = 3, T = 3 s
    fixed = scen.controller("MultiPreview")
    path = scen.controller("MultiPreview@preview.horizon=path")
    assert isinstance(fixed, MultiPreview) and isinstance(path, MultiPreview)
    assert np.allclose(fixed.future_times(10.0), [13.0, 16.0, 19.0])  # the paper's, past the end
    assert np.allclose(path.future_times(1.0), [4.0, 7.0, 10.0])  # room left: the same
    assert np.allclose(path.future_times(10.0), [12.0, 14.0, 16.0])  # the rest, in thirds
    assert np.allclose(path.future_times(16.0), [16.0, 16.0, 16.0])


def test_local_adds_the_local_methods_step_to_the_previews_reference():
    from multipreview.preview.no_preview import gradient_reference

    scen = load_scenario(str(Path(__file__).resolve().parents[1] / "suites" / "generated"
                             / "pa10" / "pa10-s0-007.toml"))  # fmt: skip
    state = ControlState(0.0, Configuration(scen.robot, scen.initial_configuration))
    outs = []
    for name in ("SinglePreview@preview.local=0", "SinglePreview"):  # local = 1 by default
        ctrl = scen.controller(name)
        ctrl.prepare(state)
        outs.append(ctrl.reference(state).q_ref)
    step = gradient_reference(ctrl.field, ctrl.path, state, ctrl.local) - state.conf.q
    assert np.abs(step).max() > 1e-3  # the arm starts inside d_s: a real step
    assert np.allclose(outs[1] - outs[0], step, atol=1e-12)


def test_budget_turns_steps_the_gas_in_turn_while_the_estimate_fits():
    from multipreview.preview.budget import budget_turns

    rows = [100, 60, 80]
    assert budget_turns(0, rows, 50, float("inf")) == ((0, 1, 2), 0)  # no budget: all
    assert budget_turns(0, rows, 50, 0) == ((0,), 1)  # rotate: the first in turn only
    assert budget_turns(2, rows, 50, 0) == ((2,), 0)  # the turn wraps
    assert budget_turns(0, rows, 50, 210) == ((0, 1), 2)  # 50 + 100 + 60 fits, + 80 not
    assert budget_turns(0, rows, 50, 209) == ((0,), 1)
    assert budget_turns(1, rows, 50, 290) == ((1, 2, 0), 1)  # 50 + 60 + 80 + 100 = 290
    assert budget_turns(1, rows, 500, 10) == ((1,), 2)  # over budget: still one a period


def _run(name: str, duration: float = 0.3):
    from multipreview.simulation import SimulationConfig, simulate

    scen = load_scenario("planar4")
    ctrl = scen.controller(name)
    return simulate(scen, ctrl, SimulationConfig(duration=duration)), ctrl


def test_a_row_budget_spans_rotate_to_the_unbudgeted_controller():
    runs = {n: _run(n)[0] for n in ("MultiPreview", "MultiPreview@preview.rotate=true")}
    for name, same in (
        ("MultiPreview@preview.rows=1000000000", "MultiPreview"),  # fits every GA
        ("MultiPreview@preview.rows=1", "MultiPreview@preview.rotate=true"),  # one a period
    ):
        run = _run(name)[0]
        assert np.array_equal(run.q, runs[same].q), name
        assert np.array_equal(run.q_ref, runs[same].q_ref), name


def test_a_row_budget_steps_as_many_gas_as_its_estimate_fits():
    """The GAs stepped each period, against an estimate kept here from each GA's calls."""
    from multipreview.preview.budget import budget_turns

    ctrl, state = _prepared("MultiPreview@preview.rows=450@preview.reevaluate_every=4")
    calls = _spy_steps(ctrl)
    ctrl.reference(state)  # period 0: every GA steps, and the turn moves on by one
    turn, counts, kinds = 1, [], set()
    for n in range(1, 40):
        estimate = []
        for c in calls:
            fresh = len(c) % 4 == 0  # this GA's next step re-evaluates
            same = [rows for f, rows in c if f == fresh]
            estimate.append(same[-1] if same else c[-1][1])
            kinds.add(bool(same) and fresh)
        due = budget_turns(turn, estimate, ctrl.period_rows.other, 450).due
        before = [len(c) for c in calls]
        rows0 = ctrl.field.evaluations
        ctrl.reference(ControlState(0.01 * n, state.conf))
        stepped = [i for i, c in enumerate(calls) if len(c) > before[i]]
        assert stepped == sorted(due), n
        turn = (due[-1] + 1) % 3
        ga_rows = sum(calls[i][-1][1] for i in stepped)
        assert ctrl.period_rows == (ga_rows, ctrl.field.evaluations - rows0 - ga_rows), n
        counts.append(len(stepped))
    assert 1 in counts and max(counts) > 1  # the budget decides, period by period
    assert True in kinds  # a re-evaluating step was estimated from one of its kind


def test_a_row_budget_is_validated():
    import pytest

    from multipreview.errors import MultipreviewError
    from multipreview.preview import PreviewConfig

    with pytest.raises(MultipreviewError, match=r"PreviewConfig\.rows: must be >= 0"):
        PreviewConfig(rows=-1)
    with pytest.raises(MultipreviewError, match="one budget or the other"):
        PreviewConfig(rows=300, rotate=True)
    with pytest.raises(MultipreviewError, match=r"PreviewConfig\.rows"):
        PreviewConfig(rows=2.5)  # type: ignore[arg-type]


def test_a_reset_repeats_the_run_of_a_new_controller():
    """The GAs restart from their seeds, the row budget's turn and estimates start again."""
    from multipreview.simulation import SimulationConfig, simulate

    scen = load_scenario("planar4")
    config = SimulationConfig(duration=0.3)
    for name in ("MultiPreview", "MultiPreview@preview.rows=450"):
        used = scen.controller(name)
        simulate(scen, used, config)
        rows0 = used.field.evaluations
        again = simulate(scen, used, config)  # reset by simulate
        rows1 = used.field.evaluations
        new = scen.controller(name)
        fresh = simulate(scen, new, config)
        assert np.array_equal(again.q_ref, fresh.q_ref), name
        assert rows1 - rows0 == new.field.evaluations - rows1, name  # the same work


def test_rotate_steps_one_ga_a_period_even_when_steps_cost_no_rows():
    """With no generations and no re-evaluation a GA's step solves nothing: still one a period."""
    name = "MultiPreview@preview.rotate=true@preview.generations=0@preview.reevaluate_every=1000"
    calls = _stage_calls(name, 7)
    assert [len(c) for c in calls] == [3, 3, 3]  # period 0 all three, then 0, 1, 2, 0, 1, 2
