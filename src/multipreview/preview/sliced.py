"""Multi preview on one core at 1 kHz: the previewer's work sliced into the periods (issue 12).

A whole multi-preview period (GAs, peaks, own-basin climbs, transition checks,
selection: :meth:`MultiPreview.reference`) costs several milliseconds, more than a
1 ms control period. :class:`SlicedPreview` runs it as a coroutine (a greenlet)
beside the control step, on the same core and thread: each period the previewer
resumes where it paused, and pauses again at the first point where the chart + S
rows it solved this period reach ``rows`` (the field's work counter,
:class:`~multipreview.field.WorkCounter`, is the only place it is watched, so a
pause falls between two kernel calls, never inside one; the counter's ``chunk``
splits the long calls so that a slice ends at about ``rows`` rows). When a preview finishes,
its answer is published at the next period and the next preview starts there, on
that period's state. The control step (Eqs. 27-28 and the safety term, the split's
compiled law) runs every period on the last published ``q_ref``, as in
:class:`~multipreview.preview.split.SplitPreview`.

What is sliced is only *when* the work runs: the previewer's calls, their order and
their random numbers are those of one uninterrupted :meth:`MultiPreview.reference`
on the same state, so each preview's answer is the same bits (tests hold it), and a
run repeats bit for bit because the pauses depend on row counts only, never on the
clock. One exception: with a work budget on (``[controller.preview] rows`` or
``rotate``, off by default), the budget measures rows as counter differences, and
the rows a published fallback's local reference solves between two slices enter
them, as do the rows of chunked calls before a rare fallback to Python
(``ga/fused.py``). With ``rows`` larger than any preview's work every preview ends in the
period it starts, and the controller is :class:`SplitPreview` with ``delay = 1``
(its ``config`` is that; ``previewer_periods`` stays empty).

A preview spans as many periods as its rows need (667 rows on pa10-paper: 8 periods
at 64 rows a period), so ``q_ref`` is older than with the synchronous controller:
:attr:`SlicedPreview.ages` records its age each period, and
:attr:`SlicedPreview.cycle_starts` when each preview started (the previewer's rate,
in simulated time). A period's time is the control step, the previewer's Python up
to its pause and its last kernel call, which can overshoot ``rows``. During a
slice the work counter's ``chunk`` is the slice's rows left (``rows`` at its start,
lowered after each call), so the GA's generations, climbs and peaks, the fused field
solves on one chart thread and the compiled transition checks run in calls that end
the slice at ``rows`` rows plus at most one climb round, one candidate's hill-valley
tests or one point's retry, with the same decisions (``ga/fused.py``,
``CompiledMoves``; ``tests/test_fused.py``, ``tests/test_transition_points.py``,
``tests/test_sliced.py``); anything solved on several chart threads, ``configurations``
and the Coal path are still one call each
(``benchmarks/bench_controller.py`` measures the periods' median, p95 and worst at
1 ms, and the largest slice). A previewer that raises loses its preview (the
exception reaches the caller; the next period starts a new one).

One thread: a preview is resumed only in the thread it started in, and the field's
work counter has one watcher slot, saved and restored by each slice, so
controllers that share a field (a scenario's controllers do) may be stepped in turn
in one thread, not in several threads at once. Rows that another controller solves
on a shared field also enter a work budget's measurement (see above).
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

from greenlet import greenlet

from multipreview.config import check_fields, require
from multipreview.errors import MultipreviewError
from multipreview.field import WorkCounter
from multipreview.preview.base import ControlOutput, ControlState
from multipreview.preview.compiled import CompiledLaw
from multipreview.preview.multi_preview import MultiPreview
from multipreview.preview.split import LAWS, SplitConfig, SplitPreview, law_name


@dataclass(frozen=True)
class SlicedConfig:
    """Settings of :class:`SlicedPreview` (the scenario's ``[controller.sliced]`` table).

    Attributes:
        rows: the chart + S rows after which the previewer pauses in a period
            (>= 1; it pauses after the kernel call that reaches them).
        law: the control step's law, ``"compiled"`` or ``"python"``.
    """

    rows: int = 64
    law: str = "compiled"

    def __post_init__(self) -> None:
        check_fields(self)
        require(self.rows >= 1, self, "rows", ">= 1 [chart + S rows a period]", self.rows)
        require(self.law in LAWS, self, "law", f"one of {LAWS}", self.law)


class SlicedPreview(SplitPreview):
    """Multi preview whose previewer runs in slices of ``rows`` rows a period.

    Attributes:
        sliced: the slicing settings.
        cycle_starts: the periods (step indices since :meth:`reset`) where a preview
            started.
        slice_rows: the rows the previewer solved in each period.
        ages: the age of the published ``q_ref`` in each period [periods]: the
            period minus the one its preview started at.
    """

    name = "SlicedPreview"
    options_table: ClassVar[str] = "sliced"
    options_type: ClassVar[type[Any]] = SlicedConfig

    def __init__(
        self,
        previewer: MultiPreview,
        config: SlicedConfig | None = None,
        law: CompiledLaw | None = None,
    ) -> None:
        """Wrap ``previewer`` (its path, field and gains are this controller's).

        Args:
            previewer: the multi-preview controller.
            config: the slice's rows and the law's name (default: 64 rows, and the
                law ``law`` gives).
            law: the control step's compiled law (None: the Python law).

        Raises:
            MultipreviewError: as :class:`SplitPreview` (``config.law`` names another
                law than ``law`` is).
        """
        self.sliced = config or SlicedConfig(law=law_name(law))
        super().__init__(previewer, SplitConfig(delay=1, law=self.sliced.law), law)
        self.cycle_starts: list[int] = []
        self.slice_rows: list[int] = []
        self.ages: list[int] = []
        self._worker: greenlet | None = None
        self._started = 0  # the period the running preview started at
        self._thread = threading.get_ident()  # the running preview's thread
        self._published_start = 0

    def close(self) -> None:
        """End a preview still running (GreenletExit at its pause: it unwinds and ends).

        A preview paused in another thread cannot be resumed here: it is dropped
        (greenlet ends it in its own thread).
        """
        worker, self._worker = self._worker, None
        if worker is not None and not worker.dead and threading.get_ident() == self._thread:
            worker.parent = greenlet.getcurrent()
            worker.throw()

    def prepare(self, state: ControlState) -> None:
        """End a preview still running, then converge and publish as the split does."""
        self.close()
        super().prepare(state)
        self.cycle_starts, self.slice_rows, self.ages = [], [], []
        self._published_start = 0

    def reference(self, state: ControlState) -> ControlOutput:
        """Publish a finished preview, run this period's slice, give the published answer.

        Raises:
            MultipreviewError: called from another thread than the running preview's,
                or the previewer ended without an answer.
            Exception: what the previewer raised (the preview is dropped; the next
                period starts a new one).
        """
        n = self.next_period(state)
        if self._pending is not None:
            self._published, self._pending = self._pending, None
            self._published_start = self._started
        self.ages.append(n - self._published_start)
        if self._worker is None:
            self._started, self._thread = n, threading.get_ident()
            self.cycle_starts.append(n)
            self._worker = greenlet(self.previewer.reference)
            answer = self._slice(state)
        else:
            answer = self._slice(None)
        if answer is not None:
            self._pending, self._worker = answer, None
        return self.published_output(state)

    def _slice(self, start: ControlState | None) -> ControlOutput | None:
        """Run the previewer to its pause (None) or its end (its answer); ``start`` begins one."""
        worker = self._worker
        assert worker is not None
        self._check_thread()
        work = self.field.work
        mark, saved, saved_chunk = work.rows, work.watcher, work.chunk
        work.watcher = _Pause(self.sliced.rows, mark, worker, saved, work)
        work.chunk = self.sliced.rows
        worker.parent = greenlet.getcurrent()  # the pause returns to this caller
        try:
            answer = worker.switch(start) if start is not None else worker.switch()
        except BaseException:
            self._worker = None  # the preview is lost: the next period starts one
            raise
        finally:
            work.watcher, work.chunk = saved, saved_chunk
            self.slice_rows.append(work.rows - mark)
        if not worker.dead:
            return None
        if not isinstance(answer, ControlOutput):  # e.g. a GreenletExit, returned as a value
            self._worker = None
            raise MultipreviewError(
                f"SlicedPreview: the previewer ended without an answer (it gave {answer!r})"
            )
        return answer

    def _check_thread(self) -> None:
        if threading.get_ident() != self._thread:
            raise MultipreviewError(
                "SlicedPreview: a preview started in one thread is resumed only in it; "
                "call reference() from one thread, or prepare() in the new one first"
            )


class _Pause:
    """The work counter's watcher in a slice: back to the control loop once its rows are spent.

    Until then it sets the counter's ``chunk`` to the slice's rows left, so that the
    next chunked call stops about where the slice ends. It holds the worker weakly
    and not the controller (a paused worker's stack holds this object), so a
    controller dropped mid-preview is freed with its worker. The watcher that was
    installed before the slice is called first (chained).
    """

    def __init__(
        self,
        rows: int,
        mark: int,
        worker: greenlet,
        chained: Callable[[int], None] | None,
        work: WorkCounter,
    ) -> None:
        self.rows, self.mark, self.chained, self.work = rows, mark, chained, work
        self.worker = weakref.ref(worker)

    def __call__(self, count: int) -> None:
        if self.chained is not None:
            self.chained(count)
        if greenlet.getcurrent() is not self.worker():  # not the preview's rows
            return
        left = self.rows - (count - self.mark)
        if left > 0:
            self.work.chunk = left
            return
        parent = greenlet.getcurrent().parent
        assert parent is not None  # set by the slice
        parent.switch()  # the next slice resumes here, with its own watcher and chunk
