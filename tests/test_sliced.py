"""The sliced previewer: multi preview's work spread over the periods, answers unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from multipreview.config import ConfigError
from multipreview.errors import MultipreviewError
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


def _counts(
    ctrl: MultiPreview, state: ControlState, chunk: int | None, sliced: bool = False
) -> tuple[np.ndarray, list[int]]:
    """One uninterrupted reference's q_ref and the work counter's values, one per change,
    its kernel calls in chunks of ``chunk`` rows, or (``sliced``) of the rows left in
    slices of ``chunk`` rows (as a sliced previewer's are: a slice ends at the first
    count ``chunk`` rows past its start, and the next starts there)."""
    seen: list[int] = []
    work, mark = ctrl.field.work, [ctrl.field.work.rows]

    def watch(count: int) -> None:
        seen.append(count)
        if sliced and chunk is not None:
            if count - mark[0] >= chunk:
                mark[0] = count
            work.chunk = chunk - (count - mark[0])

    work.watcher, work.chunk = watch, chunk
    try:
        q_ref = ctrl.reference(state).q_ref
    finally:
        ctrl.field.work.watcher, ctrl.field.work.chunk = None, None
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
    """Answers, publication periods, pauses and ages against one MultiPreview run alone.

    At one row a period a preview (about 1,000 rows on planar4) spans about 1,000
    periods: the recorded states are gone through again, 40 times (any sequence of
    states will do)."""
    states = states * (40 if rows == 1 else 1)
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
        answer, counts = _counts(alone, states[c], rows, sliced=True)
        want = _slices(counts, mark, rows)
        if end < len(states):  # a finished preview: its slices are those of the rule
            assert sliced.slice_rows[c:end] == want, k
        mark = counts[-1]
    assert sliced.field.work.chunk is None  # each slice restores the chunk it found
    # the calls stop at the slice's rows left: a slice ends a climb round (2k = 4 rows)
    # or a candidate's hill-valley tests past ``rows``, not a whole call of ``rows``
    assert rows <= max(sliced.slice_rows) <= rows + 8, max(sliced.slice_rows)


def test_in_closed_loop_the_paused_previews_answer_as_uninterrupted_ones(planar):
    """The control step and the simulation's checks run while a preview is paused.

    They share the field with the paused previewer: its answers must not change.
    """
    sliced = _sliced(planar)
    run = simulate(planar, sliced, SimulationConfig(duration=0.8))
    pairs = zip(run.t, run.q, strict=True)
    states = [ControlState(float(t), Configuration(planar.robot, q)) for t, q in pairs]
    alone = planar.controller("MultiPreview")
    alone.prepare(states[0])
    answer, starts = alone.reference(states[0]).q_ref, sliced.cycle_starts
    assert len(starts) >= 3 and run.q_ref.shape[0] == len(states)
    for c, end in zip(starts, [*starts[1:], len(states)], strict=True):
        assert all(np.array_equal(q_ref, answer) for q_ref in run.q_ref[c:end]), c
        answer = alone.reference(states[c]).q_ref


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


def test_another_watcher_still_sees_every_count(planar, states):
    """A watcher installed before (a profiler's) is chained in a slice, and back after it."""
    sliced = _sliced(planar)
    sliced.prepare(states[0])  # not sliced: converges the GAs, publishes a first answer
    outside: list[int] = []
    sliced.field.work.watcher = outside.append
    try:
        before = sliced.field.evaluations
        for s in states[:6]:
            sliced.reference(s)
            assert sliced.field.work.watcher == outside.append
    finally:
        sliced.field.work.watcher = None  # the field is the module's
    assert outside and outside[-1] == sliced.field.evaluations > before
    assert len(outside) > len(sliced.slice_rows)  # every count, not one a slice


def test_a_previewer_that_raises_loses_its_preview_only(planar, states):
    """The exception reaches the caller; the next period starts a new preview."""

    class Fails(MultiPreview):
        calls = 0

        def reference(self, state):
            Fails.calls += 1
            self.field.evaluations += 5
            if Fails.calls == 2:
                raise ValueError("previewer failed (test)")
            return super().reference(state)

    multi = planar.controller("MultiPreview")
    previewer = Fails(multi.path, multi.field, multi.gains, multi.config, None, multi.local)
    sliced = SlicedPreview(previewer, SlicedConfig(rows=2, law="python"))
    sliced.prepare(states[0])  # call 1
    sliced.reference(states[1])  # call 2: paused after its 5 rows
    with pytest.raises(ValueError, match="previewer failed"):
        sliced.reference(states[2])  # ... and raises when resumed
    assert sliced.cycle_starts == [0] and len(sliced.ages) == len(sliced.slice_rows) == 2
    for s in states[3:30]:
        assert not sliced.reference(s).fallback  # a new preview, then its answers
    assert len(sliced.cycle_starts) >= 2


def test_a_controller_dropped_mid_preview_is_freed(planar, states):
    import gc
    import weakref

    sliced = _sliced(planar)
    for s in states[:3]:
        sliced.reference(s)
    assert sliced._worker is not None and not sliced._worker.dead  # mid-preview
    gone, worker_gone = weakref.ref(sliced), weakref.ref(sliced._worker)
    del sliced
    gc.collect()
    assert gone() is None and worker_gone() is None
    assert planar.controller("MultiPreview").field.work.watcher is None


def test_sliced_config_is_validated(planar):
    with pytest.raises(ScenarioError, match=r"\[sliced\]: SlicedConfig.rows: must be >= 1"):
        planar.controller("SlicedPreview@sliced.rows=0")
    with pytest.raises(ScenarioError, match=r"SlicedConfig.law: must be one of"):
        planar.controller("SlicedPreview@sliced.law=fast")
    with pytest.raises(ConfigError, match="rows"):
        SlicedConfig(rows=0)


def test_a_published_fallback_is_the_local_method_at_the_present_state(planar, states):
    from multipreview.preview import ControlOutput
    from multipreview.preview.no_preview import gradient_reference

    class NoSequence(MultiPreview):
        def reference(self, state):
            self.field.evaluations += 5  # some work, then no sequence
            return ControlOutput(np.asarray(state.conf.q).copy(), fallback="none (test)")

    multi = planar.controller("MultiPreview")
    previewer = NoSequence(multi.path, multi.field, multi.gains, multi.config, None, multi.local)
    sliced = SlicedPreview(previewer, SlicedConfig(rows=2, law="python"))
    sliced.prepare(states[0])
    for s in states[1:8]:
        out = sliced.reference(s)
        assert out.fallback
        want = gradient_reference(sliced.field, sliced.path, s, previewer.local)
        assert np.array_equal(out.q_ref, want)
    assert sliced.slice_rows == [5, 0] * 3 + [5]  # paused after its 5 rows, ended next period


def test_a_pause_returns_to_the_caller_of_the_period(planar, states):
    """A preview started in another greenlet (a task) pauses back to whoever resumes it."""
    from greenlet import greenlet

    sliced = _sliced(planar)
    sliced.prepare(states[0])

    def task():
        sliced.reference(states[1])  # the preview starts here and pauses
        greenlet.getcurrent().parent.switch()  # the task waits, still alive
        return "the task's end"

    waiting = greenlet(task)
    waiting.switch()
    out = sliced.reference(states[2])  # resumed from the main greenlet
    assert not isinstance(out, str) and len(sliced.ages) == 2
    assert sliced.field.work.watcher is None and not waiting.dead


def test_a_previewer_ending_without_an_answer_is_an_error(planar, states):
    """greenlet returns a GreenletExit raised inside as the worker's value: not published."""
    from greenlet import GreenletExit

    class Quits(MultiPreview):
        def reference(self, state):
            raise GreenletExit("quits (test)")

    multi = planar.controller("MultiPreview")
    previewer = Quits(multi.path, multi.field, multi.gains, multi.config, None, multi.local)
    sliced = SlicedPreview(previewer, SlicedConfig(law="python"))
    sliced._published = multi.reference(states[0])  # as if prepared
    with pytest.raises(MultipreviewError, match="ended without an answer"):
        sliced.reference(states[1])
    assert sliced._pending is None and sliced._worker is None


def test_prepare_in_another_thread_starts_over_there(planar, states):
    import threading

    sliced = _sliced(planar)
    for s in states[:3]:
        sliced.reference(s)
    assert sliced._worker is not None and not sliced._worker.dead  # paused in this thread
    errors: list[BaseException] = []

    def elsewhere() -> None:
        try:
            with pytest.raises(MultipreviewError, match="resumed only in it"):
                sliced.reference(states[3])
            sliced.prepare(states[3])  # drops the paused preview, starts over here
            for s in states[3:8]:
                sliced.reference(s)
        except BaseException as exc:  # reported in the main thread
            errors.append(exc)

    thread = threading.Thread(target=elsewhere)
    thread.start()
    thread.join()
    assert not errors, errors
    assert sliced.cycle_starts[0] == 0 and len(sliced.ages) == 5


def test_the_law_named_is_the_law_given(planar):
    multi = planar.controller("MultiPreview")
    with pytest.raises(MultipreviewError, match="law = 'compiled' but the law given is 'python'"):
        SlicedPreview(multi, SlicedConfig(law="compiled"))
    assert SlicedPreview(multi).sliced.law == "python"  # the default follows the law given
    # from [controller.sliced]: the law it names is built (the split's from_settings)
    assert _sliced(planar).law is not None and _sliced(planar).config.delay == 1
    assert planar.controller("SlicedPreview@sliced.law=python").law is None


@pytest.mark.parametrize("rows", [1, ROWS])
def test_a_chunked_preview_answers_and_counts_as_an_unchunked_one(planar, states, rows):
    """The work counter's chunk cuts the GA's kernel calls into calls of about ``rows``
    rows: the same answer, the same rows, more counter changes."""
    answers, finals, changes = [], [], []
    for chunk in (None, rows):
        alone = planar.controller("MultiPreview")
        assert isinstance(alone, MultiPreview)
        alone.prepare(states[0])
        start = alone.field.evaluations
        q_ref, counts = _counts(alone, states[0], chunk)
        answers.append(q_ref)
        finals.append(counts[-1] - start)
        changes.append(len(counts))
    assert np.array_equal(answers[0], answers[1]) and finals[0] == finals[1]
    assert changes[1] > changes[0]
