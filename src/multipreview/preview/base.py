"""Preview control: the shared control law (Eqs. 21, 27-28) and the controller interface.

Every controller chooses a reference ``q_ref`` for the redundant joints; the base
class turns it into joint velocities with the Preview Control Equation read with
weights (formulation Sec. 5), the attraction corrected by control barriers (a
documented departure)::

    dq_d  = dq_task + P E v,   dq_task = J_n^+ dr_nd               (Eq. 27-28)
    dr_nd = dr_d + K_p (r_d - r)                                 (hand servo)
    v_z   = s K_v (z_ref - z) + dv     s <= 1: within the speed limits
    dv    = argmin |dv|  such that, for every joint j and every link i inside d_s,
            |dq_task_j + P_jz v_z| <= vmax_j                      (speed limits)
            G_i . (dq_task + P E v) >= -K_s (phi_i - Phi_m)       (potential)
            s_j (dq_task_j + P_jz v_z) >= -K_l (g_j - m_l)        (joint limits)

``J_n`` is the task-selected hand Jacobian (world-aligned rows ``U_m``), ``E``
keeps the redundant joints' rows (Eq. 28), ``z`` the redundant joints, ``P`` the
null-space projector ``I - J_n^+ J_n`` (``P_jz`` row j on the redundant columns),
``G_i = dphi_i/dq`` link i's potential gradient (central differences of the
evaluator), ``g_j`` joint j's gap to its nearer limit (sign ``s_j``).
Each barrier row is a control-barrier condition: a link's potential may fall no
faster than ``K_s`` times its distance to ``Phi_m`` (the potential at
``margin * d_s``), and is pushed back above it; a joint may approach its limit no
faster than ``K_l`` times its distance to the band ``m_l`` inside it. The hand
part's own rates count (``G_i . dq_task``): the hand's motion alone can drive a link
into the scene. ``dv`` is a least-distance programme, solved exactly
(:func:`least_change`); where its rows cannot all hold, the joint limits and then
the potential ask for less (:func:`prioritized_change`). Eq. 27 alone only attracts,
and lets S slide to 0 between peaks; with the barriers, the safety monitor is the
last line of defence, not what ends runs.

``dr_d`` is the path's secant over the period (:meth:`Controller.hand_velocity`);
the README's "The control law" gives the reasons for each part.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import nnls

from multipreview.chart import task_residual
from multipreview.config import check_fields, require
from multipreview.errors import ShapeError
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


def null_speed_scale(
    dq_task: NDArray[np.float64], dq_null: NDArray[np.float64], vmax: NDArray[np.float64]
) -> float:
    """The largest ``s`` in [0, 1] with ``|dq_task + s dq_null| <= vmax`` in every joint.

    Args:
        dq_task: ``(nq,)`` the hand part [rad/s].
        dq_null: ``(nq,)`` the null-space part [rad/s].
        vmax: ``(nq,)`` the speed limits [rad/s].

    Returns:
        s (0 where the hand part alone exceeds a limit along ``dq_null``'s sign).
    """
    s = 1.0
    for j in np.flatnonzero(np.abs(dq_task + dq_null) > vmax):
        bound = np.sign(dq_null[j]) * vmax[j]
        s = min(s, (bound - dq_task[j]) / dq_null[j])
    return max(0.0, s)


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
        if not np.all(np.isfinite(dq_task)):
            raise ShapeError(
                f"{self.name} at t = {state.t:.3f} s: the hand part of the joint velocities "
                f"is not finite ({dq_task} rad/s): the path's velocity or target is not finite"
            )
        v = self.gains.K_v * self.E * (out.q_ref - state.conf.q)
        v = v * null_speed_scale(dq_task, P @ v, self.robot.velocity_limit)
        out.dq_task, out.dq_null = dq_task, P @ self.barriers(state, v, P, dq_task)
        return out

    def barriers(
        self,
        state: ControlState,
        v: NDArray[np.float64],
        P: NDArray[np.float64],
        dq_task: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """``v`` changed least so that every barrier holds: joint limits and the potential.

        One small problem for all of them (:func:`prioritized_change` on the rows of
        :meth:`speed_rows`, :meth:`safety_rows` and :meth:`joint_limit_rows`, in that
        order): with two joints near their limits, or two links near the scene,
        correcting one then the other undid the first. The speed limits are rows too:
        two nearly opposite barrier rows can be met together only by a huge ``v``,
        which the simulation's speed limiter then scaled into a useless direction.
        Where the rows cannot all hold, the later ones ask for less (collision before
        joint limits); the safety monitor has the last word.
        """
        red = self.field.redundant_index
        levels = [
            self.speed_rows(P, dq_task),
            self.safety_rows(state, P, dq_task),
            self.joint_limit_rows(state, P, dq_task),
        ]
        if not all(np.isfinite(A).all() and np.isfinite(b).all() for A, b in levels):
            raise ShapeError(
                f"{self.name} at t = {state.t:.3f} s: the barrier rows overflow (hand part "
                f"up to {np.max(np.abs(dq_task)):.3g} rad/s): the path is too fast to follow"
            )
        out = v.copy()
        out[red] = prioritized_change(levels, v[red])
        return out

    def speed_rows(
        self, P: NDArray[np.float64], dq_task: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The speed limits as rows ``A v_z >= b``: ``|dq_task + P E v| <= vmax``, ``(2 nq, k)``.

        A joint whose hand part alone exceeds its limit gets ``|dq_task_j|`` as its limit
        (``v = 0`` always meets these rows; the simulation then scales the whole step).
        """
        vmax = np.maximum(self.robot.velocity_limit, np.abs(dq_task))
        Pz = P[:, self.field.redundant_index]
        return np.vstack([Pz, -Pz]), np.concatenate([-vmax - dq_task, dq_task - vmax])

    def joint_limits(
        self,
        state: ControlState,
        v: NDArray[np.float64],
        P: NDArray[np.float64],
        dq_task: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """``v`` changed least so that the joint-limit barrier alone holds (:meth:`barriers`)."""
        red = self.field.redundant_index
        out = v.copy()
        z = least_change(*self.joint_limit_rows(state, P, dq_task), v[red])
        out[red] = v[red] if z is None else z
        return out

    def joint_limit_rows(
        self, state: ControlState, P: NDArray[np.float64], dq_task: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The joint-limit barrier as rows ``A v_z >= b``: ``(nq, k)``, ``(nq,)`` (none if off).

        For each joint j, with gap ``g_j`` to its nearer limit (``q_j - lower_j`` or
        ``upper_j - q_j``, sign ``s_j = +1`` or ``-1``), the control-barrier condition
        ``dg_j/dt = s_j (dq_task_j + P_jz v_z) >= -K_l (g_j - limit_margin)``: a joint
        may approach its limit no faster than ``K_l`` times its distance to the band
        ``limit_margin`` inside the limit, and is pushed back out of the band. It binds
        only near a limit (far from one, the bound exceeds every speed limit), and is
        continuous there. Without it the hand part drove a joint into its limit, where
        the simulation clips it and the hand leaves the path.
        """
        g, k = self.gains, self.field.redundant_index.size
        if g.K_l == 0:
            return np.zeros((0, k)), np.zeros(0)
        q, lower, upper = np.asarray(state.conf.q), self.robot.lower, self.robot.upper
        sign = np.where(q - lower <= upper - q, 1.0, -1.0)
        gaps = np.minimum(q - lower, upper - q)
        A = sign[:, None] * P[:, self.field.redundant_index]
        return A, -g.K_l * (gaps - g.limit_margin) - sign * dq_task

    def potential_gradient(self, state: ControlState) -> NDArray[np.float64]:
        """``(L, nq)`` each link's ``dphi_i/dq`` at the current configuration [1/rad].

        Central differences of the evaluator (step ``h``) in every joint: no chart, so
        no trouble where the chart is singular (a straight pair of solved links, where
        the chart's gradient blows up while the arm's own motion does not).
        """
        q, h, n = np.asarray(state.conf.q), self.gains.h, self.robot.nq
        Q = np.concatenate([q + h * np.eye(n), q - h * np.eye(n)])
        pot = self.field.evaluator.evaluate(Q).potentials
        return np.asarray((pot[:n] - pot[n:]).T / (2 * h))

    def safety_rows(
        self, state: ControlState, P: NDArray[np.float64], dq_task: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The safety term's barrier as rows ``A v_z >= b``: one per link inside ``d_s``.

        For each link i with ``phi_i < 0``, with ``G_i = dphi_i/dq``:
        ``dphi_i/dt = G_i . (dq_task + P E v) >= -K_s (phi_i - Phi_m)``, so the row is
        ``(P G_i)_z`` (``P`` symmetric; it equals ``P_zz g_i`` with ``g_i`` the gradient
        along the chart) and the hand part's rate ``G_i . dq_task`` moves the bound.
        One row per link, not one on their minimum: where two links are near the
        scene the worst one alternates between periods, and a barrier on the minimum
        pushed each into the scene in turn (planar4-s0-037). None with ``K_s = 0`` or
        no link inside.

        Returns:
            ``(r, k)`` rows and ``(r,)`` bounds.
        """
        k = self.field.redundant_index.size
        if self.gains.K_s == 0:
            return np.zeros((0, k)), np.zeros(0)
        phi = self.field.evaluator.evaluate(state.conf.q).potentials[0]
        inside = np.flatnonzero(phi < 0)
        if inside.size == 0:
            return np.zeros((0, k)), np.zeros(0)
        G = self.potential_gradient(state)[inside]
        bound = -self.gains.K_s * (phi[inside] - self.gains.barrier_potential())
        return (G @ P)[:, self.field.redundant_index], bound - G @ dq_task


def least_change(
    A: NDArray[np.float64], b: NDArray[np.float64], z: NDArray[np.float64]
) -> NDArray[np.float64] | None:
    """The nearest ``x`` to ``z`` with ``A x >= b`` (least-distance programming), or None.

    Exact, by Lawson and Hanson's reduction to non-negative least squares (Solving
    Least Squares Problems, ch. 23; ``scipy.optimize.nnls``): with ``h = b - A z``,
    ``u >= 0`` minimising ``|[A^T; h^T] u - e|`` gives ``x - z = -r[:k] / r[k]`` from the
    residual ``r``; ``r = 0`` means no ``x`` meets every row (None). Rows with
    ``|a_i| ~ 0`` are left out.

    Args:
        A: ``(r, k)`` rows.
        b: ``(r,)`` bounds.
        z: ``(k,)`` the point to correct.

    Returns:
        ``(k,)`` the corrected point (a copy of ``z`` when every row holds there), or
        None when the rows cannot all hold.
    """
    norms = np.sqrt(np.einsum("ij,ij->i", A, A))
    use = norms > 1e-9
    A = A[use] / norms[use, None]  # unit rows: the tolerances below are in [rad/s]
    z = np.asarray(z, dtype=float)
    h = b[use] / norms[use] - A @ z
    if not np.all(np.isfinite(h)):
        raise ShapeError(f"least_change: the rows' bounds overflow (up to {np.max(np.abs(b)):.3g})")
    if not np.any(h > 1e-12):
        return z.copy()
    k, scale = z.size, float(np.max(np.abs(h)))  # x scales with h: solve for h / scale
    E = np.vstack([A.T, h[None] / scale])
    e = np.zeros(k + 1)
    e[k] = 1.0
    u, _ = nnls(E, e)
    r = E @ u - e
    if abs(r[k]) < 1e-9:
        return None
    return np.asarray(z - scale * (r[:k] / r[k]))


def prioritized_change(
    levels: list[tuple[NDArray[np.float64], NDArray[np.float64]]],
    z: NDArray[np.float64],
    bisections: int = 12,
) -> NDArray[np.float64]:
    """The nearest ``x`` to ``z`` meeting rows ``A_l x >= b_l`` of every level, or the best effort.

    Where all levels' rows can hold together, :func:`least_change` on all of them.
    Else level by level, in order: each level's bounds are relaxed towards what the
    point so far already gives, ``b(tau) = m + tau (b - m)`` with ``m = min(b, A x)``,
    and the largest ``tau`` in [0, 1] (bisection) that the earlier levels' rows allow
    is kept. The first level must hold at ``x = 0`` (the speed limits do).

    Args:
        levels: ``(A_l (r_l, k), b_l (r_l,))`` in priority order.
        z: ``(k,)`` the point to correct.
        bisections: halvings of ``tau`` per level that cannot hold in full.

    Returns:
        ``(k,)`` the corrected point.
    """
    A_all = np.vstack([A for A, _ in levels])
    x = least_change(A_all, np.concatenate([b for _, b in levels]), z)
    if x is not None:
        return x
    rows: list[NDArray[np.float64]] = []
    bounds: list[NDArray[np.float64]] = []
    x = np.zeros_like(z, dtype=float)
    for A, b in levels:
        m = np.minimum(b, A @ x)
        lo, best, hi = 0.0, x, 1.0
        for tau in [1.0] + [0.0] * bisections:
            trial = 0.5 * (lo + hi) if tau == 0.0 else tau
            y = least_change(
                np.vstack([*rows, A]), np.concatenate([*bounds, m + trial * (b - m)]), z
            )
            if y is not None:
                lo, best = trial, y
                if trial == 1.0:
                    break
            else:
                hi = trial
        rows.append(A)
        bounds.append(m + lo * (b - m))
        x = best
    return x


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
