"""Scene generator and feasibility labels."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from multipreview.scenario import load_scenario
from multipreview.suite import SuiteError
from multipreview.suite.feasibility import feasibility, label_path, label_suite, read_label
from multipreview.suite.generate import (
    PROFILES,
    REJECTION_REASONS,
    check_written,
    generate_suite,
    profile_for,
)


def _tree(folder):
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("robot", ["pa10", "panda"])
def test_same_seed_same_files(robot, tmp_path):
    a = generate_suite(PROFILES[robot], 2, 3, tmp_path / "a")
    b = generate_suite(PROFILES[robot], 2, 3, tmp_path / "b")
    assert _tree(tmp_path / "a") == _tree(tmp_path / "b")
    c = generate_suite(PROFILES[robot], 2, 4, tmp_path / "c")
    assert (tmp_path / "a" / a.files[0].name).read_bytes() != c.files[0].read_bytes()
    assert a.rejected == b.rejected and set(a.rejected) == set(REJECTION_REASONS)


def test_generated_files_load_and_record_their_parameters(tmp_path):
    rep = generate_suite(PROFILES["pa10"], 2, 0, tmp_path)
    check_written(rep.files)
    doc = json.loads((tmp_path / "generation.json").read_text())
    assert doc["candidates"] == sum(rep.attempts) == 2 + sum(rep.rejected.values())
    for f in rep.files:
        text = f.read_text()
        header = json.loads(text.splitlines()[1].removeprefix("# generator = "))
        assert header["seed"] == 0 and header["robot"] == "pa10"
        data = tomllib.loads(text)
        assert 1 <= len(data["path"]["segments"]) <= 3
        scen = load_scenario(f)
        scene = scen.scene
        kinds = [s.kind for s in scene.shapes]
        assert [s.role for s in scene.shapes].count("target") == 1
        assert 1 <= len(kinds) - 1 <= 4
        assert set(kinds[1:]) <= {"box", "sphere", "capsule", "cylinder"}
        # the tool is normal to the target's top face, and the path lies on it
        top = scene.shapes[0].translation[2] + scene.shapes[0].params[2] / 2
        P = scen.path.position(np.linspace(0, scen.duration, 20))
        assert np.allclose(P[:, 2], top, atol=1e-5)
        assert np.allclose(scen.path.rotation_at(0.0)[:, 2], [0, 0, -1], atol=1e-6)


def test_planar_and_urdf_profiles(tmp_path):
    rep = generate_suite(PROFILES["planar4"], 1, 0, tmp_path)
    scen = load_scenario(rep.files[0])
    assert scen.robot.nq == 4 and scen.scene.shapes[0].kind in ("box", "cylinder")
    with pytest.raises(SuiteError, match="redundant joints"):
        profile_for("my_arm.urdf")
    with pytest.raises(SuiteError, match="robots are: 'pa10', 'planar4', 'panda'"):
        profile_for("ur99")
    prof = profile_for("x.urdf", ("a", "b"), "x y", (0.5, 0.9))
    assert (prof.redundant, prof.planar, prof.radius) == (("a", "b"), True, (0.5, 0.9))
    assert profile_for("pa10", axes="x y z wx wy").axes == "x y z wx wy"


def test_generate_command_on_a_urdf_file(tmp_path, capsys):
    from multipreview.cli import main
    from multipreview.robot import data_dir

    urdf = str(data_dir("urdf") / "pa10.urdf")
    argv = ["suite", "generate", "--robot", urdf, "--redundant", "S1,S2", "--n", "1",
            "--seed", "2", "--out", str(tmp_path), "--radius", "0.4,0.6"]  # fmt: skip
    assert main(argv) == 0
    assert "pa10: 1 scenarios from" in capsys.readouterr().out
    scen = load_scenario(tmp_path / "pa10-s2-000.toml")
    assert scen.robot.nq == 7 and scen.redundant == ("S1", "S2")
    assert main(argv[:3] + ["ur99"] + argv[4:]) == 2


def test_labels_are_stored_beside_the_scene(tmp_path):
    rep = generate_suite(PROFILES["planar4"], 1, 0, tmp_path)
    f = str(rep.files[0])
    new = label_suite([f], timeout_s=120.0)
    lab = new[f]
    assert lab is not None and lab.label in ("feasible", "infeasible")
    assert read_label(f) == lab.label
    doc = json.loads(label_path(f).read_text())
    assert doc["label"] == lab.label and doc["reason"]
    assert label_suite([f], timeout_s=120.0)[f] is None  # kept, not redone


def test_a_time_out_is_unknown(tmp_path):
    rep = generate_suite(PROFILES["planar4"], 1, 0, tmp_path)
    lab = feasibility(rep.files[0], timeout_s=0.05)
    assert lab.label == "unknown" and "0.05 s" in lab.reason


def test_a_hand_link_inside_an_obstacle_is_found():
    """The check behind ``hand_in_obstacle``: Coal on the last joint's shapes only."""
    from multipreview import load_robot
    from multipreview.kinematics import Configuration
    from multipreview.scene import parse_scene
    from multipreview.suite.generate import _hand_touches_obstacle

    robot = load_robot("panda_collision")
    q = np.radians([0.0, -30.0, 0.0, -120.0, 0.0, 90.0, 45.0])
    conf = Configuration(robot, q)
    hand = conf.data.oMi[robot.nq].translation
    elbow = conf.data.oMi[4].translation

    def scene(role: str, at) -> object:
        box = {"name": "b", "type": "box", "size": [0.05] * 3, "xyz": list(at), "role": role}
        target = {"name": "t", "type": "box", "size": [0.1] * 3, "xyz": [0.0, 0.9, 0.1]}
        shapes = [target, box] if role == "obstacle" else [box]
        return parse_scene({"safety_distance": 0.1, "shapes": shapes}, Path("t.toml"))

    assert _hand_touches_obstacle(robot, scene("obstacle", hand), q)
    assert not _hand_touches_obstacle(robot, scene("target", hand), q)  # it works on that
    assert not _hand_touches_obstacle(robot, scene("obstacle", elbow), q)  # not the hand
