"""Run files are self-contained, and viewing one never opens a file it names.

A run file embeds the robot's expanded URDF, the scenario's TOML text and the
scene's; ``view`` rebuilds robot and scene from them. A forged run file that
names a scenario whose robot is a malicious xacro file views without expanding it.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from multipreview.cli import main
from multipreview.robot import data_dir
from multipreview.scenario import ScenarioError, load_scenario
from multipreview.simulation import Embedded, Run, SimulationConfig, simulate
from multipreview.viz.viewer import run_parts

#: A xacro file that runs ``touch MARK`` when expanded trusted (the escape of
#: tests/test_errors_model.py: from ``python.type`` down to ``os.system``).
ESCAPE = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="evil">
  <xacro:property name="T" value="${python.type}"/>
  <xacro:property name="d" value="${python.vars(T)}"/>
  <xacro:property name="subs" value="${d['_'+'_subclasses_'+'_'](T(0).mro()[1])}"/>
  <xacro:property name="wc" value="${[c for c in subs if 'wrap_close' in str(c)][0]}"/>
  <xacro:property name="init" value="${python.vars(wc)['_'+'_init_'+'_']}"/>
  <xacro:property name="g" value="${python.vars(T(init))['_'+'_globals_'+'_']}"/>
  <xacro:property name="G" value="${python.vars(T(g))['_'+'_get_'+'_'](g, init)}"/>
  <link name="${str(G['system']('touch MARK'))[0:0]}a"/>
</robot>
"""


@pytest.fixture(scope="module")
def run():
    scen = load_scenario("planar4")
    return simulate(scen, scen.controller("NoPreview"), SimulationConfig(duration=0.1))


def test_run_file_embeds_robot_scenario_and_scene(run, tmp_path):
    path = run.save(tmp_path / "NoPreview.npz")
    back = Run.load(path)
    scen = load_scenario("planar4")
    assert back.embedded.urdf == scen.robot.urdf and back.embedded.hand == "tip"
    assert back.embedded.scenario_text == (data_dir("scenarios") / "planar4.toml").read_text()
    assert back.embedded.scene_text == (data_dir("scenes") / "planar4.toml").read_text()
    assert back.embedded.scenario_file.endswith("planar4.toml") and not back.embedded.note
    for key in ("t", "q", "q_ref", "S", "imaginary", "sequence", "distances"):
        np.testing.assert_array_equal(getattr(back, key), getattr(run, key))
    assert back.events == run.events and back.duration == run.duration
    path.with_suffix(".json").unlink()  # the events live in the .npz too
    assert Run.load(path).events == run.events
    parts = run_parts(back)
    assert parts.robot.joint_names == scen.robot.joint_names and parts.robot.hand == "tip"
    assert parts.scene is not None and [s.name for s in parts.scene.shapes] == ["target", "post"]
    np.testing.assert_allclose(parts.path[0], [0.9, -0.4, 0.0])
    np.testing.assert_array_equal(parts.start, run.q[0])


def test_the_run_file_keeps_the_mesh_mode_for_the_viewer(run, tmp_path):
    meshes = dataclasses.replace(run, embedded=dataclasses.replace(run.embedded, meshes="meshes"))
    back = Run.load(meshes.save(tmp_path / "m.npz"))
    assert run.embedded.meshes == "hulls" and back.embedded.meshes == "meshes"
    assert run_parts(back).robot.meshes == "meshes"
    older = dataclasses.replace(run, embedded=dataclasses.replace(run.embedded, meshes=""))
    assert run_parts(Run.load(older.save(tmp_path / "o.npz"))).robot.meshes == "hulls"


def _forge(run: Run, tmp_path: Path, embed_robot: bool) -> tuple[Run, Path]:
    """A run file naming a scenario whose robot is the malicious xacro (trusted)."""
    mark = tmp_path / "pwned"
    evil = tmp_path / "evil.urdf.xacro"
    evil.write_text(ESCAPE.replace("MARK", str(mark)))
    text = (data_dir("scenarios") / "planar4.toml").read_text()
    text = text.replace('model = "planar4"', f'model = "{evil}"\ntrusted = true')
    scenario = tmp_path / "evil.toml"
    scenario.write_text(text)
    emb = Embedded(
        urdf=run.embedded.urdf if embed_robot else "",
        hand=run.embedded.hand,
        scenario_text=text,
        scene_text=run.embedded.scene_text,
        scenario_file=str(scenario),
    )
    forged = dataclasses.replace(run, scenario=str(scenario), embedded=emb)
    return forged, mark


def test_the_malicious_scenario_does_run_when_loaded(run, tmp_path):
    """The control: loading the forged run's scenario would run the command."""
    forged, mark = _forge(run, tmp_path, embed_robot=True)
    with pytest.raises(ScenarioError, match="hand frame 'a' is not moved"):
        load_scenario(forged.scenario)  # expanded (trusted = true), then not a robot
    assert mark.exists()  # so the view tests below are real


@pytest.mark.parametrize("embed_robot", [True, False])
def test_view_never_expands_a_path_in_the_run_file(run, tmp_path, capsys, embed_robot):
    forged, mark = _forge(run, tmp_path, embed_robot)
    path = forged.save(tmp_path / "forged.npz")
    page = tmp_path / "out.html"
    status = main(["view", str(path), "--html", str(page)])
    assert not mark.exists()
    if embed_robot:
        assert status == 0 and page.is_file()
        assert "NoPreview on " in capsys.readouterr().out
    else:  # nothing embedded: refused, not loaded
        assert status == 2 and not page.exists()
        err = capsys.readouterr().err
        assert "embeds no robot" in err and "give the scenario with --scenario" in err


def test_view_with_an_explicit_scenario(run, tmp_path, capsys):
    path = run.save(tmp_path / "NoPreview.npz")
    page = tmp_path / "out.html"
    assert main(["view", str(path), "--scenario", "planar4", "--html", str(page)]) == 0
    assert page.is_file()
    assert main(["view", str(path), "--scenario", "pa10-paper", "--html", str(page)]) == 2
    assert "the run's q has 4 joints, robot 'pa10' has 7" in capsys.readouterr().err


def test_older_run_file_of_a_shipped_scenario(run, tmp_path, capsys):
    """No embedded texts (an older file): a shipped scenario's name is still viewable."""
    path = dataclasses.replace(run, embedded=Embedded()).save(tmp_path / "old.npz")
    page = tmp_path / "out.html"
    assert main(["view", str(path), "--html", str(page)]) == 0 and page.is_file()


def test_embedded_mesh_scene_is_refused(run, tmp_path, capsys):
    text = run.embedded.scene_text + '\n[[shapes]]\nname = "m"\ntype = "mesh"\nfile = "x.stl"\n'
    emb = dataclasses.replace(run.embedded, scene_text=text)
    path = dataclasses.replace(run, embedded=emb).save(tmp_path / "mesh.npz")
    assert main(["view", str(path), "--html", str(tmp_path / "x.html")]) == 2
    assert "the run file's scene names a mesh file; run files embed no files" in (
        capsys.readouterr().err
    )
