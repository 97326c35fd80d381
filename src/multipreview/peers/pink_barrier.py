"""``PinkBarrier``: pink's differential IK with collision barriers, behind our interface.

The QP (``pink.solve_ik``): the hand task in the scenario's task rows, a posture
task towards q(0), pink's default configuration and velocity limits (from the
Pinocchio model's limits), and one ``SelfCollisionBarrier`` over the link-object
pairs. The barrier is pink's self-collision one: the scene's shapes are put in the
same ``GeometryModel`` as the links, on the universe joint (id 0), so that a
"self" pair is a link-obstacle pair. Gains: :class:`~multipreview.peers.config.PinkConfig`.
"""

from __future__ import annotations

import numpy as np
import pink
import pinocchio as pin
from numpy.typing import NDArray
from pink.barriers import SelfCollisionBarrier
from pink.exceptions import PinkError
from pink.tasks import PostureTask, Task

from multipreview.field import ChartField
from multipreview.kinematics import TaskSpace
from multipreview.path import HandPath
from multipreview.peers.base import (
    PeerController,
    PeerError,
    Target,
    guarded_pairs,
    hand_error,
    hand_error_jacobian,
    link_geometries,
    shape_placement,
    task_costs,
)
from multipreview.peers.config import PinkConfig
from multipreview.preview.base import ControllerSettings, ControlState, Gains
from multipreview.robot import Robot
from multipreview.scene import Scene


class PinkHandTask(Task):
    """A pink task on the hand frame in our task rows (world-aligned, free rows left out)."""

    def __init__(self, frame_id: int, task: TaskSpace, cost: NDArray[np.float64]) -> None:
        """Args: frame_id: the hand frame; task: its rows; cost: ``(m,)`` per-row cost."""
        super().__init__(cost=cost, gain=1.0, lm_damping=0.0)
        self.frame_id = frame_id
        self.task = task
        self.target: Target | None = None

    def compute_error(self, configuration: pink.Configuration) -> NDArray[np.float64]:
        """``e(q)`` ``(m,)`` [m, rad] (pink drives ``J dq = -e``)."""
        assert self.target is not None
        oMf = configuration.data.oMf[self.frame_id]
        return hand_error(oMf.translation, oMf.rotation, self.target, self.task)

    def compute_jacobian(self, configuration: pink.Configuration) -> NDArray[np.float64]:
        """``de/dq`` ``(m, nv)``."""
        assert self.target is not None
        J = pin.getFrameJacobian(
            configuration.model,
            configuration.data,
            self.frame_id,
            pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
        )
        rotation = configuration.data.oMf[self.frame_id].rotation
        return hand_error_jacobian(rotation, J, self.target, self.task)

    def __repr__(self) -> str:
        return f"PinkHandTask(frame={self.frame_id}, task={self.task}, cost={self.cost})"


def barrier_geometry(robot: Robot, scene: Scene) -> pin.GeometryModel:
    """One ``GeometryModel``: the links' shapes, the scene's on joint 0, their pairs.

    Raises:
        PeerError: the scene has no shape a link can be paired with.
    """
    gm = pin.GeometryModel()
    links = link_geometries(robot)
    for link in links:
        gm.addGeometryObject(
            pin.GeometryObject(link.name, link.joint, link.placement, link.geometry)
        )
    for shape in scene.shapes:
        gm.addGeometryObject(
            pin.GeometryObject(
                f"scene_{shape.name}", 0, shape_placement(shape), shape.coal_geometry()
            )
        )
    pairs = guarded_pairs(links, scene)
    if not pairs:
        raise PeerError(f"PinkBarrier: no link-object pair in scene {scene.name!r}")
    for i, j in pairs:
        gm.addCollisionPair(pin.CollisionPair(i, len(links) + j))
    return gm


class PinkBarrier(PeerController):
    """pink: hand task + posture task, QP with pink's limits and collision barriers."""

    name = "PinkBarrier"

    def __init__(
        self,
        path: HandPath,
        field: ChartField,
        gains: Gains | None = None,
        config: PinkConfig | None = None,
    ) -> None:
        """Args: path, field, gains: see :class:`Controller` (gains unused); config: pink's."""
        self.config = config or PinkConfig()
        super().__init__(path, field, gains, self.config.period)
        robot, cfg = self.robot, self.config
        self.model = pin.Model(robot.model)  # pink adds attributes: keep the robot's clean
        self.data = self.model.createData()
        self.geometry = barrier_geometry(robot, field.evaluator.scene)
        self.geometry_data = pin.GeometryData(self.geometry)
        self.hand_task = PinkHandTask(
            robot.frame_id(robot.hand),
            self.task,
            task_costs(self.task, cfg.position_cost, cfg.orientation_cost),
        )
        self.posture_task = PostureTask(cost=cfg.posture_cost)
        self.barrier = SelfCollisionBarrier(
            n_collision_pairs=len(self.geometry.collisionPairs),
            gain=cfg.barrier_gain,
            safe_displacement_gain=cfg.safe_displacement_gain,
            d_min=cfg.d_min,
        )
        self.configuration = self._configuration(robot.neutral())

    @classmethod
    def from_settings(
        cls, path: HandPath, field: ChartField, settings: ControllerSettings
    ) -> PinkBarrier:
        """Build with the ``[controller.pink]`` settings."""
        return cls(path, field, settings.gains, settings.options.get("pink"))

    def _configuration(self, q: NDArray[np.float64]) -> pink.Configuration:
        return pink.Configuration(
            self.model,
            self.data,
            q,
            copy_data=False,
            collision_model=self.geometry,
            collision_data=self.geometry_data,
        )

    def prepare(self, state: ControlState) -> None:
        """Posture target q(0)."""
        super().prepare(state)
        self.posture_task.set_target(self.q0)

    def solve(self, q: NDArray[np.float64], target: Target, dt: float) -> NDArray[np.float64]:
        """``pink.solve_ik`` at ``q`` towards ``target`` [rad/s]."""
        self.configuration.update(q)
        self.hand_task.target = target
        try:
            v = pink.solve_ik(
                self.configuration,
                [self.hand_task, self.posture_task],
                dt,
                solver=self.config.solver,
                damping=self.config.damping,
                barriers=[self.barrier],
                safety_break=False,
            )
        except PinkError as exc:
            raise PeerError(f"pink found no solution ({type(exc).__name__}: {exc})") from exc
        return np.asarray(v)
