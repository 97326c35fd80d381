"""The paper's PA10 set-up (Sec. 6, Eq. 29) as a documented preset.

Formulation Sec. 7 leaves the base placement and the tool to us:

- tool pointing straight down (``-z``) onto the top face of the workpiece, task
  ``"x y z wy wz"`` (rotation about the world x axis free), redundancy on S1, S2;
- base at ``(-0.5, -0.05, 0)`` m and tool 0.2 m: with the tool upright, the
  shoulder-to-wrist distance stays between 68 % and 83 % of the 0.93 m reach over
  the whole path (:meth:`PaperPA10.reach_fraction`). The formulation's suggestion
  x = -0.3 m gives 80-96 %, too close to the reach limit at the path's ends.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multipreview.chart import HandTarget, RedundancyChart, solve_task
from multipreview.kinematics import TaskSpace
from multipreview.robot import Robot, load_robot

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

    base_xyz: tuple[float, float, float] = (-0.5, -0.05, 0.0)
    tool_length: float = 0.2
    task: str = "x y z wy wz"
    redundant: tuple[str, str] = ("S1", "S2")
    duration: float = 18.0

    def robot(self) -> Robot:
        """The PA10 with this base and tool."""
        return load_robot("pa10", base_xyz=self.base_xyz, tool_length=self.tool_length)

    def hand_position(self, t: ArrayLike) -> NDArray[np.float64]:
        """Eq. 29: ``x = -0.8``, ``y = -0.5 + 0.05 t``, ``z = 0.6`` [m]; ``(3,)`` or ``(T, 3)``."""
        tt = np.asarray(t, dtype=float)
        pos = np.stack(np.broadcast_arrays(-0.8, -0.5 + 0.05 * tt, 0.6), axis=-1)
        return np.asarray(pos, dtype=float)

    def target(self, t: float) -> HandTarget:
        """The hand target at time t [s]: Eq. 29 with the tool pointing down."""
        return HandTarget(self.hand_position(t), TOOL_DOWN)

    def reach_fraction(self, t: ArrayLike) -> NDArray[np.float64]:
        """Shoulder-to-wrist distance over :data:`PA10_REACH` with the tool upright."""
        wrist = self.hand_position(t) + np.array([0.0, 0.0, self.tool_length + 0.07])
        shoulder = np.asarray(self.base_xyz) + np.array([0.0, 0.0, 0.317])
        return np.asarray(np.linalg.norm(wrist - shoulder, axis=-1) / PA10_REACH)

    def chart(self, robot: Robot | None = None) -> RedundancyChart:
        """The S1, S2 chart, warm-started from an elbow-up configuration on the t = 0 target."""
        robot = robot or self.robot()
        start = np.array([-2.6, 0.6, 0.0, 1.2, 0.0, 1.3, 0.0])
        home = solve_task(robot, TaskSpace(self.task), self.target(0.0), start).q
        return RedundancyChart(robot, self.task, self.redundant, home=home)


PA10_PAPER = PaperPA10()
