"""The real-time split with its previewer in a background thread (issue 12, item 3).

:class:`ThreadedSplit` runs the previewer of a :class:`~multipreview.preview.split.SplitPreview`
(:meth:`MultiPreview.reference <multipreview.preview.multi_preview.MultiPreview.reference>`:
GAs, peaks, selection) in a daemon thread, again and again, each time on the latest
state the control loop gave it, and publishes each answer. The control step
(:meth:`ThreadedSplit.control`) runs in the caller's thread, every period, on the
last published ``q_ref``, with the split's compiled law (Eqs. 27-28 and the
barriers, :class:`~multipreview.preview.compiled.CompiledLaw`).

The previewer's kernels release the GIL (``nogil``), the previewer's Python between
kernel calls does not: the control step can wait for the GIL up to the interpreter's
switch interval (``sys.getswitchinterval()``, 5 ms by default), which is longer than
a 1 ms period. The control step's own kernel
(:func:`~multipreview.kernels.control.control_step`) keeps the GIL through its call,
so that each step waits for it once, not again after the kernel.
``benchmarks/bench_threaded.py`` measures the control step's latency, the time
from each tick to its answer, the previewer's rate and the age of ``q_ref`` for two
switch intervals.

Unlike :class:`SplitPreview`, nothing here is deterministic (the thread's timing
decides which state each answer is computed on): use it on a real robot or in a
wall-clock benchmark, and :class:`SplitPreview` for runs that repeat. A published
stop holds the arm (zero velocity); a published fallback's ``q_ref`` is used as
published (it was relative to the state it was computed on).
"""

from __future__ import annotations

import threading
import time
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from multipreview.errors import MultipreviewError
from multipreview.kinematics import Configuration
from multipreview.preview.base import ControlState
from multipreview.preview.split import SplitPreview


class Publication(NamedTuple):
    """One answer of the previewer.

    Attributes:
        q_ref: ``(nq,)`` the reference configuration [rad].
        t_state: the time of the state it was computed on [s] (the control loop's clock).
        wall: when it was published (``time.perf_counter()``) [s].
        stop: why the hand must stop ("" if not).
    """

    q_ref: NDArray[np.float64]
    t_state: float
    wall: float
    stop: str


class ThreadedSplit:
    """A split controller whose previewer runs in a background thread (module docstring)."""

    def __init__(self, split: SplitPreview) -> None:
        """Args: split: the split controller (its previewer, law and path).

        Raises:
            MultipreviewError: the split has no compiled law (``split.law = "python"``).
        """
        if split.law is None:
            raise MultipreviewError(
                "ThreadedSplit needs the compiled control law ([controller.split] law = "
                "'compiled'): the Python law holds the GIL the previewer thread needs"
            )
        self.split = split
        self.publications: list[Publication] = []
        self.error: BaseException | None = None
        self._latest: tuple[NDArray[np.float64], float] | None = None
        self._lock = threading.Lock()
        self._halt = threading.Event()
        self._thread: threading.Thread | None = None

    def _state(self, q: NDArray[np.float64], t: float) -> ControlState:
        return ControlState(t, Configuration(self.split.robot, q))

    def _publish(self, state: ControlState) -> None:
        out = self.split.previewer.reference(state)
        self.publications.append(
            Publication(out.q_ref.copy(), state.t, time.perf_counter(), out.stop)
        )

    def start(self, q: NDArray[np.float64], t: float = 0.0) -> None:
        """Converge the previewer at ``(q, t)``, publish its first answer, start the thread.

        Raises:
            MultipreviewError: already started.
        """
        if self._thread is not None:
            raise MultipreviewError("ThreadedSplit.start: already started; call stop() first")
        state = self._state(np.asarray(q, dtype=float), float(t))
        self.split.previewer.prepare(state)
        self._publish(state)
        self._latest = (state.conf.q.copy(), state.t)
        self._halt.clear()
        self._thread = threading.Thread(target=self._run, name="previewer", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        """The previewer's loop: the latest state in, an answer out, until :meth:`stop`."""
        try:
            while not self._halt.is_set():
                with self._lock:
                    assert self._latest is not None
                    q, t = self._latest
                self._publish(self._state(q, t))
        except BaseException as exc:  # handed to the control loop by control()
            self.error = exc

    def control(
        self, q: NDArray[np.float64], t: float, dt: float
    ) -> tuple[NDArray[np.float64], Publication]:
        """Joint velocities ``dq_task + dq_null`` [rad/s] at ``(q, t)`` towards the last ``q_ref``.

        Args:
            q: ``(nq,)`` the configuration now [rad] (also handed to the previewer).
            t: the time now [s].
            dt: the control period [s] (the path's feed-forward secant).

        Returns:
            The velocities (zero after a published stop) and the publication used
            (after :meth:`stop`, the last one).

        Raises:
            MultipreviewError: not started, or the previewer thread failed (its
                error is the cause).
        """
        if not self.publications:
            raise MultipreviewError("ThreadedSplit.control: call start(q, t) first")
        if self.error is not None:
            raise MultipreviewError(f"the previewer thread failed: {self.error}") from self.error
        with self._lock:
            self._latest = (np.array(q, dtype=float), float(t))
        pub = self.publications[-1]
        if pub.stop:
            return np.zeros(q.size), pub
        task, null = self.split.compiled_velocities(q, pub.q_ref, t, dt, "ThreadedSplit")
        return task + null, pub

    def stop(self) -> None:
        """Stop the previewer thread (waits for its current answer)."""
        self._halt.set()
        if self._thread is not None:
            self._thread.join()
        self._thread = None
