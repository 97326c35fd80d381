"""The compiled control law against the Python law it replaces, and its parts against scipy."""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import nnls as scipy_nnls

from multipreview.errors import MultipreviewError, ShapeError
from multipreview.kernels import control as K
from multipreview.kinematics import Configuration, pinv
from multipreview.preview import ControlState
from multipreview.preview.base import least_change, null_speed_scale, rows_error
from multipreview.preview.compiled import CompiledLaw, LawStatus, _law_error
from multipreview.scenario import load_scenario
from multipreview.simulation import SimulationConfig, simulate

ROOT = Path(__file__).resolve().parents[1]
SCENES = {
    "pa10-paper": "pa10-paper",
    "planar4": "planar4",
    "panda": str(ROOT / "suites" / "generated" / "panda" / "panda-s0-002.toml"),
}


def _on_path(scen, ctrl, rng, n, spread, near_limit=0.0):
    """``(q, t)`` with the hand on the path at a random ``t``: the redundant joints the
    start's plus noise [rad] (a third of them ``near_limit`` inside a limit when > 0),
    the others solved by the chart; up to ``n`` of them, none in collision (there the
    rows' bounds grow with the penetration, and the two solvers agree to 1e-10 of them,
    not of the velocities; the loop stops before)."""
    red, q0 = ctrl.field.redundant_index, scen.initial_configuration
    lo, hi = ctrl.robot.lower[red], ctrl.robot.upper[red]
    Z = np.clip(q0[red] + rng.normal(0, spread, (n, red.size)), lo, hi)
    if near_limit > 0:
        for k in range(0, n, 3):
            j = rng.integers(red.size)
            Z[k, j] = lo[j] + near_limit if k % 2 else hi[j] - near_limit
    times = rng.uniform(0, scen.path.duration, n)
    for z, t in zip(Z, times, strict=True):
        sol = ctrl.field.configurations(z[None], scen.path.target(float(t)), q0[None])
        if sol.converged[0] and ctrl.field.evaluator.evaluate(sol.Q[0]).S[0] >= 0:
            yield sol.Q[0], float(t)


def _states(scen, ctrl, rng, n):
    """Up to n states with the hand on the path (so the null space has room: off the path,
    the hand part alone saturates the speed limits), a third with a redundant joint
    0.02 rad inside a limit. Where a link is inside ``d_s``, every other ``q_ref`` lies
    down the potential's gradient: the attraction drives the links in."""
    for k, (q, t) in enumerate(_on_path(scen, ctrl, rng, n, 0.6, 0.02)):
        q_ref = q + rng.normal(0, 0.5, q.size)
        phi = ctrl.field.evaluator.evaluate(q).potentials[0]
        if k % 2 and (phi < 0).any():
            q_ref = _down(ctrl, q, t, phi, 2.0)
        yield q, q_ref, t


def _down(ctrl, q, t, phi, step):
    """``q`` moved ``step`` [rad] down the potential of the links inside ``d_s``."""
    g = ctrl.potential_gradient(ControlState(t, Configuration(ctrl.robot, q)))
    down = -g[phi < 0].sum(axis=0)
    return q + step * down / max(np.linalg.norm(down), 1e-12)


def _deep_states(scen, ctrl, rng, count):
    """Up to ``count`` states on the path with a link deep inside ``d_s`` (Phi in
    [-900, -200], no collision), pulled 0.3 rad further in: the barrier's rate at work."""
    found = 0
    for q, t in _on_path(scen, ctrl, rng, 600, 1.5):
        phi = ctrl.field.evaluator.evaluate(q).potentials[0]
        if -900 < phi.min() < -200 and found < count:
            found += 1
            yield q, _down(ctrl, q, t, phi, 0.3), t


def _limit_states(scen, ctrl, rng, n):
    """States on the path with a redundant joint 0.01 rad inside a limit and ``q_ref``
    1 rad beyond it: the attraction against the joint's barrier, where rows conflict."""
    red, lo, hi = ctrl.field.redundant_index, ctrl.robot.lower, ctrl.robot.upper
    for q, t in _on_path(scen, ctrl, rng, n, 0.6, 0.01):
        gaps = np.minimum(q - lo, hi - q)[red]
        j = red[int(np.argmin(gaps))]
        if gaps.min() < 0.05:
            q_ref = q.copy()
            q_ref[j] += -1.0 if q[j] - lo[j] < hi[j] - q[j] else 1.0
            yield q, q_ref, t


def _branches(ctrl, stiffer, law, state, q_ref, dq):
    """Which parts of the Python law this state uses, and whether the kernel pruned rows.

    Args:
        stiffer: the same controller with ``K_s`` 1 % higher.
        dq: the Python law's ``(dq_task, dq_null)``.

    Returns:
        (potential rows, joint-limit rows that can bind, the soft programme, pruned,
        the potential barrier's rate shapes the result: it moves with ``K_s``).
    """
    q, (dq_task, _) = np.asarray(state.conf.q), dq
    Jn = ctrl.task.select(state.conf.frame_jacobian(ctrl.robot.hand))
    P = np.eye(q.size) - pinv(Jn) @ Jn
    v = ctrl.gains.K_v * ctrl.E * (q_ref - q)
    v = v * null_speed_scale(dq_task, P @ v, ctrl.robot.velocity_limit)
    z = v[ctrl.field.redundant_index]
    pot, lim = ctrl.safety_rows(state, P, dq_task), ctrl.joint_limit_rows(state, P, dq_task)
    vm = np.maximum(ctrl.robot.velocity_limit, np.abs(dq_task))
    H, c = ctrl.speed_rows(P, dq_task)
    A = np.vstack([H, pot.A, lim.A])
    b = np.concatenate([c, pot.full()[1], lim.full()[1]])
    fr = K.frames_at(q, law.problem)
    kept = K.potential_rows(q, fr, P, dq_task, vm, law.problem)[0].shape[0]
    moved = stiffer.velocities(state, q_ref, 0.01)[1] - dq[1]
    return (
        pot.A.shape[0] > 0,
        bool(np.any(lim.rate >= -vm)),
        least_change(A, b, z) is None,
        kept < pot.A.shape[0],
        bool(np.max(np.abs(moved)) > 1e-6),
    )


def test_the_compiled_law_gives_the_python_laws_velocities():
    """On the three robots, states with the hand on the path (300 tries each, around the
    start), up to 40 with a link deep inside d_s, and the attraction driving a joint
    into its limit (300 tries): links inside, joints at their limits, rows in conflict,
    the barrier's rate at work; every branch is seen."""
    seen = dict.fromkeys(("potential", "limit", "soft", "pruned", "rate"), 0)
    for name in sorted(SCENES):
        scen = load_scenario(SCENES[name])
        ctrl, stiffer = scen.controller("NoPreview"), scen.controller("NoPreview")
        stiffer.gains = dataclasses.replace(ctrl.gains, K_s=1.01 * ctrl.gains.K_s)
        law = CompiledLaw(ctrl.field, ctrl.gains)
        rng = np.random.default_rng(7)
        states = itertools.chain(
            _states(scen, ctrl, rng, 300),
            _deep_states(scen, ctrl, rng, 40),
            _limit_states(scen, ctrl, rng, 300),
        )
        for q, q_ref, t in states:
            want = _compare(ctrl, law, q, q_ref, t)
            state = ControlState(t, Configuration(ctrl.robot, q))
            hits = _branches(ctrl, stiffer, law, state, q_ref, want)
            for key, hit in zip(seen, hits, strict=True):
                seen[key] += hit
    assert min(seen.values()) > 0, seen  # every branch of the law was compared


def _compare(ctrl, law, q, q_ref, t):
    """Assert the compiled law's velocities are the Python law's; return the latter."""
    want = ctrl.velocities(ControlState(t, Configuration(ctrl.robot, q)), q_ref, 0.01)
    p_d, R_d, linear = ctrl.feed_forward(t, 0.01)
    got = law.velocities(q, q_ref, (p_d, R_d), linear)
    assert np.max(np.abs(got[0] - want[0])) <= 1e-9 * (1.0 + np.max(np.abs(want[0])))
    assert np.max(np.abs(got[1] - want[1])) <= 1e-6 * (1.0 + np.max(np.abs(want[1]))), (q, t)
    return want


def test_nnls_is_scipys():
    """Random non-negative least squares: the residual is unique, the kernel's equals scipy's."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        m, n = rng.integers(2, 9), rng.integers(2, 30)
        E, e = rng.normal(size=(m, n)), rng.normal(size=m)
        u, ok = K.nnls(E, e, 3 * n)
        want, _ = scipy_nnls(E, e)
        assert ok and np.all(u >= 0)
        assert np.allclose(E @ u, E @ want, atol=1e-10)


def test_least_change_is_the_python_one():
    """The nearest point under random rows, and None where the rows cannot all hold."""
    rng = np.random.default_rng(4)
    none = 0
    for _ in range(300):
        k, r = rng.integers(1, 5), rng.integers(1, 12)
        A, b, z = rng.normal(size=(r, k)), rng.normal(size=r), rng.normal(size=k)
        want = least_change(A, b, z)
        got, status = K.least_change(A, b, z)
        if want is None:
            none += 1
            assert status == 1
        else:
            assert status == 0 and np.allclose(got, want, atol=1e-9)
    assert 0 < none < 300


def test_meets_is_least_changes_first_test():
    """``meets`` says z meets every row exactly where each row's normalised miss is at
    most 1e-12 (rows of norm <= 1e-9 ignored); then ``least_change`` returns z itself.
    A NaN or an infinite bound is not met, and ``least_change`` reports the overflow."""
    rng = np.random.default_rng(11)
    met = 0
    for _ in range(400):
        k, r = rng.integers(1, 5), rng.integers(0, 12)
        A, z = rng.normal(size=(r, k)), rng.normal(size=k)
        miss = rng.uniform(-1.0, 0.05, r)  # > 0: the row misses z by that much [normalised]
        miss[np.abs(miss) < 1e-6] = -1e-6
        b = A @ z + miss * np.linalg.norm(A, axis=1)
        A[rng.random(r) < 0.1] = 0.0  # rows least_change drops
        want = bool(np.all((miss <= 0) | ~A.any(axis=1)))
        assert K.meets(A, b, z) == want
        if want:
            met += 1
            x, status = K.least_change(A, b, z)
            assert status == 0 and np.array_equal(x, z)
            assert np.array_equal(least_change(A, b, z), z)
    assert 50 < met < 350, met
    A, z = np.array([[3.0, 4.0]]), np.array([0.2, -0.1])  # |A| = 5
    for miss, want in ((1e-10, False), (5e-13, True), (-1e-10, True)):
        assert K.meets(A, A @ z + 5.0 * miss, z) == want, miss  # the 1e-12 is least_change's
    A, z = np.eye(2), np.zeros(2)
    for bad in (np.nan, np.inf):
        b = np.array([-1.0, bad])
        assert not K.meets(A, b, z) and K.least_change(A, b, z)[1] == K.LAW_OVERFLOW


def _chain(name, prismatic):
    """``(scenario, law problem)`` of a SCENES entry; with ``prismatic`` its second joint
    made to slide along its axis [m] (no shipped arm has a prismatic joint)."""
    scen = load_scenario(SCENES[name])
    ctrl = scen.controller("NoPreview")
    prob = CompiledLaw(ctrl.field, ctrl.gains).problem
    if prismatic:
        prob = prob._replace(prismatic=np.arange(scen.robot.nq) == 1)
    return scen, prob


def _anywhere(scen, rng, count):
    """``(count, nq)`` configurations drawn within the joint limits (clipped to +-3)."""
    lo, hi = np.maximum(scen.robot.lower, -3), np.minimum(scen.robot.upper, 3)
    return rng.uniform(lo, hi, (count, scen.robot.nq))


def _capsule_ends(q, cc, prob):
    """The world positions [m] of capsule cc's two ends at q."""
    fr = K.frames_at(q, prob)
    f = prob.cap_joint[cc] - 1
    return [fr.pw[f] + fr.Rw[f] @ e[cc] for e in (prob.cap_a, prob.cap_b)]


def test_the_gradients_steps_are_the_whole_chains_central_differences():
    """``potential_gradient`` (frames recomputed from the stepped joint on) equals, bit for
    bit, central differences of the link potentials with the whole chain's kinematics at
    ``q +- h e_j``, for random sets of links; also with a prismatic joint (whose frame's
    origin moves with it), on the three robots."""
    for name, prismatic in itertools.product(sorted(SCENES), (False, True)):
        scen, prob = _chain(name, prismatic)
        n, rng = scen.robot.nq, np.random.default_rng(14)
        for q in _anywhere(scen, rng, 8):
            links = rng.random(prob.n_links) < 0.6
            got = K.potential_gradient(q, K.frames_at(q, prob), links, prob)
            want = np.zeros_like(got)
            for j in range(n):
                for sign in (1.0, -1.0):
                    x = q.copy()
                    x[j] += sign * prob.h
                    want[:, j] += sign * K.potentials(K.frames_at(x, prob), prob)
            want = np.where(links[:, None], want, 0.0) / (2.0 * prob.h)
            assert np.array_equal(got, want), (name, prismatic, q)


def test_a_capsules_reach_is_its_ends_top_speed():
    """``_reach`` of capsule cc from joint j is the larger speed of its two ends [m/s]
    when joint j moves at 1 rad/s (central differences of the ends' positions), 0 for a
    joint beyond the capsule's frame; on the three robots at random configurations, and
    on each with its second joint made prismatic (no shipped arm has one)."""
    for name, prismatic in itertools.product(sorted(SCENES), (False, True)):
        scen, prob = _chain(name, prismatic)
        n, rng = scen.robot.nq, np.random.default_rng(13)

        for q in _anywhere(scen, rng, 5):
            fr = K.frames_at(q, prob)
            for cc in range(prob.cap_joint.size):
                for j in range(n):
                    step = np.zeros(n)
                    step[j] = 1e-6
                    speed = max(
                        np.linalg.norm(a - b) / 2e-6
                        for a, b in zip(
                            _capsule_ends(q + step, cc, prob),
                            _capsule_ends(q - step, cc, prob),
                            strict=True,
                        )
                    )
                    assert abs(K._reach(fr, cc, j, prob) - speed) <= 1e-6, (name, cc, j)


def test_the_gradient_bound_holds_and_spares_rows_their_gradient():
    """``gradient_bound`` (with ``bound_implies``' margin for rounding) is at least
    ``|G_i| . vm`` of the central differences, on every link inside ``d_s`` of the three
    robots' states (deep ones too; at its tightest 1.15 times it, 2026-12-15), and on
    the PA10 and the Panda it shows many of the rows the speed limits imply without
    their gradient."""
    for name in sorted(SCENES):
        scen = load_scenario(SCENES[name])
        ctrl = scen.controller("NoPreview")
        law = CompiledLaw(ctrl.field, ctrl.gains)
        vm = ctrl.robot.velocity_limit + 0.5  # as max(vmax, |dq_task|) can be
        rng = np.random.default_rng(12)
        states = itertools.chain(_states(scen, ctrl, rng, 150), _deep_states(scen, ctrl, rng, 20))
        rows = implied = spared = 0
        for q, _, _ in states:
            fr = K.frames_at(q, law.problem)
            d, phi = K.distances(fr, law.problem), K.potentials(fr, law.problem)
            G = K.potential_gradient(q, fr, phi < 0, law.problem)
            for i in np.flatnonzero(phi < 0):
                bound = K.gradient_bound(fr, i, d[i], vm, law.problem)
                fd = np.abs(G[i]) @ vm
                assert not K.bound_implies(-fd, bound), (name, q, i)  # with its margin
                rate = -ctrl.gains.K_s * (phi[i] - ctrl.gains.barrier_potential())
                rows += 1
                implied += rate < -fd
                spared += K.bound_implies(rate, bound)
        assert rows > 10, (name, rows)
        if name != "planar4":  # pa10-paper: 9 of 17 spared, the Panda 28 of 43 (2026-12-15)
            assert spared > 0.3 * implied > 0, (name, rows, implied, spared)


def test_pinv_is_the_kinematics_one_also_near_a_singularity():
    rng = np.random.default_rng(5)
    for _ in range(100):
        J = rng.normal(size=(5, 7))
        assert np.allclose(K._pinv(J), pinv(J), atol=1e-10)
    for gap in (0.0, 1e-7):  # rank 4, and sigma_min ~ 1e-7: the normal equations lose it all
        J[4] = J[3] + gap * rng.normal(size=7)
        want = pinv(J)
        assert np.max(np.abs(K._pinv(J) - want)) <= 1e-8 * np.max(np.abs(want)), gap


def test_the_gradient_of_the_links_inside_is_the_python_one():
    """Central differences on the kernel's distances, joints beyond a link's capsules skipped;
    the rows the speed limits imply are left out, and no others (pa10-paper, planar4)."""
    compared, near = 0, 0
    for name in ("pa10-paper", "planar4"):
        scen = load_scenario(SCENES[name])
        ctrl = scen.controller("NoPreview")
        law = CompiledLaw(ctrl.field, ctrl.gains)
        vmax, n = ctrl.robot.velocity_limit, scen.robot.nq
        for q, _, t in _states(scen, ctrl, np.random.default_rng(8), 150):
            phi = ctrl.field.evaluator.evaluate(q).potentials[0]
            links = phi < 0
            want = ctrl.potential_gradient(ControlState(t, Configuration(ctrl.robot, q)))
            got = K.potential_gradient(q, K.frames_at(q, law.problem), links, law.problem)
            assert np.array_equal(got[links], want[links]) and not got[~links].any()
            compared += int(links.sum())
            rate = -ctrl.gains.K_s * (phi[links] - ctrl.gains.barrier_potential())
            bound = np.abs(want[links]) @ vmax
            fr = K.frames_at(q, law.problem)
            rows = K.potential_rows(q, fr, np.eye(n), np.zeros(n), vmax, law.problem)
            kept = rows[0].shape[0]
            assert kept == int(np.count_nonzero(rate >= -bound))
            near += int(np.count_nonzero((rate < -0.5 * bound) & (rate >= -bound)))
    assert compared > 40 and near > 0, (compared, near)


def test_a_split_run_with_the_compiled_law_is_the_python_laws():
    scen = load_scenario("planar4")
    runs = [
        simulate(
            scen,
            scen.controller(f"SplitPreview@split.delay=3@split.law={law}"),
            SimulationConfig(duration=0.6),
        )
        for law in ("compiled", "python")
    ]
    assert runs[0].t.size == runs[1].t.size
    assert np.max(np.abs(runs[0].q - runs[1].q)) < 1e-9


def test_a_hand_part_that_is_not_finite_is_a_shape_error():
    scen = load_scenario("planar4")
    ctrl = scen.controller("NoPreview")
    law = CompiledLaw(ctrl.field, ctrl.gains)
    q = scen.initial_configuration
    p_d, R_d, _ = ctrl.feed_forward(0.0, 0.01)
    with pytest.raises(ShapeError, match="hand part of the joint velocities is not finite"):
        law.velocities(q, q, (p_d, R_d), np.array([np.nan, 0.0, 0.0]), ("X", 0.0))


def test_rows_that_are_not_finite_are_named_as_the_python_law_names_them():
    """A projector of NaN: the kernel flags the speed rows, the message is the Python law's."""
    scen = load_scenario("planar4")
    ctrl = scen.controller("NoPreview")
    law = CompiledLaw(ctrl.field, ctrl.gains)
    q, n = scen.initial_configuration, scen.robot.nq
    assert not (ctrl.field.evaluator.evaluate(q).potentials < 0).any()  # no potential rows
    fr, P = K.frames_at(q, law.problem), np.full((n, n), np.nan)
    _, status = K.barrier_change(q, fr, np.zeros(n), P, np.zeros(n), law.problem)
    assert LawStatus(status) == LawStatus.SPEED  # the joint-limit rows left out: far from limits
    got = _law_error(LawStatus(status), ("X", 1.0), np.ones(n))
    assert str(got) == str(rows_error("X", 1.0, ["speed"], np.ones(n)))
    both = _law_error(LawStatus.POTENTIAL | LawStatus.JOINT_LIMIT, ("X", 1.0), np.ones(n))
    assert str(both) == str(rows_error("X", 1.0, ["potential", "joint limit"], np.ones(n)))


def test_the_compiled_law_needs_closed_form_distances():
    scen = load_scenario("planar4")
    with pytest.raises(MultipreviewError, match="'fast' evaluator backend"):
        CompiledLaw(scen.field("reference"), scen.controller("NoPreview").gains)


def test_the_compiled_law_refuses_a_pair_left_to_coal(tmp_path):
    """A mesh obstacle's distances come from Coal: the law names the pair."""
    from multipreview.evaluator import make_evaluator
    from multipreview.field import ChartField
    from multipreview.scene import scene_from_text

    facets = [((0, 0, 0), (1, 0, 0), (0, 1, 0)), ((0, 0, 0), (0, 0, 1), (1, 0, 0))]
    facets += [((0, 0, 0), (0, 1, 0), (0, 0, 1)), ((1, 0, 0), (0, 0, 1), (0, 1, 0))]
    stl = "solid t\n" + "".join(
        "facet normal 0 0 0\nouter loop\n"
        + "".join(f"vertex {x} {y} {z}\n" for x, y, z in f)
        + "endloop\nendfacet\n"
        for f in facets
    )
    (tmp_path / "tetra.stl").write_text(stl + "endsolid t\n")
    scene = scene_from_text(
        'name = "m"\nsafety_distance = 0.08\n[[shapes]]\nname = "part"\ntype = "mesh"\n'
        'file = "tetra.stl"\nxyz = [0.5, 0.5, 0.0]\n',
        tmp_path / "scene.toml",
    )
    scen = load_scenario("planar4")
    field = ChartField(scen.chart(), make_evaluator(scen.robot, scen.task, scene, "fast"))
    with pytest.raises(MultipreviewError, match="against obstacle 'part' is left to Coal"):
        CompiledLaw(field, scen.controller("NoPreview").gains)


@pytest.mark.parametrize(
    "scene", ["pa10-paper", str(ROOT / "suites" / "generated" / "pa10" / "pa10-s0-008.toml")]
)
def test_the_step_with_the_feed_forward_in_the_kernel_is_the_two_calls_to_the_bit(scene):
    """``CompiledLaw.step`` (the path's secant in the kernel) against ``feed_forward`` in
    Python and ``velocities``: a line path, and segments with an arc; at the ends of the
    path too (held there)."""
    scen = load_scenario(scene)
    ctrl = scen.controller("NoPreview")
    law = CompiledLaw(ctrl.field, ctrl.gains, scen.path.table())
    rng, T, compared = np.random.default_rng(11), scen.path.duration, 0
    for q, q_ref, t in _states(scen, ctrl, rng, 60):
        for tt in (t, 0.0, T - 0.004, T):
            p_d, R_d, linear = ctrl.feed_forward(tt, 0.01)
            want = law.velocities(q, q_ref, (p_d, R_d), linear)
            got = law.step(q, q_ref, tt, 0.01)
            assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True)), (q, tt)
            compared += 1
    assert compared >= 40


def test_the_step_needs_the_paths_table():
    scen = load_scenario("planar4")
    ctrl = scen.controller("NoPreview")
    law = CompiledLaw(ctrl.field, ctrl.gains)
    q = scen.initial_configuration
    with pytest.raises(MultipreviewError, match="needs the path's kernel table"):
        law.step(q, q, 0.0, 0.01)


def test_the_step_takes_any_float_vector_as_velocities_does_and_pickles():
    """A strided view, float32 and a list give the float64 contiguous call's velocities
    (one kernel signature: nothing compiles in a control loop); a pickled law steps alike."""
    import pickle

    scen = load_scenario("pa10-paper")
    ctrl = scen.controller("NoPreview")
    law = CompiledLaw(ctrl.field, ctrl.gains, scen.path.table())
    q = scen.initial_configuration
    q_ref = q + 0.1
    want = law.step(q, q_ref, 0.3, 0.01)
    strided = np.stack([q, q], axis=1)[:, 0]
    assert not strided.flags.c_contiguous
    for qq in (strided, q.tolist()):
        got = law.step(qq, q_ref, 0.3, 0.01)
        assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))
    q32 = q.astype(np.float32)
    got = law.step(q32, q_ref, 0.3, 0.01)
    p_d, R_d, linear = ctrl.feed_forward(0.3, 0.01)
    also = law.velocities(q32, q_ref, (p_d, R_d), linear)
    assert all(np.array_equal(g, w) for g, w in zip(got, also, strict=True))
    again = pickle.loads(pickle.dumps(law))
    got = again.step(q, q_ref, 0.3, 0.01)
    assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))
