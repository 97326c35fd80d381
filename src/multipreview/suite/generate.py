"""Random scenario + scene pairs: a target whose surface carries the hand path, and obstacles.

Scene ``i`` of a suite is drawn by ``numpy.random.default_rng([seed, i])``: the same
seed gives the same files. Candidates are drawn until one passes the checks (at
most ``max_attempts``); every rejection is counted by reason.

Random ranges (uniform unless said; lengths [m], angles [deg]). 3-D arms (PA10, Panda,
URDF), the tool normal to the target's top face (pointing down):

- path start: horizontal distance from the base ``radius`` (per robot, below), azimuth
  -180..180, height ``height`` (per robot);
- 1 to 3 segments, each a line (p = 0.5) or an arc, in the horizontal plane: a line
  heads -180..180 for 0.08..0.20 m; an arc has radius 0.06..0.20 m, its centre in a
  direction -180..180 from the current point, and turns 40..120 deg either way;
- speed 0.03..0.06 m/s (duration = length / speed, rounded up to 0.5 s);
- target: a box from the floor (z = 0) to the path's height, over the path's
  footprint plus a margin of 0.05..0.12 m on each side;
- 1 to 4 obstacles, each a box (sides 0.04..0.20 m), sphere (radius 0.04..0.10 m),
  capsule or cylinder (radius 0.02..0.05 m, length 0.10..0.35 m), uniformly random
  orientation, centred 0.15..0.30 m in a random direction from a random point of a
  random moving intermediate link (links 2..n-1) of the arm at a random time, the arm
  following the path by minimum-norm inverse kinematics from q(0).

Per robot: PA10 (base at the origin, 0.2 m tool) radius 0.35..0.75 m, height
0.05..0.55 m, task ``x y z wy wz``, redundant S1, S2 (the paper's). Panda
(example-robot-data's ``panda_collision``: spheres and cylinders, hand frame
``panda_hand_tcp``) radius 0.30..0.65 m, height 0.05..0.45 m, task ``x y z wy wz``,
redundant ``panda_joint1`` (base yaw, as the PA10's S1) and ``panda_joint3``
(upper-arm roll, the elbow's swivel): of the 21 pairs, every pair passes
``check_chart`` for this task with the tool down, this one with a condition number of
42 at a typical target (``x y z wx wy`` fails unless joint 7 is redundant).

Planar arms (``planar4``; task ``x y``, J1, J2 redundant; shapes 0.2 m thick about
z = 0): path start at 0.60..1.10 m from the base, azimuth -180..180; one segment,
either a line (heading -180..180, 0.25..0.60 m) on the face of a box 0.10..0.30 m deep
behind it (away from the base), or an arc (radius 0.10..0.30 m, 40..120 deg either
way) on the surface of a cylinder (axis z) of that radius whose centre lies
away from the base; obstacles as above, in the plane (boxes turned about z only,
cylinders along z, capsules lying in the plane, sphere centres at z = 0).

A candidate is rejected (reasons, in the order checked):

- ``out_of_reach``: the full inverse kinematics fails at a path point (every 0.25 s)
  or q(0) is not found from 30 random starts;
- ``chart``: the redundant joints do not parametrise the self-motion there
  (the task Jacobian with respect to the other joints is rank-deficient or has a
  condition number above 1e3 at a path point, or the chart fails to solve a grid
  neighbour of q(0), 2 deg away);
- ``target_on_base``: the target comes within 0.15 m of the base axis;
- ``obstacle_on_path``: an obstacle comes within 0.05 m of the hand path;
- ``start_collision``: q(0) has S <= 0 (a link within reach of the scene);
- ``hand_in_obstacle``: at q(0) a shape of the hand link (the link of the last
  joint, which S does not measure: it works on the target) touches an obstacle
  (added in generator version 2; the peers' barriers refused such starts).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from multipreview.chart import (
    FastChart,
    IKStatus,
    RedundancyChart,
    solve_task,
    task_residual_jacobian,
)
from multipreview.errors import MultipreviewError, choices
from multipreview.evaluator import make_evaluator
from multipreview.kinematics import Configuration, TaskSpace
from multipreview.path import HandPath, parse_path
from multipreview.robot import Robot, load_robot
from multipreview.scene import Scene, parse_scene
from multipreview.suite import SuiteError

GENERATOR_VERSION = 2
REJECTION_REASONS = (
    "out_of_reach",
    "chart",
    "target_on_base",
    "obstacle_on_path",
    "start_collision",
    "hand_in_obstacle",
)


@dataclass(frozen=True)
class RobotProfile:
    """What the generator needs to know about a robot.

    Attributes:
        name: short name used in scene names (``pa10``).
        model: what :func:`load_robot` gets.
        args: its xacro arguments.
        hand: the hand frame (None: the model's default).
        axes: the task rows.
        redundant: the two redundant joints.
        planar: the arm moves in the x-y plane.
        radius: range of the path start's horizontal distance from the base [m].
        height: range of the path's height [m] (3-D arms).
        safety_distance: the scenes' d_s [m].
    """

    name: str
    model: str
    args: dict[str, Any] = field(default_factory=dict)
    hand: str | None = None
    axes: str = "x y z wy wz"
    redundant: tuple[str, str] = ("S1", "S2")
    planar: bool = False
    radius: tuple[float, float] = (0.35, 0.75)
    height: tuple[float, float] = (0.05, 0.55)
    safety_distance: float = 0.1

    def load(self) -> Robot:
        """The robot."""
        return load_robot(self.model, hand=self.hand, **self.args)


PROFILES: dict[str, RobotProfile] = {
    "pa10": RobotProfile("pa10", "pa10", {"tool_length": 0.2}),
    "planar4": RobotProfile(
        "planar4", "planar4", axes="x y", redundant=("J1", "J2"), planar=True,
        radius=(0.6, 1.1), height=(0.0, 0.0), safety_distance=0.08,
    ),
    "panda": RobotProfile(
        "panda", "panda_collision", hand="panda_hand_tcp",
        redundant=("panda_joint1", "panda_joint3"), radius=(0.30, 0.65), height=(0.05, 0.45),
    ),
}  # fmt: skip


def profile_for(
    robot: str,
    redundant: tuple[str, str] | None = None,
    axes: str | None = None,
    radius: tuple[float, float] | None = None,
    height: tuple[float, float] | None = None,
) -> RobotProfile:
    """The profile of a shipped robot, or one for a URDF/xacro file.

    Args:
        robot: ``pa10``, ``planar4``, ``panda`` or a ``.urdf``/``.xacro`` path.
        redundant: the two redundant joints (required for a file).
        axes: the task rows (default: the robot's; ``x y z wy wz`` for a file, which is
            planar when the rows have no ``z``).
        radius: range of the path start's distance from the base [m] (default: the
            robot's; the PA10's for a file).
        height: range of the path's height [m] (likewise).

    Raises:
        SuiteError: a file without ``redundant``, or an unknown name.
    """
    if robot in PROFILES:
        base = PROFILES[robot]
    elif robot.endswith((".urdf", ".xacro")):
        if redundant is None:
            raise SuiteError(f"{robot}: give the two redundant joints (--redundant J1,J2)")
        planar = axes is not None and "z" not in axes.split()
        base = RobotProfile(Path(robot).name.split(".")[0], str(Path(robot).resolve()),
                            planar=planar)  # fmt: skip
    else:
        raise SuiteError(
            f"unknown robot {robot!r}; robots are: {choices(PROFILES)} or a .urdf/.xacro path"
        )
    changes = {"redundant": redundant, "axes": axes, "radius": radius, "height": height}
    given: dict[str, Any] = {k: v for k, v in changes.items() if v is not None}
    return dataclasses.replace(base, **given) if given else base


class Candidate(NamedTuple):
    """A drawn scenario before it is written.

    Attributes:
        path_table: the scenario's ``[path]`` table.
        shapes: the scene's ``[[shapes]]`` tables.
        q0: the initial configuration [rad].
    """

    path_table: dict[str, Any]
    shapes: list[dict[str, Any]]
    q0: NDArray[np.float64]


class Rejected(Exception):
    """A candidate failed a check (``reason`` is one of :data:`REJECTION_REASONS`)."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def _r(x: float) -> float:
    """Round to 1e-6 (micrometres, micro-radians): what the files hold."""
    return round(float(x), 6)


def _rv(v: Any) -> list[float]:
    return [_r(x) for x in np.asarray(v, dtype=float).ravel()]


def _planar_dir(a: float) -> NDArray[np.float64]:
    return np.array([math.cos(a), math.sin(a), 0.0])


def _draw_path_3d(prof: RobotProfile, rng: np.random.Generator) -> dict[str, Any]:
    """Start, 1-3 line/arc segments in a horizontal plane, tool down."""
    z = rng.uniform(*prof.height)
    p = rng.uniform(*prof.radius) * _planar_dir(rng.uniform(-np.pi, np.pi))
    p = np.array(_rv([p[0], p[1], z]))
    start, segments, length = p.copy(), [], 0.0
    for _ in range(int(rng.integers(1, 4))):
        if rng.uniform() < 0.5:
            L = rng.uniform(0.08, 0.20)
            end = np.array(_rv(p + L * _planar_dir(rng.uniform(-np.pi, np.pi))))
            segments.append({"type": "line", "to": end.tolist()})
            length += float(np.linalg.norm(end - p))
            p = end
        else:
            rho = rng.uniform(0.06, 0.20)
            c = np.array(_rv(p + rho * _planar_dir(rng.uniform(-np.pi, np.pi))))
            ang = rng.uniform(40.0, 120.0) * rng.choice([-1.0, 1.0])
            segments.append({"type": "arc", "center": c.tolist(), "angle_deg": _r(ang)})
            r0 = p - c
            a = math.radians(ang)
            p = c + math.cos(a) * r0 + math.sin(a) * np.cross([0.0, 0.0, 1.0], r0)
            length += abs(a) * float(np.linalg.norm(r0))
    duration = math.ceil(2.0 * length / rng.uniform(0.03, 0.06)) / 2.0
    return {"start": start.tolist(), "duration": duration, "rpy": [_r(math.pi), 0.0, 0.0],
            "segments": segments}  # fmt: skip


def _draw_planar(rng: np.random.Generator) -> tuple[dict[str, Any], dict[str, Any]]:
    """One line on a box face or one arc on a cylinder; returns (path table, target shape)."""
    r, phi = rng.uniform(0.6, 1.1), rng.uniform(-np.pi, np.pi)
    p = np.array(_rv(r * _planar_dir(phi)))
    color = [0.55, 0.55, 0.6, 1.0]
    if rng.uniform() < 0.5:
        h, L, depth = rng.uniform(-np.pi, np.pi), rng.uniform(0.25, 0.6), rng.uniform(0.1, 0.3)
        d = _planar_dir(h)
        end = np.array(_rv(p + L * d))
        n = np.array([-d[1], d[0], 0.0])
        mid = 0.5 * (p + end)
        n = n if n @ mid > 0 else -n  # the box lies behind the face, away from the base
        centre = mid + 0.5 * depth * n
        target: dict[str, Any] = {"type": "box", "size": _rv([L + 0.1, depth, 0.2]),
                                  "xyz": _rv(centre), "rpy": [0.0, 0.0, _r(h)]}  # fmt: skip
        seg: dict[str, Any] = {"type": "line", "to": end.tolist()}
        length = float(np.linalg.norm(end - p))
    else:
        rho = rng.uniform(0.1, 0.3)
        c = np.array(_rv(p + rho * _planar_dir(phi + math.radians(rng.uniform(-60, 60)))))
        ang = rng.uniform(40.0, 120.0) * rng.choice([-1.0, 1.0])
        target = {"type": "cylinder", "radius": _r(float(np.linalg.norm(p - c))), "length": 0.2,
                  "xyz": _rv(c)}  # fmt: skip
        seg = {"type": "arc", "center": c.tolist(), "angle_deg": _r(ang)}
        length = math.radians(abs(ang)) * float(np.linalg.norm(p - c))
    duration = math.ceil(2.0 * length / rng.uniform(0.03, 0.06)) / 2.0
    table = {"start": p.tolist(), "duration": duration, "segments": [seg]}
    return table, {"name": "target", "role": "target", **target, "color": color}


def _target_box(path: HandPath, rng: np.random.Generator) -> dict[str, Any]:
    """A box from the floor to the path's height over its footprint plus a margin."""
    P = path.position(np.linspace(0.0, path.duration, 200))
    m = rng.uniform(0.05, 0.12)
    lo, hi = P[:, :2].min(axis=0) - m, P[:, :2].max(axis=0) + m
    z = float(P[0, 2])
    return {"name": "target", "role": "target", "type": "box",
            "size": _rv([hi[0] - lo[0], hi[1] - lo[1], z]),
            "xyz": _rv([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, z / 2]),
            "color": [0.55, 0.55, 0.6, 1.0]}  # fmt: skip


def _draw_obstacle(
    i: int, anchor: NDArray[np.float64], planar: bool, rng: np.random.Generator
) -> dict[str, Any]:
    """Obstacle ``i``: a random primitive 0.15..0.30 m from a point ``anchor`` of a link."""
    kind = str(rng.choice(["box", "sphere", "capsule", "cylinder"]))
    if planar:
        u = _planar_dir(rng.uniform(-np.pi, np.pi))
    else:
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
    centre = anchor + rng.uniform(0.15, 0.30) * u
    rpy = rng.uniform(-np.pi, np.pi, size=3)
    shape: dict[str, Any] = {"name": f"obstacle{i + 1}", "type": kind}
    if kind == "box":
        size = rng.uniform(0.04, 0.20, size=3)
        if planar:
            size[2], rpy[:2] = 0.2, 0.0
        shape["size"] = _rv(size)
    elif kind == "sphere":
        shape["radius"] = _r(rng.uniform(0.04, 0.10))
    else:
        shape["radius"] = _r(rng.uniform(0.02, 0.05))
        shape["length"] = _r(rng.uniform(0.10, 0.35))
        if planar and kind == "cylinder":
            shape["length"], rpy[:] = 0.2, 0.0
        elif planar:
            rpy[0], rpy[1] = math.pi / 2, 0.0  # the capsule lies in the plane
    if planar:
        centre[2] = 0.0
    shape.update(xyz=_rv(centre), rpy=_rv(rpy), color=[0.8, 0.3, 0.25, 1.0])
    return shape


def _reach(
    robot: Robot, task: TaskSpace, path: HandPath, rng: np.random.Generator
) -> NDArray[np.float64]:
    """q(0) from random starts, then the arm along the path (every 0.25 s): ``(T, nq)``.

    Raises:
        Rejected: ``out_of_reach``.
    """
    times = np.arange(0.0, path.duration + 1e-9, 0.25)
    target0 = path.target(0.0)
    starts = robot.random_configurations(30, rng)
    q = next((r.q for r in (solve_task(robot, task, target0, s) for s in starts) if r.success),
             None)  # fmt: skip
    if q is None:
        raise Rejected("out_of_reach")
    Q = [q]
    for t in times[1:]:
        res = solve_task(robot, task, path.target(float(t)), Q[-1])
        if not res.success or not robot.within_limits(res.q[None])[0]:
            raise Rejected("out_of_reach")
        Q.append(res.q)
    return np.array(Q)


def _check_chart(
    robot: Robot, task: TaskSpace, redundant: tuple[str, str], path: HandPath,
    Q: NDArray[np.float64],
) -> None:  # fmt: skip
    """The redundant joints parametrise the self-motion along the path.

    The m x m task Jacobian with respect to the other joints must be regular
    (condition number <= 1e3) at every path point, and at t = 0 the chart must
    solve the four grid neighbours of q(0), 2 deg away in each redundant joint, as
    the global reference's map does.

    Raises:
        Rejected: ``chart``.
    """
    free = [i for i in range(robot.nq) if robot.joint_names[i] not in redundant]
    times = np.arange(0.0, path.duration + 1e-9, 0.25)
    for t, q in zip(times, Q, strict=True):
        J = task_residual_jacobian(Configuration(robot, q), task, path.target(float(t)))
        s = np.linalg.svd(J[:, free], compute_uv=False)
        if not s[-1] > 0 or s[0] / s[-1] > 1e3:
            raise Rejected("chart")
    chart = FastChart(RedundancyChart(robot, task, redundant, home=Q[0]))
    red = chart.chart.redundant_index
    Z = Q[0][red] + np.radians(2.0) * np.array([[1, 0], [-1, 0], [0, 1], [0, -1]])
    status = chart.solve_raw(Z, path.target(0.0), np.repeat(Q[:1], 4, axis=0))[1]
    if np.any(status != IKStatus.CONVERGED):
        raise Rejected("chart")


def _clear_of_path(scene: Scene, path: HandPath, clearance: float = 0.05) -> bool:
    """Every obstacle is more than ``clearance`` [m] from the hand path."""
    P = path.position(np.linspace(0.0, path.duration, 100))
    ball = coal.Sphere(clearance)
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    for shape in scene.shapes:
        if shape.role == "target":
            continue
        geom, tf = shape.coal_geometry(), coal.Transform3s(shape.rotation, shape.translation)
        for p in P:
            res.clear()
            if coal.distance(geom, tf, ball, coal.Transform3s(np.eye(3), p), req, res) <= 0:
                return False
    return True


def _hand_touches_obstacle(robot: Robot, scene: Scene, q: NDArray[np.float64]) -> bool:
    """A collision shape on the last joint (the hand link) touches an obstacle at ``q``."""
    model, geoms = robot.model, robot.collision_model
    data, gdata = model.createData(), pin.GeometryData(geoms)
    pin.updateGeometryPlacements(model, data, geoms, gdata, q)
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    hand = [
        (obj.geometry, coal.Transform3s(gdata.oMg[k]))
        for k, obj in enumerate(geoms.geometryObjects)
        if obj.parentJoint == robot.nq
    ]
    for shape in scene.shapes:
        if shape.role == "target":
            continue
        tf = coal.Transform3s(shape.rotation, shape.translation)
        for geom, T in hand:
            res.clear()
            if coal.distance(shape.coal_geometry(), tf, geom, T, req, res) <= 0:
                return True
    return False


def _anchor(robot: Robot, Q: NDArray[np.float64], rng: np.random.Generator) -> NDArray[np.float64]:
    """A random point of a random moving intermediate link at a random path time [m]."""
    tips = Configuration(robot, Q[int(rng.integers(len(Q)))]).tip_positions()
    j = int(rng.integers(1, robot.nq - 1))
    return np.asarray(tips[j - 1] + rng.uniform() * (tips[j] - tips[j - 1]))


def _near_base(scene: Scene, radius: float = 0.15) -> bool:
    """The target comes within ``radius`` [m] of the base axis (the z axis)."""
    column = coal.Cylinder(radius, 4.0)
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    shape = next(s for s in scene.shapes if s.role == "target")
    tf = coal.Transform3s(shape.rotation, shape.translation)
    d = coal.distance(shape.coal_geometry(), tf, column, coal.Transform3s(), req, res)
    return bool(d <= 0)


def draw_candidate(
    prof: RobotProfile, robot: Robot, task: TaskSpace, rng: np.random.Generator
) -> Candidate:
    """Draw one scenario and check it.

    Raises:
        Rejected: it fails a check (the reason is one of :data:`REJECTION_REASONS`).
    """
    target: dict[str, Any] | None = None
    if prof.planar:
        table, target = _draw_planar(rng)
    else:
        table = _draw_path_3d(prof, rng)
    path = parse_path(table, "generated [path]")
    Q = _reach(robot, task, path, rng)
    _check_chart(robot, task, prof.redundant, path, Q)
    if target is None:
        target = _target_box(path, rng)
    shapes = [target] + [
        _draw_obstacle(i, _anchor(robot, Q, rng), prof.planar, rng)
        for i in range(int(rng.integers(1, 5)))
    ]
    doc = {"safety_distance": prof.safety_distance, "shapes": shapes}
    scene = parse_scene(doc, Path("<generated>"))
    if _near_base(scene):
        raise Rejected("target_on_base")
    if not _clear_of_path(scene, path):
        raise Rejected("obstacle_on_path")
    S = make_evaluator(robot, task, scene, "fast").evaluate(Q[0]).S[0]
    if not S > 0:
        raise Rejected("start_collision")
    if _hand_touches_obstacle(robot, scene, Q[0]):
        raise Rejected("hand_in_obstacle")
    return Candidate(table, shapes, Q[0])


def _toml_value(v: Any) -> str:
    """A value in TOML (inline tables and arrays; strings as JSON, which TOML reads)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float | np.floating | np.integer):
        return repr(float(v)) if isinstance(v, float | np.floating) else str(int(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise SuiteError(f"cannot write {type(v).__name__} {v!r} to TOML")


def _toml_tables(tables: dict[str, dict[str, Any]]) -> str:
    out = []
    for name, table in tables.items():
        out.append(f"\n[{name}]")
        out.extend(f"{k} = {_toml_value(v)}" for k, v in table.items())
    return "\n".join(out) + "\n"


def _header(params: dict[str, Any]) -> str:
    return (
        f"# Generated by multipreview.suite.generate (version {GENERATOR_VERSION}); "
        "regenerate rather than edit.\n"
        f"# generator = {json.dumps(params, sort_keys=True)}\n"
    )


def scenario_text(prof: RobotProfile, name: str, cand: Candidate, params: dict[str, Any]) -> str:
    """The scenario TOML of a candidate (its scene in ``scenes/NAME.toml``)."""
    robot: dict[str, Any] = {"model": prof.model}
    if prof.args:
        robot["args"] = prof.args
    if prof.hand:
        robot["hand"] = prof.hand
    head = (
        f"name = {json.dumps(name)}\n"
        f'description = "generated: robot {prof.name}, seed {params["seed"]}, '
        f'scene {params["index"]}"\n'
    )
    tables = {
        "robot": robot,
        "task": {"axes": prof.axes, "redundant": list(prof.redundant),
                 "initial_guess_deg": _rv(np.degrees(cand.q0))},
        "path": cand.path_table,
        "scene": {"file": f"scenes/{name}.toml"},
    }  # fmt: skip
    return _header(params) + head + _toml_tables(tables)


def scene_text(prof: RobotProfile, name: str, cand: Candidate, params: dict[str, Any]) -> str:
    """The scene TOML of a candidate."""
    lines = [
        _header(params) + f"name = {json.dumps(name)}",
        f'description = "generated: target and {len(cand.shapes) - 1} obstacle(s)"',
        f"safety_distance = {prof.safety_distance!r}",
    ]
    for shape in cand.shapes:
        lines.append("\n[[shapes]]")
        lines.extend(f"{k} = {_toml_value(v)}" for k, v in shape.items())
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class GenerationReport:
    """What :func:`generate_suite` did.

    Attributes:
        robot: the profile's name.
        seed: the suite seed.
        files: the scenario files written, in scene order.
        attempts: candidates drawn per scene.
        rejected: rejected candidates per reason (every reason listed, 0 included).
    """

    robot: str
    seed: int
    files: tuple[Path, ...]
    attempts: tuple[int, ...]
    rejected: dict[str, int]

    def to_json(self) -> dict[str, Any]:
        """The ``generation.json`` document (no times: the same seed gives the same file)."""
        return {
            "generator_version": GENERATOR_VERSION,
            "robot": self.robot,
            "seed": self.seed,
            "scenes": [p.name for p in self.files],
            "attempts": list(self.attempts),
            "candidates": sum(self.attempts),
            "rejected": self.rejected,
        }


def _draw_scene(
    prof: RobotProfile,
    robot: Robot,
    task: TaskSpace,
    seed: int,
    index: int,
    max_attempts: int,
    rejected: Counter[str],
) -> tuple[Candidate, int]:
    """Scene ``index``: candidates from ``default_rng([seed, index])`` until one passes."""
    rng = np.random.default_rng([seed, index])
    for attempt in range(1, max_attempts + 1):
        try:
            return draw_candidate(prof, robot, task, rng), attempt
        except Rejected as exc:
            rejected[exc.reason] += 1
    raise SuiteError(
        f"{prof.name} scene {index}: no candidate passed in {max_attempts} attempts "
        f"(rejections so far: {dict(rejected)})"
    )


def generate_suite(
    prof: RobotProfile, n: int, seed: int, out: Path, max_attempts: int = 200
) -> GenerationReport:
    """Write ``n`` scenario + scene pairs into ``out`` (scenes in ``out/scenes``).

    Scene i is drawn from ``numpy.random.default_rng([seed, i])`` until a candidate
    passes the checks; ``out/generation.json`` records the counts.

    Raises:
        SuiteError: ``n < 1``, a negative seed, or no candidate passes in ``max_attempts``.
    """
    if n < 1 or seed < 0:
        raise SuiteError(f"need --n >= 1 and --seed >= 0, got {n}, {seed}")
    robot = prof.load()
    task = TaskSpace(prof.axes)
    (out / "scenes").mkdir(parents=True, exist_ok=True)
    rejected: Counter[str] = Counter({r: 0 for r in REJECTION_REASONS})
    files, attempts = [], []
    for i in range(n):
        cand, attempt = _draw_scene(prof, robot, task, seed, i, max_attempts, rejected)
        name = f"{prof.name}-s{seed}-{i:03d}"
        params = {"robot": prof.name, "seed": seed, "index": i, "attempt": attempt,
                  "generator_version": GENERATOR_VERSION}  # fmt: skip
        (out / "scenes" / f"{name}.toml").write_text(scene_text(prof, name, cand, params))
        path = out / f"{name}.toml"
        path.write_text(scenario_text(prof, name, cand, params))
        files.append(path)
        attempts.append(attempt)
    report = GenerationReport(prof.name, seed, tuple(files), tuple(attempts), dict(rejected))
    (out / "generation.json").write_text(json.dumps(report.to_json(), indent=2) + "\n")
    return report


def check_written(files: tuple[Path, ...]) -> None:
    """Load every written scenario (robot, scene, q(0), chart) as a sweep would.

    Raises:
        SuiteError: a file does not load (a generator bug: the message names it).
    """
    from multipreview.scenario import load_scenario

    for f in files:
        try:
            load_scenario(f)
        except MultipreviewError as exc:
            raise SuiteError(f"generated {f} does not load: {exc}") from exc
