from __future__ import annotations

import numpy as np
import pytest

from multipreview.chart import HandTarget, task_residual
from multipreview.cli import main
from multipreview.distribution import COLLISION, FEASIBLE, IK_FAILED, JOINT_LIMIT_CELL, amsip_map
from multipreview.evaluator import make_evaluator
from multipreview.field import ChartField
from multipreview.kinematics import Configuration
from multipreview.scenario import load_scenario


@pytest.fixture(scope="module")
def planar():
    scen = load_scenario("planar4")
    chart = scen.chart()
    ev = make_evaluator(scen.robot, scen.task, scen.scene, "fast")
    return (
        scen,
        chart,
        ev,
        amsip_map(ChartField(chart, ev), scen.path.target(8.0), step=np.radians(3.0)),
    )


def test_map_cells_are_chart_solutions_with_their_S(planar):
    scen, chart, _, m = planar
    ok = np.argwhere(np.isfinite(m.S))
    assert ok.shape[0] > 100
    ref = make_evaluator(scen.robot, scen.task, scen.scene, "reference")
    rng = np.random.default_rng(0)
    for a, b in ok[rng.choice(len(ok), 25, replace=False)]:
        q = m.Q[a, b]
        assert np.allclose(q[chart.redundant_index], [m.q1[a], m.q2[b]])
        r = task_residual(Configuration(scen.robot, q), chart.task, m.target)
        assert np.linalg.norm(r) <= 1e-9
        assert ref(q)[0] == pytest.approx(m.S[a, b], abs=1e-9)


def test_map_marks_causes(planar):
    _, _, _, m = planar
    codes = set(np.unique(m.cause).tolist())
    assert {FEASIBLE, IK_FAILED, COLLISION} <= codes
    assert np.all(np.isinf(m.S[m.cause == IK_FAILED]))
    assert np.all(np.isinf(m.S[m.cause == JOINT_LIMIT_CELL]))
    assert np.all(m.S[m.cause == COLLISION] < 0)
    assert np.all(m.S[m.cause == FEASIBLE] >= 0)
    assert not np.any(np.isnan(m.S))


def test_unreachable_target_map_is_all_ik_failed(planar):
    _, chart, ev, _ = planar
    m = amsip_map(
        ChartField(chart, ev), HandTarget([3.0, 0.0, 0.0]), step=np.radians(10.0), seeds=2
    )
    assert np.all(m.cause == IK_FAILED) and np.all(np.isinf(m.S))
    with pytest.raises(Exception, match="no feasible cell"):
        m.optimum()


def test_map_command_writes_figures_and_arrays(tmp_path, capsys):
    assert main(["map", "planar4", "--t", "0,8", "--step", "4", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "best S" in out
    for t in ("0", "8"):
        png = tmp_path / f"map_t{t}.png"
        assert png.stat().st_size > 10_000
        data = np.load(tmp_path / f"map_t{t}.npz")
        assert data["S"].shape == (data["q1"].size, data["q2"].size)
        assert data["peaks"].shape[1] == 2
    assert main(["map", "planar4", "--t", "99", "--out", str(tmp_path)]) == 2
    assert "outside the path" in capsys.readouterr().err
