"""Multi preview on one core at 1 kHz: the previewer's work sliced into the periods (issue 12).

A whole multi-preview period (GAs, peaks, own-basin climbs, transition checks,
selection: :meth:`MultiPreview.reference`) costs several milliseconds, more than a
1 ms control period. :class:`SlicedPreview` runs it as a coroutine (a greenlet)
beside the control step, on the same core and thread: each period the previewer
resumes where it paused, and pauses again at the first point where the chart + S
rows it solved this period reach ``rows`` (the field's work counter,
:class:`~multipreview.field.WorkCounter`, is the only place it is watched, so a
pause falls between two kernel calls, never inside one). When a preview finishes,
its answer is published at the next period and the next preview starts there, on
that period's state. The control step (Eqs. 27-28 and the safety term, the split's
compiled law) runs every period on the last published ``q_ref``, as in
:class:`~multipreview.preview.split.SplitPreview`.

What is sliced is only *when* the work runs: the previewer's calls, their order and
their random numbers are those of one uninterrupted :meth:`MultiPreview.reference`
on the same state, so each preview's answer is the same bits (tests hold it), and a
run repeats bit for bit because the pauses depend on row counts only, never on the
clock. With ``rows`` larger than any preview's work every preview ends in the
period it starts, and the controller is :class:`SplitPreview` with ``delay = 1``.

A preview spans as many periods as its rows need (about 667 / ``rows`` on
pa10-paper), so ``q_ref`` is older than with the synchronous controller:
:attr:`SlicedPreview.ages` records its age each period, and
:attr:`SlicedPreview.cycle_starts` when each preview started (the previewer's rate).
A period's time is the control step, the previewer's Python up to its pause and its
last kernel call, which can overshoot ``rows`` by one call's rows (a population's
re-evaluation or a generation of 64; ``benchmarks/bench_controller.py`` measures
the periods' median, p95 and worst at 1 ms).
"""

from __future__ import annotations

from dataclasses import dataclass

from greenlet import greenlet

from multipreview.config import check_fields, require
from multipreview.field import ChartField
from multipreview.path import HandPath
from multipreview.preview.base import ControllerSettings, ControlOutput, ControlState
from multipreview.preview.compiled import CompiledLaw
from multipreview.preview.multi_preview import MultiPreview
from multipreview.preview.split import LAWS, SplitConfig, SplitPreview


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

    def __init__(
        self,
        previewer: MultiPreview,
        config: SlicedConfig | None = None,
        law: CompiledLaw | None = None,
    ) -> None:
        """Wrap ``previewer`` (its path, field and gains are this controller's).

        Args:
            previewer: the multi-preview controller.
            config: the slice's rows (``config.law`` is read by :meth:`from_settings`).
            law: the control step's compiled law (None: the Python law).
        """
        self.sliced = config or SlicedConfig()
        super().__init__(previewer, SplitConfig(delay=1, law=self.sliced.law), law)
        self.cycle_starts: list[int] = []
        self.slice_rows: list[int] = []
        self.ages: list[int] = []
        self._worker: greenlet | None = None
        self._mark = 0  # the work counter when this period's slice began
        self._started = 0  # the period the running preview started at
        self._published_start = 0

    @classmethod
    def from_settings(
        cls, path: HandPath, field: ChartField, settings: ControllerSettings
    ) -> SlicedPreview:
        """A :class:`MultiPreview` from the same settings, sliced by ``[controller.sliced]``."""
        config = settings.options.get("sliced") or SlicedConfig()
        law = CompiledLaw(field, settings.gains, path.table()) if config.law == "compiled" else None
        return cls(MultiPreview.from_settings(path, field, settings), config, law)

    def prepare(self, state: ControlState) -> None:
        """End a preview still running, then converge and publish as the split does."""
        if self._worker is not None and not self._worker.dead:
            self._worker.throw()  # GreenletExit at its pause: it unwinds and ends
        self._worker = None
        super().prepare(state)
        self.cycle_starts, self.slice_rows, self.ages = [], [], []
        self._published_start = 0

    def reference(self, state: ControlState) -> ControlOutput:
        """Publish a finished preview, run this period's slice, give the published answer."""
        if self._published is None:
            self.prepare(state)
        n, self._n = self._n, self._n + 1
        if self._pending is not None:
            self._published, self._pending = self._pending, None
            self._published_start = self._started
        if self._worker is None:
            self._started = n
            self.cycle_starts.append(n)
            self._worker = greenlet(self.previewer.reference)
            answer = self._slice(state)
        else:
            answer = self._slice()
        if self._worker.dead:
            self._pending, self._worker = answer, None
        self.ages.append(n - self._published_start)
        return self.published_output(state)

    def _slice(self, *start: ControlState) -> ControlOutput | None:
        """Run the previewer until its pause (or its end: its answer); ``start`` begins one."""
        assert self._worker is not None
        work = self.field.work
        self._mark = work.rows
        saved, work.watcher = work.watcher, self._pause_when_due
        try:
            answer = self._worker.switch(*start)
        finally:
            work.watcher = saved
            self.slice_rows.append(work.rows - self._mark)
        return answer if self._worker.dead else None

    def _pause_when_due(self, rows: int) -> None:
        """The work counter's watcher: back to the control loop once the slice's rows are spent."""
        worker = self._worker
        due = rows - self._mark >= self.sliced.rows
        if due and worker is not None and greenlet.getcurrent() is worker:
            assert worker.parent is not None  # the control loop's greenlet
            worker.parent.switch()
