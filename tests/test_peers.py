"""The peer controllers (extra ``peers``): PinkBarrier and MinkAvoid in our simulation."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pink")
pytest.importorskip("mink")
pytest.importorskip("mujoco")

from multipreview.cli import main
from multipreview.compare import check_controllers
from multipreview.config import ConfigError
from multipreview.kinematics import Configuration
from multipreview.peers import PEERS, MinkConfig, PinkConfig
from multipreview.peers.mink_avoid import MinkAvoid, build_mujoco_scene
from multipreview.peers.pink_barrier import PinkBarrier, barrier_geometry
from multipreview.preview import OPTION_TABLES
from multipreview.preview.registry import available_controllers
from multipreview.scenario import ScenarioError, load_scenario
from multipreview.simulation import simulate

PEER_NAMES = ("PinkBarrier", "MinkAvoid")
ROOT = Path(__file__).resolve().parents[1]

#: only a far-away target: nothing near the arm
FAR = 'name = "far"\nrole = "target"\ntype = "sphere"\nradius = 0.05\nxyz = [3.0, 3.0, 3.0]'
#: a 0.1 m box 2 cm above where the forearm (link 4) is at t = 2 s of a run without
#: null-space motion on the path below; 3.4 cm from every link at t = 0
BOX = (
    'name = "box"\ntype = "box"\nsize = [0.1, 0.1, 0.1]\nxyz = [-0.693, -0.029, 0.897]'
    "\ncolor = [0.8, 0.3, 0.25, 1.0]"
)


def write_scenario(tmp: Path, name: str, shapes: list[str], extra: str = "") -> Path:
    """A PA10 scenario (the paper's start and task, the hand at 0.2 m/s for 2 s)."""
    body = "\n".join(f"[[shapes]]\n{s}\n" for s in shapes)
    (tmp / f"{name}_scene.toml").write_text(f'name = "{name}"\nsafety_distance = 0.1\n{body}')
    path = tmp / f"{name}.toml"
    path.write_text(
        f"""name = "{name}"
[robot]
model = "pa10"
args = {{ base_xyz = [-0.5, -0.05, 0.0], tool_length = 0.2 }}
[task]
axes = "x y z wy wz"
redundant = ["S1", "S2"]
initial_guess_deg = [-149.0, 34.4, 0.0, 68.8, 0.0, 74.5, 0.0]
[path]
start = [-0.8, -0.5, 0.6]
velocity = [0.0, 0.2, 0.0]
duration = 2.0
rpy = [3.141592653589793, 0.0, 0.0]
[scene]
file = "{name}_scene.toml"
{extra}"""
    )
    return path


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    return tmp_path_factory.mktemp("peers")


@pytest.fixture(scope="module")
def free(tmp):
    return load_scenario(write_scenario(tmp, "free", [FAR]))


@pytest.fixture(scope="module")
def boxed(tmp):
    return load_scenario(write_scenario(tmp, "boxed", [FAR, BOX], "[controller]\nK_v = 0.0\n"))


def test_peers_are_registered():
    assert set(PEER_NAMES) <= set(PEERS)
    assert set(PEER_NAMES) <= set(available_controllers())
    assert check_controllers(["MultiPreview", *PEER_NAMES]) == ["MultiPreview", *PEER_NAMES]
    assert OPTION_TABLES["pink"] is PinkConfig and OPTION_TABLES["mink"] is MinkConfig


@pytest.mark.parametrize("name", PEER_NAMES)
def test_peer_tracks_the_hand_within_1mm_without_obstacles(free, name):
    run = simulate(free, free.controller(name))
    s = run.summary()
    assert s["completed"] and s["safe_stops"] == 0, s
    assert s["max_hand_error_m"] < 1e-3 and s["max_hand_rotation_error_rad"] < 1e-3


def test_box_is_hit_without_null_space_motion(boxed):
    # K_v = 0 and no safety term: minimum-norm velocities
    run = simulate(boxed, boxed.controller("NoPreview@controller.K_s=0"))
    assert run.distances[0].min() > 0.03
    stops = [e for e in run.events if e["kind"] == "safe_stop"]
    assert stops and "safety monitor" in stops[0]["reason"], run.events


def test_the_safety_term_counters_the_hands_own_motion(boxed):
    """K_v = 0: no attraction at all; the hand's motion drives a link into the box, and
    the potential's barrier, which counts the hand part's rate, holds the link at its
    margin: the potential never falls below Phi_m (-490; without the hand's rate in the
    rows it fell to -617)."""
    ctrl = boxed.controller("NoPreview")
    run = simulate(boxed, ctrl)
    assert run.summary()["completed"], run.events
    assert float(np.min(run.distances)) > 0.0
    assert float(np.min(run.potential)) >= ctrl.gains.barrier_potential() - 1.0


@pytest.mark.parametrize("name", PEER_NAMES)
def test_peer_keeps_every_link_out_of_the_box(boxed, name):
    run = simulate(boxed, boxed.controller(name))
    s = run.summary()
    assert s["safe_stops"] == 0 and s["collisions"] == 0, run.events
    assert run.distances.min() > 0.0
    assert s["completed"]


def test_mujoco_model_matches_pinocchio(free):
    import mujoco

    mj = build_mujoco_scene(free.robot, free.scene)
    rng = np.random.default_rng(0)
    d = mujoco.MjData(mj.model)
    for q in rng.uniform(free.robot.lower, free.robot.upper, size=(5, free.robot.nq)):
        d.qpos[mj.qpos] = q
        mujoco.mj_kinematics(mj.model, d)
        hand = Configuration(free.robot, q).hand_placement()
        assert np.allclose(d.xpos[mj.hand_body], hand.translation, atol=1e-9)
        assert np.allclose(d.xmat[mj.hand_body].reshape(3, 3), hand.rotation, atol=1e-9)
    assert len(mj.link_geoms) == free.robot.nq - 1 and len(mj.hand_geoms) == 1


def test_every_link_object_pair_is_guarded():
    scen = load_scenario("pa10-paper")  # 6 links x 2 shapes + the hand x 1 obstacle
    assert len(barrier_geometry(scen.robot, scen.scene).collisionPairs) == 13
    mink_ctrl = scen.controller("MinkAvoid")
    assert isinstance(mink_ctrl, MinkAvoid)
    assert len(mink_ctrl.collision.geom_id_pairs) == 13  # none dropped by mink's filter
    assert isinstance(scen.controller("PinkBarrier"), PinkBarrier)


def test_peer_settings_are_checked(tmp):
    with pytest.raises(ConfigError, match="d_min"):
        PinkConfig(d_min=-0.1)
    with pytest.raises(ConfigError, match="detection_distance"):
        MinkConfig(minimum_distance=0.2, detection_distance=0.1)
    bad = write_scenario(tmp, "bad", [FAR], "[controller.pink]\nbarrier_gainz = 1.0\n")
    with pytest.raises(ScenarioError, match=r"\[controller.pink\].*barrier_gainz"):
        load_scenario(bad)
    ok = write_scenario(tmp, "ok", [FAR], "[controller.mink]\ncollision_gain = 0.5\n")
    ctrl = load_scenario(ok).controller("MinkAvoid")
    assert isinstance(ctrl, MinkAvoid) and ctrl.config.collision_gain == 0.5


@pytest.fixture(scope="module")
def short_comparison(tmp):
    out = tmp / "cmp"
    argv = ["compare", "pa10-paper", "--out", str(out), "--duration", "0.05", "--quiet"]
    assert main([*argv, "--no-maps", "--controllers", "MultiPreview,PinkBarrier,MinkAvoid"]) == 0
    return out


def test_compare_cli_runs_ours_and_the_peers(short_comparison):
    doc = json.loads((short_comparison / "summary.json").read_text())
    assert list(doc["controllers"]) == ["MultiPreview", "PinkBarrier", "MinkAvoid"]
    assert all(s["completed"] for s in doc["controllers"].values())


def test_peers_figure_and_table(short_comparison, tmp):
    from multipreview.peers.figure import main as figure_main

    png = tmp / "fig" / "peers.png"
    assert figure_main([str(png), f"{short_comparison}=pa10-paper"]) == 0
    assert png.stat().st_size > 10_000
    table = png.with_suffix(".md").read_text().splitlines()
    assert len(table) == 2 + 3 and "| pa10-paper | PinkBarrier | True |" in table[3]


def test_both_peers_are_found_for_the_benchmark():
    """bench_controller.py times the peers peer_controllers() finds (tests/test_benchmarks.py)."""
    from multipreview.peers import missing_peers, peer_controllers

    assert set(peer_controllers()) == set(PEER_NAMES) and missing_peers() == []


def test_a_missing_peer_is_named_with_the_extra_to_install():
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['pink'] = None\n"
        "from multipreview.compare import check_controllers\n"
        "try:\n    check_controllers(['PinkBarrier'])\n"
        "except Exception as exc:\n    print(exc)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300
    ).stdout
    assert "'PinkBarrier'" in out and "multipreview[peers]" in out and "MinkAvoid" in out


def test_mujoco_model_of_a_gripper_arm_locks_the_fingers():
    """The Panda's finger joints are outside our chain: fixed in MuJoCo, as Pinocchio locks them."""
    import mujoco

    scen = load_scenario(str(ROOT / "suites" / "generated" / "panda" / "panda-s0-002.toml"))
    mj = build_mujoco_scene(scen.robot, scen.scene)
    assert mj.model.nq == scen.robot.nq == 7
    d = mujoco.MjData(mj.model)
    for q in scen.robot.random_configurations(5, np.random.default_rng(1)):
        d.qpos[mj.qpos] = q
        mujoco.mj_kinematics(mj.model, d)
        hand = Configuration(scen.robot, q).hand_placement()
        assert np.allclose(d.xpos[mj.hand_body], hand.translation, atol=1e-9)
