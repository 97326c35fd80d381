"""The simulation's start checks and its tracking-loss event."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from multipreview.cli import main
from multipreview.robot import data_dir
from multipreview.scenario import load_scenario
from multipreview.simulation import SimulationConfig, StartError, simulate
from multipreview.simulation.loop import check_start

PLANAR4 = (data_dir("scenarios") / "planar4.toml").read_text()


def _scenario(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # NoPreview's gradient at full stretch
def test_path_out_of_reach_loses_tracking(tmp_path):
    """The hand is sent 1.3 m along -y at 0.3 m/s: beyond the 1.3 m reach by 3 s."""
    text = PLANAR4.replace("velocity = [0.0, 0.05, 0.0]", "velocity = [0.0, -0.3, 0.0]")
    scen = load_scenario(_scenario(tmp_path, text.replace("duration = 16.0", "duration = 3.0")))
    run = simulate(scen, scen.controller("NoPreview"))
    lost = [e for e in run.events if e["kind"] == "tracking_lost"]
    assert len(lost) == 1, lost  # one event, at the first step beyond the tolerance
    k = int(np.flatnonzero(run.hand_error > scen.simulation.tracking_tolerance)[0])
    assert lost[0]["t"] == pytest.approx(run.t[k])
    assert lost[0]["error_m"] == pytest.approx(run.hand_error[k])
    assert run.t[-1] == pytest.approx(3.0)  # the run goes on
    assert run.hand_error[-1] > 0.1 and not run.completed()
    assert not run.summary()["completed"]


def test_tracked_path_has_no_event():
    scen = load_scenario("planar4")
    run = simulate(scen, scen.controller("NoPreview"), SimulationConfig(duration=0.2))
    assert not [e for e in run.events if e["kind"] == "tracking_lost"] and run.completed()


def _in_collision(tmp_path: Path) -> Path:
    """planar4 with a box on link 1's tip at q(0) (0.393, -0.076) m."""
    scene = (data_dir("scenes") / "planar4.toml").read_text() + (
        '\n[[shapes]]\nname = "block"\ntype = "box"\nsize = [0.1, 0.1, 0.2]\n'
        "xyz = [0.39, -0.08, 0.0]\n"
    )
    (tmp_path / "scene.toml").write_text(scene)
    return _scenario(tmp_path, PLANAR4.replace('file = "planar4"', 'file = "scene.toml"'))


def test_start_in_collision(tmp_path, capsys):
    path = _in_collision(tmp_path)
    scen = load_scenario(path)
    with pytest.raises(StartError) as info:
        simulate(scen, scen.controller("NoPreview"))
    msg = str(info.value)
    assert msg.startswith(f"scenario 'planar4' ({path}): the start configuration q(0) = [")
    assert "deg is in collision: link 2 (link2_tip) is at -0.0770 m from the scene (S = -" in msg
    assert "change [task].initial_guess_deg or the scene" in msg
    out = tmp_path / "out"
    argv = ["compare", str(path), "--out", str(out), "--controllers", "NoPreview", "--quiet"]
    assert main([*argv, "--no-maps", "--duration", "0.05"]) == 2
    assert "is in collision: link 2" in capsys.readouterr().err
    assert not (out / "runs").exists()


def test_start_outside_the_joint_limits():
    scen = load_scenario("planar4")
    robot = scen.robot
    q = scen.initial_configuration.copy()
    q[2] = robot.upper[2] + 0.1
    ev = scen.field().evaluator
    with pytest.raises(StartError, match=r"is outside the joint limits of \['J3'\]"):
        check_start(scen, robot, ev.evaluate(q))
