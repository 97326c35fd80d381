"""What the peer controllers share: the hand task's maths, link-object pairs, the step.

A peer controller is a differential-IK QP of another library (pink, mink): each
period it returns a joint velocity ``v = dq / dt`` that moves the hand onto its
target of the *next* period (the libraries' tasks are dead-beat with gain 1:
``J dq = -e``), subject to the library's own limits and collision constraints.
Behind our :class:`~multipreview.preview.base.Controller` interface that velocity
is all hand part: ``dq_task = v``, ``dq_null = 0`` and ``q_ref = q`` (there is no
reference configuration), so the simulation's speed limiting, joint limits,
safety monitor and run record treat it as they treat ours.

The hand task uses the scenario's own task rows (world-aligned ``x y z wx wy wz``,
as :func:`multipreview.chart.task_residual`): a free row is not in the error at
all, so the rotation about a free axis is unconstrained for any task, not only
where a free world axis stays along one axis of the hand.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import Any, NamedTuple

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from multipreview.errors import MultipreviewError
from multipreview.field import ChartField
from multipreview.kinematics import TaskSpace
from multipreview.path import HandPath
from multipreview.preview.base import Controller, ControlOutput, ControlState, Gains
from multipreview.robot import Robot
from multipreview.scene import Scene, Shape


class PeerError(MultipreviewError):
    """A peer controller cannot be built for this robot or scene, or its QP failed."""


class Target(NamedTuple):
    """A hand target without :class:`~multipreview.chart.HandTarget`'s checks (the hot path).

    Attributes:
        position: ``(3,)`` [m].
        rotation: ``(3, 3)`` rotation matrix (world from hand).
    """

    position: NDArray[np.float64]
    rotation: NDArray[np.float64]


def hand_error(
    position: NDArray[np.float64],
    rotation: NDArray[np.float64],
    target: Target,
    task: TaskSpace,
) -> NDArray[np.float64]:
    """The hand error in the task rows ``(m,)`` [m, rad]: ``p - p_d`` and ``log3(R R_d^T)``.

    Args:
        position: ``(3,)`` hand position in the world [m].
        rotation: ``(3, 3)`` hand orientation (world from hand).
        target: the hand target.
        task: the task rows.
    """
    err = np.concatenate([position - target.position, pin.log3(rotation @ target.rotation.T)])
    return np.asarray(err[task.rows])


def hand_error_jacobian(
    rotation: NDArray[np.float64],
    jacobian: NDArray[np.float64],
    target: Target,
    task: TaskSpace,
) -> NDArray[np.float64]:
    """Jacobian ``(m, nv)`` of :func:`hand_error`.

    Args:
        rotation: ``(3, 3)`` hand orientation.
        jacobian: ``(6, nv)`` world-aligned hand Jacobian (linear rows first).
        target: the hand target.
        task: the task rows.
    """
    E = rotation @ target.rotation.T
    rows = np.vstack([jacobian[:3], pin.Jlog3(E) @ E.T @ jacobian[3:]])
    return np.asarray(rows[task.rows])


def task_costs(task: TaskSpace, position_cost: float, orientation_cost: float) -> NDArray[Any]:
    """The per-row cost vector ``(m,)`` of the hand task [cost/m, cost/rad]."""
    return np.where(task.rows < 3, position_cost, orientation_cost).astype(float)


class LinkGeometry(NamedTuple):
    """One collision shape of a link, as the peers use it.

    Attributes:
        joint: the Pinocchio joint id it moves with (link ``joint``).
        geometry: the Coal geometry (a URDF cylinder read as a capsule, as our evaluator).
        placement: its placement in the joint frame.
        name: the geometry object's name.
        hand: whether it belongs to the hand link (kept from obstacles only).
    """

    joint: int
    geometry: coal.CollisionGeometry
    placement: pin.SE3
    name: str
    hand: bool


def link_geometries(robot: Robot) -> list[LinkGeometry]:
    """Collision shapes of the moving links 1..n (cylinders read as capsules)."""
    out = []
    for obj in robot.collision_model.geometryObjects:
        joint = int(obj.parentJoint)
        if not 1 <= joint <= robot.nq:
            continue
        geom = obj.geometry
        if isinstance(geom, coal.Cylinder):
            geom = coal.Capsule(geom.radius, 2.0 * geom.halfLength)
        out.append(LinkGeometry(joint, geom, pin.SE3(obj.placement), obj.name, joint == robot.nq))
    return out


def guarded_pairs(links: list[LinkGeometry], scene: Scene) -> list[tuple[int, int]]:
    """Index pairs ``(link, shape)`` the peers keep apart.

    Every intermediate link (1..n-1, the links our evaluator measures) against every
    scene shape, and the hand link against the obstacles: the hand works on the
    target object, so it touches that by design.
    """
    return [
        (i, j)
        for i, link in enumerate(links)
        for j, shape in enumerate(scene.shapes)
        if not (link.hand and shape.role == "target")
    ]


def shape_placement(shape: Shape) -> pin.SE3:
    """A scene shape's world placement (a copy)."""
    return pin.SE3(np.array(shape.rotation), np.array(shape.translation))


class PeerController(Controller):
    """A controller whose velocity comes from another library's differential-IK QP.

    Subclasses build the library's problem in :meth:`prepare` and solve one step in
    :meth:`solve`. The step's period is read from successive step times (the first
    step assumes ``config.period``).
    """

    def __init__(
        self, path: HandPath, field: ChartField, gains: Gains | None, period: float
    ) -> None:
        """Args: path, field, gains: see :class:`Controller`; period: first-step period [s]."""
        super().__init__(path, field, gains)
        self._first_period = period
        self.q0 = np.zeros(self.robot.nq)

    def prepare(self, state: ControlState) -> None:
        """Remember q(0) (the posture target); :meth:`reset` forgets the last step time."""
        self.q0 = np.array(state.conf.q)

    def reference(self, state: ControlState) -> ControlOutput:
        """No reference configuration: ``q_ref = q``."""
        return ControlOutput(np.array(state.conf.q))

    def period(self, t: float) -> float:
        """The period of this step [s]: time since the last step, or the configured one."""
        dt = super().period(t)
        return self._first_period if dt is None else dt

    @abstractmethod
    def solve(self, q: NDArray[np.float64], target: Target, dt: float) -> NDArray[np.float64]:
        """The library's joint velocity ``(nq,)`` [rad/s] towards ``target`` within ``dt`` [s].

        Raises:
            PeerError: the library found no solution.
        """

    def step_state(self, state: ControlState) -> ControlOutput:
        """One QP step: all of the velocity is the hand part (no null-space term)."""
        dt = self.period(state.t)
        q = np.array(state.conf.q)
        out = self.reference(state)
        try:
            t = state.t + dt  # the libraries' tasks are dead-beat: reach the next target
            v = self.solve(q, Target(self.path.position(t), self.path.rotation_at(t)), dt)
        except PeerError as exc:
            out.stop = f"{self.name}: {exc}"
            v = np.zeros_like(q)
        out.dq_task, out.dq_null = v, np.zeros_like(q)
        return out
