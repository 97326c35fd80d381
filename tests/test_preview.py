from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from helpers import blocked_planar_scenario
from multipreview.cli import main
from multipreview.errors import MultipreviewError
from multipreview.kinematics import Configuration
from multipreview.preview import (
    CONTROLLERS,
    GlobalReference,
    MultiPreview,
    NoPreview,
    SinglePreview,
)
from multipreview.scenario import ScenarioError, load_scenario
from multipreview.simulation import Run, SimulationConfig, simulate

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


@pytest.fixture(scope="module")
def planar():
    return load_scenario("planar4")


@pytest.fixture(scope="module")
def short_runs(planar):
    """Each controller for 1.5 s on the planar scenario."""
    cfg = SimulationConfig(duration=1.5)
    return {name: simulate(planar, planar.controller(name), cfg) for name in CONTROLLERS}


def test_hand_error_below_1mm_for_each_controller(short_runs):
    for name, run in short_runs.items():
        assert run.hand_error.max() <= 1e-3, name
        assert np.all(np.isfinite(run.q)) and np.all(np.isfinite(run.S)), name


def test_joint_limits_hold(short_runs, planar):
    robot = planar.robot
    for run in short_runs.values():
        assert np.all(run.q >= robot.lower - 1e-12) and np.all(run.q <= robot.upper + 1e-12)


@pytest.mark.parametrize("cls", [NoPreview, SinglePreview, MultiPreview, GlobalReference])
def test_null_space_term_never_moves_the_hand(planar, short_runs, cls):
    ctrl = planar.controller(cls.name)
    run = short_runs[cls.name]
    ctrl.reset(run.q[0], 0.0)
    for k in (0, 50, 100, 149):
        conf = Configuration(planar.robot, run.q[k])
        out = ctrl.step(run.q[k], float(run.t[k]))
        Jn = planar.task.select(conf.frame_jacobian(planar.robot.hand))
        assert np.linalg.norm(Jn @ out.dq_null) <= 1e-9
        assert np.allclose(out.dq, out.dq_task + out.dq_null)


def test_paper_pa10_multi_preview_short_run():
    scen = load_scenario("pa10-paper")
    run = simulate(scen, scen.controller("MultiPreview"), SimulationConfig(duration=0.3))
    assert run.hand_error.max() <= 1e-3
    assert run.imaginary.shape[1:] == (3, 7)
    assert np.all(run.S > 0)
    assert run.sequence.shape == (run.t.size, 3)


def test_global_reference_bounds_the_online_controllers(planar):
    glob = planar.controller("GlobalReference")
    assert isinstance(glob, GlobalReference)
    glob.reset(planar.initial_configuration, 0.0)
    plan = glob.plan
    assert plan is not None and np.all(plan.S > 0)
    red = glob.field.redundant_index
    for cls in (NoPreview,):  # a whole-path run; preview controllers are too slow for the tests
        run = simulate(planar, planar.controller(cls.name))
        total = 0.0
        for m, t in zip(plan.maps, plan.times, strict=True):
            z = run.q[int(np.argmin(np.abs(run.t - t))), red]
            a = int(np.argmin(np.abs(m.q1 - z[0])))
            b = int(np.argmin(np.abs(m.q2 - z[1])))
            total += m.S[a, b]
        assert plan.value >= total - 1e-12, cls.name


def test_unavoidable_collision_ends_in_a_safe_stop(tmp_path):
    path = blocked_planar_scenario(tmp_path, '[controller.preview]\non_no_sequence = "stop"\n')
    scen = load_scenario(path)
    run = simulate(scen, scen.controller("SinglePreview"))
    summary = run.summary()
    assert summary["safe_stops"] == 1 and summary["collisions"] == 0
    assert summary["safe_stop"]["t"] < scen.duration
    reason = summary["safe_stop"]["reason"]
    assert "no safe reachable sequence" in reason or "safety monitor" in reason
    assert np.all(np.isfinite(run.S))


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (
            lambda s: s.replace('axes = "x y"', 'axes = "x q"'),
            r"\[task\]\.axes.*unknown task axis 'q'",
        ),
        (
            lambda s: s.replace("start = [0.9, -0.4, 0.0]", "start = [0.9, -0.4]"),
            r"\[path\]\.start: expected 3",
        ),
        (
            lambda s: s.replace("duration = 16.0", "duration = -1.0"),
            r"\[path\]\.duration: must be > 0",
        ),
        (lambda s: s.replace('model = "planar4"', 'model = "nosuch"'), "unknown robot 'nosuch'"),
        (
            lambda s: s.replace('redundant = ["J1", "J2"]', 'redundant = ["J1", "J9"]'),
            "unknown joint 'J9'",
        ),
        (lambda s: s.replace("[scene]", "[scenery]"), "unknown key"),
        (lambda s: s + "\n[[[", "not valid TOML"),
    ],
)
def test_scenario_errors_name_file_and_key(tmp_path, edit, match):
    path = tmp_path / "bad.toml"
    path.write_text(edit((SCENARIOS / "planar4.toml").read_text()))
    with pytest.raises(ScenarioError, match=match) as info:
        load_scenario(path)
    assert str(path) in str(info.value)


def test_paper_scenario_matches_the_preset():
    from multipreview.paper import PA10_PAPER

    scen = load_scenario("pa10-paper")
    assert scen.robot_args["base_xyz"] == list(PA10_PAPER.base_xyz)
    assert scen.robot_args["tool_length"] == PA10_PAPER.tool_length
    assert str(scen.task) == PA10_PAPER.task and scen.redundant == PA10_PAPER.redundant
    for t in (0.0, 7.5, 18.0):
        assert np.allclose(scen.path.position(t), PA10_PAPER.hand_position(t))
        assert np.allclose(scen.path.rotation, PA10_PAPER.target(t).rotation)


def test_run_save_and_load(short_runs, tmp_path):
    run = short_runs["MultiPreview"]
    path = run.save(tmp_path / "multi.npz")
    back = Run.load(path)
    assert back.controller == "MultiPreview" and np.array_equal(back.q, run.q)
    doc = json.loads(path.with_suffix(".json").read_text())
    assert doc["max_hand_error_m"] == pytest.approx(run.summary()["max_hand_error_m"])


def test_compare_command_on_a_short_scenario(tmp_path, capsys):
    argv = ["compare", "planar4", "--out", str(tmp_path), "--duration", "1.0",
            "--map-step", "6", "--map-every", "1", "--quiet"]  # fmt: skip
    assert main(argv) == 0
    doc = json.loads((tmp_path / "summary.json").read_text())
    assert doc["scenario"] == "planar4"
    keys = {"collisions", "safe_stops", "min_potential", "min_S", "mean_S", "max_hand_error_m",
            "step_time_median_s", "step_time_p95_s"}  # fmt: skip
    assert set(doc["controllers"]) == set(CONTROLLERS)
    for s in doc["controllers"].values():
        assert keys <= set(s)
    for f in ("potential.png", "amsip.png", "snapshots_MultiPreview.png", "map_t0.png",
              "map_t1.png",
              "summary.md", "runs/GlobalReference.npz"):  # fmt: skip
        assert (tmp_path / f).stat().st_size > 0, f
    assert "| MultiPreview |" in capsys.readouterr().out


def test_compare_on_two_processes_gives_the_same_runs(tmp_path):
    from multipreview.compare import compare

    scen = load_scenario("planar4")
    names = ["NoPreview", "SinglePreview"]
    cfg = SimulationConfig(duration=0.3)
    one = compare(scen, tmp_path / "one", names, config=cfg)
    two = compare(scen, tmp_path / "two", names, config=cfg, workers=2)
    assert list(two.runs) == names  # the order asked for, whatever finished first
    for n in names:
        assert np.array_equal(one.runs[n].q, two.runs[n].q)
        assert np.array_equal(one.runs[n].S, two.runs[n].S)
    with pytest.raises(MultipreviewError, match="workers"):
        compare(scen, tmp_path / "bad", names, config=cfg, workers=0)
