"""Robust preview control: transition checks, candidates, blends, the safety term, the plan."""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import numpy as np
import pytest

from helpers import blocked_planar_scenario
from multipreview.errors import MultipreviewError
from multipreview.ga import Peak
from multipreview.kernels.planning import dp_step
from multipreview.kinematics import Configuration
from multipreview.preview import (
    Controller,
    ControlOutput,
    ControlState,
    Gains,
    GlobalReference,
    MultiPreview,
    PreviewConfig,
)
from multipreview.preview.global_reference import GlobalConfig, plan_global, stage_times
from multipreview.preview.multi_preview import unique_shapes
from multipreview.preview.transition import TransitionCheck, TransitionConfig
from multipreview.scenario import load_scenario
from multipreview.simulation import SimulationConfig, simulate

SUITE = Path(__file__).resolve().parents[1] / "suites" / "generated"


@pytest.fixture(scope="module")
def paper():
    scen = load_scenario("pa10-paper")
    ctrl = scen.controller("MultiPreview")
    assert isinstance(ctrl, MultiPreview)
    q = scen.initial_configuration
    ctrl.reset(q, 0.0)
    state = ControlState(0.0, Configuration(scen.robot, q))
    return scen, ctrl, state, ctrl.stages(state)


def three_point_check(ctrl, q_a, t_a, q_b, t_b):
    """The check before: S > 0 at 3 fixed points of the straight move, linear times."""
    if not ctrl.transitions.reachable(q_a, q_b, t_b - t_a):
        return False
    red = ctrl.field.redundant_index
    f = np.array([0.25, 0.5, 0.75])[:, None]
    Q0 = q_a + f * (q_b - q_a)
    targets = [ctrl.path.target(t_a + x * (t_b - t_a)) for x in f[:, 0]]
    res = ctrl._field.solve(Q0[:, red], targets, Q0)
    return bool(np.all(res.S > 0))


def moves(scen, ctrl, state, stages):
    """Reachable moves from the arm to the first GA's living individuals and between stages."""
    q = np.asarray(state.conf.q)
    P = ctrl.gas[0].population
    out = [(q, 0.0, P.Q[i], stages[0].t) for i in np.flatnonzero(P.S > 0)]
    for s0, s1 in itertools.pairwise(stages):
        out += [(a.q, s0.t, b.q, s1.t) for a in s0.candidates for b in s1.candidates]
    return [m for m in out if ctrl.transitions.reachable(m[0], m[2], m[3] - m[1])]


def test_certified_check_rejects_a_colliding_move_the_three_point_check_accepts(paper):
    scen, ctrl, state, stages = paper
    fractions = np.linspace(0.0, 1.0, 201)
    # first points 90 degrees apart: only the certification can find what lies between
    coarse = TransitionCheck(ctrl._field, ctrl.path, ctrl.gains.K_v, TransitionConfig(90.0))
    found = 0
    for q_a, t_a, q_b, t_b in moves(scen, ctrl, state, stages):
        brute = bool(np.all(ctrl.transitions.distances_along(q_a, t_a, q_b, t_b, fractions) > 0))
        new = ctrl.transitions.safe(q_a, t_a, q_b, t_b)
        assert brute or not new  # conservative: certified safe => safe at 201 points
        assert brute or not coarse.safe(q_a, t_a, q_b, t_b)
        if three_point_check(ctrl, q_a, t_a, q_b, t_b) and not brute:
            found += 1
            assert not new
    assert found >= 1  # the old check let at least one colliding move through


def test_candidates_are_distinct_shapes_with_the_arm_s_basin_first(paper):
    scen, ctrl, state, stages = paper
    q = np.asarray(state.conf.q)
    red = ctrl.field.redundant_index
    for stage in stages:
        assert stage.kinds[0] == "own" and stage.candidates[0].S > 0
        assert all(c.S > 0 for c in stage.candidates)
        tips = [Configuration(scen.robot, c.q).tip_positions() for c in stage.candidates]
        for i in range(len(tips)):
            for j in range(i):
                assert np.max(np.linalg.norm(tips[i] - tips[j], axis=1)) > 0.02
    # the own basin at t + T is the climb from the arm itself, within reach
    own = stages[0].candidates[0]
    arm = Peak(q[red].copy(), q.copy(), -np.inf)
    climbed = ctrl.gas[0].climb(arm, ctrl.path.target(stages[0].t), h=0.02)
    assert np.array_equal(climbed.z, own.z) and climbed.S == own.S
    assert np.all(np.abs(own.q - q) <= ctrl.reach + 1e-12)


def test_a_stage_with_no_safe_candidate_is_empty_not_an_error(paper, monkeypatch):
    """Every future target out of reach: no candidate has S > 0, the stages are empty."""
    scen, _, state, _ = paper
    ctrl = scen.controller("MultiPreview")
    ctrl.prepare(state)
    far = ctrl.path.target(0.0)
    far = type(far)(far.position + 50.0, far.rotation)

    class FarPath:  # the path, with every target 50 m away
        def __getattr__(self, name):
            return getattr(scen.path, name)

        def target(self, t):
            return far

    monkeypatch.setattr(ctrl, "path", FarPath())
    stages = ctrl.stages(state)
    assert len(stages) == 3 and all(not s.candidates for s in stages)
    assert not ctrl.select(state, stages).found


def test_unique_shapes_keep_the_first_of_each_shape():
    rng = np.random.default_rng(0)
    base = rng.normal(size=(3, 4, 3))
    # 0, 1 and 2 are distinct; 3 copies 0 within 1 cm on every tip, 4 copies 1 but one
    # tip 3 cm away (another shape), 5 copies 2 exactly
    near = base[0] + 0.009 / np.sqrt(3)
    far = base[1].copy()
    far[2] += [0.03, 0.0, 0.0]
    tips = np.concatenate([base, [near, far, base[2]]])
    assert unique_shapes(tips, 0.02) == [0, 1, 2, 4]
    assert unique_shapes(tips, 0.001) == [0, 1, 2, 3, 4]
    assert unique_shapes(tips[[3, 0]], 0.02) == [0]
    assert unique_shapes(tips[:0], 0.02) == []


def test_first_member_blend_and_mean_blend(paper):
    _, ctrl, state, _ = paper
    q = np.asarray(state.conf.q)
    red = ctrl.field.redundant_index
    mean = MultiPreview(ctrl.path, ctrl.field, config=PreviewConfig(blend="mean"))
    Z = q[red] + np.array([[0.0, 0.0], [0.02, 0.01], [0.04, 0.02]])
    res = ctrl.field.solve_from(Z, ctrl.path.target(3.0), q)
    assert np.all(res.S > 0)
    chosen = res.Q
    assert np.allclose(ctrl.blend(state, chosen, None)[red], chosen[0, red])
    assert np.allclose(mean.blend(state, chosen, None)[red], chosen[:, red].mean(axis=0))
    # a waypoint (basin switch) overrides both
    via = chosen[2]
    assert np.allclose(mean.blend(state, chosen, via)[red], via[red])


class FixedReference(Controller):
    """Steers the redundant joints to one fixed reference (a blend that lies in collision)."""

    name = "FixedReference"

    def __init__(self, path, field, gains, z_ref):
        super().__init__(path, field, gains)
        self.z_ref = z_ref

    def reference(self, state):
        q_ref = np.array(state.conf.q)
        q_ref[self.field.redundant_index] = self.z_ref
        return ControlOutput(q_ref)


def test_pulled_towards_a_colliding_reference_the_arm_stays_safe_without_the_monitor():
    scen = load_scenario("planar4")
    z_ref = np.radians([60.0, 0.0])  # J1 up: link 2 swings into the post (checked below)
    cfg = SimulationConfig(duration=3.0)
    bare = FixedReference(scen.path, scen.field(), Gains(K_s=0.0), z_ref)  # Eq. 27 alone
    run = simulate(scen, bare, cfg)
    stops = [e for e in run.events if e["kind"] == "safe_stop"]
    assert stops and "safety monitor" in stops[0]["reason"]  # the premise: it would collide
    print(f"Eq. 27 alone: stopped by the monitor at t = {stops[0]['t']:.2f} s")
    safe = FixedReference(scen.path, scen.field(), Gains(), z_ref)
    run = simulate(scen, safe, cfg)
    assert not [e for e in run.events if e["kind"] == "safe_stop"]
    assert run.t[-1] == pytest.approx(3.0) and np.all(run.S > 0)
    print(f"with the safety term: {run.t[-1]:.2f} s, closest link {run.distances.min():.4f} m")
    d_margin = Gains().margin * scen.scene.safety_distance
    assert run.distances.min() > 0.5 * d_margin  # held near the barrier, not at contact


def test_dp_step_does_not_jump_across_an_unsafe_wall():
    A = B = 9
    V = np.full((A, B), -np.inf)
    V[1, 4], V[7, 4] = 1.0, 5.0  # the better cell lies beyond the wall
    S = np.ones((A, B))
    safe = np.ones((A, B), dtype=bool)
    safe[4, :] = False  # a wall of unsafe cells at row 4
    V_next, back = np.empty_like(V), np.empty((A, B, 2), dtype=np.intp)
    dp_step(V, S, safe, safe, 8, 8, V_next, back)
    assert V_next[2, 4] == 2.0 and tuple(back[2, 4]) == (1, 4)  # not 6.0 from (7, 4)
    assert V_next[6, 4] == 6.0 and tuple(back[6, 4]) == (7, 4)
    assert V_next[4, 4] == -np.inf  # unsafe cells are never planned
    open_wall = np.ones((A, B), dtype=bool)
    dp_step(V, S, open_wall, open_wall, 8, 8, V_next, back)
    assert V_next[2, 4] == 6.0  # the same move is taken when nothing is in the way


def test_global_reference_calls_a_blocked_scene_infeasible(tmp_path):
    path = blocked_planar_scenario(tmp_path)
    scen = load_scenario(path)
    field = scen.field()
    for starts in (1, 20):  # one flood start, and the default's 20
        plan = plan_global(
            field, scen.path, scen.initial_configuration, 1.0, np.radians(4.0), starts=starts
        )
        assert not plan.complete and plan.times[-1] < 14.0
    ctrl = scen.controller("GlobalReference")
    assert isinstance(ctrl, GlobalReference)
    run = simulate(scen, ctrl)
    stop = next(e for e in run.events if e["kind"] == "safe_stop")
    assert stop["reason"].startswith("infeasible")
    # the shipped scene is feasible
    planar = load_scenario("planar4")
    full = plan_global(
        planar.field(), planar.path, planar.initial_configuration, 1.0, np.radians(4.0)
    )
    assert full.complete and np.all(full.S > 0)


def test_the_global_plan_reaches_the_end_of_a_path_between_whole_stages():
    """planar4-s0-018 lasts 4.5 s: the plan's last stage is the path's end (a 0.5 s
    stage); planned to 4 s only, the controller stopped at 4.01 s and
    the scene was labelled feasible all the same."""
    scen = load_scenario(str(SUITE / "planar4" / "planar4-s0-018.toml"))
    assert scen.duration == 4.5
    plan = plan_global(scen.field(), scen.path, scen.initial_configuration, 1.0, np.radians(4.0))
    assert plan.complete and plan.times[-1] == 4.5 and np.all(plan.S > 0)
    assert np.allclose(stage_times(4.5, 1.0), [0, 1, 2, 3, 4, 4.5])
    assert (
        np.allclose(stage_times(0.3, 0.1), [0, 0.1, 0.2, 0.3]) and stage_times(0.3, 0.1)[-1] == 0.3
    )
    ctrl = GlobalReference(scen.path, scen.field(), config=GlobalConfig(step_deg=4.0))
    run = simulate(scen, ctrl)
    assert run.summary()["completed"], run.events


def test_global_reference_with_the_local_term_adds_the_gradient_step():
    from multipreview.preview.no_preview import NoPreviewConfig, gradient_reference

    scen = load_scenario("planar4")
    field, cfg = scen.field(), GlobalConfig(step_deg=6.0)
    plain = GlobalReference(scen.path, field, config=dataclasses.replace(cfg, local=0.0))
    local = GlobalReference(scen.path, field, config=dataclasses.replace(cfg, local=2.0))
    assert GlobalConfig().local == 1.0  # the preview controllers' default
    q = scen.initial_configuration
    for t in (0.0, 3.0):
        state = ControlState(t, Configuration(scen.robot, q))
        a, b = plain.reference(state).q_ref, local.reference(state).q_ref
        step = gradient_reference(field, scen.path, state, NoPreviewConfig()) - q
        assert np.any(step != 0) and np.allclose(b - a, 2.0 * step, rtol=0, atol=1e-12)
    with pytest.raises(MultipreviewError, match="local"):
        GlobalConfig(local=-1.0)


def test_more_flood_starts_keep_the_arm_s_branch_through_a_narrow_passage():
    """pa10-paper at 15 s: the best cells' side of the branch narrows to a few safe
    cells and the one-start maps lose the rest; NoPreview completes the path, and so
    does the plan on maps flooded from 20 starts spread over the previous safe cells."""
    scen = load_scenario("pa10-paper")
    field, q0, step = scen.field(), scen.initial_configuration, np.radians(2.0)
    one = plan_global(field, scen.path, q0, 1.0, step)
    many = plan_global(field, scen.path, q0, 1.0, step, starts=20)
    assert not one.complete and one.times[-1] == 15.0
    assert many.complete and many.times[-1] == 18.0 and np.all(many.S > 0)
    assert np.array_equal(many.Z[0], one.Z[0])  # the same start cell
    # the controller plans with its config's starts (default 20): many's plan
    ctrl = scen.controller("GlobalReference")
    assert isinstance(ctrl, GlobalReference) and ctrl.config.branch_starts == 20
    ctrl.prepare(ControlState(0.0, Configuration(scen.robot, q0)))
    assert ctrl.plan is not None and np.array_equal(ctrl.plan.Z, many.Z)
    with pytest.raises(MultipreviewError, match="branch_starts"):
        GlobalConfig(branch_starts=0)


def test_every_move_of_the_chosen_sequence_is_certified(paper):
    _, ctrl, state, stages = paper
    choice = ctrl.select(state, stages)
    assert choice.found
    q = np.asarray(state.conf.q)
    seq = choice.indices
    first = stages[0].candidates[seq[0]]
    assert ctrl.transitions.safe(q, state.t, first.q, stages[0].t) or seq[0] in ctrl._via
    for k in range(1, len(seq)):
        a, b = stages[k - 1].candidates[seq[k - 1]], stages[k].candidates[seq[k]]
        assert ctrl.transitions.safe(a.q, stages[k - 1].t, b.q, stages[k].t)
    # the selection's predicate is the certified check: it refuses what the check refuses
    strict = MultiPreview(ctrl.path, ctrl.field, config=PreviewConfig(waypoints=0))
    verdicts = [
        strict._move_safe(state, stages, 0, -1, j) for j in range(len(stages[0].candidates))
    ]
    checks = [ctrl.transitions.safe(q, state.t, c.q, stages[0].t) for c in stages[0].candidates]
    assert verdicts == checks and not all(verdicts)


def test_the_null_space_term_pulls_the_redundant_joints_to_a_safe_reference():
    scen = load_scenario("planar4")
    z0 = scen.initial_configuration[:2]
    z_ref = z0 + np.radians([4.0, -4.0])
    ctrl = FixedReference(scen.path, scen.field(), Gains(), z_ref)
    run = simulate(scen, ctrl, SimulationConfig(duration=2.0))
    gap = np.abs(run.q[:, :2] - z_ref).max(axis=1)
    assert gap[-1] < 0.6 * gap[0] and gap.min() < 0.1 * gap[0]
    assert np.all(np.diff(gap[:50]) < 0)  # closing in from the start


def test_with_no_safe_sequence_the_controller_falls_back_or_stops(tmp_path):
    runs = {}
    end = None
    for policy in ("stop", "local"):
        extra = f'[controller.preview]\non_no_sequence = "{policy}"\n'
        path = blocked_planar_scenario(tmp_path, extra, f"{policy}.toml")
        scen = load_scenario(path)
        cfg = None if end is None else SimulationConfig(duration=end + 1.0)
        runs[policy] = simulate(scen, scen.controller("SinglePreview"), cfg)
        end = float(runs[policy].t[-1])
    stop = next(e for e in runs["stop"].events if e["kind"] == "safe_stop")
    assert stop["reason"].startswith("no safe reachable sequence")
    falls = [e for e in runs["local"].events if e["kind"] == "fallback"]
    assert falls and falls[0]["t"] == pytest.approx(stop["t"])
    assert runs["local"].t[-1] > runs["stop"].t[-1]  # the local method carries on
    assert np.all(runs["local"].S[:-1] > 0)


def test_the_plans_last_short_stage_has_its_own_speed_window():
    """Synthetic maps on planar4-s0-018's path (4.5 s): up to 4 s only the arm's own cell
    is safe; at 4 s and 4.5 s a row of cells is, and at 4.5 s the best one lies beyond
    what the joint can reach in 0.5 s but within a whole stage's reach. The plan must
    not take it (with the whole stage's window it did)."""
    from multipreview.distribution import AMSIPMap

    scen = load_scenario(str(SUITE / "planar4" / "planar4-s0-018.toml"))
    field, q0, step = scen.field(), scen.initial_configuration, np.radians(4.0)
    red = field.redundant_index
    vmax = field.robot.velocity_limit[red]
    full, half = (int(np.ceil(vmax[0] * dt / step)) + 1 for dt in (1.0, 0.5))
    far = half + 1
    assert far <= full  # reachable in a whole stage, not in half of one
    n = 2 * full + 3
    a0 = b0 = n // 2
    grid = [q0[red[i]] + step * (np.arange(n) - n // 2) for i in range(2)]

    def stage_map(S):
        return AMSIPMap(grid[0], grid[1], S, np.zeros(S.shape, np.int8),
                        np.zeros((*S.shape, scen.robot.nq)), None, ("J1", "J2"))  # fmt: skip

    own = np.full((n, n), -1.0)
    own[a0, b0] = 1.0
    row = own.copy()
    row[a0 : a0 + far + 1, b0] = 0.01
    row[a0, b0] = 1.0
    end = row.copy()
    end[a0 + far, b0] = 10.0
    maps = [stage_map(own)] * 4 + [stage_map(row), stage_map(end)]
    plan = plan_global(field, scen.path, q0, 1.0, step, maps=maps)
    assert plan.complete and np.allclose(plan.times, [0, 1, 2, 3, 4, 4.5])
    assert tuple(plan.cells[-2]) == (a0, b0)
    assert abs(int(plan.cells[-1][0]) - a0) <= half and plan.S[-1] < 10.0
