"""The transition check's compiled points and compiled check repeat the Python ones, bit for bit.

``TransitionCheck`` solves the points of a move in one kernel call
(:class:`~multipreview.preview.compiled.CompiledPoints`) when the evaluator is the
fast one with every pair in closed form, and makes the whole check of a move in one
call (:class:`~multipreview.preview.compiled.CompiledMoves`) when the path also has
a kernel table. Compared here with the Python solve (chart,
retry from the nearer end, the evaluator's distances) on the moves a MultiPreview
controller checks in its first steps, on three robots, plus moves between far-apart
configurations (retries, failures, joint limits).
"""

from __future__ import annotations

import numpy as np
import pytest

from bench_transition import recorded_moves
from multipreview._arrays import kernel_array
from multipreview.errors import MultipreviewError
from multipreview.evaluator import make_evaluator
from multipreview.field import ChartField
from multipreview.kernels import transition as KT
from multipreview.kernels.amsip import amsip_scratch
from multipreview.preview.compiled import CompiledPoints
from multipreview.preview.transition import TransitionCheck, TransitionConfig
from multipreview.scenario import load_scenario


def _far_moves(scen, ctrl, rng, count=12):
    """Moves from q(0) to random chart solutions 3 s ahead: long, often off the branch."""
    field, q0 = ctrl._field, scen.initial_configuration
    red = field.redundant_index
    Z = q0[red] + rng.uniform(-1.5, 1.5, size=(count, red.size))
    Q0 = scen.robot.random_configurations(count, rng)
    sol = field.configurations(Z, scen.path.target(3.0), Q0)
    back = q0.copy()
    back[red[0]] += np.pi  # the first redundant joint turned away: no solution on the way
    return [(q0, 0.0, q, 3.0) for q in sol.Q[sol.converged]] + [(q0, 0.0, back, 3.0)]


@pytest.fixture(scope="module", params=["pa10-paper", "planar4", "panda-s0-002", "panda-s0-000"])
def checks(request):
    """``fast``: the whole check compiled; ``slow``: the Python loop on Python points.

    pa10-paper and planar4 have a ``LinePath``, the Panda scenes a ``SegmentPath``
    (panda-s0-000's with an arc).
    """
    name = request.param
    scen = load_scenario(f"suites/generated/panda/{name}.toml" if "-s0-" in name else name)
    ctrl, moves = recorded_moves(scen, 0.2)  # the moves its own check received
    moves += _far_moves(scen, ctrl, np.random.default_rng(0))
    field, path_, K_v = ctrl._field, ctrl.path, ctrl.gains.K_v
    fast = TransitionCheck(field, path_, K_v, ctrl.transitions.config)
    slow = TransitionCheck(field, path_, K_v, ctrl.transitions.config, points=None)
    assert fast.points is not None and fast.moves is not None
    assert slow.points is None and slow.moves is None
    return scen, moves, fast, slow


def test_compiled_points_equal_python(checks):
    scen, moves, fast, slow = checks
    f = np.linspace(0.0, 1.0, 33)
    retried = blocked = 0
    for q_a, t_a, q_b, t_b in moves:
        rows = slow.rows
        Qa, da = fast._solve(f, q_a, q_b, t_a, t_b)
        Qb, db = slow._solve(f, q_a, q_b, t_a, t_b)
        assert np.array_equal(da, db, equal_nan=True)
        ok = np.isfinite(db)
        assert np.array_equal(Qa, Qb)  # failed points too: the same last iterate
        retried += slow.rows - rows > f.size
        blocked += not ok.all()
    assert retried >= 1 and blocked >= 1, (scen.name, retried, blocked)


def test_compiled_check_gives_the_python_verdicts_and_rows(checks):
    scen, moves, fast, slow = checks
    seen = set()
    for q_a, t_a, q_b, t_b in moves:
        a, b = fast.check(q_a, t_a, q_b, t_b), slow.check(q_a, t_a, q_b, t_b)
        assert a == b
        seen.add((b.safe, b.reachable))
    assert {(True, True), (False, True)} <= seen, scen.name  # safe and unsafe moves


def test_whole_compiled_check_is_the_loop_on_compiled_points(checks):
    """``check_move`` (one call) against the Python rounds over ``move_points``: equal
    verdicts, rows and smallest distance, on moves that need bisection rounds."""
    scen, moves, fast, _ = checks
    coarse = TransitionConfig(max_step_deg=5.0, min_step_deg=5.0)  # the finest step ends checks
    rounds = {}
    for config in (fast.config, coarse):
        whole = TransitionCheck(fast.field, fast.path, fast.K_v, config)
        loop = TransitionCheck(fast.field, fast.path, fast.K_v, config, moves=None)
        assert loop.points is not None and loop.moves is None and whole.moves is not None
        got = [(whole.check(*m), loop.check(*m)) for m in moves]
        assert all(a == b for a, b in got)
        rounds[config] = [b.rows for _, b in got]
    # some moves were halved, and the coarse finest step stopped some of them sooner
    # (planar4's moves are all certified on their first points: nothing to halve)
    sooner = any(a < b for a, b in zip(rounds[coarse], rounds[fast.config], strict=True))
    assert sooner or scen.name == "planar4", scen.name


@pytest.mark.parametrize("chunk", [1, 5])
def test_a_chunked_check_is_the_whole_check(checks, chunk):
    """With the work counter's ``chunk`` set (as the sliced previewer sets it), a check
    runs in kernel calls of at most ``chunk`` + 1 rows (a point's retry), counted as
    each returns, with the one call's verdict, rows and smallest distance."""
    scen, moves, fast, _ = checks
    work = fast.field.work
    steps: list[int] = []
    calls = 0
    for m in moves:
        whole = fast.check(*m)
        seen = [work.rows]
        work.watcher, work.chunk = seen.append, chunk
        try:
            part = fast.check(*m)
        finally:
            work.watcher, work.chunk = None, None
        assert part == whole, scen.name
        assert seen[-1] - seen[0] == whole.rows
        steps += np.diff(seen).tolist()
        calls = max(calls, len(seen) - 1)
    assert chunk <= max(steps) <= chunk + 1, (scen.name, steps)
    assert calls > 2, scen.name  # checks were cut into several calls


def test_resumed_with_any_budgets_the_check_is_one_call(checks):
    """``move_step`` with a budget drawn anew for each call (below 1 too: one point a
    call), then resumed once finished: one ``check_move``'s answer, each call at most
    its budget + 1 rows, and the finished check answers again with no rows."""
    scen, moves, fast, _ = checks
    assert fast.moves is not None
    mp, rng = fast.moves.problem, np.random.default_rng(7)
    for q_a, t_a, q_b, t_b in moves:
        move = (kernel_array(q_a), float(t_a), kernel_array(q_b), float(t_b))  # writeable:
        safe, reachable, rows, d = KT.check_move(*move, mp)  # the wrappers' one signature
        ok, run = KT.move_begin(*move, mp)
        assert ok == reachable
        if not ok:
            continue
        verdict, spent = KT.PENDING, []
        while verdict == KT.PENDING:
            budget = int(rng.integers(-2, 8))
            verdict, run, used = KT.move_step(*move, mp, run, budget)
            assert 1 <= used <= max(budget, 1) + 1
            spent.append(used)
        assert (verdict == KT.SAFE, sum(spent), run.d.min()) == (safe, rows, d), scen.name
        again, run, used = KT.move_step(*move, mp, run, 3)
        assert (again, used, run.counts[1]) == (verdict, 0, rows)


def test_field_work_counter_counts_the_compiled_rows(checks):
    _, moves, fast, slow = checks
    q_a, t_a, q_b, t_b = moves[-1]
    for tc in (fast, slow):
        before = tc.field.evaluations
        rows = tc.check(q_a, t_a, q_b, t_b).rows
        assert tc.field.evaluations - before == rows


def test_min_distance_is_the_evaluator_s(checks):
    """On random configurations, in the limits and out of them (the chart never returns those)."""
    scen, _, fast, _ = checks
    rng = np.random.default_rng(4)
    Q = scen.robot.random_configurations(40, rng)
    Q[::4, 0] = scen.robot.upper[0] + 0.1
    ev = fast.field.evaluator.evaluate(Q)
    want = np.where(ev.feasible, ev.distances.min(axis=1), -np.inf)
    sc = amsip_scratch(Q.shape[1], fast.points.evaluator.problem.rows.shape[0])
    lower, upper = fast.points.limits
    dist = np.empty(Q.shape[1] - 1)
    got = [KT.min_distance(q, fast.points.evaluator.problem, sc, dist, lower, upper) for q in Q]
    assert np.array_equal(got, want) and not ev.feasible.all()


def test_compiled_points_need_closed_form_distances():
    scen = load_scenario("planar4")
    ref = ChartField(scen.chart(), make_evaluator(scen.robot, scen.task, scen.scene, "reference"))
    with pytest.raises(MultipreviewError, match="'fast' evaluator backend"):
        CompiledPoints(ref)
    assert TransitionCheck(ref, scen.path, 1.0).points is None


def test_move_times_follow_the_formula():
    """``t_a + min(t_b - t_a, max(-ln(1 - f) / K_v, f T_v))``, by hand at chosen points."""
    from multipreview.preview.compiled import move_times

    f = np.array([0.0, 0.5, 0.9, 1.0])
    # fast gain: the slowest joint's time at its limit rules (T_v = 4 s over a 10 s move),
    # except at f = 1, which the exponential reaches only at the move's end
    got = move_times(f, 4.0, 100.0, 1.0, 11.0)
    assert np.allclose(got, [1.0, 3.0, 4.6, 11.0], rtol=0, atol=1e-15)
    # slow gain: the exponential rules, and the move's end caps it (f = 1: t_b)
    got = move_times(f, 0.1, 0.5, 1.0, 4.0)
    assert np.allclose(got[:3], 1.0 + np.minimum(3.0, -np.log1p(-f[:3]) / 0.5), atol=1e-15)
    assert got[3] == 4.0 and got[2] == 4.0  # -ln(0.1) / 0.5 = 4.6 s > 3 s
    assert move_times(f, 0.0, 0.0, 2.0, 3.0)[1] == 3.0  # K_v = 0: at the end


def test_the_speed_limit_has_its_tolerance_on_both_paths(checks):
    """A move 0.5e-12 rad over vmax dt is reachable, one 2e-12 over is not, on both paths."""
    scen, _, fast, slow = checks
    q_a, dt = scen.initial_configuration, 0.5
    for over, reachable in ((0.5e-12, True), (2e-12, False)):
        q_b = q_a.copy()
        q_b[0] += fast.vmax[0] * dt + over
        for tc in (fast, slow):
            assert tc.check(q_a, 0.0, q_b, dt).reachable is reachable
