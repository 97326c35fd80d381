"""multipreview: multi-preview configuration control for redundant manipulators."""

from multipreview.errors import (
    ChartError,
    FrameError,
    IKError,
    ModelLoadError,
    MultipreviewError,
    SceneError,
    ShapeError,
    TaskError,
)
from multipreview.robot import Robot, load_robot

__version__ = "0.1.0"

__all__ = [
    "ChartError",
    "FrameError",
    "IKError",
    "ModelLoadError",
    "MultipreviewError",
    "Robot",
    "SceneError",
    "ShapeError",
    "TaskError",
    "__version__",
    "load_robot",
]
