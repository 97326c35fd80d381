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
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from multipreview.chart import task_residual
from multipreview.config import check_fields, require
from multipreview.field import ChartField
from multipreview.ga import GAConfig
from multipreview.kinematics import Configuration, TaskSpace, pinv
from multipreview.path import HandPath
from multipreview.robot import Robot


@dataclass(frozen=True)
class Gains:
    """Gains of the control law (the scenario's ``[controller]`` table).

    Attributes:
        K_p: hand servo gain [1/s].
        K_v: null-space gain towards q_ref [1/s].
    """

    K_p: float = 20.0
    K_v: float = 2.0

    def __post_init__(self) -> None:
        check_fields(self)
        require(self.K_p > 0, self, "K_p", "> 0 [1/s]", self.K_p)
        require(self.K_v >= 0, self, "K_v", ">= 0 [1/s]", self.K_v)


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
    """A redundancy controller: chooses ``q_ref``; :meth:`step` applies Eq. 27.

    Built from explicit parts: the hand path and the chart field (which holds the
    robot, the task, the redundant joints and the evaluator). Drive it yourself::

        ctrl.reset(q0, t0)
        out = ctrl.step(q, t)        # each period; out.dq [rad/s]
    """

    #: name used in summaries and figures
    name: str = "Controller"

    def __init__(self, path: HandPath, field: ChartField, gains: Gains | None = None) -> None:
        """Set up.

        Args:
            path: the hand path ``r_d(t)``.
            field: the chart field (robot, task, redundant joints, evaluator).
            gains: control gains (paper-like defaults).
        """
        self.path = path
        self.field = field
        self.gains = gains or Gains()
        self.E = np.zeros(self.robot.nq)
        self.E[field.redundant_index] = 1.0

    @classmethod
    def from_settings(
        cls, path: HandPath, field: ChartField, settings: ControllerSettings
    ) -> Controller:
        """Build from a scenario's settings (each controller takes the parts it needs)."""
        return cls(path, field, settings.gains)

    @property
    def robot(self) -> Robot:
        """The arm."""
        return self.field.robot

    @property
    def task(self) -> TaskSpace:
        """The hand's task rows."""
        return self.field.task

    def reset(self, q0: NDArray[np.float64], t0: float = 0.0) -> None:
        """Prepare for a run from ``q0`` at ``t0`` [s] (GA populations, offline plans)."""
        self.prepare(ControlState(float(t0), Configuration(self.robot, q0)))

    def prepare(self, state: ControlState) -> None:  # noqa: B027 - optional hook
        """What :meth:`reset` does at the start state (subclasses)."""

    @abstractmethod
    def reference(self, state: ControlState) -> ControlOutput:
        """Choose ``q_ref`` and report the imaginary manipulators (:meth:`step` adds ``dq``)."""

    def hand_velocity(self, state: ControlState) -> NDArray[np.float64]:
        """``dr_nd = dr_d + K_p (r_d - r)`` in the task rows ``(m,)``."""
        target = self.path.target(state.t)
        feed = np.concatenate([self.path.velocity_at(state.t), np.zeros(3)])
        return np.asarray(
            feed[self.task.rows] - self.gains.K_p * task_residual(state.conf, self.task, target)
        )

    def step(self, q: NDArray[np.float64], t: float) -> ControlOutput:
        """Joint velocities at configuration ``q`` [rad] and time ``t`` [s] (Eq. 27-28)."""
        return self.step_state(ControlState(float(t), Configuration(self.robot, q)))

    def step_state(self, state: ControlState) -> ControlOutput:
        """:meth:`step` on a state whose kinematics are already computed."""
        out = self.reference(state)
        Jn = self.task.select(state.conf.frame_jacobian(self.robot.hand))
        Jp = pinv(Jn)
        P = np.eye(self.robot.nq) - Jp @ Jn
        dq_task = Jp @ self.hand_velocity(state)
        dq_null = P @ (self.gains.K_v * self.E * (out.q_ref - state.conf.q))
        out.dq_task, out.dq_null = dq_task, dq_null
        return out


@dataclass(frozen=True)
class ControllerSettings:
    """Everything a scenario file says about its controllers (validated dataclasses).

    Attributes:
        gains: ``[controller]``.
        ga: ``[ga]``.
        options: ``[controller.NAME]`` tables, by controller name, each built into that
            controller's config dataclass by the controller itself.
    """

    gains: Gains = field(default_factory=Gains)
    ga: GAConfig = field(default_factory=GAConfig)
    options: dict[str, Any] = field(default_factory=dict)
