from __future__ import annotations

from pathlib import Path

import coal
import numpy as np
import pytest

from multipreview import SceneError
from multipreview.scene import builtin_scenes, load_scene


def test_shipped_scenes_load():
    names = builtin_scenes()
    assert {"pa10-paper", "planar4"} <= set(names)
    paper = load_scene("pa10-paper")
    assert paper.safety_distance == pytest.approx(0.1)
    top = paper.shape("workpiece")
    assert top.role == "target"
    # the top face carries the Eq. 29 path: z = 0.6, x = -0.8, y in [-0.5, 0.4]
    half = top.params / 2
    assert top.translation[2] + half[2] == pytest.approx(0.6)
    assert top.translation[0] - half[0] < -0.8 < top.translation[0] + half[0]
    assert top.translation[1] - half[1] < -0.5 and top.translation[1] + half[1] > 0.4
    assert len(paper.shapes) >= 2  # at least one feature besides the workpiece


def test_geometry_kinds(tmp_path: Path):
    path = tmp_path / "all.toml"
    path.write_text(
        """
safety_distance = 0.05
[[shapes]]
name = "b"
type = "box"
size = [1, 2, 3]
[[shapes]]
name = "s"
type = "sphere"
radius = 0.5
[[shapes]]
name = "c"
type = "cylinder"
radius = 0.1
length = 0.4
rpy = [0, 1.5707963267948966, 0]
[[shapes]]
name = "k"
type = "capsule"
radius = 0.1
length = 0.4
"""
    )
    scene = load_scene(path)
    kinds = [type(s.coal_geometry()) for s in scene.shapes]
    assert kinds == [coal.Box, coal.Sphere, coal.Cylinder, coal.Capsule]
    assert np.allclose(scene.shape("c").rotation @ [0, 0, 1], [1, 0, 0])
    with pytest.raises(SceneError, match=r"no shape 'x'.*'b'"):
        scene.shape("x")


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


BOX = '[[shapes]]\nname = "b"\ntype = "box"\nsize = [1, 1, 1]\n'


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (
            "safety_distance = 0.1\n" + BOX.replace('"box"', '"cone"'),
            r"shapes\[0\]\.type: unknown shape 'cone'.*'box'",
        ),
        (
            "safety_distance = 0.1\n" + BOX.replace("size = [1, 1, 1]\n", ""),
            r"shapes\[0\]: missing field 'size'",
        ),
        (
            "safety_distance = 0.1\n" + BOX.replace("[1, 1, 1]", "[1, -1, 1]"),
            r"shapes\[0\]\.size\[1\]: must be > 0",
        ),
        (
            "safety_distance = 0.1\n" + BOX.replace("[1, 1, 1]", "[1, 1]"),
            r"shapes\[0\]\.size: expected a list of 3",
        ),
        (
            "safety_distance = 0.1\n" + BOX + "radius = 2\n",
            r"shapes\[0\]: unknown field\(s\) 'radius'",
        ),
        (BOX, "missing field 'safety_distance'"),
        ("safety_distance = -1\n" + BOX, "safety_distance: must be > 0"),
        ("safety_distance = 0.1\n", "missing field 'shapes'"),
        ("safety_distance = 0.1\n" + BOX + BOX, "shape names repeat: 'b'"),
        ("safety_distance = 0.1\nshapes = [\n", "not valid TOML"),
        ("safety_distance = 0.1\nobstacles = 3\n" + BOX, r"unknown field\(s\) 'obstacles'"),
        (
            'safety_distance = 0.1\n[[shapes]]\nname = "m"\ntype = "mesh"\nfile = "no.stl"\n',
            r"shapes\[0\]\.file: mesh not found",
        ),
        (
            "safety_distance = 0.1\n" + BOX + 'xyz = [0, "a", 0]\n',
            r"shapes\[0\]\.xyz\[1\]: expected a number",
        ),
    ],
)
def test_bad_scene_files_name_file_and_field(tmp_path: Path, text: str, match: str):
    path = _write(tmp_path, text)
    with pytest.raises(SceneError, match=match) as info:
        load_scene(path)
    assert str(path) in str(info.value)


def test_missing_scene_lists_shipped():
    with pytest.raises(SceneError, match=r"not found.*'pa10-paper'"):
        load_scene("no-such-scene")


def _cube_stl(path: Path, half: float) -> None:
    """An ASCII STL of the cube [-half, half]^3 (12 triangles)."""
    v = np.array([[x, y, z] for x in (-half, half) for y in (-half, half) for z in (-half, half)])
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
             (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]  # fmt: skip
    lines = ["solid cube"]
    for a, b, c in faces:
        lines += ["facet normal 0 0 0", "outer loop"]
        lines += [f"vertex {x} {y} {z}" for x, y, z in (v[a], v[b], v[c])]
        lines += ["endloop", "endfacet"]
    path.write_text("\n".join([*lines, "endsolid cube"]) + "\n")


def test_mesh_shape_matches_the_box(tmp_path: Path, planar4):
    from multipreview.evaluator import make_evaluator

    _cube_stl(tmp_path / "cube.stl", 0.1)
    common = "xyz = [0.3, 0.4, 0.0]\n"
    head = 'safety_distance = 0.05\n[[shapes]]\nname = "s"\n'
    (tmp_path / "mesh.toml").write_text(f'{head}type = "mesh"\nfile = "cube.stl"\n{common}')
    (tmp_path / "box.toml").write_text(f'{head}type = "box"\nsize = [0.2, 0.2, 0.2]\n{common}')
    Q = planar4.random_configurations(20, np.random.default_rng(5))
    box = make_evaluator(planar4, "x y", load_scene(tmp_path / "box.toml"), "reference").evaluate(Q)
    for backend in ("reference", "fast"):
        mesh = make_evaluator(planar4, "x y", load_scene(tmp_path / "mesh.toml"), backend).evaluate(
            Q
        )
        clear = box.distances > 1e-3
        assert np.allclose(mesh.distances[clear], box.distances[clear], atol=1e-6), backend
