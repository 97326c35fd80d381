"""The real-time split of multi preview, simulated deterministically (issue 12, item 3).

In a real controller the previewer (GAs, peaks, selection: :meth:`MultiPreview.reference`)
cannot finish within one control period; it runs beside the control loop and
publishes ``q_ref`` when it is done, while the control step (Eqs. 27-28 and the
safety term of :class:`~multipreview.preview.base.Controller`) runs every period
with the last published ``q_ref``. :class:`SplitPreview` simulates that
deterministically: the previewer starts at period n on the state of period n,
its answer is published at period ``n + delay`` and the next one starts there, so
runs repeat bit for bit whatever the machine's speed. ``delay`` is set from the
previewer's measured time (``benchmarks/bench_controller.py`` prints it). The
previewer also runs once at the reset (its answer is published for the first
``delay`` periods), so with ``delay = 1`` the controller is close to, not equal to,
:class:`MultiPreview` one period late: its GAs are one generation ahead.

Between publications ``q_ref`` ages from ``delay`` to ``2 delay - 1`` periods; a
``stop`` or a ``fallback`` is published with the answer, ``delay`` periods after the
state that caused it (its reason names the previewer's time). A published fallback's
reference is the local method's, which is relative to the present configuration
(``q + gain grad S``), so the control step computes it each period from the state
then, as a real split would (it is cheap). The
simulation records each period's step time; the periods where the previewer ran
are listed in :attr:`SplitPreview.previewer_periods`, so the control step's own
time is the step time of the other periods.

The control step is :class:`~multipreview.preview.compiled.CompiledLaw` (one
compiled call: the hand part, the attraction and the barriers; ``law =
"compiled"``, the default) or the Python law of the base class (``law = "python"``,
for a scene whose distances need Coal); the two give the same velocities (tests
hold them to 1e-6).

The previewer in a real background thread, in wall-clock time, is
:class:`~multipreview.preview.threaded.ThreadedSplit` (not deterministic: for a real
robot or a benchmark, ``benchmarks/bench_threaded.py``).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any, ClassVar, Self

import numpy as np
from numpy.typing import NDArray

from multipreview.config import check_fields, require
from multipreview.errors import MultipreviewError
from multipreview.field import ChartField
from multipreview.path import HandPath, same_table
from multipreview.preview.base import Controller, ControllerSettings, ControlOutput, ControlState
from multipreview.preview.compiled import CompiledLaw
from multipreview.preview.multi_preview import MultiPreview
from multipreview.preview.no_preview import gradient_reference

#: The control step's law: compiled (:class:`CompiledLaw`) or the base class's Python.
LAWS = ("compiled", "python")


@dataclass(frozen=True)
class SplitConfig:
    """Settings of :class:`SplitPreview` (the scenario's ``[controller.split]`` table).

    Attributes:
        delay: periods between the start of a preview and the use of its ``q_ref``
            (>= 1; the previewer's rate is ``1 / (delay * period)``).
        law: the control step's law, ``"compiled"`` or ``"python"``.
    """

    delay: int = 10
    law: str = "compiled"

    def __post_init__(self) -> None:
        check_fields(self)
        require(self.delay >= 1, self, "delay", ">= 1 [periods]", self.delay)
        require(self.law in LAWS, self, "law", f"one of {LAWS}", self.law)


def law_name(law: CompiledLaw | None) -> str:
    """The name in :data:`LAWS` of the control step's law ``law`` (None: the Python law)."""
    return "python" if law is None else "compiled"


class SplitPreview(Controller):
    """Multi preview whose ``q_ref`` is published ``delay`` periods after its state.

    Attributes:
        previewer: the multi-preview controller whose :meth:`reference` is the previewer.
        previewer_periods: periods (step indices since :meth:`reset`) where it ran.
        previewer_seconds: its wall time at each of those [s].
    """

    name = "SplitPreview"
    #: the scenario's ``[controller.X]`` table of this controller's settings, and their type
    options_table: ClassVar[str] = "split"
    options_type: ClassVar[type[Any]] = SplitConfig

    def __init__(
        self,
        previewer: MultiPreview,
        config: SplitConfig | None = None,
        law: CompiledLaw | None = None,
    ) -> None:
        """Wrap ``previewer`` (its path, field and gains are this controller's).

        Args:
            previewer: the multi-preview controller.
            config: the delay and the law's name (default: 10 periods, and the law
                ``law`` is).
            law: the control step's compiled law (None: the Python law).

        Raises:
            MultipreviewError: ``config.law`` names another law than ``law`` is, or the
                law is built on another path's table.
        """
        super().__init__(previewer.path, previewer.field, previewer.gains)
        given = law_name(law)
        config = config or SplitConfig(law=given)
        if config.law != given:
            raise MultipreviewError(
                f"{self.name}: its settings' law = {config.law!r} but the law given is "
                f"{given!r}; pass law=CompiledLaw(field, gains, path.table()) for 'compiled', "
                "none for 'python'"
            )
        table = previewer.path.table()
        if law is not None and law.path is not None and not same_table(law.path, table):
            raise MultipreviewError(
                "SplitPreview: the compiled law's path table is not the previewer's path's; "
                "build the law with CompiledLaw(field, gains, path.table())"
            )
        self.previewer = previewer
        self.config = config
        self.law = law
        self.previewer_periods: list[int] = []
        self.previewer_seconds: list[float] = []
        self._n = 0
        self._published: ControlOutput | None = None
        self._pending: ControlOutput | None = None

    @classmethod
    def from_settings(cls, path: HandPath, field: ChartField, settings: ControllerSettings) -> Self:
        """A :class:`MultiPreview` from the same settings, split by its ``[controller.X]``.

        The table is :attr:`options_table` (``split``; ``sliced`` for
        :class:`~multipreview.preview.sliced.SlicedPreview`), its settings
        :attr:`options_type`; the control step's law is the one it names.
        """
        config = settings.options.get(cls.options_table) or cls.options_type()
        law = CompiledLaw(field, settings.gains, path.table()) if config.law == "compiled" else None
        return cls(MultiPreview.from_settings(path, field, settings), config, law)

    def velocities(
        self, state: ControlState, q_ref: NDArray[np.float64], dt: float | None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The control step's law: the compiled one if given, else the base class's."""
        if self.law is None:
            return super().velocities(state, q_ref, dt)
        return self.compiled_velocities(state.conf.q, q_ref, state.t, dt)

    def compiled_velocities(
        self,
        q: NDArray[np.float64],
        q_ref: NDArray[np.float64],
        t: float,
        dt: float | None,
        name: str | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(dq_task, dq_null)`` [rad/s] of the compiled law at ``(q, t)`` towards ``q_ref``.

        One kernel call with the path's feed-forward in it where the path has a kernel
        table and the period ``dt`` [s] is known; else the feed-forward in Python
        (:meth:`feed_forward`: the tangent when ``dt`` is None), then the law's call.
        The two give the same velocities bit for bit. ``name`` is the caller's, for
        the messages (default this controller's).

        Raises:
            MultipreviewError: the split has no compiled law (``law = "python"``).
            ShapeError: as :meth:`CompiledLaw.velocities`.
        """
        if self.law is None:
            raise MultipreviewError(
                "SplitPreview.compiled_velocities needs the compiled law ([controller.split] "
                "law = 'compiled'); with law = 'python' use velocities()"
            )
        name = name or self.name
        if dt is not None and self.law.path is not None:
            return self.law.step(q, q_ref, t, dt, name)
        p_d, R_d, linear = self.feed_forward(t, dt)
        return self.law.velocities(q, q_ref, (p_d, R_d), linear, (name, t))

    def prepare(self, state: ControlState) -> None:
        """Converge the previewer and publish its first answer (as if run before t0)."""
        self.previewer.prepare(state)
        self._published = self.previewer.reference(state)
        self._pending = None
        self._n = 0
        self.previewer_periods, self.previewer_seconds = [], []

    def reference(self, state: ControlState) -> ControlOutput:
        """The last published ``q_ref``; publish and restart the previewer when it is due."""
        n = self.next_period(state)
        if n % self.config.delay == 0:
            if self._pending is not None:
                self._published = self._pending
            t0 = time.perf_counter()
            self._pending = self.previewer.reference(state)
            self.previewer_seconds.append(time.perf_counter() - t0)
            self.previewer_periods.append(n)
        return self.published_output(state)

    def next_period(self, state: ControlState) -> int:
        """This period's index since :meth:`prepare` (prepared at ``state`` on the first call)."""
        if self._published is None:
            self.prepare(state)
        n, self._n = self._n, self._n + 1
        return n

    def published_output(self, state: ControlState) -> ControlOutput:
        """A copy of the published answer; a fallback's local reference taken at ``state``."""
        assert self._published is not None
        out = dataclasses.replace(self._published)
        if out.fallback:  # the local method's reference is relative to q: take it now
            local = self.previewer.local
            out.q_ref = gradient_reference(self.field, self.path, state, local)
        else:
            out.q_ref = out.q_ref.copy()
        return out
