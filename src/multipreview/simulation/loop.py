"""Closed-loop kinematic simulation of a controller on a scenario (paper Sec. 6).

At a fixed control period the controller gives joint velocities (Eq. 27); the
joint speed limits are enforced by first scaling the null-space part (the hand
keeps tracking), and only if the hand part alone exceeds them by scaling all
(the hand slows, recorded); q is integrated (Euler) and kept inside the joint
limits. A controller that finds no safe sequence stops the hand safely: the run
ends there, with the time and the reason. So does the safety monitor, which
checks every next configuration before it is taken: a step that would bring a
link into the object (S < 0) is not taken, the hand stops, and the link is named.

Before the first step the start configuration q(0) must be inside the joint
limits and out of collision (S >= 0), else :class:`StartError`. When the hand's
position error first exceeds ``tracking_tolerance`` the run records one
``tracking_lost`` event and goes on (such a run is not ``completed``).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from multipreview.chart import task_residual
from multipreview.errors import MultipreviewError
from multipreview.kinematics import Configuration
from multipreview.preview.base import Controller, ControlState, null_speed_scale
from multipreview.simulation.config import SimulationConfig
from multipreview.simulation.record import Embedded, Run

if TYPE_CHECKING:
    from multipreview.scenario import Scenario


class StartError(MultipreviewError):
    """The start configuration q(0) is outside the joint limits or in collision."""


def check_start(scenario: Scenario, robot: Any, e: Any) -> None:
    """Check q(0) (its evaluation ``e``): inside the joint limits and S >= 0.

    Raises:
        StartError: naming the scenario, the joints out of limits or the link in collision.
    """
    q = e.Q[0]
    where = f"scenario {scenario.name!r} ({scenario.source or 'built in Python'})"
    qd = np.round(np.degrees(q), 2).tolist()
    if not e.feasible[0]:
        out = [robot.joint_names[j] for j in np.flatnonzero((q < robot.lower) | (q > robot.upper))]
        raise StartError(
            f"{where}: the start configuration q(0) = {qd} deg is outside the joint limits "
            f"of {out}; change [task].initial_guess_deg"
        )
    if not e.S[0] >= 0:
        link = int(np.argmin(e.distances[0]))
        raise StartError(
            f"{where}: the start configuration q(0) = {qd} deg is in collision: link {link + 1} "
            f"({robot.tips[link]}) is at {e.distances[0][link]:+.4f} m from the scene "
            f"(S = {e.S[0]:.4g}); change [task].initial_guess_deg or the scene"
        )


def _limit_speed(
    dq_task: NDArray[np.float64], dq_null: NDArray[np.float64], vmax: NDArray[np.float64]
) -> tuple[NDArray[np.float64], bool]:
    """Respect the speed limits: scale the null-space part (or all, if the hand part exceeds)."""
    if np.any(np.abs(dq_task) > vmax):
        scale = float(np.min(vmax / np.maximum(np.abs(dq_task + dq_null), 1e-300)))
        return (dq_task + dq_null) * min(1.0, scale), True
    return dq_task + null_speed_scale(dq_task, dq_null, vmax) * dq_null, False


class _Recorder:
    """Per-step lists of everything a :class:`Run` holds."""

    KEYS = (
        "t", "q", "q_ref", "hand_error", "hand_rotation_error", "distances", "potential",
        "volumes", "amsi", "S", "imaginary", "sequence", "step_time",
    )  # fmt: skip

    def __init__(self) -> None:
        self.rec: dict[str, list[Any]] = {k: [] for k in self.KEYS}
        self.events: list[dict[str, Any]] = []
        self.lost = False

    def track(self, t: float, error: float, tolerance: float) -> None:
        """Record one ``tracking_lost`` event, at the first hand error above ``tolerance``."""
        if error > tolerance and not self.lost:
            self.events.append({"kind": "tracking_lost", "t": t, "error_m": error})
            self.lost = True

    def add(self, **values: Any) -> None:
        for key, value in values.items():
            self.rec[key].append(value)

    def run(
        self,
        scenario: str,
        controller: str,
        nq: int,
        duration: float,
        tol: float,
        embedded: Embedded | None = None,
    ) -> Run:
        """The record as a :class:`Run` (imaginary arms padded with NaN to the most previews)."""
        rec = self.rec
        p = max((len(x) for x in rec["sequence"]), default=0)
        imag = np.full((len(rec["t"]), p, nq), np.nan)
        seq = np.full((len(rec["t"]), p), -1, dtype=np.int64)
        for i, (im, sq) in enumerate(zip(rec["imaginary"], rec["sequence"], strict=True)):
            if np.size(im):
                imag[i, : len(im)] = im
            seq[i, : len(sq)] = sq
        arrays = {k: np.array(rec[k]) for k in self.KEYS if k not in ("imaginary", "sequence")}
        return Run(
            scenario=scenario, controller=controller, imaginary=imag, sequence=seq,
            events=self.events, duration=duration, tracking_tolerance=tol,
            embedded=embedded or Embedded(), **arrays,
        )  # fmt: skip


def _progress(enabled: bool, total: int, desc: str) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="step", leave=False, disable=None)


def _monitor(robot: Any, e: Any, e_next: Any) -> str:
    """The safety monitor: why the next step must not be taken, or ""."""
    if e_next.S[0] < 0 <= e.S[0]:
        link = int(np.argmin(e_next.distances[0]))
        return (
            f"safety monitor: the next step would bring link {link + 1} "
            f"({robot.tips[link]}) into the scene"
        )
    return ""


def simulate(
    scenario: Scenario,
    controller: Controller,
    config: SimulationConfig | None = None,
    progress: bool = False,
) -> Run:
    """Run ``controller`` on ``scenario`` from its initial configuration.

    The safety monitor and the record use the controller's evaluator (one per run).
    The run embeds the robot's URDF and the scenario's and scene's texts.

    Args:
        scenario: robot, path, scene, initial configuration.
        controller: the controller (reset here).
        config: period and duration (default: the scenario's ``[simulation]``).
        progress: show a progress bar (tqdm, only on a terminal).

    Raises:
        StartError: q(0) outside the joint limits or in collision (S < 0).
    """
    cfg = config or scenario.simulation
    robot, path, ev = controller.robot, controller.path, controller.field.evaluator
    duration = cfg.duration if cfg.duration is not None else path.duration
    steps = round(duration / cfg.period)
    q = scenario.initial_configuration.copy()
    e = ev.evaluate(q)  # then each step's is the safety monitor's look at the next q
    check_start(scenario, robot, e)
    controller.reset(q, 0.0)
    rec = _Recorder()
    bar = _progress(progress, steps + 1, f"{scenario.name}: {controller.name}")
    was_colliding = was_falling_back = False
    pos_rows = controller.task.rows < 3
    for k in range(steps + 1):
        t = k * cfg.period
        conf = Configuration(robot, q)
        res = task_residual(conf, controller.task, path.target(t))
        t0 = time.perf_counter()
        out = controller.step_state(ControlState(t, conf))
        elapsed = time.perf_counter() - t0
        colliding = bool(e.S[0] < 0)
        if colliding and not was_colliding:
            rec.events.append({"kind": "collision", "t": t, "distances": e.distances[0].tolist()})
        was_colliding = colliding
        rot_err = float(np.linalg.norm(res[~pos_rows])) if (~pos_rows).any() else 0.0
        hand_err = float(np.linalg.norm(res[pos_rows]))
        rec.track(t, hand_err, cfg.tracking_tolerance)
        rec.add(
            t=t, q=q.copy(), q_ref=out.q_ref, hand_error=hand_err,
            hand_rotation_error=rot_err, distances=e.distances[0], potential=float(e.potential[0]),
            volumes=e.volumes[0], amsi=float(e.amsi[0]), S=float(e.S[0]),
            imaginary=out.imaginary, sequence=out.sequence, step_time=elapsed,
        )  # fmt: skip
        if bar is not None:
            bar.update(1)
        if out.fallback and not was_falling_back:
            rec.events.append({"kind": "fallback", "t": t, "reason": out.fallback})
        was_falling_back = bool(out.fallback)
        if out.stop:
            rec.events.append({"kind": "safe_stop", "t": t, "reason": out.stop})
            break
        if k == steps:
            break
        q_next = _advance(robot, q, out, cfg.period, rec.events, t)
        e_next = ev.evaluate(q_next)
        reason = _monitor(robot, e, e_next)
        if reason:
            rec.events.append({"kind": "safe_stop", "t": t, "reason": reason})
            break
        q, e = q_next, e_next
    if bar is not None:
        bar.close()
    embedded = Embedded.of(scenario)
    return rec.run(
        scenario.name, controller.name, robot.nq, steps * cfg.period, cfg.tracking_tolerance,
        embedded,
    )  # fmt: skip


def _advance(
    robot: Any,
    q: NDArray[np.float64],
    out: Any,
    period: float,
    events: list[dict[str, Any]],
    t: float,
) -> NDArray[np.float64]:
    """One Euler step within the speed and joint limits (events recorded)."""
    dq, slowed = _limit_speed(out.dq_task, out.dq_null, robot.velocity_limit)
    if slowed:
        events.append({"kind": "hand_slowed", "t": t})
    q_next = q + dq * period
    clipped = np.clip(q_next, robot.lower, robot.upper)
    if np.any(clipped != q_next):
        hit = np.flatnonzero(clipped != q_next).tolist()
        events.append({"kind": "joint_limit", "t": t, "joints": hit})
    return np.asarray(clipped)
