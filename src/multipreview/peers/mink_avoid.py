"""``MinkAvoid``: mink's differential IK with collision avoidance, behind our interface.

A MuJoCo model is compiled from the robot's own URDF (static links kept as bodies,
``fusestatic="false"``; visuals dropped; link cylinders turned into capsules, as our
evaluator reads them) with the scene's primitives added on fixed mocap bodies:
mink's pair filter drops pairs whose bodies are parent and child, and a geom on
the world body is the parent of link 1. The QP (``mink.solve_ik``): the hand task
in the scenario's task rows (MuJoCo kinematics), a ``PostureTask`` towards q(0),
``ConfigurationLimit``, ``VelocityLimit`` (the URDF speeds, which MuJoCo does not
import) and ``CollisionAvoidanceLimit`` on the link-object pairs. Gains:
:class:`~multipreview.peers.config.MinkConfig`.
"""

from __future__ import annotations

import re
from typing import NamedTuple

import mink
import mujoco
import numpy as np
from numpy.typing import NDArray

from multipreview.field import ChartField
from multipreview.kinematics import TaskSpace
from multipreview.path import HandPath
from multipreview.peers.base import (
    PeerController,
    PeerError,
    Target,
    hand_error,
    hand_error_jacobian,
    task_costs,
)
from multipreview.peers.config import MinkConfig
from multipreview.preview.base import ControllerSettings, ControlState, Gains
from multipreview.robot import Robot
from multipreview.scene import Scene, Shape

_COMPILER = '<mujoco><compiler fusestatic="false" discardvisual="true"/></mujoco>'


class MujocoScene(NamedTuple):
    """The compiled MuJoCo model and the ids the controller needs.

    Attributes:
        model: the MuJoCo model (robot + scene).
        link_geoms: geom ids of the intermediate links 1..n-1.
        hand_geoms: geom ids of the hand link.
        target_geoms: geom ids of the scene's target shapes.
        obstacle_geoms: geom ids of the scene's obstacles.
        hand_body: body id of the hand frame.
        qpos: ``(nq,)`` qpos index of each of our joints, in q order.
    """

    model: mujoco.MjModel
    link_geoms: list[int]
    hand_geoms: list[int]
    target_geoms: list[int]
    obstacle_geoms: list[int]
    hand_body: int
    qpos: NDArray[np.intp]


def _mj_geom(shape: Shape) -> tuple[mujoco.mjtGeom, list[float]]:
    """MuJoCo type and size (half extents / half lengths) of a scene shape [m].

    Raises:
        PeerError: a mesh (not supported here).
    """
    p = [float(v) for v in shape.params]
    if shape.kind == "box":
        return mujoco.mjtGeom.mjGEOM_BOX, [v / 2 for v in p]
    if shape.kind == "sphere":
        return mujoco.mjtGeom.mjGEOM_SPHERE, [p[0], 0.0, 0.0]
    if shape.kind == "cylinder":
        return mujoco.mjtGeom.mjGEOM_CYLINDER, [p[0], p[1] / 2, 0.0]
    if shape.kind == "capsule":
        return mujoco.mjtGeom.mjGEOM_CAPSULE, [p[0], p[1] / 2, 0.0]
    raise PeerError(
        f"MinkAvoid: scene shape {shape.name!r} is a {shape.kind}; MinkAvoid takes box, "
        "sphere, cylinder and capsule shapes"
    )


def _lock_other_joints(urdf: str, keep: list[str]) -> str:
    """The URDF with every movable joint not in ``keep`` made fixed (at q = 0).

    Our robot model locks joints outside the chain to the hand (a gripper's fingers) at
    Pinocchio's neutral configuration, 0 for them; a fixed joint at its origin is that.
    """

    def fix(match: re.Match[str]) -> str:
        tag = match.group(0)
        name = re.search(r'\bname\s*=\s*"([^"]*)"', tag)
        if name is None or name.group(1) in keep:
            return tag
        return re.sub(r'\btype\s*=\s*"[^"]*"', 'type="fixed"', tag)

    urdf = re.sub(r"<joint\b[^>]*>", fix, urdf)
    return re.sub(r"<mimic\b[^>]*/>", "", urdf)  # a fixed joint mimics nothing


def _robot_spec(robot: Robot) -> mujoco.MjSpec:
    """The robot's URDF as a MuJoCo spec (static links kept, cylinders as capsules).

    Joints outside the chain to the hand are fixed (:func:`_lock_other_joints`).
    """
    urdf = _lock_other_joints(robot.urdf, list(robot.joint_names))
    urdf, count = re.subn(r"(<robot\b[^>]*>)", r"\1" + _COMPILER, urdf, count=1)
    if not count:
        raise PeerError(f"MinkAvoid: no <robot> element in the URDF of {robot.name!r}")
    try:
        spec = mujoco.MjSpec.from_string(urdf)
    except ValueError as exc:
        raise PeerError(f"MinkAvoid: MuJoCo cannot read the URDF of {robot.name!r}: {exc}") from exc
    for k, geom in enumerate(spec.geoms):
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
            raise PeerError(
                f"MinkAvoid: robot {robot.name!r} has mesh collision geometry; MinkAvoid "
                "takes primitive link shapes"
            )
        if geom.type == mujoco.mjtGeom.mjGEOM_CYLINDER:
            geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
        geom.name = f"link_geom_{k}"
    return spec


def _add_scene(spec: mujoco.MjSpec, scene: Scene) -> None:
    """Each scene shape as a geom on its own fixed mocap body."""
    for shape in scene.shapes:
        kind, size = _mj_geom(shape)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, np.asarray(shape.rotation, dtype=float).ravel())
        body = spec.worldbody.add_body(
            name=f"scene_{shape.name}", pos=list(shape.translation), quat=list(quat), mocap=True
        )
        body.add_geom(name=f"scene_{shape.name}", type=kind, size=size)


def build_mujoco_scene(robot: Robot, scene: Scene) -> MujocoScene:
    """Compile the robot's URDF and the scene's shapes into one MuJoCo model.

    Raises:
        PeerError: mesh geometry, joints MuJoCo adds or lacks, or no hand body.
    """
    spec = _robot_spec(robot)
    _add_scene(spec, scene)
    model = spec.compile()
    if model.nq != robot.nq or model.nv != robot.nq:
        raise PeerError(
            f"MinkAvoid: MuJoCo's model of {robot.name!r} has nq = {model.nq}, ours {robot.nq}"
        )
    try:
        qpos = np.array([model.jnt_qposadr[model.joint(n).id] for n in robot.joint_names])
        hand_body = int(model.body(robot.hand).id)
    except KeyError as exc:
        raise PeerError(f"MinkAvoid: MuJoCo's model of {robot.name!r} lacks {exc}") from exc
    link_geoms: list[int] = []
    hand_geoms: list[int] = []
    for g in range(model.ngeom):
        name = model.geom(g).name
        if not name.startswith("link_geom_"):
            continue
        joint = _geom_joint(model, g)
        if joint is None:
            continue  # the fixed base
        (hand_geoms if robot.joint_index(joint) == robot.nq - 1 else link_geoms).append(g)
    targets = [model.geom(f"scene_{s.name}").id for s in scene.shapes if s.role == "target"]
    obstacles = [model.geom(f"scene_{s.name}").id for s in scene.shapes if s.role != "target"]
    return MujocoScene(model, link_geoms, hand_geoms, targets, obstacles, hand_body, qpos)


def _geom_joint(model: mujoco.MjModel, geom: int) -> str | None:
    """Name of the joint a geom moves with (its body's, or the nearest parent's), None if fixed."""
    body = int(model.geom_bodyid[geom])
    while body > 0 and model.body_jntnum[body] == 0:
        body = int(model.body_parentid[body])
    if body == 0:
        return None
    return str(model.joint(int(model.body_jntadr[body])).name)


class MinkHandTask(mink.Task):
    """A mink task on the hand body in our task rows (world-aligned, free rows left out)."""

    def __init__(self, body: int, task: TaskSpace, cost: NDArray[np.float64]) -> None:
        """Args: body: the hand body id; task: its rows; cost: ``(m,)`` per-row cost."""
        super().__init__(cost=cost, gain=1.0, lm_damping=0.0)
        self.body = body
        self.task = task
        self.target: Target | None = None

    def compute_error(self, configuration: mink.Configuration) -> NDArray[np.float64]:
        """``e(q)`` ``(m,)`` [m, rad] (mink drives ``J dq = -e``)."""
        assert self.target is not None
        d = configuration.data
        R = d.xmat[self.body].reshape(3, 3)
        return hand_error(d.xpos[self.body], R, self.target, self.task)

    def compute_jacobian(self, configuration: mink.Configuration) -> NDArray[np.float64]:
        """``de/dq`` ``(m, nv)`` from ``mj_jacBody`` (world frame, body origin)."""
        assert self.target is not None
        m, d = configuration.model, configuration.data
        J = np.zeros((6, m.nv))
        mujoco.mj_jacBody(m, d, J[:3], J[3:], self.body)
        R = d.xmat[self.body].reshape(3, 3)
        return hand_error_jacobian(R, J, self.target, self.task)


class MinkAvoid(PeerController):
    """mink: hand task + posture task, QP with mink's limits and collision avoidance."""

    name = "MinkAvoid"

    def __init__(
        self,
        path: HandPath,
        field: ChartField,
        gains: Gains | None = None,
        config: MinkConfig | None = None,
    ) -> None:
        """Args: path, field, gains: see :class:`Controller` (gains unused); config: mink's."""
        self.config = config or MinkConfig()
        super().__init__(path, field, gains, self.config.period)
        robot, cfg = self.robot, self.config
        self.mj = build_mujoco_scene(robot, field.evaluator.scene)
        model = self.mj.model
        self.configuration = mink.Configuration(model)
        self.hand_task = MinkHandTask(
            self.mj.hand_body,
            self.task,
            task_costs(self.task, cfg.position_cost, cfg.orientation_cost),
        )
        self.posture_task = mink.PostureTask(model, cost=cfg.posture_cost)
        pairs = [(self.mj.link_geoms, self.mj.target_geoms + self.mj.obstacle_geoms)]
        if self.mj.hand_geoms and self.mj.obstacle_geoms:
            pairs.append((self.mj.hand_geoms, self.mj.obstacle_geoms))
        self.collision = mink.CollisionAvoidanceLimit(
            model,
            geom_pairs=pairs,
            gain=cfg.collision_gain,
            minimum_distance_from_collisions=cfg.minimum_distance,
            collision_detection_distance=cfg.detection_distance,
        )
        speeds = {n: float(v) for n, v in zip(robot.joint_names, robot.velocity_limit, strict=True)}
        self.limits = [
            mink.ConfigurationLimit(model, gain=cfg.configuration_gain),
            mink.VelocityLimit(model, speeds),
            self.collision,
        ]

    @classmethod
    def from_settings(
        cls, path: HandPath, field: ChartField, settings: ControllerSettings
    ) -> MinkAvoid:
        """Build with the ``[controller.mink]`` settings."""
        return cls(path, field, settings.gains, settings.options.get("mink"))

    def _qpos(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        qpos = np.zeros(self.mj.model.nq)
        qpos[self.mj.qpos] = q
        return qpos

    def prepare(self, state: ControlState) -> None:
        """Posture target q(0)."""
        super().prepare(state)
        self.posture_task.set_target(self._qpos(self.q0))

    def solve(self, q: NDArray[np.float64], target: Target, dt: float) -> NDArray[np.float64]:
        """``mink.solve_ik`` at ``q`` towards ``target`` [rad/s]."""
        self.configuration.update(self._qpos(q))
        self.hand_task.target = target
        try:
            v = mink.solve_ik(
                self.configuration,
                [self.hand_task, self.posture_task],
                dt,
                solver=self.config.solver,
                damping=self.config.damping,
                limits=self.limits,
            )
        except mink.exceptions.MinkError as exc:
            raise PeerError(f"mink found no solution ({type(exc).__name__}: {exc})") from exc
        return np.asarray(v)[self.mj.qpos]  # hinge joints only: dof index = qpos index


__all__ = ["MinkAvoid", "MinkHandTask", "MujocoScene", "build_mujoco_scene"]
