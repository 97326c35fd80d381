"""Hand paths: where the hand must be at time t (the ``r_d(t)`` of Eq. 27).

A path gives the hand target (position and orientation) and its feed-forward
velocity at any time; controllers read the path only through :class:`HandPath`,
so a user can pass a Python function (:class:`FunctionPath`) instead of a file.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from multipreview._arrays import kernel_array
from multipreview._toml import check_keys, number, vector
from multipreview.chart import HandTarget
from multipreview.errors import MultipreviewError
from multipreview.kernels.path import ARC, LINE, PathTable


class PathError(MultipreviewError):
    """A hand path is malformed."""


class HandPath(ABC):
    """A hand path over ``[0, duration]`` s; held at its end afterwards."""

    duration: float

    @abstractmethod
    def position(self, t: ArrayLike) -> NDArray[np.float64]:
        """Hand position at t [s]: ``(3,)`` for a scalar t, ``(T, 3)`` for ``(T,)`` [m]."""

    @abstractmethod
    def rotation_at(self, t: float) -> NDArray[np.float64]:
        """Hand orientation at t: ``(3, 3)`` rotation matrix (world from hand)."""

    def rotations(self, t: ArrayLike) -> NDArray[np.float64]:
        """Hand orientations at times ``t`` ``(T,)`` [s]: ``(T, 3, 3)``."""
        return np.stack([self.rotation_at(float(x)) for x in np.atleast_1d(t)])

    def velocity_at(self, t: float) -> NDArray[np.float64]:
        """Linear feed-forward velocity at t [m/s] ``(3,)`` (central difference; 0 at the end)."""
        if not 0.0 <= t < self.duration:
            return np.zeros(3)
        h = 1e-5
        a, b = max(0.0, t - h), min(self.duration, t + h)
        return np.asarray((self.position(b) - self.position(a)) / (b - a))

    def target(self, t: float) -> HandTarget:
        """The hand target at t."""
        return HandTarget(self.position(t), self.rotation_at(t))

    def table(self) -> PathTable | None:
        """The path as arrays for the compiled checks, if it has a constant orientation.

        None for a path the kernels cannot evaluate (a Python function, a turning
        hand); those are checked by the Python loop.
        """
        return None


@dataclass(frozen=True)
class LinePath(HandPath):
    """A straight hand path at constant speed (the paper's Eq. 29 is one).

    Attributes:
        start: ``(3,)`` position at t = 0 [m].
        velocity: ``(3,)`` [m/s].
        duration: [s].
        rotation: ``(3, 3)`` hand orientation, constant.
    """

    start: NDArray[np.float64]
    velocity: NDArray[np.float64]
    duration: float
    rotation: NDArray[np.float64]

    def position(self, t: ArrayLike) -> NDArray[np.float64]:
        """Hand position at t [s]: ``(3,)`` or ``(T, 3)``; held at the end after ``duration``."""
        tt = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        return np.asarray(self.start + tt[..., None] * self.velocity)

    def rotation_at(self, t: float) -> NDArray[np.float64]:
        """The constant hand orientation."""
        return self.rotation

    def rotations(self, t: ArrayLike) -> NDArray[np.float64]:
        """The constant orientation, ``(T, 3, 3)`` for times ``t`` ``(T,)``."""
        n = np.atleast_1d(np.asarray(t)).size
        return np.repeat(self.rotation[None], n, axis=0)

    def velocity_at(self, t: float) -> NDArray[np.float64]:
        """Hand velocity at t [m/s] (zero after the end)."""
        return self.velocity.copy() if 0.0 <= t < self.duration else np.zeros(3)

    def table(self) -> PathTable:
        """One line at the path's velocity (``velocity_line``)."""
        return _table(True, self, self.velocity, 0.0, np.zeros(1), [])


class FunctionPath(HandPath):
    """A path given by a Python function of time, for a controller driven from user code.

    Example::

        path = FunctionPath(lambda t: np.array([-0.8, -0.5 + 0.05 * t, 0.6]), TOOL_DOWN, 18.0)
    """

    def __init__(
        self,
        position: Callable[[float], ArrayLike],
        rotation: ArrayLike | Callable[[float], ArrayLike],
        duration: float,
    ) -> None:
        """Args: position: ``t -> (3,)`` [m]; rotation: ``(3, 3)`` or ``t -> (3, 3)``; [s].

        Raises:
            PathError: a non-positive duration, or a function that does not give
                finite ``(3,)`` positions / ``(3, 3)`` rotations at t = 0.
        """
        if not (isinstance(duration, int | float) and np.isfinite(duration) and duration > 0):
            raise PathError(f"duration must be a finite number > 0 [s], got {duration!r}")
        self.duration = float(duration)
        self._position = position
        self._rotation = rotation
        p0, R0 = self.position(0.0), self.rotation_at(0.0)
        if p0.shape != (3,) or R0.shape != (3, 3):
            raise PathError(
                f"position(0) must be (3,) and rotation (3, 3), got {p0.shape}, {R0.shape}"
            )

    def position(self, t: ArrayLike) -> NDArray[np.float64]:
        """The function's position at t, clipped to ``[0, duration]``."""
        tt = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        if tt.ndim:
            return np.array([self.position(float(x)) for x in tt])
        p = np.asarray(self._position(float(tt)), dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise PathError(f"path position at t = {float(tt)} s must be 3 finite numbers, got {p}")
        return p

    def rotation_at(self, t: float) -> NDArray[np.float64]:
        """The rotation (constant, or the function's at t)."""
        tt = float(np.clip(t, 0.0, self.duration))
        R = self._rotation(tt) if callable(self._rotation) else self._rotation
        return np.asarray(R, dtype=float)


@dataclass(frozen=True)
class Segment:
    """One piece of a :class:`SegmentPath`.

    Attributes:
        kind: ``"line"`` or ``"arc"``.
        start: ``(3,)`` where the segment begins [m].
        end: ``(3,)`` where it ends [m].
        center: ``(3,)`` the arc's centre [m] (unused for a line).
        axis: ``(3,)`` unit axis the arc turns about (right hand; unused for a line).
        angle: the arc's signed angle [rad] (0 for a line).
        length: the segment's length [m].
    """

    kind: str
    start: NDArray[np.float64]
    end: NDArray[np.float64]
    center: NDArray[np.float64]
    axis: NDArray[np.float64]
    angle: float
    length: float

    def point(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        """Points at fractions ``u`` ``(T,)`` of the segment: ``(T, 3)`` [m]."""
        if self.kind == "line":
            return np.asarray(self.start + u[:, None] * (self.end - self.start))
        r0 = self.start - self.center
        a = self.angle * np.asarray(u, dtype=float)
        k = self.axis
        # scalar libm cos / sin, as the kernels' (numpy's may be SIMD, CPU-dependent)
        cos = np.array([math.cos(x) for x in a])[:, None]
        sin = np.array([math.sin(x) for x in a])[:, None]
        # Rodrigues' rotation of r0 about k by a (r0 is perpendicular to k)
        return np.asarray(self.center + cos * r0 + sin * np.cross(k, r0))

    def tangent(self, u: float) -> NDArray[np.float64]:
        """d(point)/du at fraction u ``(3,)`` [m]."""
        if self.kind == "line":
            return np.asarray(self.end - self.start)
        p = self.point(np.array([u]))[0]
        return np.asarray(self.angle * np.cross(self.axis, p - self.center))


def line_segment(start: ArrayLike, to: ArrayLike) -> Segment:
    """A straight segment from ``start`` to ``to`` [m]."""
    a, b = np.asarray(start, dtype=float), np.asarray(to, dtype=float)
    z = np.zeros(3)
    return Segment("line", a, b, z, z, 0.0, float(np.linalg.norm(b - a)))


def arc_segment(
    start: ArrayLike, center: ArrayLike, angle: float, axis: ArrayLike = (0.0, 0.0, 1.0)
) -> Segment:
    """A circular arc from ``start`` about ``center`` by ``angle`` [rad] around ``axis``.

    Raises:
        PathError: a zero axis or radius, or a start not in the arc's plane.
    """
    a, c = np.asarray(start, dtype=float), np.asarray(center, dtype=float)
    k = np.asarray(axis, dtype=float)
    if not np.linalg.norm(k) > 0:
        raise PathError(f"arc axis must be non-zero, got {k.tolist()}")
    k = k / np.linalg.norm(k)
    r0 = a - c
    radius = float(np.linalg.norm(r0))
    if not radius > 1e-9:
        raise PathError(f"arc centre {c.tolist()} is the arc's start: radius 0")
    if abs(float(r0 @ k)) > 1e-9 * max(1.0, radius):
        raise PathError(
            f"arc start {a.tolist()} is not in the plane through centre {c.tolist()} "
            f"normal to axis {k.tolist()} (offset {float(r0 @ k):.3g} m along the axis)"
        )
    seg = Segment("arc", a, a, c, k, float(angle), abs(float(angle)) * radius)
    end = seg.point(np.array([1.0]))[0]
    return Segment("arc", a, end, c, k, float(angle), seg.length)


class SegmentPath(HandPath):
    """Line and arc segments, one after the other, travelled at constant speed.

    The hand orientation is constant (the tool normal to a flat face) unless
    segments give their own: then it turns uniformly along each such segment, about
    one axis (the geodesic), from the orientation at the segment's start to the one
    given for its end. Between segments the position and orientation are continuous;
    the velocity may turn at a corner.

    Attributes:
        segments: the pieces, each starting where the previous ends.
        duration: [s].
        rotation: ``(3, 3)`` hand orientation at the start.
        speed: path length / duration [m/s].
    """

    def __init__(
        self,
        segments: tuple[Segment, ...],
        duration: float,
        rotation: ArrayLike,
        end_rotations: tuple[NDArray[np.float64] | None, ...] | None = None,
    ) -> None:
        """Args: segments: at least one, of non-zero total length; duration [s]; rotation.

        ``end_rotations[i]`` is the ``(3, 3)`` orientation at the end of segment i
        (None: the orientation at its start, kept).

        Raises:
            PathError: no segments, zero length, a gap between segments, duration <= 0,
                or ``end_rotations`` of another length than ``segments``.
        """
        if not segments:
            raise PathError("a segment path needs at least one segment")
        for i in range(1, len(segments)):
            gap = float(np.linalg.norm(segments[i].start - segments[i - 1].end))
            if gap > 1e-9:
                raise PathError(f"segment {i} starts {gap:.3g} m away from the end of {i - 1}")
        lengths = np.array([s.length for s in segments])
        if not lengths.sum() > 0 or not duration > 0:
            raise PathError(
                f"need total length > 0 and duration > 0, got {lengths.sum()} m, {duration} s"
            )
        ends = end_rotations or (None,) * len(segments)
        if len(ends) != len(segments):
            raise PathError(f"{len(ends)} end rotations for {len(segments)} segments")
        self.segments = tuple(segments)
        self.duration = float(duration)
        self.rotation = np.asarray(rotation, dtype=float)
        self.speed = float(lengths.sum() / duration)
        self._bounds = np.concatenate([[0.0], np.cumsum(lengths)])
        # per segment: the orientation at its start and the rotation vector to its end
        self._turns: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []
        R = self.rotation
        for end in ends:
            w = np.zeros(3) if end is None else np.asarray(pin.log3(R.T @ np.asarray(end)))
            self._turns.append((R, w))
            R = R @ pin.exp3(w)

    def _locate(self, t: NDArray[np.float64]) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
        """Segment index and fraction in it at times ``t`` ``(T,)``."""
        s = np.clip(t, 0.0, self.duration) * self.speed
        i = np.clip(np.searchsorted(self._bounds, s, side="right") - 1, 0, len(self.segments) - 1)
        length = np.maximum(self._bounds[i + 1] - self._bounds[i], 1e-300)
        return i, np.clip((s - self._bounds[i]) / length, 0.0, 1.0)

    def position(self, t: ArrayLike) -> NDArray[np.float64]:
        """Hand position at t [s]: ``(3,)`` or ``(T, 3)``; held at the end after ``duration``."""
        tt = np.asarray(t, dtype=float)
        flat = np.atleast_1d(tt)
        idx, u = self._locate(flat)
        out = np.empty((flat.size, 3))
        for k in np.unique(idx):
            sel = idx == k
            out[sel] = self.segments[int(k)].point(u[sel])
        return out[0] if tt.ndim == 0 else out

    def rotation_at(self, t: float) -> NDArray[np.float64]:
        """The hand orientation at t [s] (constant, or turning along the segments)."""
        return self.rotations(np.array([float(t)]))[0]

    def rotations(self, t: ArrayLike) -> NDArray[np.float64]:
        """Hand orientations at times ``t`` ``(T,)`` [s]: ``(T, 3, 3)``, one search for all."""
        idx, u = self._locate(np.atleast_1d(np.asarray(t, dtype=float)))
        out = np.empty((idx.size, 3, 3))
        for k in range(idx.size):
            R0, w = self._turns[int(idx[k])]
            out[k] = R0 if not w.any() else R0 @ pin.exp3(float(u[k]) * w)
        return out

    def velocity_at(self, t: float) -> NDArray[np.float64]:
        """Hand velocity at t [m/s] (the tangent at constant speed; zero after the end)."""
        if not 0.0 <= t < self.duration:
            return np.zeros(3)
        idx, u = self._locate(np.array([float(t)]))
        seg = self.segments[int(idx[0])]
        return np.asarray(seg.tangent(float(u[0])) * (self.speed / seg.length))

    def table(self) -> PathTable | None:
        """The segments as arrays; None if a segment turns the hand."""
        if any(w.any() for _, w in self._turns):
            return None
        return _table(False, self, np.zeros(3), self.speed, self._bounds, self.segments)


def _table(
    velocity_line: bool,
    path: LinePath | SegmentPath,
    velocity: NDArray[np.float64],
    speed: float,
    bounds: NDArray[np.float64],
    segments: Sequence[Segment],
) -> PathTable:
    """A :class:`PathTable`: a line's start and step, an arc's centre, radius and cross."""
    lines = [s.kind == "line" for s in segments]
    origin = [s.start if line else s.center for s, line in zip(segments, lines, strict=True)]
    delta = [
        s.end - s.start if line else s.start - s.center
        for s, line in zip(segments, lines, strict=True)
    ]
    start = np.asarray(path.position(0.0), dtype=float)

    def rows(x: list[NDArray[np.float64]]) -> NDArray[np.float64]:
        return np.ascontiguousarray(np.reshape(x, (-1, 3)), dtype=float)

    return PathTable(
        velocity_line, np.array(start), np.array(velocity, dtype=float), float(path.duration),
        float(speed), kernel_array(bounds),
        np.array([LINE if line else ARC for line in lines], dtype=np.int64),
        rows(origin), rows(delta),
        rows([np.cross(s.axis, d) for s, d in zip(segments, delta, strict=True)]),
        np.array([s.angle for s in segments], dtype=float),
        kernel_array(path.rotation),
    )  # fmt: skip


def same_table(a: PathTable, b: PathTable | None) -> bool:
    """Whether two path tables are the same path (every field equal, arrays by value)."""
    if b is None:
        return False
    return all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(a, b, strict=True))


#: Keys of a scenario's ``[path]`` table for a straight line.
LINE_KEYS = ("start", "velocity", "duration", "rpy")
#: Keys of a ``[path]`` table made of segments, and of each kind of segment.
SEGMENT_PATH_KEYS = ("start", "segments", "duration", "rpy")
SEGMENT_KEYS = {
    "line": ("type", "to", "rpy"),
    "arc": ("type", "center", "angle_deg", "axis", "rpy"),
}


def _parse_segment(item: Any, start: NDArray[np.float64], where: str) -> Segment:
    """One ``segments[i]`` table, beginning at ``start``."""
    if not isinstance(item, dict) or "type" not in item:
        raise PathError(f"{where}: expected a table with a 'type' ('line' or 'arc'), got {item!r}")
    kind = item["type"]
    if kind not in SEGMENT_KEYS:
        raise PathError(f"{where}.type: unknown segment {kind!r}; types are: 'arc', 'line'")
    t = check_keys(item, SEGMENT_KEYS[kind], where, PathError)
    need = ("to",) if kind == "line" else ("center", "angle_deg")
    for key in need:
        if key not in t:
            raise PathError(f"{where}: missing key {key!r} for a {kind}")
    if kind == "line":
        return line_segment(start, vector(t["to"], 3, f"{where}.to", PathError))
    angle = number(t["angle_deg"], f"{where}.angle_deg", PathError)
    if angle == 0:
        raise PathError(f"{where}.angle_deg: must be non-zero [deg], got {angle}")
    axis = vector(t.get("axis", [0.0, 0.0, 1.0]), 3, f"{where}.axis", PathError)
    center = vector(t["center"], 3, f"{where}.center", PathError)
    try:
        return arc_segment(start, center, np.radians(angle), axis)
    except PathError as exc:
        raise PathError(f"{where}: {exc}") from exc


def _parse_segment_path(t: dict[str, Any], where: str, duration: float) -> SegmentPath:
    start = vector(t["start"], 3, f"{where}.start", PathError)
    raw = t["segments"]
    if not isinstance(raw, list) or not raw:
        raise PathError(f"{where}.segments: expected a non-empty array of tables, got {raw!r}")
    segments, ends = [], []
    for i, item in enumerate(raw):
        seg = _parse_segment(item, start, f"{where}.segments[{i}]")
        segments.append(seg)
        start = seg.end
        end = item.get("rpy")
        ends.append(
            None
            if end is None
            else pin.rpy.rpyToMatrix(*vector(end, 3, f"{where}.segments[{i}].rpy", PathError))
        )
    rpy = vector(t.get("rpy", [0.0, 0.0, 0.0]), 3, f"{where}.rpy", PathError)
    try:
        return SegmentPath(tuple(segments), duration, pin.rpy.rpyToMatrix(*rpy), tuple(ends))
    except PathError as exc:
        raise PathError(f"{where}: {exc}") from exc


def parse_path(table: Mapping[str, Any], where: str) -> HandPath:
    """Build the hand path of a scenario's ``[path]`` table.

    A straight line: ``start`` [m], ``velocity`` [m/s], ``duration`` [s] and an
    optional constant ``rpy`` [rad] (roll, pitch, yaw of the hand).

    Segments (a :class:`SegmentPath`, travelled at constant speed over ``duration``)::

        start = [0.5, 0.0, 0.3]                 # [m]
        duration = 6.0                          # [s]
        rpy = [3.14159, 0.0, 0.0]               # constant hand orientation [rad]
        segments = [
            { type = "line", to = [0.5, 0.1, 0.3] },                          # [m]
            { type = "arc", center = [0.4, 0.1, 0.3], angle_deg = 90.0,       # [m], [deg]
              axis = [0.0, 0.0, 1.0],           # optional, default +z (right hand)
              rpy = [3.14159, 0.0, 1.5708] },   # optional: the orientation at its end,
        ]                                       # reached by turning uniformly along it

    Args:
        table: the parsed ``[path]`` table.
        where: ``"file: [path]"`` for messages.

    Raises:
        PathError: a missing, unknown or invalid key (the message names it).
    """
    segmented = isinstance(table, dict) and "segments" in table
    t = check_keys(table, SEGMENT_PATH_KEYS if segmented else LINE_KEYS, where, PathError)
    for key in ("start", "segments" if segmented else "velocity", "duration"):
        if key not in t:
            raise PathError(f"{where}: missing key {key!r}")
    duration = number(t["duration"], f"{where}.duration", PathError)
    if not duration > 0:
        raise PathError(f"{where}.duration: must be > 0 [s], got {duration}")
    if segmented:
        return _parse_segment_path(t, where, duration)
    rpy = vector(t.get("rpy", [0.0, 0.0, 0.0]), 3, f"{where}.rpy", PathError)
    return LinePath(
        vector(t["start"], 3, f"{where}.start", PathError),
        vector(t["velocity"], 3, f"{where}.velocity", PathError),
        duration,
        pin.rpy.rpyToMatrix(*rpy),
    )
