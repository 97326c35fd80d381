"""Preview control: the shared control law (Eqs. 21, 27-28) and the controller interface.

Every controller chooses a reference ``q_ref`` for the redundant joints; the base
class turns it into joint velocities with the Preview Control Equation read with
weights (formulation Sec. 5)::

    dq_d = J_n^+ dr_nd + (I - J_n^+ J_n) K_v E (q_ref - q)        (Eq. 27-28)
    dr_nd = dr_d + K_p (r_d - r)                                 (hand servo)

where ``J_n`` is the task-selected hand Jacobian (world-aligned rows ``U_m``),
``E`` keeps the redundant joints' rows and zeroes the others (Eq. 28), and the
hand error ``r_d - r`` is the task residual of :mod:`multipreview.chart`
(position, and the rotation vector of ``R R_d^T`` in the selected rows).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from multipreview.chart import task_residual
from multipreview.errors import MultipreviewError
from multipreview.kinematics import Configuration, pinv
from multipreview.scenario import Scenario


@dataclass(frozen=True)
class Gains:
    """Gains of the control law.

    Attributes:
        K_p: hand servo gain [1/s].
        K_v: null-space gain towards q_ref [1/s].
    """

    K_p: float = 20.0
    K_v: float = 2.0

    def __post_init__(self) -> None:
        if not (self.K_p > 0 and self.K_v >= 0):
            raise MultipreviewError(f"need K_p > 0 and K_v >= 0, got {self.K_p}, {self.K_v}")


class ControlState(NamedTuple):
    """What moves through the control loop: the time and the kinematics at q (read-only).

    Attributes:
        t: time [s].
        conf: the kinematics at the current configuration (``conf.q`` is read-only).
    """

    t: float
    conf: Configuration


@dataclass
class ControlOutput:
    """One control step's result.

    Attributes:
        q_ref: ``(nq,)`` the reference configuration of the null-space term.
        imaginary: ``(p, nq)`` the imaginary manipulators' configurations (p = 0: none).
        sequence: ``(p,)`` chosen peak index at each future time (-1: none).
        sequence_S: ``(p,)`` S of the chosen members.
        stop: a reason to stop the hand safely, or "" to go on.
        dq_task: ``(nq,)`` the hand part ``J_n^+ dr_nd`` of ``dq``.
        dq_null: ``(nq,)`` the null-space part of ``dq``.
    """

    q_ref: NDArray[np.float64]
    imaginary: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))
    sequence: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    sequence_S: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    stop: str = ""
    dq_task: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    dq_null: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    @property
    def dq(self) -> NDArray[np.float64]:
        """``(nq,)`` the commanded joint velocities [rad/s]: hand part + null-space part."""
        return self.dq_task + self.dq_null


class Controller(ABC):
    """A redundancy controller: chooses ``q_ref``; :meth:`step` applies Eq. 27."""

    #: name used in summaries and figures
    name: str = "Controller"

    def __init__(self, scenario: Scenario, gains: Gains | None = None) -> None:
        """Set up for a scenario.

        Args:
            scenario: robot, task, path and scene.
            gains: control gains (paper-like defaults).
        """
        self.scenario = scenario
        self.robot = scenario.robot
        self.task = scenario.task
        self.gains = gains or Gains()
        self.chart = scenario.chart()
        self.E = np.zeros(self.robot.nq)
        self.E[self.chart.redundant_index] = 1.0

    def reset(self, state: ControlState) -> None:  # noqa: B027 - optional hook
        """Prepare for a run starting at ``state`` (GA populations, offline plans)."""

    @abstractmethod
    def reference(self, state: ControlState) -> ControlOutput:
        """Choose ``q_ref`` and report the imaginary manipulators (:meth:`step` adds ``dq``)."""

    def hand_velocity(self, state: ControlState) -> NDArray[np.float64]:
        """``dr_nd = dr_d + K_p (r_d - r)`` in the task rows ``(m,)``."""
        path = self.scenario.path
        target = path.target(state.t)
        feed = np.concatenate([path.velocity_at(state.t), np.zeros(3)])
        return np.asarray(
            feed[self.task.rows] - self.gains.K_p * task_residual(state.conf, self.task, target)
        )

    def step(self, state: ControlState) -> ControlOutput:
        """Joint velocities for this control period (Eq. 27-28)."""
        out = self.reference(state)
        Jn = self.task.select(state.conf.frame_jacobian(self.robot.hand))
        Jp = pinv(Jn)
        P = np.eye(self.robot.nq) - Jp @ Jn
        dq_task = Jp @ self.hand_velocity(state)
        dq_null = P @ (self.gains.K_v * self.E * (out.q_ref - state.conf.q))
        out.dq_task, out.dq_null = dq_task, dq_null
        return out
