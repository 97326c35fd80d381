"""The fast backend: one fused numba kernel per batch, checked against the reference.

The kernel's inputs are arrays read from the Pinocchio model (joint placements,
joint axes from each joint's motion subspace, tip-frame placements) and from the
scene; nothing about a robot is re-typed. Link capsules, spheres and convex hulls
(a mesh's, :mod:`~multipreview.kernels.hull`) against boxes, spheres, capsules and
cylinders are computed in the kernel; any other pair (a mesh kept as a mesh, a
mesh obstacle) is computed by Coal afterwards. Rows the kernel flags as
numerically delicate are recomputed by the reference backend.
"""

from __future__ import annotations

from typing import Any

import coal
import numba
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from multipreview._arrays import kernel_array
from multipreview.errors import MultipreviewError
from multipreview.evaluator.base import (
    Evaluator,
    LinkGeometry,
    LinkShape,
    register_backend,
    shape_vertices,
)
from multipreview.evaluator.reference import SceneDistances
from multipreview.kernels import OBS_BOX, OBS_CAPSULE, OBS_CYLINDER, OBS_OTHER, OBS_SPHERE
from multipreview.kernels import amsip as K
from multipreview.kernels.model import model_arrays
from multipreview.kinematics import Configuration, TaskSpace
from multipreview.robot import Robot
from multipreview.scene import Scene


@register_backend
class FastEvaluator(Evaluator):
    """Fused numba kernel: kinematics, null space, volumes and distances per configuration."""

    name = "fast"

    def __init__(
        self,
        robot: Robot,
        task: TaskSpace | str,
        scene: Scene,
        threads: int | None = 1,
        closed_form: bool = False,
    ) -> None:
        """Set up the kernel's arrays.

        Args:
            robot: the arm.
            task: the hand's task rows.
            scene: the object and obstacles.
            threads: numba threads for a batch; ``None`` uses all cores.
            closed_form: singular values of two-column avoidance matrices in closed
                form (faster; volumes agree with the SVD's to ~1e-15 relative, not
                bit for bit with the default Jacobi sweeps).

        Raises:
            MultipreviewError: ``threads`` not None or an integer in 1..NUMBA_NUM_THREADS.
        """
        super().__init__(robot, task, scene)
        max_threads = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
        ok = threads is None or (
            isinstance(threads, int | np.integer) and not isinstance(threads, bool)
        )
        if not ok or (threads is not None and not 1 <= threads <= max_threads):
            raise MultipreviewError(
                f"threads must be None (all cores) or an integer in 1..{max_threads}, "
                f"got {threads!r}"
            )
        self.threads = max_threads if threads is None else int(threads)

        caps, analytic_caps = _link_capsules(self.shapes)
        hulls, analytic_hulls = _link_hulls(self.shapes)
        analytic_link = [c or h for c, h in zip(analytic_caps, analytic_hulls, strict=True)]
        obstacles, analytic_obs = _obstacles(scene)
        chain = model_arrays(robot)
        #: the kernel's fixed inputs (a flat NamedTuple: it enters parallel loops)
        self.problem = K.AmsipProblem(
            R_par=chain.R_par,
            p_par=chain.p_par,
            axis=chain.axis,
            prismatic=chain.prismatic,
            tip_local=chain.tip_local,
            rows=self.task.rows.astype(np.int64),
            generic=self.generic_ranks.astype(np.int64),
            **caps,
            **hulls,
            **obstacles,
            closed_form=bool(closed_form),
        )
        #: (link shape, obstacle) pairs left to Coal: no closed form for them.
        self.coal_pairs = [
            (a, b)
            for a in range(len(self.shapes))
            for b in range(len(scene.shapes))
            if not (analytic_link[a] and analytic_obs[b])
        ]
        self._coal = SceneDistances(scene, self.shapes)

    def link_geometry(self, Q: NDArray[np.float64]) -> LinkGeometry:
        """Ranks, volumes and distances from the kernel (+ Coal pairs, + flagged rows)."""
        N, L = Q.shape[0], self.n_links
        ranks = np.zeros((N, L), dtype=np.int64)
        vols = np.zeros((N, L))
        dists = np.zeros((N, L))
        flags = np.zeros(N, dtype=np.bool_)
        Qc = kernel_array(Q)
        if self.threads == 1 or N == 1:
            K.evaluate_serial(Qc, self.problem, ranks, vols, dists, flags)
        else:
            previous = numba.get_num_threads()
            numba.set_num_threads(self.threads)
            try:
                K.evaluate_parallel(
                    Qc, self.problem, ranks, vols, dists, flags, min(N, 4 * self.threads)
                )
            finally:
                numba.set_num_threads(previous)
        if self.coal_pairs:
            model, data = self.robot.model, self.robot.model.createData()
            for k in range(N):
                pin.forwardKinematics(model, data, Qc[k])
                extra = self._coal.link_distances(data, L, self.coal_pairs)
                dists[k] = np.minimum(dists[k], extra)
        for row in np.flatnonzero(flags):
            vols[row], ranks[row] = self.volumes_at(Configuration(self.robot, Qc[row]))
        #: rows of the last batch recomputed by the reference backend
        self.last_flagged = int(np.count_nonzero(flags))
        return LinkGeometry(ranks, vols, dists)


def analytic_distances(evaluator: Evaluator) -> bool:
    """Whether ``evaluator`` is the fast one with every link-obstacle distance in closed form.

    The condition of every compiled path that takes distances from the kernels alone
    (the GA's fused generation, climbs and peaks; the compiled control law and
    transition points): no pair is left to Coal.
    """
    return isinstance(evaluator, FastEvaluator) and not evaluator.coal_pairs


def _link_capsules(
    shapes: list[LinkShape],
) -> tuple[dict[str, NDArray[Any]], list[bool]]:
    """The kernel's capsule arrays (``cap_*``) of the link shapes, and which shapes they cover.

    A capsule is its segment (ends in the joint frame [m]) and radius; a sphere is a
    capsule of zero length. Other shapes are left to Coal.
    """
    caps: list[tuple[int, NDArray[np.float64], NDArray[np.float64], float, int]] = []
    analytic = []
    for s in shapes:
        g = s.geometry
        if isinstance(g, coal.Capsule):
            half = np.array([0.0, 0.0, g.halfLength])
            a, b, r = s.placement.act(-half), s.placement.act(half), g.radius
        elif isinstance(g, coal.Sphere):
            a = b = s.placement.translation.copy()
            r = g.radius
        else:
            analytic.append(False)
            continue
        analytic.append(True)
        caps.append((s.joint, a, b, float(r), s.link))
    arrays = {
        "cap_joint": np.array([c[0] for c in caps], dtype=np.int64),
        "cap_a": np.array([c[1] for c in caps], dtype=float).reshape(-1, 3),
        "cap_b": np.array([c[2] for c in caps], dtype=float).reshape(-1, 3),
        "cap_r": np.array([c[3] for c in caps], dtype=float),
        "cap_link": np.array([c[4] for c in caps], dtype=np.int64),
    }
    return arrays, analytic


#: The problem fields of the link hulls (:class:`~multipreview.kernels.amsip.AmsipProblem`).
HULL_FIELDS = tuple(f for f in K.AmsipProblem._fields if f.startswith("hull_"))


def _link_hulls(
    shapes: list[LinkShape],
) -> tuple[dict[str, Any], list[bool]]:
    """The kernel's hull arrays (``hull_*``) of the link shapes, and which shapes they cover.

    Every field is None when no shape is a hull. A Coal ``Convex`` (a mesh's hull,
    Coal's qhull) gives its vertices, their
    neighbours along its edges and its faces' unit normals, placed in the joint
    frame; each face's offset is the largest ``n . v`` over the vertices (so the hull
    is ``n . x <= c``, whatever Coal's sign convention for its own offsets), the
    centre the vertices' mean and the radius the farthest vertex from it.
    """
    verts, normals, offsets, centres, joints, links, nbrs = [], [], [], [], [], [], []
    vstart, fstart, analytic = [0], [0], []
    for s in shapes:
        g = s.geometry
        if not isinstance(g, coal.Convex) or g.getSweptSphereRadius() != 0.0:
            analytic.append(False)
            continue
        V = shape_vertices(s)
        N = np.asarray(g.normals(), dtype=float).reshape(-1, 3) @ s.placement.rotation.T
        nbrs += [[vstart[-1] + int(i) for i in g.neighbors(k)] for k in range(V.shape[0])]
        verts.append(V)
        normals.append(N)
        offsets.append(np.max(N @ V.T, axis=1))
        centres.append(V.mean(axis=0))
        vstart.append(vstart[-1] + V.shape[0])
        fstart.append(fstart[-1] + N.shape[0])
        joints.append(s.joint)
        links.append(s.link)
        analytic.append(True)
    if not verts:  # None: the kernels compile without the hull code (distance.hull_distances)
        return dict.fromkeys(HULL_FIELDS), analytic
    arrays = {
        "hull_joint": np.array(joints, dtype=np.int64),
        "hull_link": np.array(links, dtype=np.int64),
        "hull_vstart": np.array(vstart, dtype=np.int64),
        "hull_v": np.concatenate(verts),
        "hull_nbr_start": np.cumsum([0] + [len(n) for n in nbrs], dtype=np.int64),
        "hull_nbr": np.array([i for n in nbrs for i in n], dtype=np.int64),
        "hull_fstart": np.array(fstart, dtype=np.int64),
        "hull_n": np.concatenate(normals),
        "hull_c": np.concatenate(offsets),
        "hull_centre": np.array(centres, dtype=float).reshape(-1, 3),
        "hull_radius": np.array(
            [np.max(np.linalg.norm(V - c, axis=1)) for V, c in zip(verts, centres, strict=True)]
        ),
    }
    return arrays, analytic


def _obstacles(scene: Scene) -> tuple[dict[str, NDArray[Any]], list[bool]]:
    """The kernel's obstacle arrays (``obs_*``) of the scene, and which shapes are analytic.

    Parameters: a box's half sizes, a sphere's radius, a capsule's or a cylinder's
    radius and half length [m]; any other shape (a mesh) is ``OBS_OTHER`` (left to Coal).
    """
    kinds, Rs, ps, params, analytic = [], [], [], [], []
    for shape in scene.shapes:
        p = np.zeros(3)
        if shape.kind == "box":
            kind, p[:] = OBS_BOX, shape.params / 2.0
        elif shape.kind == "sphere":
            kind, p[0] = OBS_SPHERE, shape.params[0]
        elif shape.kind == "capsule":
            kind, p[0], p[1] = OBS_CAPSULE, shape.params[0], shape.params[1] / 2.0
        elif shape.kind == "cylinder":
            kind, p[0], p[1] = OBS_CYLINDER, shape.params[0], shape.params[1] / 2.0
        else:
            kind = OBS_OTHER
        analytic.append(kind != OBS_OTHER)
        kinds.append(kind)
        Rs.append(shape.rotation)
        ps.append(shape.translation)
        params.append(p)
    arrays = {
        "obs_kind": np.array(kinds, dtype=np.int64),
        "obs_R": np.array(Rs, dtype=float).reshape(-1, 3, 3),
        "obs_p": np.array(ps, dtype=float).reshape(-1, 3),
        "obs_param": np.array(params, dtype=float).reshape(-1, 3),
    }
    return arrays, analytic
