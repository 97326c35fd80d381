"""The control law's guards: the secant feed-forward, the barriers and their programme.

The first two were found on the generated PA10 suite, where NoPreview lost the hand (error > 1 mm)
on 4 of 25 feasible scenes that pink and mink completed; the scenes below are two of them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from multipreview.preview import Gains
from multipreview.scenario import load_scenario
from multipreview.simulation import simulate

SUITE = Path(__file__).resolve().parents[1] / "suites" / "generated" / "pa10"


def _run(name: str, controller: str = "NoPreview"):
    scen = load_scenario(str(SUITE / f"{name}.toml"))
    return simulate(scen, scen.controller(controller))


def test_the_hand_turns_a_corner_of_the_path_without_lag():
    """pa10-s0-013: a line then an arc, the tangent jumps at the corner.

    With the tangent as feed-forward the hand lagged |jump| / K_p there (1.10 mm,
    measured); the secant over the period leaves the servo's own error only.
    """
    run = _run("pa10-s0-013")
    assert run.summary()["completed"], run.events
    assert float(np.max(run.hand_error)) < 1e-4


def test_the_joint_limit_barrier_keeps_the_hand_on_the_path():
    """pa10-s0-000: the hand's motion drives S1 into its limit within 0.2 s."""
    run = _run("pa10-s0-000")
    kinds = [e["kind"] for e in run.events]
    assert "joint_limit" not in kinds and run.summary()["completed"], run.events
    limits = load_scenario(str(SUITE / "pa10-s0-000.toml")).robot
    gap = np.minimum(run.q - limits.lower, limits.upper - run.q).min()
    assert gap > 0.0
    off = _run("pa10-s0-000", "NoPreview@controller.K_l=0")
    assert "joint_limit" in [e["kind"] for e in off.events]  # without it: clipped
    assert float(np.max(off.hand_error)) > 1e-3


@pytest.mark.parametrize("bad", [{"K_l": -1.0}, {"limit_margin": 0.6}])
def test_joint_limit_gains_are_checked(bad):
    with pytest.raises(Exception, match=next(iter(bad))):
        Gains(**bad)


@pytest.mark.parametrize("side", ["lower", "upper"])
def test_the_joint_limit_barrier_holds_its_condition_at_either_limit(side):
    """A joint in the band, the hand part driving it into its limit: after the barrier
    its gap closes no faster than ``K_l (g - limit_margin)``."""
    from multipreview.kinematics import Configuration, pinv
    from multipreview.preview import ControlState

    scen = load_scenario("pa10-paper")
    ctrl = scen.controller("NoPreview")
    robot, g = scen.robot, ctrl.gains
    j = int(ctrl.field.redundant_index[0])
    q = scen.initial_configuration.copy()
    gap = 0.3 * g.limit_margin
    q[j] = robot.lower[j] + gap if side == "lower" else robot.upper[j] - gap
    conf = Configuration(robot, q)
    Jn = ctrl.task.select(conf.frame_jacobian(robot.hand))
    P = np.eye(robot.nq) - pinv(Jn) @ Jn
    sign = 1.0 if side == "lower" else -1.0
    dq_task = np.zeros(robot.nq)
    dq_task[j] = -sign * 0.5  # into the limit at 0.5 rad/s
    assert _outside_d_s(ctrl, q)  # only the joint-limit rows act
    v = ctrl.barriers(ControlState(0.0, conf), np.zeros(robot.nq), P, dq_task)
    rate = sign * (dq_task[j] + P[j] @ v)  # dg/dt
    assert rate >= -g.K_l * (gap - g.limit_margin) - 1e-9
    assert rate > 0  # inside the band it pushes the joint back out


def _slsqp_least_change(A, b, z):
    """The nearest point to z with A x >= b, by scipy's SLSQP (a general NLP solver)."""
    from scipy.optimize import minimize

    res = minimize(
        lambda y: 0.5 * np.sum((y - z) ** 2), z, jac=lambda y: y - z, method="SLSQP",
        constraints=[{"type": "ineq", "fun": lambda y: A @ y - b, "jac": lambda y: A}],
        options={"ftol": 1e-14, "maxiter": 500},
    )  # fmt: skip
    return res.x


def test_least_change_is_the_nearest_point_that_meets_every_row():
    """The least-distance correction against SLSQP, on feasible random rows."""
    from multipreview.preview.base import least_change

    rng = np.random.default_rng(4)
    for _ in range(200):
        k, r = int(rng.integers(1, 4)), int(rng.integers(1, 5))
        A, z = rng.normal(size=(r, k)), rng.normal(size=k)
        b = A @ rng.normal(size=k) - rng.uniform(0, 0.5, r)  # feasible: a point meets all
        x = least_change(A, b, z)
        assert np.all(A @ x >= b - 1e-8)
        assert np.allclose(x, _slsqp_least_change(A, b, z), atol=1e-6)


def test_two_joints_near_their_limits_both_keep_their_condition():
    """Two joints in the band, the hand part driving both into their limits (random PA10
    cases): one correction for both holds both conditions. Corrected one after the other
    (the law before 2026-12-14), the second undid the first in about a third of cases;
    on the Panda (panda-s0-017) that drove joint 3 into its limit and lost the hand."""
    from multipreview.kinematics import Configuration, pinv
    from multipreview.preview import ControlState

    scen = load_scenario("pa10-paper")
    ctrl = scen.controller("NoPreview")
    robot, g = scen.robot, ctrl.gains
    rng = np.random.default_rng(0)
    held = 0
    for _ in range(150):
        q = rng.uniform(robot.lower + 0.3, robot.upper - 0.3)
        pair = rng.choice(robot.nq, 2, replace=False)
        side = rng.choice([-1.0, 1.0], 2)  # +1: at the lower limit
        gap = rng.uniform(0.2, 0.9, 2) * g.limit_margin
        q[pair] = np.where(side > 0, robot.lower[pair] + gap, robot.upper[pair] - gap)
        conf = Configuration(robot, q)
        Jn = ctrl.task.select(conf.frame_jacobian(robot.hand))
        P = np.eye(robot.nq) - pinv(Jn) @ Jn
        dq_task = np.zeros(robot.nq)
        dq_task[pair] = -side * rng.uniform(0.1, 0.5, 2)
        sign = np.where(q - robot.lower <= robot.upper - q, 1.0, -1.0)  # every joint's
        need = -g.K_l * (np.minimum(q - robot.lower, robot.upper - q) - g.limit_margin)
        Pz = P[:, ctrl.field.redundant_index]
        vmax = np.maximum(robot.velocity_limit, np.abs(dq_task))
        A = np.vstack([sign[:, None] * Pz, Pz, -Pz])  # and the speed limits
        b = np.concatenate([need - sign * dq_task, -vmax - dq_task, dq_task - vmax])
        z = _slsqp_least_change(A, b, np.zeros(A.shape[1]))
        if np.any(A @ z < b - 1e-7) or not _outside_d_s(ctrl, q):
            continue  # no null-space motion meets them all, or the potential's rows act
        v = ctrl.barriers(ControlState(0.0, conf), np.zeros(robot.nq), P, dq_task)
        rate = sign * (dq_task + P @ v)
        assert np.all(rate >= need - 1e-7), (pair, rate, need)
        held += 1
    assert held >= 20


def _outside_d_s(ctrl, q) -> bool:
    """No link inside the safety distance at q: the potential has no barrier rows."""
    return bool(np.all(ctrl.field.evaluator.evaluate(q).potentials >= 0))


def test_soft_change_keeps_the_hard_rows_and_meets_what_it_can():
    """Random soft levels under a box: the box always holds; every row holds whenever
    they all can (the exact correction); else a row of weight 1e3 misses under 1 % of
    what it asks beyond the box's own point, where a conflicting one of weight 1 gives
    way."""
    from multipreview.preview.base import GIVE, least_change, soft_change

    rng = np.random.default_rng(7)
    for _ in range(200):
        k = int(rng.integers(1, 4))
        box = np.vstack([np.eye(k), -np.eye(k)]), -np.ones(2 * k)  # |x_i| <= 1
        a = rng.normal(size=k)
        a /= np.linalg.norm(a)
        hi = (a[None], np.array([rng.uniform(0, 0.8)]), 1e3)  # holdable in the box
        lo = (-a[None], np.array([rng.uniform(-1, 1)]), 1.0)  # may conflict with it
        z = rng.normal(size=k)
        x = soft_change(box, [hi, lo], z)
        assert np.all(box[0] @ x >= box[1] - 1e-8)
        rows = np.vstack([box[0], hi[0], lo[0]]), np.concatenate([box[1], hi[1], lo[1]])
        full = least_change(*rows, z)
        if full is not None:
            assert np.allclose(x, full)
        else:  # the heavy row nearly holds; the light one gives way
            x0 = least_change(*box, z)
            need = hi[1][0] - min(hi[1][0], float(hi[0][0] @ x0))
            miss = max(0.0, float(hi[1][0] - hi[0][0] @ x))
            assert miss <= 1e-2 * (need + GIVE)


def test_one_hopeless_row_does_not_switch_off_its_neighbours():
    """A row the null space can hardly move (1e-6 x1 >= 1) beside an easy one (x0 >= 0.5),
    in one level: the easy one still holds (a relaxation per level dropped both)."""
    from multipreview.preview.base import soft_change

    box = np.vstack([np.eye(2), -np.eye(2)]), -np.ones(4)
    level = (np.array([[1.0, 0.0], [0.0, 1e-6]]), np.array([0.5, 1.0]), 1e3)
    x = soft_change(box, [level], np.array([-1.0, 0.0]))
    assert x[0] >= 0.5 - 1e-5 and np.all(np.abs(x) <= 1 + 1e-9)


def test_the_null_space_part_never_needs_the_speed_limiter():
    """Random PA10 states near the pa10-paper workpiece and near joint limits, random
    attractions: hand part + corrected null-space part stay within the speed limits
    (two nearly opposite barrier rows once asked for a huge v, pa10-s0-044)."""
    from multipreview.kinematics import Configuration, pinv
    from multipreview.preview import ControlState

    scen = load_scenario("pa10-paper")
    ctrl = scen.controller("NoPreview")
    robot, red = scen.robot, ctrl.field.redundant_index
    rng = np.random.default_rng(1)
    q0 = scen.initial_configuration
    for _ in range(40):
        q = np.clip(q0 + rng.normal(scale=0.3, size=robot.nq), robot.lower, robot.upper)
        conf = Configuration(robot, q)
        Jn = ctrl.task.select(conf.frame_jacobian(robot.hand))
        P = np.eye(robot.nq) - pinv(Jn) @ Jn
        dq_task = rng.normal(scale=0.3, size=robot.nq)
        v = np.zeros(robot.nq)
        v[red] = rng.normal(scale=3.0, size=red.size)
        out = ctrl.barriers(ControlState(0.0, conf), v, P, dq_task)
        limit = np.maximum(robot.velocity_limit, np.abs(dq_task))
        assert np.all(np.abs(dq_task + P @ out) <= limit + 1e-7)


def test_links_near_the_scene_each_keep_their_barrier():
    """planar4-s0-037: links 2 and 3 both within d_s, near a straight pair of solved
    links (the chart singular). A barrier on the worst link alone pushed the other in
    (the worst alternated each period), and the chart's gradient flipped sign there;
    rows per link on the evaluator's gradient complete the scene."""
    run = _run_generated("planar4", "planar4-s0-037")
    assert run.summary()["completed"], run.events
    assert float(np.min(run.distances)) > 0.0


def _run_generated(robot: str, name: str, controller: str = "NoPreview"):
    path = SUITE.parent / robot / f"{name}.toml"
    scen = load_scenario(str(path))
    return simulate(scen, scen.controller(controller))


def test_a_links_push_back_does_not_drive_a_joint_into_its_limit():
    """pa10-s0-026: links deep inside d_s are pushed back out while S3 nears its limit,
    and the two conflict. Ranked above the joint's own barrier, the push drove S3 into
    its limit at 7.96 s and the hand left the path (19 mm); weighted below it, the run
    completes."""
    run = _run("pa10-s0-026")
    assert "joint_limit" not in [e["kind"] for e in run.events], run.events
    assert run.summary()["completed"]


def _law_with_rows(pot, lim):
    """pa10-paper's NoPreview with the barrier rows given (the programme under test)."""
    from multipreview.preview import NoPreview

    class Rows(NoPreview):
        def safety_rows(self, state, P, dq_task):
            return pot

        def joint_limit_rows(self, state, P, dq_task):
            return lim

    scen = load_scenario("pa10-paper")
    base = scen.controller("NoPreview")
    return Rows(base.path, base.field, base.gains), scen


def _null_velocity(pot, lim):
    """``v_z`` after :meth:`barriers` from v = 0, hand part 0, at pa10-paper's q(0)."""
    from multipreview.kinematics import Configuration, pinv
    from multipreview.preview import ControlState

    ctrl, scen = _law_with_rows(pot, lim)
    conf = Configuration(scen.robot, scen.initial_configuration)
    Jn = ctrl.task.select(conf.frame_jacobian(scen.robot.hand))
    P = np.eye(scen.robot.nq) - pinv(Jn) @ Jn
    zero = np.zeros(scen.robot.nq)
    return ctrl.barriers(ControlState(0.0, conf), zero, P, zero)[ctrl.field.redundant_index]


def test_a_joint_at_its_band_outranks_a_links_push_back_out():
    """A link below its margin asks to be pushed out along +z1 (rate 0.5); a joint at its
    band's edge forbids +z1. The push gives way: the joint's "no further in" holds (to
    1e-2). With the push ranked like a link's "no further in" (hold = full), the joint
    gives way instead and this fails."""
    from multipreview.preview.base import BarrierRows

    e1 = np.array([[1.0, 0.0]])
    pot = BarrierRows(e1, np.array([0.5]), np.zeros(1))
    lim = BarrierRows(-e1, np.array([0.0]), np.zeros(1))
    assert _null_velocity(pot, lim)[0] < 1e-2


def test_a_link_going_further_in_outranks_a_joints_limit():
    """The hand's motion drives a link in (its rate -0.3, the barrier at 0), and only +z1
    stops it, which a joint at its band's edge forbids: the link wins, z1 near 0.3."""
    from multipreview.preview.base import BarrierRows

    e1 = np.array([[1.0, 0.0]])
    pot = BarrierRows(e1, np.array([0.0]), np.array([-0.3]))
    lim = BarrierRows(-e1, np.array([0.0]), np.zeros(1))
    assert _null_velocity(pot, lim)[0] > 0.25


def test_an_attraction_beyond_the_speed_limits_keeps_its_direction():
    """No barrier rows but the speed limits (K_s = K_l = 0), a reference 3 rad away: the
    null-space velocity is the attraction scaled onto the limits, not a projection that
    turns it."""
    from multipreview.kinematics import Configuration, pinv
    from multipreview.preview import ControlOutput, ControlState, Gains, NoPreview

    scen = load_scenario("pa10-paper")
    base = scen.controller("NoPreview")
    offset = np.zeros(scen.robot.nq)
    offset[base.field.redundant_index] = [3.0, -2.0]

    class Far(NoPreview):
        def reference(self, state):
            return ControlOutput(np.asarray(state.conf.q) + offset)

    ctrl = Far(base.path, base.field, Gains(K_s=0.0, K_l=0.0))
    conf = Configuration(scen.robot, scen.initial_configuration)
    out = ctrl.step_state(ControlState(0.0, conf))
    Jn = ctrl.task.select(conf.frame_jacobian(scen.robot.hand))
    attraction = (np.eye(scen.robot.nq) - pinv(Jn) @ Jn) @ offset
    cos = out.dq_null @ attraction / (np.linalg.norm(out.dq_null) * np.linalg.norm(attraction))
    assert cos > 1 - 1e-9
    vmax = scen.robot.velocity_limit
    assert np.all(np.abs(out.dq) <= vmax + 1e-9) and np.any(np.abs(out.dq) > vmax - 1e-6)
