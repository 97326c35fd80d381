"""The run record: what a closed-loop run recorded, saved to and loaded from ``.npz``."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from multipreview.errors import MultipreviewError


@dataclass(frozen=True)
class Run:
    """What a run recorded, per control step (T steps, L = n - 1 links, p previews).

    Attributes:
        scenario: scenario name.
        controller: controller name.
        t: ``(T,)`` [s].
        q: ``(T, nq)`` [rad].
        q_ref: ``(T, nq)`` the null-space reference [rad].
        hand_error: ``(T,)`` hand position error [m].
        hand_rotation_error: ``(T,)`` rotation error in the task rows [rad].
        distances: ``(T, L)`` link-to-scene signed distances [m].
        potential: ``(T,)`` Phi.
        volumes: ``(T, L)`` avoidance ellipsoid volumes.
        amsi: ``(T,)``.
        S: ``(T,)``.
        imaginary: ``(T, p, nq)`` imaginary manipulators' configurations (NaN: none).
        sequence: ``(T, p)`` chosen peak indices (-1: none).
        step_time: ``(T,)`` the controller's compute time per step [s].
        events: collisions, speed and joint-limit events, and the safe stop, in order.
        duration: the simulated time asked for [s] (the run may end earlier).
        tracking_tolerance: hand position error above which the hand has lost the path [m].
    """

    scenario: str
    controller: str
    t: NDArray[np.float64]
    q: NDArray[np.float64]
    q_ref: NDArray[np.float64]
    hand_error: NDArray[np.float64]
    hand_rotation_error: NDArray[np.float64]
    distances: NDArray[np.float64]
    potential: NDArray[np.float64]
    volumes: NDArray[np.float64]
    amsi: NDArray[np.float64]
    S: NDArray[np.float64]
    imaginary: NDArray[np.float64]
    sequence: NDArray[np.int64]
    step_time: NDArray[np.float64]
    events: list[dict[str, Any]] = field(default_factory=list)
    duration: float = float("nan")
    tracking_tolerance: float = 1e-3

    @property
    def period(self) -> float:
        """The control period [s] (from the recorded times)."""
        return float(self.t[1] - self.t[0]) if self.t.size > 1 else float("nan")

    def mean_S_full(self) -> float:
        """Mean of S over the whole asked duration, S counted 0 after an early end.

        Runs that end at different times compare fairly by this, not by ``mean_S``.
        """
        if not np.isfinite(self.duration) or self.t.size < 2:
            return float(self.S.mean())
        total = round(self.duration / self.period) + 1
        return float(self.S.sum() / max(total, self.S.size))

    def completed(self) -> bool:
        """No collision, no safe stop, the hand within tolerance, and the whole duration."""
        whole = not np.isfinite(self.duration) or self.t[-1] >= self.duration - 0.5 * self.period
        return bool(
            whole
            and not np.any(self.S < 0)
            and not any(e["kind"] == "safe_stop" for e in self.events)
            and float(self.hand_error.max()) <= self.tracking_tolerance
        )

    def summary(self) -> dict[str, Any]:
        """The numbers of ``summary.json`` for this run (:func:`~.summary.summarize`)."""
        from multipreview.simulation.summary import summarize

        return summarize(self)

    def save(self, path: str | Path) -> Path:
        """Write the arrays as ``.npz`` and the summary and events beside it as ``.json``."""
        path = Path(path).with_suffix(".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, Any] = {
            k: v for k, v in asdict(self).items() if isinstance(v, np.ndarray)
        }
        arrays.update(scenario=np.array(self.scenario), controller=np.array(self.controller))
        arrays.update(
            duration=np.array(self.duration), tracking_tolerance=np.array(self.tracking_tolerance)
        )
        np.savez_compressed(path, **arrays)
        doc = {
            "scenario": self.scenario,
            "controller": self.controller,
            **self.summary(),
            "events": self.events,
        }
        path.with_suffix(".json").write_text(json.dumps(doc, indent=2))
        return path

    @classmethod
    def load(cls, path: str | Path) -> Run:
        """Read a run written by :meth:`save`.

        Raises:
            MultipreviewError: missing or foreign file.
        """
        path = Path(path)
        if not path.is_file():
            raise MultipreviewError(f"run file not found: {path}")
        try:
            data = np.load(path, allow_pickle=False)
            scalars = ("scenario", "controller", "duration", "tracking_tolerance")
            fields = {k: data[k] for k in data.files if k not in scalars}
            extra: dict[str, Any] = {k: float(data[k]) for k in scalars[2:] if k in data.files}
            meta = path.with_suffix(".json")
            events = json.loads(meta.read_text())["events"] if meta.is_file() else []
            return cls(
                str(data["scenario"]), str(data["controller"]), events=events, **fields, **extra
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise MultipreviewError(f"{path}: not a multipreview run: {exc}") from exc
