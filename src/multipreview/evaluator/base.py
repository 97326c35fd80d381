"""The evaluator's interface and the maths both backends share.

A backend computes, for a batch of configurations, each intermediate link's
avoidance-ellipsoid rank and volume (Eq. 24-26) and its signed distance to the
scene. The base class turns these into AMSI, the potential and S (formulation
Sec. 2-3), and marks configurations outside the joint limits as infeasible.

Link geometry: each intermediate link's collision shapes come from the robot's
collision model. A URDF has no capsule element, so a link *cylinder* is read as a
capsule of the same radius and length (it contains the cylinder, and its distance
has a closed form); other shapes are used as they are.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, NamedTuple

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from multipreview.errors import MultipreviewError, ShapeError, choices
from multipreview.kinematics import Configuration, TaskSpace
from multipreview.manipulability import KIND_NAMES, ellipsoid_kind, generic_ranks, link_volumes
from multipreview.potential import (
    configuration_potential,
    evaluation_value,
    link_potential,
    potential_factor,
)
from multipreview.robot import Robot
from multipreview.scene import Scene


class LinkShape(NamedTuple):
    """One collision shape of an intermediate link.

    Attributes:
        link: link index, 0-based (link i+1 of the paper).
        joint: the Pinocchio joint id it moves with (= link + 1).
        geometry: the Coal geometry (a capsule for a URDF cylinder).
        placement: its placement in the joint frame.
        name: the geometry object's name.
    """

    link: int
    joint: int
    geometry: coal.CollisionGeometry
    placement: pin.SE3
    name: str


def shape_vertices(shape: LinkShape) -> NDArray[np.float64]:
    """``(V, 3)`` the vertices of a convex hull or mesh link shape, in its joint frame [m].

    Raises:
        ShapeError: the shape has no vertices (a primitive).
    """
    g = shape.geometry
    if isinstance(g, coal.Convex):
        points = np.asarray(g.points(), dtype=float)
    elif isinstance(g, coal.BVHModelBase):
        points = np.asarray(g.vertices(), dtype=float)
    else:
        raise ShapeError(f"link shape {shape.name!r} ({type(g).__name__}) has no vertices")
    return np.asarray(points @ shape.placement.rotation.T + shape.placement.translation)


def link_shapes(robot: Robot) -> list[LinkShape]:
    """Collision shapes of the intermediate links 1..n-1, cylinders read as capsules."""
    shapes = []
    for obj in robot.collision_model.geometryObjects:
        joint = int(obj.parentJoint)
        if not 1 <= joint <= robot.nq - 1:
            continue  # the base does not move; the hand link touches the object by design
        geom = obj.geometry
        if isinstance(geom, coal.Cylinder):
            geom = coal.Capsule(geom.radius, 2.0 * geom.halfLength)
        shapes.append(LinkShape(joint - 1, joint, geom, pin.SE3(obj.placement), obj.name))
    return shapes


class Evaluation(NamedTuple):
    """AMSIP evaluation of a batch of configurations (L = n - 1 intermediate links).

    Attributes:
        Q: ``(N, nq)`` configurations [rad].
        ranks: ``(N, L)`` ranks of the avoidance matrices ``M_i``.
        volumes: ``(N, L)`` avoidance ellipsoid volumes ``V_i`` (Eq. 26).
        amsi: ``(N,)`` AMSI, the sum of the volumes.
        distances: ``(N, L)`` signed distance of each link to the scene [m] (negative
            when penetrating; +inf for a link without collision shapes).
        potentials: ``(N, L)`` link potentials ``phi_i``.
        potential: ``(N,)`` configuration potential ``Phi`` (worst link).
        S: ``(N,)`` evaluation value AMSIP; ``-inf`` where infeasible.
        feasible: ``(N,)`` inside the joint limits.
        reason: ``(N,)`` ``""`` or why infeasible (``"joint_limit"``).
        task_m: the task dimension m, for the ellipsoid kinds.
    """

    Q: NDArray[np.float64]
    ranks: NDArray[np.int_]
    volumes: NDArray[np.float64]
    amsi: NDArray[np.float64]
    distances: NDArray[np.float64]
    potentials: NDArray[np.float64]
    potential: NDArray[np.float64]
    S: NDArray[np.float64]
    feasible: NDArray[np.bool_]
    reason: NDArray[np.str_]
    task_m: int

    @property
    def kinds(self) -> NDArray[np.str_]:
        """``(N, L)`` ellipsoid kinds: ``"complete"``, ``"partial"`` or ``"none"``."""
        return np.asarray(KIND_NAMES)[ellipsoid_kind(self.ranks, self.task_m)]

    def __len__(self) -> int:
        return int(self.Q.shape[0])

    def record(self, k: int) -> dict[str, Any]:
        """Row k as a JSON-ready dict; an infeasible row has ``"S": None`` and a reason."""
        rec: dict[str, Any] = {
            "q": self.Q[k].tolist(),
            "volumes": self.volumes[k].tolist(),
            "ranks": self.ranks[k].astype(int).tolist(),
            "kinds": self.kinds[k].tolist(),
            "amsi": float(self.amsi[k]),
            "distances": [float(d) if np.isfinite(d) else None for d in self.distances[k]],
            "potential": float(self.potential[k]),
            "S": float(self.S[k]) if self.feasible[k] else None,
        }
        if not self.feasible[k]:
            rec["reason"] = str(self.reason[k])
        return rec


class LinkGeometry(NamedTuple):
    """What a backend computes per configuration: ``(N, L)`` each."""

    ranks: NDArray[np.int_]
    volumes: NDArray[np.float64]
    distances: NDArray[np.float64]


class Evaluator(ABC):
    """Computes AMSIP ``S`` and its parts for batches of configurations.

    Subclasses implement :meth:`link_geometry`; the rest is shared.
    """

    #: Backend name, as given to :func:`make_evaluator`.
    name: str = ""

    def __init__(self, robot: Robot, task: TaskSpace | str, scene: Scene) -> None:
        """Set up the evaluator.

        Args:
            robot: the arm (n links; links 1..n-1 are evaluated).
            task: the hand's task rows ``U_m``; needs ``m < n`` (a redundant arm).
            scene: the object and obstacles, with ``d_s``.

        Raises:
            MultipreviewError: the arm is not redundant for the task.
        """
        self.robot = robot
        self.task = task if isinstance(task, TaskSpace) else TaskSpace(task)
        self.scene = scene
        if not self.task.m < robot.nq:
            raise MultipreviewError(
                f"robot {robot.name!r} with {robot.nq} joints is not redundant for the "
                f"{self.task.m}-dimensional task {str(self.task)!r}"
            )
        self.shapes = link_shapes(robot)
        #: ``(n - 1,)`` generic ranks of the avoidance matrices (volume definition)
        self.generic_ranks = generic_ranks(robot, self.task)

    @property
    def n_links(self) -> int:
        """Number of intermediate links L = n - 1."""
        return self.robot.nq - 1

    def volumes_at(self, conf: Configuration) -> tuple[NDArray[np.float64], NDArray[np.int_]]:
        """Volumes and ranks at one configuration by SVD of ``M_i`` (the reference maths)."""
        return link_volumes(self.task.select(conf.link_jacobians()), self.generic_ranks)

    @abstractmethod
    def link_geometry(self, Q: NDArray[np.float64]) -> LinkGeometry:
        """Ranks, volumes and distances for a checked batch ``Q: (N, nq)``."""

    def evaluate(self, Q: ArrayLike) -> Evaluation:
        """Evaluate a batch ``Q: (N, nq)`` (or one ``(nq,)``) [rad].

        Raises:
            ShapeError: wrong shape, NaN or inf.
        """
        QQ = self.robot.check_batch(Q)
        geo = self.link_geometry(QQ)
        amsi, S, feasible = self._values(QQ, geo)
        phi = link_potential(geo.distances, self.scene.safety_distance)
        Phi = configuration_potential(phi)
        reason = np.full(QQ.shape[0], "", dtype="<U16")
        reason[~feasible] = "joint_limit"
        return Evaluation(
            QQ,
            geo.ranks,
            geo.volumes,
            amsi,
            geo.distances,
            phi,
            Phi,
            S,
            feasible,
            reason,
            self.task.m,
        )

    def _values(
        self, Q: NDArray[np.float64], geo: LinkGeometry
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
        """AMSI, S (-inf outside the limits) and feasibility from a backend's output."""
        amsi = geo.volumes.sum(axis=1)
        factor = potential_factor(geo.distances.min(axis=1), self.scene.safety_distance)
        S = evaluation_value(amsi, factor)
        feasible = np.all((self.robot.lower <= Q) & (self.robot.upper >= Q), axis=1)
        S[~feasible] = -np.inf
        return amsi, S, feasible

    def __call__(self, Q: ArrayLike) -> NDArray[np.float64]:
        """``S`` alone for a batch ``(N,)``: the GA's hot path (no per-link record)."""
        QQ = self.robot.check_batch(Q)
        return self._values(QQ, self.link_geometry(QQ))[1]


BACKENDS: dict[str, type[Evaluator]] = {}


def register_backend(cls: type[Evaluator]) -> type[Evaluator]:
    """Class decorator: make a backend available to :func:`make_evaluator` by its name."""
    BACKENDS[cls.name] = cls
    return cls


def make_evaluator(
    robot: Robot, task: TaskSpace | str, scene: Scene, backend: str = "fast", **options: Any
) -> Evaluator:
    """An evaluator of the named backend (``"fast"`` or ``"reference"``).

    Raises:
        MultipreviewError: unknown backend (the message lists them).
    """
    if not isinstance(backend, str):
        raise MultipreviewError(
            f"backend must be a name (str), got {type(backend).__name__} {backend!r}; "
            f"backends are: {choices(sorted(BACKENDS))}"
        )
    if backend not in BACKENDS:
        raise MultipreviewError(
            f"unknown backend {backend!r}; backends are: {choices(sorted(BACKENDS))}"
        )
    return BACKENDS[backend](robot, task, scene, **options)
