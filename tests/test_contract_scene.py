"""Contract of the scene layer (issue 13): any file ends in a Scene or a SceneError.

Hypothesis mutates the shipped ``scenes/pa10-paper.toml``: keys removed, added or
retyped (strings, booleans, NaN, inf, huge numbers, lists, tables), shapes
dropped or duplicated, meshes that are missing, garbage or real, and raw texts
(empty, truncated, random bytes, non-UTF-8). ``load_scene`` must return a
:class:`~multipreview.scene.Scene` whose shapes build as Coal geometry, or raise a
:class:`~multipreview.errors.MultipreviewError`; any other exception fails.
"""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from multipreview import MultipreviewError
from multipreview.scene import Scene, builtin_scenes, load_scene

BASE = tomllib.loads(builtin_scenes()["pa10-paper"].read_text())
KEYS = ["name", "description", "safety_distance", "shapes", "type", "size", "radius", "length",
        "xyz", "rpy", "color", "role", "file", "scale", "extra"]  # fmt: skip
TETRAHEDRON = """solid t
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 1 0 0
  vertex 0 1 0
 endloop
endfacet
facet normal 0 -1 0
 outer loop
  vertex 0 0 0
  vertex 0 0 1
  vertex 1 0 0
 endloop
endfacet
facet normal -1 0 0
 outer loop
  vertex 0 0 0
  vertex 0 1 0
  vertex 0 0 1
 endloop
endfacet
facet normal 1 1 1
 outer loop
  vertex 1 0 0
  vertex 0 0 1
  vertex 0 1 0
 endloop
endfacet
endsolid t
"""
MESH_FILES = ["tetra.stl", "garbage.stl", "empty.obj", "missing.stl", ".", "", "tetra.stl/x"]

scalars = st.one_of(
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 0.0, -0.0, 1e-300, 1e308, 0.1, 1.0]),
    st.booleans(),
    st.text(max_size=12),
    st.sampled_from(["box", "sphere", "cylinder", "capsule", "mesh", "target", "obstacle"]),
    st.sampled_from(MESH_FILES),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5), st.dictionaries(st.sampled_from(KEYS), inner, max_size=3)
    ),
    max_leaves=8,
)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return '"' + "".join(c if c.isprintable() and c not in '"\\' else f"\\u{ord(c):04x}"
                             for c in v) + '"'  # fmt: skip
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def _dump(data: dict[str, Any]) -> str:
    """TOML text for a scene-like table (shapes as an array of tables when possible)."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items() if k != "shapes"]
    shapes = data.get("shapes")
    if isinstance(shapes, list) and shapes and all(isinstance(s, dict) for s in shapes):
        for shape in shapes:
            lines.append("[[shapes]]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in shape.items()]
    elif "shapes" in data:
        lines.insert(0, f"shapes = {_toml_value(shapes)}")
    return "\n".join(lines) + "\n"


@st.composite
def mutated_tables(draw: st.DrawFn) -> dict[str, Any]:
    data = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 4))):
        shapes = data.get("shapes")
        in_shape = isinstance(shapes, list) and shapes and draw(st.booleans())
        target = draw(st.sampled_from(shapes)) if in_shape else data
        if not isinstance(target, dict):
            continue
        action = draw(st.sampled_from(["delete", "set", "set", "add", "shapes"]))
        if action == "delete" and target:
            del target[draw(st.sampled_from(sorted(target)))]
        elif action == "set" and target:
            target[draw(st.sampled_from(sorted(target)))] = draw(values)
        elif action == "add":
            target[draw(st.sampled_from(KEYS))] = draw(values)
        elif isinstance(shapes, list) and shapes:
            kind = draw(st.sampled_from(["drop", "dup", "mesh"]))
            if kind == "drop":
                shapes.pop()
            elif kind == "dup":
                shapes.append(copy.deepcopy(shapes[0]))
            else:
                shapes.append({"name": "part", "type": "mesh", "xyz": [-0.3, 0.4, 0.2],
                               "file": draw(st.sampled_from(MESH_FILES))})  # fmt: skip
    return data


raw_texts = st.one_of(
    st.just(b""),
    st.binary(max_size=64),
    st.builds(lambda n: _dump(BASE).encode()[:n], st.integers(0, 600)),
    st.builds(
        lambda b: _dump(BASE).encode() + b, st.sampled_from([b"\xff", b"\xe9t\xe9", b"\x00"])
    ),
    st.text(max_size=40).map(str.encode),
)


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("contract_scene")
    (path / "tetra.stl").write_text(TETRAHEDRON)
    (path / "garbage.stl").write_bytes(b"solid nothing here\x00\xff" * 3)
    (path / "empty.obj").write_bytes(b"")
    return path


def _check(folder: Path, content: bytes) -> None:
    path = folder / "scene.toml"
    path.write_bytes(content)
    try:
        scene = load_scene(path)
    except MultipreviewError:
        return
    assert isinstance(scene, Scene)
    for shape in scene.shapes:
        shape.coal_geometry()


@settings(max_examples=250, deadline=2000, suppress_health_check=[HealthCheck.too_slow])
@given(data=mutated_tables())
def test_mutated_scene_gives_a_scene_or_a_scene_error(folder, data):
    _check(folder, _dump(data).encode("utf-8"))


@settings(max_examples=80, deadline=2000)
@given(content=raw_texts)
def test_raw_scene_bytes_give_a_scene_or_a_scene_error(folder, content):
    _check(folder, content)


def test_the_contract_meets_a_real_mesh(folder):
    """The mutations above can yield a valid mesh scene: make sure that path works."""
    data = copy.deepcopy(BASE)
    data["shapes"].append({"name": "part", "type": "mesh", "file": "tetra.stl"})
    path = folder / "mesh.toml"
    path.write_text(_dump(data))
    assert load_scene(path).shape("part").mesh_file == folder / "tetra.stl"
