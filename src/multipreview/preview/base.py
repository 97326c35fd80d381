"""Preview control: the shared control law (Eqs. 21, 27-28) and the controller interface.

Every controller chooses a reference ``q_ref`` for the redundant joints; the base
class turns it into joint velocities with the Preview Control Equation read with
weights (formulation Sec. 5), plus a safety term (a documented departure)::

    dq_d  = J_n^+ dr_nd + (I - J_n^+ J_n) E v                     (Eq. 27-28)
    dr_nd = dr_d + K_p (r_d - r)                                 (hand servo)
    v_z   = K_v (z_ref - z) + lambda c,   c = P_zz g             (safety term)
    lambda = max(0, (-K_s (Phi - Phi_m) - c . K_v (z_ref - z)) / |c|^2)

``J_n`` is the task-selected hand Jacobian (world-aligned rows ``U_m``), ``E``
keeps the redundant joints' rows (Eq. 28), ``z`` the redundant joints, ``P_zz``
their block of the null-space projector ``P = I - J_n^+ J_n``, and ``g = dPhi/dz``
the gradient of the potential along the chart (the hand held on its target;
central differences). Null-space motion changes Phi at ``dPhi/dt = c . v_z``, so
the term is the least change of the attraction that keeps
``dPhi/dt >= -K_s (Phi - Phi_m)``: a control-barrier condition that never lets the
potential fall below ``Phi_m``, the potential at ``margin * d_s``, faster than at
rate ``K_s``, and pushes the links back out below it. Eq. 27 alone only attracts,
and lets S slide to 0 between peaks; with the term, the safety monitor is the last
line of defence, not what ends runs. It acts only inside ``d_s`` (Phi < 0).

Before it, :meth:`Controller.joint_limits` adds the same control-barrier form on
each joint's gap to its nearer limit (``K_l``, ``limit_margin``), and ``dr_d`` is
the path's secant over the period (:meth:`Controller.hand_velocity`); the README's
"The control law" gives the reasons.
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
        K_s: rate of the safety term's barrier on the potential [1/s] (0: off, Eq. 27).
        margin: the barrier's distance as a fraction of d_s (Phi_m is Phi there).
        h: central-difference step of the potential's gradient [rad].
        K_l: rate of the joint-limit barrier [1/s] (0: off).
        limit_margin: the joint-limit barrier's band inside each limit [rad].
    """

    K_p: float = 20.0
    K_v: float = 2.0
    K_s: float = 5.0
    margin: float = 0.3
    h: float = 1e-3
    K_l: float = 5.0
    limit_margin: float = 0.05

    def __post_init__(self) -> None:
        check_fields(self)
        require(self.K_p > 0, self, "K_p", "> 0 [1/s]", self.K_p)
        require(self.K_v >= 0, self, "K_v", ">= 0 [1/s]", self.K_v)
        require(self.K_s >= 0, self, "K_s", ">= 0 [1/s]", self.K_s)
        require(0 <= self.margin < 1, self, "margin", "in [0, 1)", self.margin)
        require(0 < self.h < 0.1, self, "h", "in (0, 0.1) [rad]", self.h)
        require(self.K_l >= 0, self, "K_l", ">= 0 [1/s]", self.K_l)
        ok = 0 <= self.limit_margin < 0.5
        require(ok, self, "limit_margin", "in [0, 0.5) [rad]", self.limit_margin)

    def barrier_potential(self) -> float:
        """Phi_m: the potential at ``margin * d_s`` (formulation Sec. 3)."""
        return -1000.0 * (1.0 - self.margin) ** 2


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
        fallback: why this step fell back to the local method, or "" (recorded by the
            simulation as a ``fallback`` event when an episode starts).
        dq_task: ``(nq,)`` the hand part ``J_n^+ dr_nd`` of ``dq``.
        dq_null: ``(nq,)`` the null-space part of ``dq``.
    """

    q_ref: NDArray[np.float64]
    imaginary: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))
    sequence: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    sequence_S: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    stop: str = ""
    fallback: str = ""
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
        self._last_t: float | None = None  # the last step's time: the period, for the feed-forward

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
        self._last_t = None
        self.prepare(ControlState(float(t0), Configuration(self.robot, q0)))

    def prepare(self, state: ControlState) -> None:  # noqa: B027 - optional hook
        """What :meth:`reset` does at the start state (subclasses)."""

    @abstractmethod
    def reference(self, state: ControlState) -> ControlOutput:
        """Choose ``q_ref`` and report the imaginary manipulators (:meth:`step` adds ``dq``)."""

    def period(self, t: float) -> float | None:
        """The time since the last step [s] (None at the first step); records ``t``.

        Called once per step, by :meth:`step_state`.
        """
        last, self._last_t = self._last_t, t
        return t - last if last is not None and t > last else None

    def hand_velocity(self, state: ControlState, dt: float | None) -> NDArray[np.float64]:
        """``dr_nd = dr_d + K_p (r_d - r)`` in the task rows ``(m,)``.

        ``dr_d`` is the path's secant over the period ``dt`` [s],
        ``(r_d(t + dt) - r_d(t)) / dt`` (the tangent when ``dt`` is None): the hand then
        follows a corner of the path, where the tangent jumps, without the lag
        ``|jump| / K_p`` the tangent gives.
        """
        t = state.t
        target = self.path.target(t)
        if dt is not None:
            linear = (self.path.position(t + dt) - target.position) / dt
        else:
            linear = self.path.velocity_at(t)
        feed = np.concatenate([linear, np.zeros(3)])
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
        dq_task = Jp @ self.hand_velocity(state, self.period(state.t))
        v = self.gains.K_v * self.E * (out.q_ref - state.conf.q)
        v = self.joint_limits(state, v, P, dq_task)
        out.dq_task, out.dq_null = dq_task, P @ self.safety(state, v, P)
        return out

    def joint_limits(
        self,
        state: ControlState,
        v: NDArray[np.float64],
        P: NDArray[np.float64],
        dq_task: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """The joint-limit barrier: ``v`` changed so that no joint runs into its limit.

        For each joint j within ``limit_margin`` of a limit, with gap ``g_j`` to it
        (``q_j - lower_j`` or ``upper_j - q_j``), the least change of ``v`` along
        row j of ``P`` (redundant columns) for which
        ``dg_j/dt >= -K_l (g_j - limit_margin)``: a control-barrier condition on the
        joint's gap, as the safety term's is on the potential; joints taken nearest
        first, each on the ``v`` the previous ones left. Without it the hand part
        drives a joint into its limit, where the simulation clips it and the hand
        leaves the path.

        Known limits (review of 2026-12-14): it switches on at the band's edge, where
        its condition is "stop approaching", so a joint arriving fast is stopped within
        a period (the velocity is not continuous there); with two joints in the band
        the sequential corrections can leave one violated where a joint solve would
        not; the safety term after it, and the simulation's speed limiter, may undo
        part of it (collision avoidance has the last word).
        """
        g = self.gains
        if g.K_l == 0:
            return v
        q, red = np.asarray(state.conf.q), self.field.redundant_index
        lower, upper = self.robot.lower, self.robot.upper
        gaps = np.minimum(q - lower, upper - q)
        out = v.copy()
        for j in np.argsort(gaps, kind="stable"):
            if gaps[j] >= g.limit_margin:
                break
            sign = 1.0 if q[j] - lower[j] <= upper[j] - q[j] else -1.0  # dg/dt = sign * dq_j
            c = sign * P[j, red]
            cc = float(c @ c)
            rate = sign * (dq_task[j] + float(P[j] @ out))
            need = -g.K_l * (gaps[j] - g.limit_margin)
            if cc > 1e-12 and rate < need:
                out[red] += (need - rate) / cc * c
        return out

    def potential_gradient(self, state: ControlState, phi: float) -> NDArray[np.float64]:
        """``dPhi/dz`` along the chart at the current target (central differences).

        Args:
            state: the current state.
            phi: Phi at the current configuration (used where a solve fails).
        """
        q = np.asarray(state.conf.q)
        red, h = self.field.redundant_index, self.gains.h
        k = red.size
        Z = np.concatenate([q[red] + h * np.eye(k), q[red] - h * np.eye(k)])
        sol = self.field.configurations(Z, self.path.target(state.t), np.repeat(q[None], 2 * k, 0))
        pot = self.field.evaluator.evaluate(sol.Q).potential
        pot[~sol.converged] = phi  # no gradient across a failed solve
        return np.asarray((pot[:k] - pot[k:]) / (2 * h))

    def safety(
        self, state: ControlState, v: NDArray[np.float64], P: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The safety term: ``v`` changed least so that the barrier condition holds (module doc)."""
        if self.gains.K_s == 0:
            return v
        phi = float(self.field.evaluator.evaluate(state.conf.q).potential[0])
        if phi >= 0:
            return v
        g = self.potential_gradient(state, phi)
        red = self.field.redundant_index
        c = P[np.ix_(red, red)] @ g
        cc = float(c @ c)
        if cc < 1e-12:
            return v
        lam = (-self.gains.K_s * (phi - self.gains.barrier_potential()) - float(c @ v[red])) / cc
        if lam <= 0:
            return v
        out = v.copy()
        out[red] += lam * c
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
