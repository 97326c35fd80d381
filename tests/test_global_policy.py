"""The global reference's closed loop: the DP backwards (value-to-go) and its replanning."""

from __future__ import annotations

import itertools
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from multipreview.kernels.planning import _line_safe
from multipreview.preview import GlobalReference
from multipreview.preview.global_reference import GlobalPlan, plan_global, plan_policy, rollout
from multipreview.scenario import load_scenario
from multipreview.simulation import SimulationConfig, simulate

SUITE = Path(__file__).resolve().parents[1] / "suites" / "generated"


def _brute_force(S: list[np.ndarray], windows: list[tuple[int, int]]) -> np.ndarray:
    """Value-to-go of every first-stage cell by enumerating every sequence of cells.

    ``windows[k]``: the cells each redundant joint may move from stage k to k + 1.
    """
    A, B = S[0].shape
    cells = list(itertools.product(range(A), range(B)))
    best = np.full((A, B), -np.inf)
    for seq in itertools.product(cells, repeat=len(S)):
        if any(S[k][c] <= 0 for k, c in enumerate(seq)):
            continue
        moves = itertools.pairwise(seq)
        if all(
            abs(a[0] - b[0]) <= windows[k][0] and abs(a[1] - b[1]) <= windows[k][1]
            and _line_safe(a[0], a[1], b[0], b[1], S[k] > 0, S[k + 1] > 0)
            for k, (a, b) in enumerate(moves)
        ):  # fmt: skip
            best[seq[0]] = max(best[seq[0]], sum(S[k][c] for k, c in enumerate(seq)))
    return best


def test_the_backward_dp_is_the_best_sum_over_every_sequence():
    """Unequal windows per joint, and a shorter last stage with a window of its own."""
    rng = np.random.default_rng(3)
    S = [np.where(rng.random((6, 4)) < 0.3, -1.0, rng.random((6, 4))) for _ in range(3)]
    times = np.array([0.0, 1.0, 1.5])  # windows ceil(v dt / step) + 1: (3, 2), then (2, 2)
    maps = [SimpleNamespace(S=s) for s in S]
    plan = GlobalPlan(
        times,
        np.zeros((3, 2), np.intp),
        np.zeros((3, 2)),
        np.zeros((3, 1)),
        np.ones(3),
        0.0,
        maps,
        np.zeros(2, np.intp),
        True,
    )  # type: ignore[arg-type]
    policy = plan_policy(plan, np.array([2.0, 1.0]), 1.0)
    expected = _brute_force(S, [(3, 2), (2, 2)])
    assert np.isfinite(expected).any() and not np.isfinite(expected).all()
    got = policy.values[0]
    assert np.array_equal(np.isfinite(got), np.isfinite(expected))
    assert np.allclose(got[np.isfinite(got)], expected[np.isfinite(expected)], atol=1e-12)
    for a, b in np.argwhere(np.isfinite(got)):  # each rollout sums to its value
        cells = rollout(policy, 0, (int(a), int(b)))
        assert cells is not None
        total = sum(S[k][c0, c1] for k, (c0, c1) in enumerate(cells))
        assert abs(total - got[a, b]) <= 1e-12


def test_a_rollout_from_the_start_is_as_good_as_the_forward_plan():
    scen = load_scenario("planar4")
    field = scen.field()
    step = np.radians(4.0)
    plan = plan_global(field, scen.path, scen.initial_configuration, 1.0, step)
    vmax = field.robot.velocity_limit[field.redundant_index]
    policy = plan_policy(plan, vmax, step)
    cells = rollout(policy, 0, (int(plan.cells[0, 0]), int(plan.cells[0, 1])))
    assert cells is not None and cells.shape == plan.cells.shape
    S = np.array([m.S[a, b] for m, (a, b) in zip(plan.maps, cells, strict=True)])
    assert np.all(S > 0)
    assert abs(S.sum() - plan.value) <= 1e-9 * plan.value  # the same optimum
    unsafe = np.argwhere(~(plan.maps[1].S > 0))[0]
    assert rollout(policy, 1, (int(unsafe[0]), int(unsafe[1]))) is None


def test_replan_continues_the_plan_from_the_arms_own_cell_at_each_stage():
    """planar4-s0-013: the barriers hold the arm back; the open-loop plan goes on without it."""
    scen = load_scenario(str(SUITE / "planar4" / "planar4-s0-013.toml"))
    plans = {}
    for replan in (False, True):
        ctrl = scen.controller(f"GlobalReference@global.replan={str(replan).lower()}")
        assert isinstance(ctrl, GlobalReference)
        run = simulate(scen, ctrl, SimulationConfig(duration=3.0))
        assert ctrl.plan is not None
        red = ctrl.field.redundant_index
        arm = []
        for k in (1, 2, 3):
            q = run.q[int(np.searchsorted(run.t, ctrl.plan.times[k] - 1e-9))]
            m = ctrl.plan.maps[k]
            arm.append((np.argmin(np.abs(m.q1 - q[red[0]])), np.argmin(np.abs(m.q2 - q[red[1]]))))
        plans[replan] = (ctrl, np.array(arm))
    ctrl, arm = plans[True]
    assert ctrl.policy is not None and ctrl.plan is not None
    assert np.array_equal(ctrl.plan.cells[1:4], arm)  # each stage starts at the arm's cell
    k, cell = 3, (int(arm[2, 0]), int(arm[2, 1]))  # the rest: the best way on from there
    assert abs(ctrl.plan.S[k:].sum() - ctrl.policy.values[k][cell]) <= 1e-9
    open_loop, arm = plans[False]
    assert open_loop.policy is None and open_loop.plan is not None
    assert not np.array_equal(open_loop.plan.cells[1:4], arm)  # the arm is not on its plan


def test_a_reset_closes_the_loop_from_the_first_stage_again():
    scen = load_scenario(str(SUITE / "planar4" / "planar4-s0-013.toml"))
    name = "GlobalReference@global.replan=true"
    used = scen.controller(name)
    config = SimulationConfig(duration=2.5)
    simulate(scen, used, config)
    again = simulate(scen, used, config)  # reset: plans and closes the loop anew
    fresh = simulate(scen, scen.controller(name), config)
    assert np.array_equal(again.q, fresh.q)
