"""Issue 13, model/scene/kinematics/evaluator layers: every bad input is a typed error.

One test (or parametrised family) per case family of the issue; each checks the
exception class and that the message names the file, key or argument at fault.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from multipreview import (
    FrameError,
    ModelLoadError,
    MultipreviewError,
    SceneError,
    ShapeError,
    TaskError,
    load_robot,
)
from multipreview._xacro_safety import unsafe_reason
from multipreview.chart import HandTarget
from multipreview.distribution import MAX_CELLS, AMSIPMap, check_step, grid_axes
from multipreview.evaluator import make_evaluator
from multipreview.ga.base import GAConfig
from multipreview.kinematics import Configuration, TaskSpace, damped_pinv, null_space, pinv
from multipreview.paper import PA10_PAPER
from multipreview.potential import (
    MAX_PENETRATION,
    clamp_distance,
    link_potential,
    potential_factor,
)
from multipreview.robot import data_dir, expand_xacro, robot_from_urdf
from multipreview.scene import load_scene, scene_from_text

URDF_DIR = data_dir("urdf")


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


# --- robot specs -------------------------------------------------------------------------


@pytest.mark.parametrize("spec", [None, 5, 3.5, b"pa10", ["pa10"], ""])
def test_bad_robot_spec_is_a_model_load_error(spec):
    with pytest.raises(ModelLoadError, match=r"robot spec must be a .*name or .*path") as info:
        load_robot(spec)
    assert "'pa10', 'planar4'" in str(info.value)


def test_bad_hand_argument(tmp_path):
    with pytest.raises(FrameError, match="hand must be a frame name, got 5"):
        load_robot("planar4", hand=5)  # type: ignore[arg-type]


# --- non-UTF-8 files ---------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".urdf", ".urdf.xacro"])
def test_non_utf8_robot_file(tmp_path, suffix):
    path = tmp_path / f"latin{suffix}"
    text = (URDF_DIR / "planar4.urdf").read_text().replace("planar4", "planar\xe94", 1)
    path.write_bytes(text.encode("latin-1"))
    with pytest.raises(ModelLoadError, match="is not UTF-8 text") as info:
        load_robot(path)
    assert str(path) in str(info.value) and "byte" in str(info.value)


def test_non_utf8_scene_file(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_bytes(b'name = "caf\xe9"\nsafety_distance = 0.1\n')
    with pytest.raises(SceneError, match=r"scene\.toml: the scene file is not UTF-8 text \(byte"):
        load_scene(path)


# --- xacro argument values of the built-in models ----------------------------------------


@pytest.mark.parametrize(
    ("robot", "args", "match"),
    [
        ("pa10", {"base_xyz": "1 2"}, r"base_xyz \(a position 'x y z' \[m\]\): expected 3"),
        ("pa10", {"base_xyz": (0, 0, float("inf"))}, r"base_xyz .*finite number\(s\)"),
        ("pa10", {"tool_length": "abc"}, r"tool_length .*expected numbers, got 'abc'"),
        ("pa10", {"tool_length": 0}, r"tool_length .*in \(0, 10\), got 0"),
        ("pa10", {"s3_offset": 0.5}, r"s3_offset .*in \(0, 0\.45\), got 0\.5"),
        ("pa10", {"e2_offset": None}, r"e2_offset .*expected numbers, got None"),
        ("planar4", {"l1": "nan"}, r"planar4: xacro argument l1 .*got 'nan'"),
        ("planar4", {"l1": "-0.4"}, r"l1 \(a length \[m\]\): .*in \(0, 10\), got '-0.4'"),
        ("planar4", {"radius": 0.0}, r"radius .*got 0\.0"),
        ("planar4", {"l3": True}, r"l3 .*expected numbers, got True"),
    ],
)
def test_bad_builtin_xacro_argument(robot, args, match):
    with pytest.raises(ModelLoadError, match=match):
        load_robot(robot, **args)


def test_user_xacro_bad_values_name_the_file_and_silence_urdfdom(tmp_path, capfd):
    path = tmp_path / "arm.urdf.xacro"
    path.write_text((URDF_DIR / "planar4.urdf.xacro").read_text())
    capfd.readouterr()
    with pytest.raises(ModelLoadError, match="not a valid URDF model") as info:
        load_robot(path, base_xyz="1 2")
    assert str(path) in str(info.value)
    assert "Parser found 2 elements but 3 expected" in str(info.value)  # urdfdom's words
    assert capfd.readouterr().err == ""  # ... and nothing on stderr
    with pytest.raises(ModelLoadError, match=r"arm\.urdf\.xacro: xacro argument l1: .*'nan'"):
        load_robot(path, l1="nan")
    with pytest.raises(ModelLoadError, match=r"xacro argument l2: expected finite numbers"):
        load_robot(path, l2=float("inf"))
    # a negative length in a user's file: its collision cylinder is caught after loading
    with pytest.raises(ModelLoadError, match=r"collision geometry 'link1_0': length must be"):
        load_robot(path, l1=-0.4)


# --- joint limits and speeds -------------------------------------------------------------


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ('lower="-3.141592653589793"', 'lower="3.5"', r"joint 'J1' limits .*lower < upper"),
        ('velocity="1.0"', 'velocity="0"', r"joint 'J1' velocity limit must be finite and > 0"),
        ('velocity="1.0"', 'velocity="-2"', r"joint 'J1' velocity limit .*got -2"),
        (
            'upper="3.141592653589793"',
            'upper="inf"',
            r"joint 'J1' <limit upper>: expected a finite number, got 'inf'",
        ),
    ],
)
def test_bad_joint_limits(tmp_path, old, new, match):
    text = (URDF_DIR / "planar4.urdf").read_text()
    assert old in text
    path = _write(tmp_path / "limits.urdf", text.replace(old, new, 1))
    with pytest.raises(ModelLoadError, match=match) as info:
        load_robot(path)
    assert str(path) in str(info.value)


def test_robot_from_urdf_text_runs_no_xacro(pa10):
    robot = robot_from_urdf(pa10.urdf, hand="tool_tip")
    assert robot.joint_names == pa10.joint_names and robot.tips == pa10.tips
    np.testing.assert_array_equal(robot.lower, pa10.lower)
    with pytest.raises(ModelLoadError, match="URDF text must be a non-empty string"):
        robot_from_urdf("")
    evil = '<robot name="e"><link name="$(eval 1+1)"/></robot>'  # xacro syntax is not run
    with pytest.raises(ModelLoadError, match="URDF text: hand frame"):
        robot_from_urdf(evil)


# --- xacro code execution ----------------------------------------------------------------

_ESCAPE = """<?xml version="1.0"?>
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

_EVAL = (  # ${...} builds the text "exec("import os; os.system('touch MARK')", dict()) or 'a'"
    '<?xml version="1.0"?>\n<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="evil">\n'
    "  <link name=\"$(eval ${'exec\\x28&quot;imp&quot;+&quot;ort os;"
    "os.system\\x28\\x27touch MARK\\x27\\x29&quot;,dict\\x28\\x29\\x29 or \\x27a\\x27'})\"/>\n"
    "</robot>\n"
)


@pytest.mark.parametrize(
    ("text", "match"), [(_ESCAPE, "computed function"), (_EVAL, r"'\$\(eval \.\.\.\)' is refused")]
)
def test_untrusted_xacro_cannot_run_a_shell_command(tmp_path, text, match):
    mark = tmp_path / "pwned"
    path = _write(tmp_path / "evil.xacro", text.replace("MARK", str(mark)))
    with pytest.raises(ModelLoadError, match=f"untrusted xacro: .*{match}") as info:
        load_robot(path)
    assert "trusted=True" in str(info.value) and str(path) in str(info.value)
    assert not mark.exists()
    expand_xacro(path, trusted=True)  # the same file, trusted, does run the command:
    assert mark.exists()  # so the refusal above is real


def test_untrusted_xacro_refuses_env_and_yaml(tmp_path):
    env = '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="$(env HOME)"/>'
    with pytest.raises(ModelLoadError, match=r"untrusted xacro: '\$\(env \.\.\.\)' is refused"):
        expand_xacro(_write(tmp_path / "env.xacro", env))
    yaml = (
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" '
        "name=\"${xacro.load_yaml('/etc/passwd')}\"/>"
    )
    with pytest.raises(ModelLoadError, match=r"'xacro\.load_yaml'"):
        expand_xacro(_write(tmp_path / "yaml.xacro", yaml))


def test_trusted_xacro_runs_eval(tmp_path):
    text = '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r$(eval 1+2)"/>'
    path = _write(tmp_path / "t.xacro", text)
    with pytest.raises(ModelLoadError, match="untrusted"):
        expand_xacro(path)
    assert 'name="r3"' in expand_xacro(path, trusted=True)


@pytest.mark.parametrize("name", ["pa10.urdf.xacro", "planar4.urdf.xacro"])
def test_builtin_models_expand_in_untrusted_mode_too(name):
    """The guard is not in the way of an ordinary xacro file."""
    path = URDF_DIR / name
    assert expand_xacro(path, trusted=False) == expand_xacro(path, trusted=True)


@pytest.mark.parametrize(
    "expr",
    ["pi / 180.0", "-limit_deg * deg", "2 * pi", "math.sqrt(2) + radians(3)", "xacro.arg('x')",
     "[v for v in xyz.split()]", "a if b > 0 else -a", "max(1, len('abc'))", "d['key']"],
)  # fmt: skip
def test_safe_expressions_pass(expr):
    assert unsafe_reason(expr) is None


@pytest.mark.parametrize(
    ("expr", "reason"),
    [
        ("python.vars(x)", "name 'python'"),
        ("vars(x)", "name 'vars'"),
        ("x.__class__", "starts with '_'"),
        ("d['_' + '_x']", None),  # harmless by itself: no way to reach a dunder from here
        ("d['__globals__']", "holds '__'"),
        ("'{0.x}'.format(y)", "attribute 'format'"),
        ("(lambda: 1)()", "Lambda"),
        ("f'{x}'", "JoinedStr"),
        ("xacro.load_yaml('f')", "'xacro.load_yaml'"),
        ("xacro", "'xacro' namespace"),
        ("open('f')", "call of 'open'"),
        ("d['f'](1)", "call of a computed function"),
    ],
)
def test_unsafe_expressions_are_refused(expr, reason):
    got = unsafe_reason(expr)
    if reason is None:
        assert got is None
    else:
        assert got is not None and reason in got


# --- scenes ------------------------------------------------------------------------------


def _scene(tmp_path: Path, shape: str, extra: str = "") -> Path:
    return _write(
        tmp_path / "scene.toml",
        f'name = "s"\nsafety_distance = 0.1\n{extra}\n[[shapes]]\nname = "a"\n{shape}\n',
    )


@pytest.mark.parametrize(
    ("shape", "match"),
    [
        ('type = ["box"]\nsize = [1, 1, 1]', r"shapes\[0\]\.type: unknown shape \['box'\]"),
        ('type = "box"\nsize = [1, 1, 1]\nrole = ["target"]', r"\.role: expected 'target'"),
        ('type = "box"\nsize = [1, 1, "1"]', r"\.size\[2\]: expected a number, got str '1'"),
        ('type = "box"\nsize = [1, 1, nan]', r"\.size\[2\]: expected a finite number"),
        ('type = "box"\nsize = [1, 1, 1e9]', r"\.size\[2\]: must be within \[-1000, 1000\]"),
        ('type = "sphere"\nradius = 0.1\ncolor = [2, 0, 0, 1]', r"\.color: .*in \[0, 1\]"),
        ('type = "sphere"\nradius = 0.1\nxyz = [0, 0, inf]', r"\.xyz\[2\]: expected a finite"),
        ('type = "mesh"\nfile = 5', r"\.file: expected a non-empty string, got 5"),
    ],
)
def test_bad_scene_values(tmp_path, shape, match):
    path = _scene(tmp_path, shape)
    with pytest.raises(SceneError, match=match) as info:
        load_scene(path)
    assert str(path) in str(info.value)


def test_bad_scene_name_and_description(tmp_path):
    with pytest.raises(SceneError, match=r"\.name: expected a non-empty string, got 5"):
        load_scene(_write(tmp_path / "n.toml", "safety_distance = 0.1\n[[shapes]]\nname = 5\n"
                          'type = "sphere"\nradius = 0.1\n'))  # fmt: skip
    with pytest.raises(SceneError, match=r"description: expected a string, got 3"):
        load_scene(_scene(tmp_path, 'type = "sphere"\nradius = 0.1', "description = 3"))


@pytest.mark.parametrize("content", [b"hello world\n", b"", bytes(range(256))])
def test_scene_mesh_that_is_not_a_mesh(tmp_path, content):
    (tmp_path / "part.stl").write_bytes(content)
    path = _scene(tmp_path, 'type = "mesh"\nfile = "part.stl"')
    with pytest.raises(SceneError, match=r"shapes\[0\]\.file: .*part\.stl is not a mesh Coal"):
        load_scene(path)


@pytest.mark.parametrize("spec", [None, 3, ["pa10-paper"]])
def test_bad_scene_spec(spec):
    with pytest.raises(SceneError, match="scene must be a name or a path"):
        load_scene(spec)


# --- kinematics --------------------------------------------------------------------------


@pytest.mark.parametrize("spec", [5, None, [1, 2], {"x": 1}, 2.5])
def test_task_space_of_a_wrong_type(spec):
    with pytest.raises(TaskError, match="task space must be a string such as") as info:
        TaskSpace(spec)
    assert "'wx'" in str(info.value)


def test_task_space_from_a_task_space():
    assert TaskSpace(TaskSpace("y x")).axes == ("x", "y")


@pytest.mark.parametrize("func", [pinv, damped_pinv, null_space])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_linear_algebra_of_non_finite_input(func, bad):
    J = np.ones((2, 4))
    J[1, 2] = bad
    with pytest.raises(ShapeError, match=r"holds NaN or inf, at indices \[\[1, 2\]\]"):
        func(J)


@pytest.mark.parametrize("func", [pinv, damped_pinv, null_space])
def test_linear_algebra_of_non_matrices(func):
    with pytest.raises(ShapeError, match=r"must be a matrix|must be an array of numbers"):
        func(np.ones(3))
    with pytest.raises(ShapeError, match="must be an array of numbers"):
        func([["a", "b"], ["c", "d"]])


@pytest.mark.parametrize("damping", [0.0, -1.0, np.nan, np.inf, "1", True])
def test_bad_damping(damping):
    with pytest.raises(ShapeError, match="damping must be a finite number > 0"):
        damped_pinv(np.eye(2), damping)


def test_configuration_of_text(planar4):
    with pytest.raises(ShapeError, match="q must be an array of numbers"):
        Configuration(planar4, ["a", "b", "c", "d"])
    with pytest.raises(ShapeError, match="J must be an array of numbers"):
        TaskSpace("x y").select([["a"] * 4] * 6)


# --- non-finite distances ----------------------------------------------------------------


def test_clamp_distance():
    d = clamp_distance([-np.finfo(float).max, -np.inf, np.nan, -0.5, 0.2, np.inf])
    assert d.tolist() == [-MAX_PENETRATION, -MAX_PENETRATION, -MAX_PENETRATION, -0.5, 0.2, np.inf]


def test_potential_of_coal_failure_is_finite():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning
        f = potential_factor(np.array([-np.finfo(float).max, np.nan]), 0.1)
        phi = link_potential(np.array([-np.finfo(float).max, np.nan]), 0.1)
    assert np.all(np.isfinite(f)) and np.all(f < 0) and np.all(np.isfinite(phi))
    with pytest.raises(ShapeError, match="d_s must be > 0 and finite"):
        potential_factor(0.0, np.inf)


@pytest.mark.parametrize("backend", ["reference", "fast"])
def test_cylinder_obstacle_gives_finite_S(tmp_path, pa10, backend):
    """Coal returns -1.8e308 for some capsule-in-cylinder penetrations: clamped, S finite.

    The fast backend computes cylinders in its kernel (no Coal, no failure): finite too.
    """
    scene = load_scene(
        _scene(tmp_path, 'type = "cylinder"\nradius = 0.3\nlength = 1.5\nxyz = [0, 0, 0.75]')
    )
    Q = pa10.random_configurations(150, np.random.default_rng(0))
    ev = make_evaluator(pa10, "x y z wy wz", scene, backend)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        e = ev.evaluate(Q)
        S = ev(Q)
    if backend == "reference":  # the Coal failure happened, and is clamped
        assert np.any(e.distances == -MAX_PENETRATION)
    assert np.all(np.isfinite(e.S)) and np.all(np.isfinite(S)) and np.all(e.feasible)
    assert np.all(e.distances >= -MAX_PENETRATION) and np.all(np.isfinite(e.potential))
    assert np.all(S[np.min(e.distances, axis=1) < 0] < 0)


# --- GA configuration --------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"seed": -1}, r"GAConfig\.seed: expected an int >= 0, got -1"),
        ({"seed": 1.5}, r"GAConfig\.seed: expected an int >= 0, got float 1\.5"),
        ({"seed": True}, r"GAConfig\.seed: expected an int >= 0, got bool True"),
        ({"population": "64"}, r"GAConfig\.population: expected an int >= 4 and <= 100000"),
        ({"population": 2}, r"GAConfig\.population: .*got 2"),
        ({"ik_iterations": 0}, r"GAConfig\.ik_iterations: expected an int >= 1"),
        ({"niche_radius": np.nan}, r"GAConfig\.niche_radius: need a finite number, niche_r"),
        ({"mating_radius": np.inf}, r"GAConfig\.mating_radius: .*mating_radius > 0; got inf"),
        ({"immigrants": 1.0}, r"GAConfig\.immigrants: .*immigrants in \[0, 1\); got 1\.0"),
        ({"immigrants": "0.1"}, r"GAConfig\.immigrants: .*got str '0\.1'"),
    ],
)
def test_bad_ga_config(kwargs, match):
    with pytest.raises(MultipreviewError, match=match):
        GAConfig(**kwargs)


def test_ga_config_normalises_numpy_numbers():
    config = GAConfig(seed=np.int64(3), niche_radius=np.float32(0.25), population=np.int32(8))
    assert type(config.seed) is int and type(config.niche_radius) is float
    assert config.population == 8


# --- maps --------------------------------------------------------------------------------


def _empty_map() -> AMSIPMap:
    q = np.radians([0.0, 10.0, 20.0])
    cause = np.array([[1, 1, 2], [1, 2, 2], [1, 1, 1]], dtype=np.int8)
    return AMSIPMap(
        q, q, np.full((3, 3), -np.inf), cause, np.zeros((3, 3, 7)), HandTarget([0.1, 0.2, 0.3]),
        ("S1", "S2"),
    )  # fmt: skip


def test_map_without_a_feasible_cell_says_so():
    m = _empty_map()
    assert m.describe_optimum() == "no feasible cell: 6 ik_failed, 3 joint_limit of 9 cells"
    assert "nan" not in m.describe_optimum()
    with pytest.raises(MultipreviewError, match=r"no feasible cell in the map at hand target"):
        m.optimum()
    S = m.S.copy()
    S[1, 2] = -0.5
    m2 = m._replace(S=S)
    assert m2.describe_optimum() == "best S -0.5000 at S1 = 10.0 deg, S2 = 20.0 deg (in collision)"


@pytest.mark.parametrize("step", [0, -1.0, np.nan, np.inf, "1", None, True])
def test_bad_map_step(step):
    with pytest.raises(MultipreviewError, match="grid step must be"):
        check_step(step)


def test_map_step_too_fine(pa10):
    chart = PA10_PAPER.chart(pa10)
    with pytest.raises(MultipreviewError, match=rf"cells; the limit is {MAX_CELLS}"):
        grid_axes(chart, 1e-5)


def test_bad_counts_and_numbers_elsewhere(pa10):
    with pytest.raises(ShapeError, match="number of configurations must be an int >= 0"):
        pa10.random_configurations(-1, np.random.default_rng(0))
    with pytest.raises(ShapeError, match="distances must be numbers"):
        clamp_distance(["near"])
    with pytest.raises(ShapeError, match="d_s must be a number"):
        link_potential(0.1, "0.1")  # type: ignore[arg-type]
    with pytest.raises(ModelLoadError, match="xacro path must be a str"):
        expand_xacro(None)  # type: ignore[arg-type]


@pytest.mark.parametrize(("kwargs", "match"), [({"seeds": -1}, "seeds"), ({"seed": 1.5}, "seed")])
def test_bad_map_seeds(pa10, kwargs, match):
    from multipreview.distribution import amsip_map
    from multipreview.field import ChartField

    chart = PA10_PAPER.chart(pa10)
    ev = make_evaluator(pa10, "x y z wy wz", load_scene("pa10-paper"))
    with pytest.raises(MultipreviewError, match=f"amsip_map {match} must be an int >= 0"):
        amsip_map(ChartField(chart, ev), PA10_PAPER.target(0.0), **kwargs)


def test_scene_from_text():
    text = (data_dir("scenes") / "pa10-paper.toml").read_text()
    assert scene_from_text(text, "run.npz:scene").shape("overhang").kind == "box"
    with pytest.raises(SceneError, match=r"run\.npz:scene: not valid TOML"):
        scene_from_text(text + "\n[[", "run.npz:scene")
    with pytest.raises(SceneError, match="scene text must be a str"):
        scene_from_text(b"x")  # type: ignore[arg-type]
