"""The compiled control law against the Python law it replaces, and its parts against scipy."""

from __future__ import annotations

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


def _states(scen, ctrl, rng, n):
    """Configurations around the start, a third with a joint 0.02 rad inside a limit.

    Where a link is inside ``d_s``, every other ``q_ref`` lies down the potential's
    gradient: the attraction drives the links in, so the potential's rows bind.
    """
    lo, hi = ctrl.robot.lower, ctrl.robot.upper
    for k in range(n):
        q = np.clip(scen.initial_configuration + rng.normal(0, 0.4, lo.size), lo, hi)
        if k % 3 == 0:
            j = rng.integers(q.size)
            q[j] = lo[j] + 0.02 if k % 2 else hi[j] - 0.02
        q_ref = q + rng.normal(0, 0.5, q.size)
        t = float(rng.uniform(0, scen.path.duration))
        phi = ctrl.field.evaluator.evaluate(q).potentials[0]
        if k % 2 and (phi < 0).any():
            g = ctrl.potential_gradient(ControlState(t, Configuration(ctrl.robot, q)))
            down = -g[phi < 0].sum(axis=0)
            q_ref = q + 2.0 * down / max(np.linalg.norm(down), 1e-12)
        yield q, q_ref, t


def _branches(ctrl, law, state, z, dq):
    """Which parts of the Python law this state uses, and whether the kernel pruned rows.

    Args:
        dq: the Python law's ``(dq_task, dq_null)``.

    Returns:
        (potential rows, joint-limit rows that can bind, the soft programme, pruned,
        a potential row binding: the link's potential falls at its barrier's rate).
    """
    q, (dq_task, dq_null) = np.asarray(state.conf.q), dq
    Jn = ctrl.task.select(state.conf.frame_jacobian(ctrl.robot.hand))
    P = np.eye(q.size) - pinv(Jn) @ Jn
    pot, lim = ctrl.safety_rows(state, P, dq_task), ctrl.joint_limit_rows(state, P, dq_task)
    vm = np.maximum(ctrl.robot.velocity_limit, np.abs(dq_task))
    H, c = ctrl.speed_rows(P, dq_task)
    A = np.vstack([H, pot.A, lim.A])
    b = np.concatenate([c, pot.full()[1], lim.full()[1]])
    fr = K.frames_at(q, law.problem)
    kept = K.potential_rows(q, fr, P, dq_task, vm, law.problem)[0].shape[0]
    G = ctrl.potential_gradient(state)[ctrl.field.evaluator.evaluate(q).potentials[0] < 0]
    slack = G @ (dq_task + dq_null) - pot.rate
    return (
        pot.A.shape[0] > 0,
        bool(np.any(lim.rate >= -vm)),
        least_change(A, b, z) is None,
        kept < pot.A.shape[0],
        bool(np.any(slack < 1e-6 * (1.0 + np.abs(pot.rate)))),
    )


@pytest.mark.parametrize("name", sorted(SCENES))
def test_the_compiled_law_gives_the_python_laws_velocities(name):
    """On 150 states per robot, links inside d_s, joints at their limits, rows in conflict."""
    scen = load_scenario(SCENES[name])
    ctrl = scen.controller("NoPreview")
    law = CompiledLaw(ctrl.field, ctrl.gains)
    rng = np.random.default_rng(7)
    seen = dict.fromkeys(("potential", "limit", "soft", "pruned", "binding"), 0)
    vmax = ctrl.robot.velocity_limit
    for q, q_ref, t in _states(scen, ctrl, rng, 150):
        state = ControlState(t, Configuration(ctrl.robot, q))
        want = ctrl.velocities(state, q_ref, 0.01)
        p_d, R_d, linear = ctrl.feed_forward(t, 0.01)
        got = law.velocities(q, q_ref, (p_d, R_d), linear)
        scale = 1.0 + np.max(np.abs(want[1]))
        assert np.max(np.abs(got[0] - want[0])) <= 1e-9 * (1.0 + np.max(np.abs(want[0])))
        assert np.max(np.abs(got[1] - want[1])) <= 1e-6 * scale, (q, q_ref, t)
        v = ctrl.gains.K_v * ctrl.E * (q_ref - q)
        Jn = ctrl.task.select(state.conf.frame_jacobian(ctrl.robot.hand))
        v = v * null_speed_scale(want[0], (np.eye(q.size) - pinv(Jn) @ Jn) @ v, vmax)
        z = v[ctrl.field.redundant_index]
        for key, hit in zip(seen, _branches(ctrl, law, state, z, want), strict=True):
            seen[key] += hit
    assert min(seen.values()) > 0, seen  # every branch of the law was compared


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
            got = K.potential_gradient(q, links, law.problem)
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
