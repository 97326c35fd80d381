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
(:func:`least_change`); where its rows cannot all hold, each gives way by its weight
(:func:`soft_change`; the speed limits never). Eq. 27 alone only attracts,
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

from multipreview.chart import pose_residual
from multipreview.config import check_fields, require
from multipreview.errors import ShapeError
from multipreview.field import ChartField
from multipreview.ga import GAConfig
from multipreview.kernels.control import GIVE, JOINT_WEIGHT, LINK_WEIGHT, PUSH_WEIGHT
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


class BarrierRows(NamedTuple):
    """Control-barrier conditions on the attraction, ``A v_z >= rate - hand``.

    Attributes:
        A: ``(r, k)`` how ``v_z`` moves each barrier's function [per rad/s].
        rate: ``(r,)`` the slowest decrease allowed, ``-K (h - h_m)`` [1/s]: negative
            above the margin ``h_m``, positive (a push back) below it.
        hand: ``(r,)`` what the hand part ``dq_task`` alone does to each function [1/s].
    """

    A: NDArray[np.float64]
    rate: NDArray[np.float64]
    hand: NDArray[np.float64]

    def full(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(A, b)``: the conditions themselves."""
        return self.A, self.rate - self.hand

    def hold(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(A, b)``: no push back below the margin, only "no further in" (rate <= 0)."""
        return self.A, np.minimum(self.rate, 0.0) - self.hand

    @classmethod
    def none(cls, k: int) -> BarrierRows:
        """No rows, for ``k`` redundant joints."""
        return cls(np.zeros((0, k)), np.zeros(0), np.zeros(0))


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
        if dq_null[j] == 0.0:
            continue  # the hand part alone exceeds the limit: no s helps (nor hurts)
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

    def feed_forward(
        self, t: float, dt: float | None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The hand target at ``t`` [s] and the linear ``dr_d``: ``p_d``, ``R_d``, ``(3,)`` [m/s].

        ``dr_d`` is the path's secant over the period ``dt`` [s],
        ``(r_d(t + dt) - r_d(t)) / dt`` (the tangent when ``dt`` is None): the hand then
        follows a corner of the path, where the tangent jumps, without the lag
        ``|jump| / K_p`` the tangent gives; its angular part is 0. The pose
        (``(3,)`` [m], ``(3, 3)``) is the path's, unchecked (the control step builds no
        :class:`~multipreview.chart.HandTarget`: its checks are for what a user gives).
        """
        if dt is not None:
            p_d, ahead = self.path.position(np.array([t, t + dt]))
            return p_d, self.path.rotation_at(t), (ahead - p_d) / dt
        return self.path.position(t), self.path.rotation_at(t), self.path.velocity_at(t)

    def hand_velocity(self, state: ControlState, dt: float | None) -> NDArray[np.float64]:
        """``dr_nd = dr_d + K_p (r_d - r)`` in the task rows ``(m,)`` (:meth:`feed_forward`)."""
        p_d, R_d, linear = self.feed_forward(state.t, dt)
        feed = np.concatenate([linear, np.zeros(3)])[self.task.rows]
        return np.asarray(feed - self.gains.K_p * pose_residual(state.conf, self.task, p_d, R_d))

    def step(self, q: NDArray[np.float64], t: float) -> ControlOutput:
        """Joint velocities at configuration ``q`` [rad] and time ``t`` [s] (Eq. 27-28)."""
        return self.step_state(ControlState(float(t), Configuration(self.robot, q)))

    def step_state(self, state: ControlState) -> ControlOutput:
        """:meth:`step` on a state whose kinematics are already computed."""
        out = self.reference(state)
        out.dq_task, out.dq_null = self.velocities(state, out.q_ref, self.period(state.t))
        return out

    def velocities(
        self, state: ControlState, q_ref: NDArray[np.float64], dt: float | None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(dq_task, dq_null)`` [rad/s]: the law (Eq. 27-28 with the barriers) towards ``q_ref``.

        Args:
            state: the time and the kinematics at q.
            q_ref: ``(nq,)`` the null-space term's reference [rad].
            dt: the period [s] of the path's secant (None: its tangent).

        Raises:
            ShapeError: the hand part, or a barrier's rows, are not finite.
        """
        Jn = self.task.select(state.conf.frame_jacobian(self.robot.hand))
        Jp = pinv(Jn)
        P = np.eye(self.robot.nq) - Jp @ Jn
        dq_task = Jp @ self.hand_velocity(state, dt)
        if not np.all(np.isfinite(dq_task)):
            raise task_error(self.name, state.t, dq_task)
        v = self.gains.K_v * self.E * (q_ref - state.conf.q)
        v = v * null_speed_scale(dq_task, P @ v, self.robot.velocity_limit)
        return dq_task, P @ self.barriers(state, v, P, dq_task)

    def barriers(
        self,
        state: ControlState,
        v: NDArray[np.float64],
        P: NDArray[np.float64],
        dq_task: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """``v`` changed least so that every barrier holds: joint limits and the potential.

        One small problem for all of them (:func:`soft_change` on the rows of
        :meth:`speed_rows`, :meth:`safety_rows` and :meth:`joint_limit_rows`): with two
        joints near their limits, or two links near the scene, correcting one then the
        other undid the first. The speed limits are rows too: two nearly opposite
        barrier rows can be met together only by a huge ``v``, which the simulation's
        speed limiter then scaled into a useless direction.
        The speed limits always hold; where the rest cannot all hold, the rows give way
        by weight: least the links going no further into ``d_s`` than their barrier
        allows (below the margin: no further in at all; weight 1e3), then the joints
        likewise (1e2), most the push back out below the margins (10;
        :meth:`BarrierRows.hold`, :meth:`BarrierRows.full`). Ranked strictly before the
        joints, a push of the links back out drove the PA10's S3 into its limit
        (pa10-s0-026). The safety monitor has the last word.
        """
        red = self.field.redundant_index
        pot = self.safety_rows(state, P, dq_task)
        lim = self.joint_limit_rows(state, P, dq_task)
        speed = self.speed_rows(P, dq_task)
        sources = {"speed": speed, "potential": pot.full(), "joint limit": lim.full()}
        bad = [
            n
            for n, (A, b) in sources.items()
            if not (np.isfinite(A).all() and np.isfinite(b).all())
        ]
        if bad:
            raise rows_error(self.name, state.t, bad, dq_task)
        soft = [
            (*pot.hold(), LINK_WEIGHT),
            (*lim.hold(), JOINT_WEIGHT),
            (
                np.vstack([pot.A, lim.A]),
                np.concatenate([pot.full()[1], lim.full()[1]]),
                PUSH_WEIGHT,
            ),
        ]
        out = v.copy()
        out[red] = soft_change(speed, soft, v[red])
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

    def joint_limit_rows(
        self, state: ControlState, P: NDArray[np.float64], dq_task: NDArray[np.float64]
    ) -> BarrierRows:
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
            return BarrierRows.none(k)
        q, lower, upper = np.asarray(state.conf.q), self.robot.lower, self.robot.upper
        sign = np.where(q - lower <= upper - q, 1.0, -1.0)
        gaps = np.minimum(q - lower, upper - q)
        A = sign[:, None] * P[:, self.field.redundant_index]
        return BarrierRows(A, -g.K_l * (gaps - g.limit_margin), sign * dq_task)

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
    ) -> BarrierRows:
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
            return BarrierRows.none(k)
        phi = self.field.evaluator.evaluate(state.conf.q).potentials[0]
        inside = np.flatnonzero(phi < 0)
        if inside.size == 0:
            return BarrierRows.none(k)
        G = self.potential_gradient(state)[inside]
        rate = -self.gains.K_s * (phi[inside] - self.gains.barrier_potential())
        return BarrierRows((G @ P)[:, self.field.redundant_index], rate, G @ dq_task)


def task_error(name: str, t: float, dq_task: NDArray[np.float64]) -> ShapeError:
    """The error of a hand part that is not finite (controller ``name`` at ``t`` [s])."""
    return ShapeError(
        f"{name} at t = {t:.3f} s: the hand part of the joint velocities "
        f"is not finite ({dq_task} rad/s): the path's velocity or target is not finite"
    )


def rows_error(name: str, t: float, sources: list[str], dq_task: NDArray[np.float64]) -> ShapeError:
    """The error of barrier rows that are not finite, naming their ``sources``."""
    return ShapeError(
        f"{name} at t = {t:.3f} s: the {', '.join(sources)} rows are not "
        f"finite (hand part up to {np.max(np.abs(dq_task)):.3g} rad/s)"
    )


def least_change(
    A: NDArray[np.float64], b: NDArray[np.float64], z: NDArray[np.float64]
) -> NDArray[np.float64] | None:
    """The nearest ``x`` to ``z`` with ``A x >= b`` (least-distance programming), or None.

    By Lawson and Hanson's reduction to non-negative least squares (Solving Least
    Squares Problems, ch. 23; ``scipy.optimize.nnls``): with ``h = b - A z``, ``u >= 0``
    minimising ``|[A^T; h^T] u - e|`` gives ``x - z = -r[:k] / r[k]`` from the residual
    ``r``; ``r ~ 0`` means no ``x`` meets every row (None). ``r[k] = -|r|^2``, so a
    solution farther than about ``3e4 max|h|`` from ``z`` is reported as none, and a
    result that misses a row by more than ``1e-7 (1 + |b_i|)`` (unit rows) too. Rows with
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
    try:
        u, _ = nnls(E, e)
    except RuntimeError:  # nnls's iteration cap: treated as no solution
        return None
    r = E @ u - e
    if abs(r[k]) < 1e-9:
        return None
    x = np.asarray(z - scale * (r[:k] / r[k]))
    if np.any(A @ x < b[use] / norms[use] - 1e-7 * (1.0 + np.abs(b[use] / norms[use]))):
        return None  # ill-conditioned: the residual test passed, the rows do not hold
    return x


def soft_change(
    hard: tuple[NDArray[np.float64], NDArray[np.float64]],
    soft: list[tuple[NDArray[np.float64], NDArray[np.float64], float]],
    z: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The nearest ``x`` to ``z`` meeting the hard rows, and the soft rows where it can.

    Where every row can hold, :func:`least_change` on all of them (exact). Else let
    ``x_0`` be ``z`` corrected for the hard rows alone. Each soft (unit) row may miss a
    fraction ``f_i`` of what it asks beyond ``x_0``, ``g_i = max(b_i - a_i . x_0, 0) + GIVE``:
    ``a_i . x + f_i g_i >= b_i``, and ``|x - z|^2 + sum_i (w_i f_i)^2`` is minimised under
    the hard rows: again a least-distance programme, in ``(x, w f)``, always feasible
    when the hard rows are. A row the null space can hardly move misses its own
    fraction, not its neighbours'; rows of one weight share what is missed in
    proportion to what they ask; a heavier row gives way less.

    Args:
        hard: ``(H (h, k), c (h,))``, rows that hold at ``x = 0`` (the speed limits).
        soft: ``(A_l (r_l, k), b_l (r_l,), w_l)`` levels of rows with their weight.
        z: ``(k,)`` the point to correct.

    Returns:
        ``(k,)`` the corrected point (``x_0`` if the programme fails numerically).
    """
    H, c = hard
    A = np.vstack([H, *(a for a, _, _ in soft)])
    x = least_change(A, np.concatenate([c, *(b for _, b, _ in soft)]), z)
    if x is not None:
        return x
    k = z.size
    x0 = least_change(H, c, z)
    x0 = np.zeros(k) if x0 is None else x0
    S = np.vstack([a for a, _, _ in soft])
    b = np.concatenate([b for _, b, _ in soft])
    w = np.concatenate([np.full(len(b_l), w_l) for _, b_l, w_l in soft])
    norms = np.maximum(np.sqrt(np.einsum("ij,ij->i", S, S)), 1e-300)
    S, b = S / norms[:, None], b / norms  # unit rows: misses in [rad/s] along them
    gap = np.maximum(b - S @ x0, 0.0) + GIVE  # what each row asks for beyond x_0
    r = b.size
    M = np.block([[H, np.zeros((len(c), r))], [S, np.diag(gap / w)]])
    u = least_change(M, np.concatenate([c, b]), np.concatenate([z, np.zeros(r)]))
    return x0 if u is None else u[:k]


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
