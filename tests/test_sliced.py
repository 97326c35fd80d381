"""The sliced previewer: multi preview's work spread over the periods, answers unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from multipreview.kinematics import Configuration
from multipreview.preview import ControlState, MultiPreview, SlicedConfig, SlicedPreview
from multipreview.scenario import ScenarioError, load_scenario
from multipreview.simulation import SimulationConfig, simulate

ROWS = 24  # well under one preview's rows on planar4, so that a preview spans periods


@pytest.fixture(scope="module")
def planar():
    return load_scenario("planar4")


@pytest.fixture(scope="module")
def states(planar):
    """States along a recorded NoPreview run (any sequence of states will do)."""
    run = simulate(planar, planar.controller("NoPreview"), SimulationConfig(duration=0.8))
    pairs = zip(run.t, run.q, strict=True)
    return [ControlState(float(t), Configuration(planar.robot, q)) for t, q in pairs]


def _sliced(scen, rows=ROWS):
    ctrl = scen.controller(f"SlicedPreview@sliced.rows={rows}")
    assert isinstance(ctrl, SlicedPreview) and ctrl.sliced.rows == rows
    return ctrl


def _counts(ctrl: MultiPreview, state: ControlState) -> tuple[np.ndarray, list[int]]:
    """One uninterrupted reference's q_ref and the work counter's values, one per change."""
    seen: list[int] = []
    ctrl.field.work.watcher = seen.append
    try:
        q_ref = ctrl.reference(state).q_ref
    finally:
        ctrl.field.work.watcher = None
    return q_ref, seen


def _slices(counts: list[int], start: int, rows: int) -> list[int]:
    """Brute force of the pause rule: a slice ends at the first count ``rows`` past its start.

    The preview ends in the slice after its last pause (with no rows if it paused at
    its last count).
    """
    slices, mark = [], start
    for c in counts:
        if c - mark >= rows:
            slices.append(c - mark)
            mark = c
    return [*slices, counts[-1] - mark]


def test_unbounded_slices_are_the_split_with_delay_one(planar):
    cfg = SimulationConfig(duration=0.5)
    sliced = simulate(planar, _sliced(planar, 10**9), cfg)
    split = simulate(planar, planar.controller("SplitPreview@split.delay=1"), cfg)
    assert np.array_equal(sliced.q, split.q) and np.array_equal(sliced.q_ref, split.q_ref)


@pytest.mark.parametrize("rows", [1, ROWS])  # 1: some kernel calls solve one row
def test_each_preview_is_an_uninterrupted_one_paused_by_rows(planar, states, rows):
    """Answers, publication periods, pauses and ages against one MultiPreview run alone."""
    sliced = _sliced(planar, rows)
    published = [sliced.reference(s).q_ref for s in states]
    starts = sliced.cycle_starts
    assert len(starts) >= 3 and min(np.diff(starts)) > 1  # previews span periods
    alone = planar.controller("MultiPreview")
    assert isinstance(alone, MultiPreview)
    alone.prepare(states[0])
    answer, mark = alone.reference(states[0]).q_ref, alone.field.evaluations
    for k, (c, end) in enumerate(zip(starts, [*starts[1:], len(states)], strict=True)):
        for n in range(c, end):  # the previous preview's answer, published at c
            assert np.array_equal(published[n], answer), (k, n)
            assert sliced.ages[n] == n - (starts[k - 1] if k else 0)
        answer, counts = _counts(alone, states[c])
        want = _slices(counts, mark, rows)
        if end < len(states):  # a finished preview: its slices are those of the rule
            assert sliced.slice_rows[c:end] == want, k
        mark = counts[-1]


def test_a_sliced_run_repeats_bit_for_bit(planar):
    cfg = SimulationConfig(duration=0.5)
    a, b = (simulate(planar, _sliced(planar), cfg) for _ in "ab")
    assert np.array_equal(a.q, b.q) and np.array_equal(a.q_ref, b.q_ref)


def test_prepare_mid_preview_ends_it_and_starts_over(planar, states):
    """A reset in the middle of a preview: the run from there is a new controller's."""
    used = _sliced(planar)
    for s in states[:5]:
        used.reference(s)
    worker = used._worker
    assert worker is not None and not worker.dead  # mid-preview
    j = 5
    used.prepare(states[j])
    assert worker.dead and used.field.work.watcher is None
    fresh = _sliced(planar)
    fresh.prepare(states[j])
    for s in states[j:]:
        assert np.array_equal(used.reference(s).q_ref, fresh.reference(s).q_ref)
    assert used.cycle_starts == fresh.cycle_starts and used.slice_rows == fresh.slice_rows


def test_the_watcher_is_only_installed_for_a_slice(planar, states):
    sliced = _sliced(planar)
    sliced.prepare(states[0])  # not sliced: converges the GAs, publishes a first answer
    outside: list[int] = []
    sliced.field.work.watcher = outside.append  # another watcher, e.g. a profiler's
    for s in states[:6]:
        sliced.reference(s)
        assert sliced.field.work.watcher == outside.append
    assert outside == []  # the slices' counts went to the slicer only
    before = sliced.field.evaluations
    sliced.field.evaluations += 3  # outside a slice: the other watcher sees it, no pause
    assert outside == [before + 3]


def test_sliced_config_is_validated(planar):
    with pytest.raises(ScenarioError, match=r"\[sliced\]: SlicedConfig.rows: must be >= 1"):
        planar.controller("SlicedPreview@sliced.rows=0")
    with pytest.raises(ScenarioError, match=r"SlicedConfig.law: must be one of"):
        planar.controller("SlicedPreview@sliced.law=fast")
    with pytest.raises(Exception, match="rows"):
        SlicedConfig(rows=0)
