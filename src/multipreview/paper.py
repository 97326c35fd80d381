"""The paper's PA10 set-up (Sec. 6, Eq. 29) as a documented preset.

One source of truth: every number here is read from the shipped scenario file
``scenarios/pa10-paper.toml`` (robot arguments, task, redundant joints, path,
initial guess). Formulation Sec. 7 leaves the base placement and the tool to us:

- tool pointing straight down (``-z``) onto the top face of the workpiece, task
  ``"x y z wy wz"`` (rotation about the world x axis free), redundancy on S1, S2;
- base at ``(-0.5, -0.05, 0)`` m and tool 0.2 m: with the tool upright, the
  shoulder-to-wrist distance stays between 68 % and 83 % of the 0.93 m reach over
  the whole path (:meth:`PaperPA10.reach_fraction`). The formulation's suggestion
  x = -0.3 m gives 80-96 %, too close to the reach limit at the path's ends.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multipreview._toml import read_toml
from multipreview.chart import HandTarget, RedundancyChart, solve_task
from multipreview.errors import MultipreviewError
from multipreview.kinematics import TaskSpace
from multipreview.path import parse_path
from multipreview.robot import Robot, data_dir, load_robot


def _paper_file() -> dict[str, Any]:
    path = data_dir("scenarios") / "pa10-paper.toml"
    return read_toml(path, {}, "scenario", MultipreviewError)[0]


_PAPER = _paper_file()
_PATH = parse_path(_PAPER["path"], "pa10-paper.toml: [path]")

#: Hand orientation with the tool axis pointing down (-z world).
TOOL_DOWN = np.diag([1.0, -1.0, -1.0])

#: Shoulder (S2) to wrist (W1) distance of the PA10 stretched out [m] (0.45 + 0.48).
PA10_REACH = 0.93


@dataclass(frozen=True)
class PaperPA10:
    """The paper's PA10 scenario parameters (Sec. 6).

    Attributes:
        base_xyz: base position in the world [m].
        tool_length: flange to tool tip [m].
        task: hand task rows (m = 5).
        redundant: the redundant joints (k = 2).
        duration: length of the path [s].
    """

    base_xyz: tuple[float, ...] = tuple(_PAPER["robot"]["args"]["base_xyz"])
    tool_length: float = float(_PAPER["robot"]["args"]["tool_length"])
    task: str = str(_PAPER["task"]["axes"])
    redundant: tuple[str, ...] = tuple(_PAPER["task"]["redundant"])
    duration: float = _PATH.duration
    initial_guess: NDArray[np.float64] = field(
        default_factory=lambda: np.radians(_PAPER["task"]["initial_guess_deg"])
    )

    def robot(self) -> Robot:
        """The PA10 with this base and tool."""
        return load_robot("pa10", base_xyz=self.base_xyz, tool_length=self.tool_length)

    def hand_position(self, t: ArrayLike) -> NDArray[np.float64]:
        """Eq. 29: ``x = -0.8``, ``y = -0.5 + 0.05 t``, ``z = 0.6`` [m]; ``(3,)`` or ``(T, 3)``."""
        tt = np.asarray(t, dtype=float)
        return np.asarray(_PATH.position(0.0) + tt[..., None] * _PATH.velocity_at(0.0))

    def target(self, t: float) -> HandTarget:
        """The hand target at time t [s]: Eq. 29 with the tool pointing down."""
        return HandTarget(self.hand_position(t), _PATH.rotation_at(0.0))

    def reach_fraction(self, t: ArrayLike) -> NDArray[np.float64]:
        """Shoulder-to-wrist distance over :data:`PA10_REACH` with the tool upright."""
        wrist = self.hand_position(t) + np.array([0.0, 0.0, self.tool_length + 0.07])
        shoulder = np.asarray(self.base_xyz) + np.array([0.0, 0.0, 0.317])
        return np.asarray(np.linalg.norm(wrist - shoulder, axis=-1) / PA10_REACH)

    def chart(self, robot: Robot | None = None) -> RedundancyChart:
        """The S1, S2 chart, warm-started from the scenario's q(0) (elbow up, t = 0 target)."""
        robot = robot or self.robot()
        home = solve_task(robot, TaskSpace(self.task), self.target(0.0), self.initial_guess).q
        return RedundancyChart(robot, self.task, self.redundant, home=home)


PA10_PAPER = PaperPA10()
