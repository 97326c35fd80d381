"""The meshcat views, and the exported replay rendered by headless Chromium."""

from __future__ import annotations

import base64
import re
from pathlib import Path

import meshcat
import numpy as np
import pytest
import umsgpack
from PIL import Image

from multipreview.cli import main
from multipreview.kinematics import Configuration
from multipreview.scenario import load_scenario
from multipreview.simulation import SimulationConfig, simulate
from multipreview.viz.viewer import RunViewer, draw_avoidance_ellipsoids, screenshot, show_robot


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("pa10-paper")


@pytest.fixture(scope="module")
def run_file(scenario, tmp_path_factory):
    run = simulate(scenario, scenario.controller("MultiPreview"), SimulationConfig(duration=0.3))
    return run.save(tmp_path_factory.mktemp("run") / "MultiPreview.npz")


def _screenshot(page: Path, out: Path) -> np.ndarray:
    return np.asarray(Image.open(screenshot(page, out)).convert("RGB")).astype(int)


def test_exported_replay_renders_in_chromium(run_file, tmp_path, capsys):
    page = tmp_path / "replay.html"
    assert main(["view", str(run_file), "--html", str(page)]) == 0
    html = page.read_text()
    assert "<html" in html.lower() and len(html) > 100_000  # the viewer's JS is inlined
    empty = tmp_path / "empty.html"
    empty.write_text(meshcat.Visualizer().static_html())
    shot = _screenshot(page, tmp_path / "replay.png")
    blank = _screenshot(empty, tmp_path / "empty.png")
    assert shot.shape == blank.shape == (600, 800, 3)
    changed = np.any(np.abs(shot - blank) > 30, axis=2).sum()
    assert changed > 0.03 * shot.shape[0] * shot.shape[1], f"only {changed} pixels differ"
    # colours of the scene: the PA10's blue column and the beam's red-orange
    r, g, b = shot[..., 0], shot[..., 1], shot[..., 2]
    red = (r > 150) & (g < 120) & (b < 100)
    blue = (b > 100) & (r < 90) & (g < 120) & (b - r > 60)
    assert red.sum() > 50, "the overhang's colour is missing"
    assert (blue & ~np.any(np.abs(blank - shot) < 10, axis=2)).sum() > 50, (
        "the arm's blue is missing"
    )


def _commands(html: str) -> list[dict]:
    """The meshcat commands a self-contained page carries (base64 msgpack blobs)."""
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def test_python_api(scenario):
    vis = meshcat.Visualizer()
    viz = show_robot(scenario.robot, scenario.initial_configuration, scenario.scene, vis)
    assert viz.model.nq == 7
    conf = Configuration(scenario.robot, scenario.initial_configuration)
    assert draw_avoidance_ellipsoids(vis, conf, scenario.task) >= 4
    viewer = RunViewer(scenario, vis=vis)
    viewer.show(scenario.initial_configuration, np.full((3, 7), np.nan))  # hidden ghosts
    cmds = _commands(viewer.html())
    paths = {c.get("path", "") for c in cmds}
    for shape in ("workpiece", "overhang"):
        assert f"/meshcat/scene/{shape}" in paths
        assert f"/meshcat/potential_shell/{shape}" in paths
    assert "/meshcat/path" in paths
    assert any(p.startswith("/meshcat/actual/visuals/") for p in paths)
    assert any(p.startswith("/meshcat/ellipsoids/link") for p in paths)
    hidden = [c for c in cmds if c.get("type") == "set_property" and c.get("property") == "visible"]
    assert {c["path"] for c in hidden if c["value"] is False} >= {
        f"/meshcat/imaginary_{i}" for i in (1, 2, 3)
    }


def test_replay_carries_an_animation(scenario, run_file):
    from multipreview.simulation import Run

    viewer = RunViewer(scenario, vis=meshcat.Visualizer())
    frames = viewer.animate(Run.load(run_file))
    cmds = _commands(viewer.html())
    anims = [c for c in cmds if c.get("type") == "set_animation"]
    assert frames > 1 and len(anims) == 1 and anims[0]["animations"]


def test_view_errors(capsys, tmp_path):
    assert main(["view", str(tmp_path / "missing.npz"), "--html", str(tmp_path / "x.html")]) == 2
    assert "run file not found" in capsys.readouterr().err
