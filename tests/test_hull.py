"""The link hulls' distance kernel (``kernels/hull.py``) against Coal, brute force and bounds.

On example-robot-data's Panda loaded from ``panda.urdf`` (mesh collision shapes, so
each link is the convex hull of its mesh), against one obstacle of each kind.
"""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
from numba import njit

from multipreview import load_robot
from multipreview.evaluator import link_shapes, make_evaluator
from multipreview.evaluator.base import shape_vertices
from multipreview.evaluator.fast import FastEvaluator, analytic_distances
from multipreview.kernels import control as C
from multipreview.kernels import distance as D
from multipreview.kernels.hull import HullArrays, _hull_support
from multipreview.kernels.kinematics import chain_frames, frames_scratch
from multipreview.potential import MAX_PENETRATION
from multipreview.preview.compiled import CompiledLaw
from multipreview.preview.transition import lipschitz_radii
from multipreview.robot import erd_robot_names
from multipreview.scenario import load_scenario
from multipreview.scene import parse_scene

ROOT = Path(__file__).resolve().parents[1]

TASK = "x y z wy wz"
SHAPES = {
    "box": {"type": "box", "size": [0.2, 0.3, 0.1], "xyz": [0.3, 0.3, 0.3], "rpy": [0.2, 0.3, 0.4]},
    "sphere": {"type": "sphere", "radius": 0.15, "xyz": [0.25, -0.2, 0.5]},
    "capsule": {"type": "capsule", "radius": 0.05, "length": 0.4, "xyz": [-0.3, 0.3, 0.5],
                "rpy": [1.0, 0.3, 0.0]},
    "cylinder": {"type": "cylinder", "radius": 0.1, "length": 1.0, "xyz": [0.5, 0.2, 0.5],
                 "rpy": [0.3, 0.1, 0.0]},
}  # fmt: skip


@pytest.fixture(scope="module")
def hull_panda():
    return load_robot(str(erd_robot_names()["panda"]))


def _scene(*kinds: str):
    shapes = [{"name": k, **SHAPES[k]} for k in kinds]
    return parse_scene({"safety_distance": 0.1, "shapes": shapes}, Path("inline.toml"))


@pytest.mark.parametrize("kind", sorted(SHAPES))
def test_hull_distances_are_coals(hull_panda, kind):
    """Apart: Coal's distance (to 1e-8 m; Coal's tolerance is 1e-10). Touching: the same
    sign, and never above Coal's signed distance (the kernel's value there is a lower
    bound of minus the penetration depth) where Coal's EPA gave an answer."""
    scene = _scene(kind)
    fast = make_evaluator(hull_panda, TASK, scene, "fast")
    assert not fast.coal_pairs and analytic_distances(fast)
    Q = hull_panda.random_configurations(300, np.random.default_rng(7))
    a = fast.evaluate(Q).distances
    b = make_evaluator(hull_panda, TASK, scene, "reference").evaluate(Q).distances
    clear = b > 1e-9
    assert clear.sum() > 100 and (b < 0).sum() > 10, kind  # both cases are exercised
    # Coal's cylinder distances are looser than its others (a review's scratch check
    # against brute force put them near 1e-6 m off; no test here measures it)
    atol = 2e-6 if kind == "cylinder" else 1e-8
    np.testing.assert_allclose(a[clear], b[clear], rtol=0, atol=atol)
    assert np.array_equal(np.sign(a), np.sign(b)), kind
    pen = (b < 0) & (b > -MAX_PENETRATION)  # -MAX_PENETRATION: Coal's EPA failed
    assert np.all(a[pen] <= b[pen] + 1e-9), kind


@njit
def _supports(prob, D_, start):
    """The hill-climbing support vertex of each direction (identity placement)."""
    H = HullArrays(prob.hull_v, prob.hull_nbr_start, prob.hull_nbr, prob.hull_n, prob.hull_c)
    M, t, out = np.eye(3), np.zeros(3), np.empty(D_.shape[0], dtype=np.int64)
    for i in range(D_.shape[0]):
        out[i] = _hull_support(H, start, M, t, D_[i, 0], D_[i, 1], D_[i, 2])[3]
    return out


def test_hull_distances_on_two_threads_are_one_threads(hull_panda):
    """The evaluator's parallel pass carries the hulls (its problem stays a flat tuple of
    arrays: numba's parallel loops take no nested tuple of arrays), the same bits."""
    scene = _scene(*sorted(SHAPES))
    Q = hull_panda.random_configurations(64, np.random.default_rng(9))
    one, two = (FastEvaluator(hull_panda, TASK, scene, threads=t).evaluate(Q) for t in (1, 2))
    assert np.array_equal(one.distances, two.distances) and np.isfinite(one.distances).all()
    assert np.array_equal(one.S, two.S, equal_nan=True)


def test_hill_climbing_finds_the_farthest_vertex(hull_panda):
    """From any start vertex, the support along a direction is the brute-force argmax."""
    prob = make_evaluator(hull_panda, TASK, _scene("box"), "fast").problem
    rng = np.random.default_rng(3)
    dirs = rng.normal(size=(400, 3))
    for hh in range(prob.hull_joint.size):
        v0, v1 = prob.hull_vstart[hh], prob.hull_vstart[hh + 1]
        V = prob.hull_v[v0:v1]
        for start in (v0, v0 + (v1 - v0) // 2, v1 - 1):
            k = _supports(prob, dirs, start)
            assert np.all((k >= v0) & (k < v1))
            values = dirs @ V.T
            got = values[np.arange(dirs.shape[0]), k - v0]
            assert np.all(got >= np.max(values, axis=1) - 1e-15), (hh, start)


@njit
def _pairs(Q, prob):
    """``(N, L)`` link distances as the minimum over every hull-obstacle pair (no culling)."""
    fr, ds = frames_scratch(Q.shape[1]), D.distance_scratch()
    out = np.full((Q.shape[0], prob.hull_link.max() + 1), np.inf)
    for i in range(Q.shape[0]):
        chain_frames(Q[i], prob, fr)
        for hh in range(prob.hull_joint.size):
            for o in range(prob.obs_kind.size):
                d = D._hull_pair(prob, fr.Rw, fr.pw, ds, hh, o)
                out[i, prob.hull_link[hh]] = min(out[i, prob.hull_link[hh]], d)
    return out


def test_skipping_far_obstacles_changes_no_distance(hull_panda):
    """The bounding-ball culling of ``hull_distance`` gives, bit for bit, the minimum over
    every pair; and it does skip pairs (most of the four obstacles are far)."""
    ev = make_evaluator(hull_panda, TASK, _scene(*sorted(SHAPES)), "fast")
    Q = hull_panda.random_configurations(300, np.random.default_rng(8))
    got = ev.evaluate(Q).distances
    want = _pairs(Q, ev.problem)[:, : got.shape[1]]
    assert np.array_equal(got, want)
    prob, fr, ds = ev.problem, frames_scratch(Q.shape[1]), D.distance_scratch()
    skipped = pairs = 0
    for q in Q[:40]:  # hull_distance's rule, replayed: the nearest bound, then in order
        chain_frames(q, prob, fr)
        for hh in range(prob.hull_joint.size):
            bounds = [D._hull_bound(prob, _centre(prob, fr, hh), hh, o) for o in range(4)]
            first = int(np.argmin(bounds))
            best = np.inf
            for o in [first] + [o for o in range(4) if o != first]:
                pairs += 1
                if bounds[o] > 0 and bounds[o] >= best:
                    skipped += 1
                else:
                    best = min(best, D._hull_pair(prob, fr.Rw, fr.pw, ds, hh, o))
    assert skipped > 0.3 * pairs


def _centre(prob, fr, hh):
    j = prob.hull_joint[hh] - 1
    return fr.pw[j] + fr.Rw[j] @ prob.hull_centre[hh]


def test_the_bounding_ball_bound_is_below_coals_distance(hull_panda):
    """``_hull_bound`` (the centre's distance to the obstacle minus the ball's radius) is a
    lower bound of the hull's distance, per pair, against Coal."""
    scene = _scene(*sorted(SHAPES))
    ev = make_evaluator(hull_panda, TASK, scene, "fast")
    shapes, prob = link_shapes(hull_panda), ev.problem
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    data = hull_panda.model.createData()
    fr = frames_scratch(hull_panda.nq)
    for q in hull_panda.random_configurations(40, np.random.default_rng(9)):
        pin.forwardKinematics(hull_panda.model, data, q)
        chain_frames(q, prob, fr)
        for hh, s in enumerate(shapes):
            T = coal.Transform3s(data.oMi[s.joint] * s.placement)
            for o, obs in enumerate(scene.shapes):
                res = coal.DistanceResult()
                d = coal.distance(
                    s.geometry, T, obs.coal_geometry(), coal.Transform3s(obs.placement), req, res
                )
                assert D._hull_bound(prob, _centre(prob, fr, hh), hh, o) <= d + 1e-9


@pytest.mark.parametrize("meshes", ["hulls", "meshes"])
def test_a_hull_link_moves_no_faster_than_the_transition_checks_radii(meshes):
    """``lipschitz_radii`` bound how far a hull's (or a mesh's) vertices move: a step of
    joint j moves none by more than ``r_j |dq_j|`` (the certification of a move rests
    on it). A hull reaches beyond its chain segment: with the capsules' radius (0 for a
    hull or a mesh) the Panda's fifth and sixth joints move vertices farther than that."""
    robot = load_robot(str(erd_robot_names()["panda"]), meshes=meshes)
    r, shapes, model = lipschitz_radii(robot), link_shapes(robot), robot.model
    da, db = model.createData(), model.createData()
    worst = np.zeros(robot.nq)
    for q in robot.random_configurations(30, np.random.default_rng(4)):
        pin.forwardKinematics(model, da, q)
        for j in range(robot.nq):
            dq = np.zeros(q.size)
            dq[j] = 0.01
            pin.forwardKinematics(model, db, q + dq)
            for s in shapes:
                V = shape_vertices(s)
                xa = V @ da.oMi[s.joint].rotation.T + da.oMi[s.joint].translation
                xb = V @ db.oMi[s.joint].rotation.T + db.oMi[s.joint].translation
                moved = np.max(np.linalg.norm(xb - xa, axis=1))
                assert moved <= r[j] * 0.01 + 1e-12, (j, s.name)
                worst[j] = max(worst[j], moved / (r[j] * 0.01))
    assert np.all(worst[:-1] > 0.3)  # not vacuous (the last joint moves no link shape)


def test_a_hulls_reach_is_its_fastest_vertex(hull_panda):
    """``_hull_reach`` of hull hh from joint j is its fastest vertex's speed when joint j
    turns at 1 rad/s (central differences), 0 for a joint beyond its frame."""
    shapes = link_shapes(hull_panda)
    model, data = hull_panda.model, hull_panda.model.createData()

    def vertices(q, s):
        pin.forwardKinematics(model, data, q)
        V = shape_vertices(s)
        return V @ data.oMi[s.joint].rotation.T + data.oMi[s.joint].translation

    ctrl = _hull_scenario().controller("NoPreview")
    law = CompiledLaw(ctrl.field, ctrl.gains).problem
    for q in hull_panda.random_configurations(4, np.random.default_rng(5)):
        fr = C.frames_at(q, law)
        for hh, s in enumerate(shapes):
            for j in range(q.size):
                e = np.zeros(q.size)
                e[j] = 1e-6
                speed = np.max(np.linalg.norm(vertices(q + e, s) - vertices(q - e, s), axis=1))
                assert abs(C._hull_reach(fr, hh, j, law) - speed / 2e-6) <= 1e-6, (hh, j)


def _hull_scenario():
    """``panda-s0-002`` (a generated suite scene) with the Panda's mesh hulls."""
    scen = load_scenario(str(ROOT / "suites" / "generated" / "panda" / "panda-s0-002.toml"))
    return dataclasses.replace(scen, robot_spec=str(erd_robot_names()["panda"]), meshes="hulls")


def test_the_gradient_bound_holds_for_hull_links():
    """``gradient_bound`` is at least ``|G_i| . vm`` of the central differences on the
    Panda's hulls (states on the path, deep ones too), and is NaN (no shortcut) where a
    step may touch: there the hulls' value jumps."""
    from test_compiled_law import _deep_states, _states

    scen = _hull_scenario()
    ctrl = scen.controller("NoPreview")
    law = CompiledLaw(ctrl.field, ctrl.gains)
    vm = ctrl.robot.velocity_limit + 0.5
    rng = np.random.default_rng(12)
    rows = bounded = 0
    for q, _, _ in itertools.chain(_states(scen, ctrl, rng, 60), _deep_states(scen, ctrl, rng, 10)):
        fr = C.frames_at(q, law.problem)
        d, phi = C.distances(fr, law.problem), C.potentials(fr, law.problem)
        G = C.potential_gradient(q, fr, phi < 0, law.problem)
        for i in np.flatnonzero(phi < 0):
            bound = C.gradient_bound(fr, i, d[i], vm, law.problem)
            rows += 1
            if d[i] <= 0.0:
                assert np.isnan(bound)
            bounded += not np.isnan(bound)
            assert not C.bound_implies(-(np.abs(G[i]) @ vm), bound), (q, i)
    assert rows > 10 and bounded > 0, (rows, bounded)
    touching = 0
    for q in ctrl.robot.random_configurations(200, rng):  # links inside an obstacle
        fr = C.frames_at(q, law.problem)
        d = C.distances(fr, law.problem)
        for i in np.flatnonzero(d <= 0.0):
            touching += 1
            assert np.isnan(C.gradient_bound(fr, i, d[i], vm, law.problem)), (q, i)
    assert touching > 5


def test_the_pandas_offset_capsules_stay_inside_the_transition_checks_radii(panda):
    """A capsule keeps its own radius in ``lipschitz_radii``, which assumes it lies along
    its link; the Panda's primitive model has capsules off their chain segments. Every
    capsule point stays within r_j of joint j's axis there (300 random configurations)."""
    r = lipschitz_radii(panda)
    model, data = panda.model, panda.model.createData()
    for q in panda.random_configurations(300, np.random.default_rng(0)):
        pin.forwardKinematics(model, data, q)
        for s in link_shapes(panda):
            g, M = s.geometry, data.oMi[s.joint] * s.placement
            half = getattr(g, "halfLength", 0.0)
            for e in (M.act(np.array([0.0, 0.0, -half])), M.act(np.array([0.0, 0.0, half]))):
                for j in range(s.joint):
                    o, a = data.oMi[j + 1].translation, data.oMi[j + 1].rotation[:, 2]
                    assert np.linalg.norm(np.cross(a, e - o)) + g.radius <= r[j], (s.name, j)
