"""Closed-loop kinematic simulation of a controller on a scenario (paper Sec. 6).

At a fixed control period the controller gives joint velocities (Eq. 27); the
joint speed limits are enforced by first scaling the null-space part (the hand
keeps tracking), and only if the hand part alone exceeds them by scaling all
(the hand slows, recorded); q is integrated (Euler) and kept inside the joint
limits. A controller that finds no safe sequence stops the hand safely: the run
ends there, with the time and the reason. So does the safety monitor, which
checks every next configuration before it is taken: a step that would bring a
link into the object (S < 0) is not taken, the hand stops, and the link is named.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from multipreview.chart import task_residual
from multipreview.errors import MultipreviewError
from multipreview.evaluator import make_evaluator
from multipreview.kinematics import Configuration
from multipreview.preview.base import Controller, ControlState
from multipreview.scenario import Scenario


@dataclass(frozen=True)
class SimulationConfig:
    """Simulation settings.

    Attributes:
        period: control period [s] (default 10 ms).
        duration: simulated time [s]; default the path's duration.
    """

    period: float = 0.01
    duration: float | None = None

    def __post_init__(self) -> None:
        if not self.period > 0 or (self.duration is not None and not self.duration > 0):
            raise MultipreviewError(
                f"need period > 0 and duration > 0, got {self.period}, {self.duration}"
            )


@dataclass(frozen=True)
class Run:
    """What a run recorded, per control step (T steps, L = n - 1 links, p previews).

    Attributes:
        scenario: scenario name.
        controller: controller name.
        t: ``(T,)`` [s].
        q: ``(T, nq)`` [rad].
        q_ref: ``(T, nq)`` the null-space reference [rad].
        hand_error: ``(T,)`` hand position error [m].
        hand_rotation_error: ``(T,)`` rotation error in the task rows [rad].
        distances: ``(T, L)`` link-to-scene signed distances [m].
        potential: ``(T,)`` Phi.
        volumes: ``(T, L)`` avoidance ellipsoid volumes.
        amsi: ``(T,)``.
        S: ``(T,)``.
        imaginary: ``(T, p, nq)`` imaginary manipulators' configurations (NaN: none).
        sequence: ``(T, p)`` chosen peak indices (-1: none).
        step_time: ``(T,)`` the controller's compute time per step [s].
        events: collisions, speed and joint-limit events, and the safe stop, in order.
        duration: the simulated time asked for [s] (the run may end earlier).
        tracking_tolerance: hand position error above which the hand has lost the path [m].
    """

    scenario: str
    controller: str
    t: NDArray[np.float64]
    q: NDArray[np.float64]
    q_ref: NDArray[np.float64]
    hand_error: NDArray[np.float64]
    hand_rotation_error: NDArray[np.float64]
    distances: NDArray[np.float64]
    potential: NDArray[np.float64]
    volumes: NDArray[np.float64]
    amsi: NDArray[np.float64]
    S: NDArray[np.float64]
    imaginary: NDArray[np.float64]
    sequence: NDArray[np.int64]
    step_time: NDArray[np.float64]
    events: list[dict[str, Any]] = field(default_factory=list)
    duration: float = float("nan")
    tracking_tolerance: float = 1e-3

    @property
    def period(self) -> float:
        """The control period [s] (from the recorded times)."""
        return float(self.t[1] - self.t[0]) if self.t.size > 1 else float("nan")

    def mean_S_full(self) -> float:
        """Mean of S over the whole asked duration, S counted 0 after an early end.

        Runs that end at different times compare fairly by this, not by ``mean_S``.
        """
        if not np.isfinite(self.duration) or self.t.size < 2:
            return float(self.S.mean())
        total = round(self.duration / self.period) + 1
        return float(self.S.sum() / max(total, self.S.size))

    def completed(self) -> bool:
        """No collision, no safe stop, the hand within tolerance, and the whole duration."""
        whole = not np.isfinite(self.duration) or self.t[-1] >= self.duration - 0.5 * self.period
        return bool(
            whole
            and not np.any(self.S < 0)
            and not any(e["kind"] == "safe_stop" for e in self.events)
            and float(self.hand_error.max()) <= self.tracking_tolerance
        )

    def summary(self) -> dict[str, Any]:
        """The numbers of ``summary.json`` for this controller."""
        collided = self.S < 0
        episodes = int(
            np.sum(collided[1:] & ~collided[:-1]) + (collided[0] if collided.size else 0)
        )
        stops = [e for e in self.events if e["kind"] == "safe_stop"]
        return {
            "collisions": episodes,
            "collision_steps": int(collided.sum()),
            "safe_stops": len(stops),
            "safe_stop": stops[0] if stops else None,
            "completed": self.completed(),
            "end_time_s": float(self.t[-1]),
            "mean_S_full": self.mean_S_full(),
            "min_potential": float(self.potential.min()),
            "min_S": float(self.S.min()),
            "mean_S": float(self.S.mean()),
            "sum_S_per_s": float(self.S.mean() * (self.t[-1] - self.t[0]))
            if self.t.size > 1
            else 0.0,
            "max_hand_error_m": float(self.hand_error.max()),
            "max_hand_rotation_error_rad": float(self.hand_rotation_error.max()),
            "step_time_median_s": float(np.median(self.step_time)),
            "step_time_p95_s": float(np.percentile(self.step_time, 95)),
            "simulated_s": float(self.t[-1]),
            "steps": int(self.t.size),
            "speed_limited_steps": sum(1 for e in self.events if e["kind"] == "hand_slowed"),
        }

    def save(self, path: str | Path) -> Path:
        """Write the arrays as ``.npz`` and the summary and events beside it as ``.json``."""
        path = Path(path).with_suffix(".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, Any] = {
            k: v for k, v in asdict(self).items() if isinstance(v, np.ndarray)
        }
        arrays.update(scenario=np.array(self.scenario), controller=np.array(self.controller))
        arrays.update(
            duration=np.array(self.duration), tracking_tolerance=np.array(self.tracking_tolerance)
        )
        np.savez_compressed(path, **arrays)
        doc = {
            "scenario": self.scenario,
            "controller": self.controller,
            **self.summary(),
            "events": self.events,
        }
        path.with_suffix(".json").write_text(json.dumps(doc, indent=2))
        return path

    @classmethod
    def load(cls, path: str | Path) -> Run:
        """Read a run written by :meth:`save`.

        Raises:
            MultipreviewError: missing or foreign file.
        """
        path = Path(path)
        if not path.is_file():
            raise MultipreviewError(f"run file not found: {path}")
        try:
            data = np.load(path, allow_pickle=False)
            scalars = ("scenario", "controller", "duration", "tracking_tolerance")
            fields = {k: data[k] for k in data.files if k not in scalars}
            extra: dict[str, Any] = {k: float(data[k]) for k in scalars[2:] if k in data.files}
            meta = path.with_suffix(".json")
            events = json.loads(meta.read_text())["events"] if meta.is_file() else []
            return cls(
                str(data["scenario"]), str(data["controller"]), events=events, **fields, **extra
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise MultipreviewError(f"{path}: not a multipreview run: {exc}") from exc


def _limit_speed(
    dq_task: NDArray[np.float64], dq_null: NDArray[np.float64], vmax: NDArray[np.float64]
) -> tuple[NDArray[np.float64], bool]:
    """Respect the speed limits: scale the null-space part (or all, if the hand part exceeds)."""
    if np.any(np.abs(dq_task) > vmax):
        scale = float(np.min(vmax / np.maximum(np.abs(dq_task + dq_null), 1e-300)))
        return (dq_task + dq_null) * min(1.0, scale), True
    s = 1.0
    for j in np.flatnonzero(np.abs(dq_task + dq_null) > vmax):
        bound = np.sign(dq_null[j]) * vmax[j]
        s = min(s, (bound - dq_task[j]) / dq_null[j])
    return dq_task + max(0.0, s) * dq_null, False


def simulate(
    scenario: Scenario,
    controller: Controller,
    config: SimulationConfig | None = None,
    progress: bool = False,
) -> Run:
    """Run ``controller`` on ``scenario`` from its initial configuration.

    Args:
        scenario: robot, path, scene.
        controller: the controller (reset here).
        config: period and duration.
        progress: show a progress bar (tqdm).
    """
    cfg = config or SimulationConfig()
    robot = scenario.robot
    duration = cfg.duration if cfg.duration is not None else scenario.duration
    steps = round(duration / cfg.period)
    ev = make_evaluator(robot, scenario.task, scenario.scene, "fast")
    vmax = robot.velocity_limit
    q = scenario.initial_configuration.copy()
    controller.reset(ControlState(0.0, Configuration(robot, q)))
    rec: dict[str, list[Any]] = {k: [] for k in (
        "t", "q", "q_ref", "hand_error", "hand_rotation_error", "distances", "potential",
        "volumes", "amsi", "S", "imaginary", "sequence", "step_time")}  # fmt: skip
    events: list[dict[str, Any]] = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(
            total=steps + 1,
            desc=f"{scenario.name}: {controller.name}",
            unit="step",
            leave=False,
            disable=None,
        )
    was_colliding = False
    e = ev.evaluate(q)  # then each step's is the safety monitor's look at the next q
    for k in range(steps + 1):
        t = k * cfg.period
        conf = Configuration(robot, q)
        res = task_residual(conf, scenario.task, scenario.path.target(t))
        pos_rows = scenario.task.rows < 3
        t0 = time.perf_counter()
        out = controller.step(ControlState(t, conf))
        elapsed = time.perf_counter() - t0
        colliding = bool(e.S[0] < 0)
        if colliding and not was_colliding:
            events.append({"kind": "collision", "t": t, "distances": e.distances[0].tolist()})
        was_colliding = colliding
        rot_err = float(np.linalg.norm(res[~pos_rows])) if (~pos_rows).any() else 0.0
        for key, value in (
            ("t", t), ("q", q.copy()), ("q_ref", out.q_ref),
            ("hand_error", float(np.linalg.norm(res[pos_rows]))), ("hand_rotation_error", rot_err),
            ("distances", e.distances[0]), ("potential", float(e.potential[0])),
            ("volumes", e.volumes[0]), ("amsi", float(e.amsi[0])), ("S", float(e.S[0])),
            ("imaginary", out.imaginary),
            ("sequence", out.sequence), ("step_time", elapsed),
        ):  # fmt: skip
            rec[key].append(value)
        if bar is not None:
            bar.update(1)
        if out.stop:
            events.append({"kind": "safe_stop", "t": t, "reason": out.stop})
            break
        if k == steps:
            break
        dq, slowed = _limit_speed(out.dq_task, out.dq_null, vmax)
        if slowed:
            events.append({"kind": "hand_slowed", "t": t})
        q_next = q + dq * cfg.period
        clipped = np.clip(q_next, robot.lower, robot.upper)
        if np.any(clipped != q_next):
            hit = np.flatnonzero(clipped != q_next).tolist()
            events.append({"kind": "joint_limit", "t": t, "joints": hit})
        e_next = ev.evaluate(clipped)
        if e_next.S[0] < 0 <= e.S[0]:  # the safety monitor
            link = int(np.argmin(e_next.distances[0]))
            reason = (
                f"safety monitor: the next step would bring link {link + 1} "
                f"({robot.tips[link]}) into the scene"
            )
            events.append({"kind": "safe_stop", "t": t, "reason": reason})
            break
        q, e = clipped, e_next
    if bar is not None:
        bar.close()
    p = max((len(x) for x in rec["sequence"]), default=0)
    nq = robot.nq
    imag = np.full((len(rec["t"]), p, nq), np.nan)
    seq = np.full((len(rec["t"]), p), -1, dtype=np.int64)
    for i, (im, sq) in enumerate(zip(rec["imaginary"], rec["sequence"], strict=True)):
        if np.size(im):
            imag[i, : len(im)] = im
        seq[i, : len(sq)] = sq
    return Run(
        scenario=scenario.name,
        controller=controller.name,
        t=np.array(rec["t"]),
        q=np.array(rec["q"]),
        q_ref=np.array(rec["q_ref"]),
        hand_error=np.array(rec["hand_error"]),
        hand_rotation_error=np.array(rec["hand_rotation_error"]),
        distances=np.array(rec["distances"]),
        potential=np.array(rec["potential"]),
        volumes=np.array(rec["volumes"]),
        amsi=np.array(rec["amsi"]),
        S=np.array(rec["S"]),
        imaginary=imag,
        sequence=seq,
        step_time=np.array(rec["step_time"]),
        events=events,
        duration=steps * cfg.period,
    )


SUMMARY_COLUMNS = (
    ("completed", "completed", "{}"),
    ("end_time_s", "end [s]", "{:.2f}"),
    ("collisions", "collisions", "{:d}"),
    ("safe_stops", "safe stops", "{:d}"),
    ("min_potential", "min Phi", "{:.1f}"),
    ("min_S", "min S", "{:.4f}"),
    ("mean_S", "mean S", "{:.4f}"),
    ("mean_S_full", "mean S (full)", "{:.4f}"),
    ("max_hand_error_m", "max hand error [mm]", "{:.4f}"),
    ("step_time_median_s", "step median [ms]", "{:.3f}"),
    ("step_time_p95_s", "step p95 [ms]", "{:.3f}"),
)


def summary_table(controllers: dict[str, dict[str, Any]]) -> str:
    """The markdown table of ``summary.json``'s controllers."""
    head = "| controller | " + " | ".join(c[1] for c in SUMMARY_COLUMNS) + " |"
    rows = [head, "|" + "---|" * (len(SUMMARY_COLUMNS) + 1)]
    for name, s in controllers.items():
        cells = []
        for key, _, fmt in SUMMARY_COLUMNS:
            v = s[key]
            if key == "max_hand_error_m" or key.startswith("step_time"):
                v *= 1e3
            cells.append(fmt.format(v))
        rows.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(rows)
