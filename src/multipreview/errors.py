"""The exceptions of multipreview: one root, one subclass per kind of mistake.

Every message says what was expected and what came (the file, the joint or frame
name with the valid ones, the array shape), so that a user can fix the input
without reading the source.
"""

from __future__ import annotations

from collections.abc import Iterable


class MultipreviewError(Exception):
    """Root of every error raised on purpose by multipreview."""


class ModelLoadError(MultipreviewError):
    """A robot model could not be found, expanded or parsed."""


class FrameError(MultipreviewError, KeyError):
    """A frame or joint name is not in the model."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class ShapeError(MultipreviewError, ValueError):
    """An array has the wrong shape, or holds NaN or inf."""


class TaskError(MultipreviewError, ValueError):
    """A task-space specification (``U_m``, Eq. 16-17) is malformed."""


class IKError(MultipreviewError):
    """Inverse kinematics was asked for something it cannot do."""


class ChartError(MultipreviewError):
    """The redundant joints do not parametrise the self-motion for a task."""


class SceneError(MultipreviewError):
    """A scene file is missing, malformed or holds an invalid shape."""


def choices(names: Iterable[str]) -> str:
    """Format valid choices for an error message: ``'a', 'b', 'c'``."""
    return ", ".join(repr(n) for n in names)
