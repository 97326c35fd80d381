"""The reference backend: Pinocchio Jacobians, Coal distances, numpy linear algebra.

Slow and plain, so that it can be trusted: ``M_i = J_i (I - J_n^+ J_n)`` is formed
as written (Eq. 24) and its singular values taken by SVD; every link-shape /
scene-shape pair goes through ``coal.distance``, its result clamped by
:func:`~multipreview.potential.clamp_distance` (Coal returns -1.8e308 when its EPA
fails on a deep penetration; it is reported as ``-MAX_PENETRATION``).
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from multipreview.evaluator.base import Evaluator, LinkGeometry, LinkShape, register_backend
from multipreview.kinematics import Configuration, TaskSpace
from multipreview.potential import clamp_distance
from multipreview.robot import Robot
from multipreview.scene import Scene


def _request() -> coal.DistanceRequest:
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    req.gjk_tolerance = 1e-10  # Coal's default 1e-6 [m] is too loose to check against
    req.epa_tolerance = 1e-10
    return req


class SceneDistances:
    """Signed distances from link shapes to the scene's shapes, with Coal."""

    def __init__(self, scene: Scene, shapes: list[LinkShape]) -> None:
        self.shapes = shapes
        self.obstacles = [(s.coal_geometry(), coal.Transform3s(s.placement)) for s in scene.shapes]
        self.request = _request()

    def link_distances(
        self, data: pin.Data, n_links: int, pairs: list[tuple[int, int]] | None = None
    ) -> NDArray[np.float64]:
        """Minimum signed distance per link ``(L,)`` at the kinematics in ``data``.

        Each Coal distance is clamped by :func:`~multipreview.potential.clamp_distance`:
        never NaN, never below ``-MAX_PENETRATION``; ``+inf`` for a link without pairs.

        Args:
            data: Pinocchio data after forward kinematics.
            n_links: L.
            pairs: (link-shape index, obstacle index) pairs to compute; default all.
        """
        dist = np.full(n_links, np.inf)
        todo = (
            pairs
            if pairs is not None
            else [(a, b) for a in range(len(self.shapes)) for b in range(len(self.obstacles))]
        )
        for a, b in todo:
            shape = self.shapes[a]
            T = coal.Transform3s(data.oMi[shape.joint] * shape.placement)
            geom, T_obs = self.obstacles[b]
            res = coal.DistanceResult()
            d = float(
                clamp_distance(coal.distance(shape.geometry, T, geom, T_obs, self.request, res))
            )
            dist[shape.link] = min(dist[shape.link], d)
        return dist


@register_backend
class ReferenceEvaluator(Evaluator):
    """Pinocchio + Coal + numpy, one configuration at a time."""

    name = "reference"

    def __init__(self, robot: Robot, task: TaskSpace | str, scene: Scene) -> None:
        """See :class:`~multipreview.evaluator.base.Evaluator`."""
        super().__init__(robot, task, scene)
        self.distances = SceneDistances(scene, self.shapes)

    def link_geometry(self, Q: NDArray[np.float64]) -> LinkGeometry:
        """Ranks, volumes and distances, one configuration at a time."""
        N, L = Q.shape[0], self.n_links
        ranks = np.zeros((N, L), dtype=np.int64)
        vols = np.zeros((N, L))
        dist = np.zeros((N, L))
        for k, q in enumerate(Q):
            conf = Configuration(self.robot, q)
            vols[k], ranks[k] = self.volumes_at(conf)
            dist[k] = self.distances.link_distances(conf.data, L)
        return LinkGeometry(ranks, vols, dist)
