"""Hand paths: where the hand must be at time t (the ``r_d(t)`` of Eq. 27).

A path gives the hand target (position and orientation) and its feed-forward
velocity at any time; controllers read the path only through :class:`HandPath`,
so a user can pass a Python function (:class:`FunctionPath`) instead of a file.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from multipreview._toml import check_keys, number, vector
from multipreview.chart import HandTarget
from multipreview.errors import MultipreviewError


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

    def velocity_at(self, t: float) -> NDArray[np.float64]:
        """Hand velocity at t [m/s] (zero after the end)."""
        return self.velocity.copy() if 0.0 <= t < self.duration else np.zeros(3)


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


#: Keys of a scenario's ``[path]`` table for a straight line.
LINE_KEYS = ("start", "velocity", "duration", "rpy")


def parse_path(table: Mapping[str, Any], where: str) -> HandPath:
    """Build the hand path of a scenario's ``[path]`` table.

    A straight line: ``start`` [m], ``velocity`` [m/s], ``duration`` [s] and an
    optional constant ``rpy`` [rad] (roll, pitch, yaw of the hand).

    Args:
        table: the parsed ``[path]`` table.
        where: ``"file: [path]"`` for messages.

    Raises:
        PathError: a missing, unknown or invalid key (the message names it).
    """
    t = check_keys(table, LINE_KEYS, where, PathError)
    for key in ("start", "velocity", "duration"):
        if key not in t:
            raise PathError(f"{where}: missing key {key!r}")
    duration = number(t["duration"], f"{where}.duration", PathError)
    if not duration > 0:
        raise PathError(f"{where}.duration: must be > 0 [s], got {duration}")
    rpy = vector(t.get("rpy", [0.0, 0.0, 0.0]), 3, f"{where}.rpy", PathError)
    return LinePath(
        vector(t["start"], 3, f"{where}.start", PathError),
        vector(t["velocity"], 3, f"{where}.velocity", PathError),
        duration,
        pin.rpy.rpyToMatrix(*rpy),
    )
