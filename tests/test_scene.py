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
