"""Transition checks: may the arm move from one configuration to another, safely, in time?

A move from ``q_a`` at ``t_a`` to ``q_b`` at ``t_b`` is *reachable* when no joint
must exceed its speed limit, and *safe* when every configuration the arm passes
through keeps its intermediate links out of the scene (S > 0).

The motion modelled is the one the control law makes (Eq. 27): the redundant
joints go along the straight line from ``z_a`` to ``z_b``, converging exponentially
at the null-space gain ``K_v`` (or linearly at the speed limit, if slower), while
the hand moves along its path; the other joints follow from the chart. A fraction
f of the way is reached at ``t_a + min(t_b - t_a, max(-ln(1 - f) / K_v, f * T_v))``,
``T_v`` the time the slowest joint needs at its speed limit.

Safety along the move is certified, not sampled at fixed points. Link points move
by at most ``r_j |dq_j|`` when joint j turns by ``dq_j``, ``r_j`` the chain length
from joint j to the farthest intermediate link tip plus the largest link radius, so
the minimum link distance d is Lipschitz in q. Between two solved configurations a,
b of the move, d stays positive if ``d_a + d_b > sum_j r_j |q_b,j - q_a,j|`` (all
joints: the chart moves the solved joints too, often much more than the redundant
ones). The check starts from points at most ``max_step`` apart (straight-line
interpolation, every joint) and halves every segment it cannot certify, until its
solved configurations differ by less than ``min_step`` in every joint; a segment
still uncertified then, a chart that fails to converge, or a configuration outside
the limits makes the move unsafe. A jump of the chart to another inverse-kinematics
branch between two points is a large ``|q_b - q_a|`` and is never certified.

Where the evaluator has every distance in closed form, the points of a round are
one kernel call (:class:`~multipreview.preview.compiled.CompiledPoints`); where the
hand path also has a kernel table (a constant orientation), the whole check of a
move is one (:class:`~multipreview.preview.compiled.CompiledMoves`). Both give the
Python loop's points, verdicts and rows, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, NamedTuple

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from multipreview.chart import TargetBatch
from multipreview.config import check_fields, require
from multipreview.evaluator import link_shapes
from multipreview.evaluator.base import LinkShape, shape_vertices
from multipreview.evaluator.fast import analytic_distances
from multipreview.field import ChartField
from multipreview.path import HandPath
from multipreview.preview.compiled import CompiledMoves, CompiledPoints, move_times
from multipreview.robot import Robot

#: Smallest fraction of a move between two checked points: a segment whose solved
#: configurations still differ by more than the finest step there straddles a jump of
#: the chart between inverse-kinematics branches, which halving never closes.
MIN_FRACTION = 1e-4


@dataclass(frozen=True)
class TransitionConfig:
    """Resolution of the transition check (the ``[controller.preview]`` keys ``check_*``).

    Attributes:
        max_step_deg: largest joint change between the first points along a move [deg].
        min_step_deg: joint change below which an uncertified segment makes the move
            unsafe [deg].
    """

    max_step_deg: float = 5.0
    min_step_deg: float = 0.25

    def __post_init__(self) -> None:
        check_fields(self)
        require(self.max_step_deg > 0, self, "max_step_deg", "> 0 [deg]", self.max_step_deg)
        ok = 0 < self.min_step_deg <= self.max_step_deg
        require(ok, self, "min_step_deg", "in (0, max_step_deg] [deg]", self.min_step_deg)


class MoveCheck(NamedTuple):
    """The outcome of checking one move.

    Attributes:
        safe: reachable, and certified safe along the motion.
        reachable: within the speed limits.
        rows: chart + S rows solved for the check (a work counter).
        min_distance: smallest link distance at the checked points [m] (inf if none).
    """

    safe: bool
    reachable: bool
    rows: int
    min_distance: float


def _shape_radius(shape: LinkShape) -> float:
    """A link shape's radius for :func:`lipschitz_radii` [m].

    A capsule's or sphere's own radius (they lie along their link, as on the PA10
    and planar arms); a convex hull's or a mesh's farthest vertex from its joint's
    origin; any other shape (a box) its bounding ball's farthest point.
    """
    g = shape.geometry
    if isinstance(g, coal.Capsule | coal.Sphere):
        return float(g.radius)
    if isinstance(g, coal.Convex | coal.BVHModelBase):
        return float(np.max(np.linalg.norm(shape_vertices(shape), axis=1)))
    g.computeLocalAABB()
    return float(np.linalg.norm(shape.placement.act(g.aabb_center)) + g.aabb_radius)


def lipschitz_radii(robot: Robot) -> NDArray[np.float64]:
    """``(n,)`` r_j: how far a link point can be from joint j's axis [m] (bound).

    The chain length from joint j's origin to the tip of the last intermediate link,
    plus the largest collision radius (:func:`_shape_radius`); rigid link lengths do
    not depend on q.
    """
    data = robot.model.createData()
    q0 = robot.neutral()
    pin.forwardKinematics(robot.model, data, q0)
    pin.updateFramePlacements(robot.model, data)
    joints = [data.oMi[i].translation for i in range(1, robot.nq + 1)]
    tips = [data.oMf[f].translation for f in robot.tip_frame_ids]
    seg = np.array([np.linalg.norm(tips[i] - joints[i]) for i in range(robot.nq - 1)])
    radius = max((_shape_radius(s) for s in link_shapes(robot)), default=0.0)
    tail = np.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]])
    return np.asarray(tail + radius)


class TransitionCheck:
    """Checks moves between configurations on a chart field along a hand path."""

    def __init__(
        self,
        field: ChartField,
        path: HandPath,
        K_v: float,
        config: TransitionConfig | None = None,
        points: CompiledPoints | Literal["auto"] | None = "auto",
        moves: Literal["auto"] | None = "auto",
    ) -> None:
        """Set up.

        Args:
            field: the chart field (its Newton cap is used for every point).
            path: the hand path (the targets along the move).
            K_v: the null-space gain of the control law [1/s].
            config: the resolution.
            points: the compiled solve of the points (the same results), None for the
                Python one; ``"auto"`` compiles it where the field allows
                (:func:`~multipreview.evaluator.fast.analytic_distances`).
            moves: ``"auto"``: the whole check of a move in one kernel call, or in
                resumable calls of the work counter's chunk when it has one
                (:class:`~multipreview.preview.compiled.CompiledMoves`, the same
                verdicts and rows) where the points are compiled and the path has a
                kernel table (:meth:`~multipreview.path.HandPath.table`); None: the
                Python loop over rounds of points.
        """
        if points == "auto":
            points = CompiledPoints(field) if analytic_distances(field.evaluator) else None
        self.points = points
        self.field, self.path = field, path
        self.K_v = float(K_v)
        self.config = config or TransitionConfig()
        self.radii = lipschitz_radii(field.robot)
        self.vmax = field.robot.velocity_limit
        self.rows = 0
        self.moves: CompiledMoves | None = None
        if moves == "auto" and points is not None and (table := path.table()) is not None:
            big, small = np.radians([self.config.max_step_deg, self.config.min_step_deg])
            steps = (float(big), float(small), MIN_FRACTION)
            self.moves = CompiledMoves(points, table, self.radii, self.K_v, steps)

    def reachable(self, q_a: NDArray[np.float64], q_b: NDArray[np.float64], dt: float) -> bool:
        """Every joint within its speed limit over ``dt`` [s] (all joints: IK branches)."""
        return bool(np.all(np.abs(q_b - q_a) <= self.vmax * dt + 1e-12))

    def times(
        self,
        f: NDArray[np.float64],
        q_a: NDArray[np.float64],
        q_b: NDArray[np.float64],
        t_a: float,
        t_b: float,
    ) -> NDArray[np.float64]:
        """When the arm is at fraction ``f`` of the move (module docstring) [s]."""
        T_v = float(np.max(np.abs(q_b - q_a) / self.vmax))
        return move_times(f, T_v, self.K_v, t_a, t_b)

    def distances_along(
        self,
        q_a: NDArray[np.float64],
        t_a: float,
        q_b: NDArray[np.float64],
        t_b: float,
        f: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """Min link distance [m] at fractions ``f`` of the modelled move (-inf: infeasible)."""
        return self._solve(np.asarray(f, dtype=float), q_a, q_b, t_a, t_b)[1]

    def _solve(
        self,
        f: NDArray[np.float64],
        q_a: NDArray[np.float64],
        q_b: NDArray[np.float64],
        t_a: float,
        t_b: float,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Configurations and min link distances at fractions ``f`` (-inf: infeasible).

        Each point is warm-started from the straight-line interpolation; a point whose
        chart fails from there is retried from the nearer end of the move (the
        interpolation of two far-apart wrist angles can lie off both branches).
        """
        red = self.field.redundant_index
        Q0 = q_a + f[:, None] * (q_b - q_a)
        tt = self.times(f, q_a, q_b, t_a, t_b)
        R = self.path.rotations(tt)
        targets = TargetBatch(np.atleast_2d(self.path.position(tt)), R)
        if self.points is not None:
            Q, d, retries = self.points.solve(Q0, f, (q_a, q_b), targets.positions, R)
            self.rows += f.size + retries
            return Q, d
        sol = self.field.configurations(Q0[:, red], targets, Q0)
        Q, ok = sol.Q, sol.converged
        if not ok.all():
            bad = np.flatnonzero(~ok)
            ends = np.where(f[bad, None] <= 0.5, q_a, q_b)
            retry = self.field.configurations(
                Q0[bad][:, red], TargetBatch(targets.positions[bad], R[bad]), ends
            )
            Q[bad], ok[bad] = retry.Q, retry.converged
            self.rows += bad.size
        d = np.full(f.size, -np.inf)
        if ok.any():
            ev = self.field.evaluator.evaluate(Q[ok])
            d[ok] = np.where(ev.feasible, ev.distances.min(axis=1), -np.inf)
        self.rows += f.size
        return Q, d

    def check(
        self, q_a: NDArray[np.float64], t_a: float, q_b: NDArray[np.float64], t_b: float
    ) -> MoveCheck:
        """Check the move ``q_a`` at ``t_a`` -> ``q_b`` at ``t_b`` (both solved configurations)."""
        if self.moves is not None:
            out = MoveCheck(*self.moves.check(q_a, t_a, q_b, t_b))
            self.rows += out.rows
            return out
        rows0 = self.rows
        if not self.reachable(q_a, q_b, t_b - t_a):
            return MoveCheck(False, False, 0, float("inf"))
        span = float(np.max(np.abs(q_b - q_a)))  # every joint: the chart moves them all
        n = max(1, int(np.ceil(span / np.radians(self.config.max_step_deg))))
        f = np.linspace(0.0, 1.0, n + 1)
        Q, d = self._solve(f, q_a, q_b, t_a, t_b)
        finest = np.radians(self.config.min_step_deg)
        while True:
            if not np.all(np.isfinite(d)) or np.any(d <= 0):
                return MoveCheck(False, True, self.rows - rows0, float(np.min(d)))
            dQ = np.abs(np.diff(Q, axis=0))
            bound = np.zeros(dQ.shape[0])
            for j, r in enumerate(self.radii):  # joint by joint, the kernel's order
                bound += dQ[:, j] * r
            bad = np.flatnonzero(d[:-1] + d[1:] <= bound)
            if bad.size == 0:
                return MoveCheck(True, True, self.rows - rows0, float(np.min(d)))
            stuck = np.any(f[bad + 1] - f[bad] < MIN_FRACTION)  # a jump between IK branches
            if stuck or np.any(dQ[bad].max(axis=1) < finest):
                return MoveCheck(False, True, self.rows - rows0, float(np.min(d)))
            mid = 0.5 * (f[bad] + f[bad + 1])
            Qm, dm = self._solve(mid, q_a, q_b, t_a, t_b)
            order = np.argsort(np.concatenate([f, mid]), kind="stable")
            f = np.concatenate([f, mid])[order]
            Q, d = np.concatenate([Q, Qm])[order], np.concatenate([d, dm])[order]

    def safe(
        self, q_a: NDArray[np.float64], t_a: float, q_b: NDArray[np.float64], t_b: float
    ) -> bool:
        """:meth:`check`'s verdict alone."""
        return self.check(q_a, t_a, q_b, t_b).safe
