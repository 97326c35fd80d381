"""The run record: what a closed-loop run recorded, saved to and loaded from ``.npz``.

A run file is self-contained: besides the arrays it embeds the expanded URDF of
the robot (and the hand frame), the scenario's TOML text and the scene's TOML text
(:class:`Embedded`), so that ``multipreview view`` rebuilds robot and scene from
them and never opens, let alone expands, a file that a run file names. A scene
with mesh shapes is not embedded (the mesh files are not copied): the run file
says so in :attr:`Embedded.note`.
"""

from __future__ import annotations

import json
import zipfile
import zlib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from multipreview.errors import MultipreviewError

if TYPE_CHECKING:
    from multipreview.scenario import Scenario

#: The first bytes of a ``.npz`` (a zip archive) and of a ``.npy`` array.
ZIP_MAGIC, NPY_MAGIC = b"PK\x03\x04", b"\x93NUMPY"
#: Per-step arrays of a run and their number of dimensions.
_ARRAYS = {
    "t": 1, "q": 2, "q_ref": 2, "hand_error": 1, "hand_rotation_error": 1, "distances": 2,
    "potential": 1, "volumes": 2, "amsi": 1, "S": 1, "imaginary": 3, "sequence": 2,
    "step_time": 1,
}  # fmt: skip
_TEXTS = ("scenario", "controller")
_SCALARS = ("duration", "tracking_tolerance")


@dataclass(frozen=True)
class Embedded:
    """What a run file carries so that it can be viewed without any other file.

    Attributes:
        urdf: the robot's expanded URDF text ("" if not embedded).
        hand: the hand frame.
        scenario_text: the scenario file's TOML text ("" if none).
        scene_text: the scene file's TOML text ("" if not embedded).
        scenario_file: where the scenario was read from: information only, never opened.
        note: why something is not embedded ("" if all is).
        meshes: how the robot's mesh collision shapes were used
            (:data:`~multipreview.robot.MESH_MODES`; "" in older files: ``"hulls"``).
    """

    urdf: str = ""
    hand: str = ""
    scenario_text: str = ""
    scene_text: str = ""
    scenario_file: str = ""
    note: str = ""
    meshes: str = "hulls"

    @classmethod
    def of(cls, scenario: Scenario) -> Embedded:
        """The texts of ``scenario``'s robot, scenario file and scene.

        A scene with mesh shapes is not embedded (``note`` says so).
        """
        scene = scenario.scene
        meshes = [s.name for s in scene.shapes if s.kind == "mesh"]
        note = ""
        scene_text = scenario.scene_text
        if meshes:
            scene_text = ""
            note = (
                f"scene {scene.name!r} is not embedded: its mesh shapes {meshes} are files "
                f"this run file does not carry; give --scenario to draw the scene"
            )
        elif not scene_text:
            note = f"scene {scene.name!r} is not embedded: it was not read from a file"
        return cls(
            urdf=scenario.robot.urdf,
            hand=scenario.robot.hand,
            meshes=scenario.robot.meshes,
            scenario_text=scenario.text,
            scene_text=scene_text,
            scenario_file=str(scenario.source or ""),
            note=note,
        )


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
        events: collisions, speed and joint-limit events, the first loss of tracking
            (``tracking_lost``: ``t``, ``error_m``) and the safe stop, in order.
        duration: the simulated time asked for [s] (the run may end earlier).
        tracking_tolerance: hand position error above which the hand has lost the path [m].
        embedded: robot, scenario and scene texts, for viewing the run on its own.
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
    embedded: Embedded = field(default_factory=Embedded)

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
        """Write the arrays, events and :class:`Embedded` texts as ``.npz``.

        The summary and the events are also written beside it as ``.json``.
        """
        path = Path(path).with_suffix(".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, Any] = {k: getattr(self, k) for k in _ARRAYS}
        arrays.update({k: np.array(getattr(self, k)) for k in (*_TEXTS, *_SCALARS)})
        arrays.update({f"embedded_{k}": np.array(v) for k, v in asdict(self.embedded).items()})
        arrays["events_json"] = np.array(json.dumps(self.events))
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
        """Read a run written by :meth:`save` (no pickles; nothing it names is opened).

        Raises:
            MultipreviewError: a missing, unreadable, truncated or foreign file (a
                ``.npy`` array, text, ...), or arrays of the wrong type or shape;
                the message names the file.
        """
        path = Path(path)
        if not path.is_file():
            raise MultipreviewError(f"run file not found: {path}")
        try:
            with path.open("rb") as fh:
                head = fh.read(8)
        except OSError as exc:
            raise MultipreviewError(f"{path}: cannot read the run file: {exc}") from exc
        if not head.startswith(ZIP_MAGIC):
            what = f"it starts {head!r}"
            if head.startswith(NPY_MAGIC):
                what = "it is a single .npy array"
            elif not head:
                what = "it is empty"
            raise MultipreviewError(
                f"{path}: not a multipreview run file (a .npz written by compare): {what}"
            )
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except (zipfile.BadZipFile, zlib.error, OSError, EOFError, ValueError, KeyError) as exc:
            raise MultipreviewError(
                f"{path}: not a readable run file (truncated or damaged?): {exc}"
            ) from exc
        return _from_arrays(cls, arrays, path)


def _text(arrays: dict[str, Any], key: str, path: Path, default: str | None = None) -> str:
    """A string stored as a 0-d unicode array."""
    if key not in arrays:
        if default is None:
            raise MultipreviewError(f"{path}: not a multipreview run: no {key!r} in it")
        return default
    a = arrays[key]
    if a.ndim != 0 or a.dtype.kind != "U":
        raise MultipreviewError(f"{path}: {key!r} must be a string, got {a.dtype} {a.shape}")
    return str(a)


def _events(arrays: dict[str, Any], path: Path) -> list[dict[str, Any]]:
    """The events: embedded, or (older files) from the ``.json`` beside the run."""
    try:
        if "events_json" in arrays:
            events = json.loads(_text(arrays, "events_json", path))
        else:
            meta = path.with_suffix(".json")
            events = json.loads(meta.read_text())["events"] if meta.is_file() else []
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise MultipreviewError(f"{path}: unreadable events: {exc}") from exc
    if not isinstance(events, list) or not all(
        isinstance(e, dict) and isinstance(e.get("kind"), str) for e in events
    ):
        raise MultipreviewError(f"{path}: events must be a list of {{'kind': ...}} tables")
    return events


def _from_arrays(cls: type[Run], arrays: dict[str, Any], path: Path) -> Run:
    """A run from the arrays of a run file, every type and shape checked."""
    missing = [k for k in (*_ARRAYS, *_TEXTS) if k not in arrays]
    if missing:
        raise MultipreviewError(f"{path}: not a multipreview run: missing {missing}")
    fields: dict[str, Any] = {}
    for key, ndim in _ARRAYS.items():
        a = arrays[key]
        if a.dtype.kind not in "fiub" or a.ndim != ndim:
            raise MultipreviewError(
                f"{path}: {key!r} must be a {ndim}-d numeric array, got {a.dtype} {a.shape}"
            )
        fields[key] = a.astype(np.int64 if key == "sequence" else float)
    T, nq = fields["t"].shape[0], fields["q"].shape[1]
    expect = {"q": (T, nq), "q_ref": (T, nq), "imaginary": (T, None, nq), "sequence": (T, None)}
    for key, a in fields.items():
        want = expect.get(key, (T,) + (None,) * (a.ndim - 1))
        if T < 1 or any(w is not None and w != n for w, n in zip(want, a.shape, strict=True)):
            raise MultipreviewError(f"{path}: {key!r} has shape {a.shape}, expected {want}")
    if not (np.isfinite(fields["t"]).all() and np.isfinite(fields["q"]).all()):
        raise MultipreviewError(f"{path}: 't' and 'q' must be finite")
    for key in _SCALARS:
        if key in arrays:
            a = arrays[key]
            if a.ndim != 0 or a.dtype.kind not in "fiu":
                raise MultipreviewError(
                    f"{path}: {key!r} must be a number, got {a.dtype} {a.shape}"
                )
            fields[key] = float(a)
    emb = {k: _text(arrays, f"embedded_{k}", path, "") for k in Embedded.__dataclass_fields__}
    return cls(
        _text(arrays, "scenario", path), _text(arrays, "controller", path),
        events=_events(arrays, path), embedded=Embedded(**emb), **fields,
    )  # fmt: skip
