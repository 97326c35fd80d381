from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from helpers import EXACT_TOL, PA10_TABLE, assert_close
from multipreview import FrameError, ModelLoadError, ShapeError, load_robot
from multipreview.kinematics import Configuration
from multipreview.robot import data_dir, expand_xacro


def test_pa10_joints_and_limits_follow_the_table(pa10):
    assert pa10.nq == 7
    assert pa10.joint_names == tuple(PA10_TABLE)
    for j in pa10.joints:
        limit_deg, speed = PA10_TABLE[j.name]
        assert j.lower == pytest.approx(-np.radians(limit_deg), abs=1e-12)
        assert j.upper == pytest.approx(np.radians(limit_deg), abs=1e-12)
        assert j.velocity == pytest.approx(speed, abs=1e-12)
    assert pa10.hand == "tool_tip"
    assert len(pa10.tips) == 7 and pa10.tips[-1] == "tool_tip"


@pytest.mark.parametrize("base", [(0.0, 0.0, 0.0), (-0.5, -0.05, 0.1)])
def test_pa10_flange_height_at_zero_pose(base):
    robot = load_robot("pa10", base_xyz=base, tool_length=0.3)
    conf = Configuration(robot, np.zeros(7))
    flange = conf.data.oMf[robot.frame_id("flange")].translation
    assert_close(flange, np.array(base) + [0, 0, 0.317 + 0.45 + 0.48 + 0.07], EXACT_TOL, "flange")
    tool = conf.hand_placement().translation
    assert_close(tool, flange + [0, 0, 0.3], EXACT_TOL, "tool tip")


def test_every_pa10_link_tip_moves(pa10):
    """Formulation Sec. 1: frames where the joints physically are, so no tip is frozen."""
    rng = np.random.default_rng(0)
    q = pa10.random_configurations(1, rng)[0]
    jac = Configuration(pa10, q).link_jacobians()
    for i in range(1, pa10.nq):  # link 1's tip sits on the S1 axis: only it may be still
        assert np.linalg.norm(jac[i, :3]) > 1e-3, pa10.tips[i]


def test_planar4_is_planar(planar4):
    assert planar4.nq == 4 and planar4.hand == "tip"
    rng = np.random.default_rng(1)
    for q in planar4.random_configurations(5, rng):
        tips = Configuration(planar4, q).tip_positions()
        assert_close(tips[:, 2], np.zeros(4), EXACT_TOL, "z of planar tips")
    conf = Configuration(planar4, np.zeros(4))
    assert_close(conf.hand_placement().translation, [1.3, 0, 0], EXACT_TOL, "stretched tip")


@pytest.mark.parametrize("name", ["pa10", "planar4"])
def test_shipped_urdf_matches_xacro(name):
    urdf_dir = data_dir("urdf")
    shipped = (urdf_dir / f"{name}.urdf").read_text()
    assert shipped == expand_xacro(urdf_dir / f"{name}.urdf.xacro"), "run `make urdf`"


def test_plain_urdf_and_xacro_give_the_same_model():
    a = load_robot(data_dir("urdf") / "pa10.urdf")
    b = load_robot("pa10")
    q = np.linspace(-1, 1, 7)
    assert_close(
        Configuration(a, q).tip_positions(), Configuration(b, q).tip_positions(), 0.0, "tips"
    )


def _yourdfpy_tips(robot, q):
    """Tip positions from yourdfpy on the same URDF text: child link of joint i+1, the hand."""
    import io

    urdf = yourdfpy.URDF.load(
        io.StringIO(robot.urdf),
        load_meshes=False,
        build_collision_scene_graph=False,
        load_collision_meshes=False,
    )
    urdf.update_cfg(dict(zip(robot.joint_names, q, strict=True)))
    base = urdf.base_link
    child = {j.name: j.child for j in urdf.robot.joints}
    links = [child[robot.joint_names[i + 1]] for i in range(robot.nq - 1)] + [robot.hand]
    poses = [urdf.get_transform(frame_to=link, frame_from=base) for link in links]
    return np.array([p[:3, 3] for p in poses]), poses[-1][:3, :3]


def test_forward_kinematics_agrees_with_yourdfpy(any_robot):
    rng = np.random.default_rng(2)
    for q in any_robot.random_configurations(10, rng):
        tips, hand_rot = _yourdfpy_tips(any_robot, q)
        conf = Configuration(any_robot, q)
        assert_close(conf.tip_positions(), tips, EXACT_TOL, f"{any_robot.name} tips")
        assert_close(conf.hand_placement().rotation, hand_rot, EXACT_TOL, "hand rotation")


def test_example_robot_data_arm_locks_fingers(panda):
    assert panda.nq == 7
    assert all(n.startswith("panda_joint") for n in panda.joint_names)
    assert panda.hand == "panda_hand_tcp"
    assert len(panda.collision_model.geometryObjects) > 0


def test_hand_frame_can_be_chosen():
    robot = load_robot("ur5", hand="tool0")
    assert robot.nq == 6 and robot.tips[-1] == "tool0"


def test_robot_models_are_not_shared():
    a, b = load_robot("planar4"), load_robot("planar4")
    assert a.model is not b.model


# --- errors -----------------------------------------------------------------------------


def test_unknown_robot_lists_choices():
    with pytest.raises(ModelLoadError, match=r"unknown robot 'nosuch'.*'pa10'.*'panda'"):
        load_robot("nosuch")


def test_missing_file(tmp_path: Path):
    with pytest.raises(ModelLoadError, match=r"not found.*missing\.urdf"):
        load_robot(tmp_path / "missing.urdf")


def test_malformed_xacro_names_the_file(tmp_path: Path):
    bad = tmp_path / "bad.urdf.xacro"
    bad.write_text('<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="x"><link name="a">')
    with pytest.raises(ModelLoadError, match=r"bad\.urdf\.xacro.*not well-formed"):
        load_robot(bad)


def test_xacro_error_names_the_file(tmp_path: Path):
    bad = tmp_path / "undef.urdf.xacro"
    bad.write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="x">'
        '<link name="a"><visual><geometry><box size="${nope} 1 1"/></geometry></visual></link>'
        "</robot>"
    )
    with pytest.raises(ModelLoadError, match=r"undef\.urdf\.xacro.*xacro expansion failed.*nope"):
        load_robot(bad)


def test_unknown_xacro_argument_lists_valid_ones():
    with pytest.raises(
        ModelLoadError, match=r"unknown xacro argument.*'tool_lenght'.*'tool_length'"
    ):
        load_robot("pa10", tool_lenght=0.2)


def test_xacro_arguments_for_plain_urdf_refused():
    with pytest.raises(ModelLoadError, match="plain URDF"):
        load_robot(data_dir("urdf") / "pa10.urdf", tool_length=0.2)


def test_unknown_hand_frame_lists_frames():
    with pytest.raises(FrameError, match=r"unknown hand frame 'tip'.*'tool_tip'"):
        load_robot("pa10", hand="tip")


def test_continuous_joint_refused(tmp_path: Path):
    urdf = tmp_path / "cont.urdf"
    urdf.write_text(
        '<robot name="c"><link name="a"/><link name="b"/>'
        '<joint name="spin" type="continuous"><parent link="a"/><child link="b"/>'
        '<axis xyz="0 0 1"/></joint></robot>'
    )
    with pytest.raises(ModelLoadError, match=r"'spin'.*continuous"):
        load_robot(urdf)


def test_unknown_joint_lists_joints(pa10):
    with pytest.raises(FrameError, match=r"unknown joint 'S9'.*'S1'"):
        pa10.joint_index("S9")


@pytest.mark.parametrize(
    ("q", "match"),
    [(np.zeros(6), r"shape \(7,\)"), (np.full(7, np.nan), "NaN"), (np.ones((2, 7)), "shape")],
)
def test_bad_q_raises_shape_error(pa10, q, match):
    with pytest.raises(ShapeError, match=match):
        Configuration(pa10, q)


def test_bad_batch_raises_shape_error(pa10):
    with pytest.raises(ShapeError, match=r"\(N, 7\)"):
        pa10.check_batch(np.zeros((3, 6)))
    Q = np.zeros((3, 7))
    Q[1, 2] = np.inf
    with pytest.raises(ShapeError, match=r"rows \[1\]"):
        pa10.check_batch(Q)


def test_within_limits(pa10):
    Q = np.zeros((2, 7))
    Q[1, 1] = np.radians(92)
    assert pa10.within_limits(Q).tolist() == [True, False]


def test_pinocchio_model_is_serial(any_robot):
    m = any_robot.model
    assert [m.parents[j] for j in range(1, m.njoints)] == list(range(m.njoints - 1))
    assert all(m.joints[j].nq == 1 for j in range(1, m.njoints))
    assert isinstance(m, pin.Model)
