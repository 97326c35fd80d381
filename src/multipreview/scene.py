"""Scenes: the target object and obstacles as primitives, read from TOML files.

A scene file lists named shapes with poses, and the safety distance ``d_s`` of the
potential (formulation Sec. 3)::

    name = "pa10-paper"
    description = "..."
    safety_distance = 0.1          # d_s [m]

    [[shapes]]
    name = "workpiece"
    type = "box"                   # box | sphere | cylinder | capsule | mesh
    size = [0.25, 1.3, 0.6]        # box: full extents [m]
    xyz = [-0.825, -0.05, 0.3]     # centre [m]
    rpy = [0, 0, 0]                # roll-pitch-yaw [rad], optional

Sphere: ``radius``; cylinder and capsule: ``radius`` and ``length`` (along the
shape's z axis; a capsule's length is that of its segment); mesh: ``file``
(relative to the scene file) and optional ``scale``, loaded as a Coal BVH when the
scene is read (a file Coal cannot read as a mesh is a :class:`SceneError`).

Values: names and descriptions are strings; sizes are finite and in
``(0, MAX_SCENE_LENGTH]`` [m]; positions finite with ``|x| <= MAX_SCENE_LENGTH``;
angles finite; colours four numbers in [0, 1]; the file is UTF-8 TOML.
"""

from __future__ import annotations

import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from multipreview._arrays import readonly
from multipreview._toml import read_toml
from multipreview.errors import SceneError, choices
from multipreview.robot import data_dir

#: Shape types and the size fields each one needs.
SHAPE_FIELDS: dict[str, tuple[str, ...]] = {
    "box": ("size",),
    "sphere": ("radius",),
    "cylinder": ("radius", "length"),
    "capsule": ("radius", "length"),
    "mesh": ("file",),
}
_COMMON_FIELDS = ("name", "type", "xyz", "rpy", "color", "role")
_OPTIONAL = {"mesh": ("scale",)}

#: Largest size or coordinate [m] a scene may hold (beyond it Coal loses precision).
MAX_SCENE_LENGTH = 1000.0


@dataclass(frozen=True)
class Shape:
    """One primitive of a scene.

    Attributes:
        name: unique name in the scene.
        kind: ``"box"``, ``"sphere"``, ``"cylinder"``, ``"capsule"`` or ``"mesh"``.
        params: size [m]: box full extents ``(3,)``; sphere ``(radius,)``;
            cylinder/capsule ``(radius, length)``; mesh ``scale (3,)``.
        rotation: ``(3, 3)`` orientation in the world.
        translation: ``(3,)`` centre in the world [m].
        mesh_file: the mesh path, for ``kind == "mesh"``.
        color: RGBA for drawing.
        role: ``"target"`` (the object the hand works on) or ``"obstacle"``.
    """

    name: str
    kind: str
    params: NDArray[np.float64]
    rotation: NDArray[np.float64]
    translation: NDArray[np.float64]
    mesh_file: Path | None = None
    color: tuple[float, float, float, float] = (0.6, 0.6, 0.65, 1.0)
    role: str = "obstacle"

    @property
    def placement(self) -> pin.SE3:
        """World placement of the shape's frame."""
        return pin.SE3(np.array(self.rotation), np.array(self.translation))

    def coal_geometry(self) -> coal.CollisionGeometry:
        """The shape as a Coal geometry (a BVH for a mesh)."""
        p = self.params
        if self.kind == "box":
            return coal.Box(*p)
        if self.kind == "sphere":
            return coal.Sphere(p[0])
        if self.kind == "cylinder":
            return coal.Cylinder(p[0], p[1])
        if self.kind == "capsule":
            return coal.Capsule(p[0], p[1])
        loader = coal.MeshLoader()
        return loader.load(str(self.mesh_file), np.asarray(p))


@dataclass(frozen=True)
class Scene:
    """The object and obstacles around the arm, with the potential's safety distance.

    Attributes:
        name: scene name.
        shapes: the primitives.
        safety_distance: ``d_s`` [m] (formulation Sec. 3).
        description: what the scene is for.
        source: the file it was read from.
    """

    name: str
    shapes: tuple[Shape, ...]
    safety_distance: float
    description: str = ""
    source: Path | None = None

    def shape(self, name: str) -> Shape:
        """The shape called ``name``.

        Raises:
            SceneError: no such shape.
        """
        for s in self.shapes:
            if s.name == name:
                return s
        raise SceneError(
            f"no shape {name!r} in scene {self.name!r}; shapes are: "
            f"{choices(s.name for s in self.shapes)}"
        )


def builtin_scenes() -> dict[str, Path]:
    """Scenes shipped in ``scenes/``, by name."""
    return {p.stem: p for p in sorted(data_dir("scenes").glob("*.toml"))}


def _number(
    where: str, value: Any, positive: bool = False, bound: float = MAX_SCENE_LENGTH
) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SceneError(f"{where}: expected a number, got {type(value).__name__} {value!r}")
    x = float(value)
    if not np.isfinite(x):
        raise SceneError(f"{where}: expected a finite number, got {value!r}")
    if positive and x <= 0.0:
        raise SceneError(f"{where}: must be > 0, got {value!r}")
    if abs(x) > bound:
        raise SceneError(f"{where}: must be within [-{bound:g}, {bound:g}], got {value!r}")
    return x


def _vector(
    where: str, value: Any, size: int, positive: bool = False, bound: float = MAX_SCENE_LENGTH
) -> NDArray[np.float64]:
    if not isinstance(value, list) or len(value) != size:
        raise SceneError(f"{where}: expected a list of {size} numbers, got {value!r}")
    return np.array([_number(f"{where}[{i}]", v, positive, bound) for i, v in enumerate(value)])


def _text(where: str, value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise SceneError(f"{where}: expected a non-empty string, got {value!r}")
    return value


def _mesh(where: str, table: Mapping[str, Any], folder: Path) -> tuple[Path, NDArray[np.float64]]:
    """The mesh file (checked to load as a mesh with Coal) and its scale."""
    mesh_file = (folder / _text(f"{where}.file", table["file"])).resolve()
    if not mesh_file.is_file():
        raise SceneError(f"{where}.file: mesh not found: {mesh_file}")
    scale = _vector(f"{where}.scale", table.get("scale", [1.0, 1.0, 1.0]), 3, positive=True)
    try:
        coal.MeshLoader().load(str(mesh_file), scale)
    except (ValueError, RuntimeError) as exc:
        reason = " ".join(str(exc).split("message:", 1)[-1].split("Hint:")[0].split())
        raise SceneError(
            f"{where}.file: {mesh_file} is not a mesh Coal can read ({reason}); "
            "give an STL, OBJ, DAE or PLY file"
        ) from exc
    return mesh_file, scale


def _shape(where: str, table: Mapping[str, Any], folder: Path) -> Shape:
    if not isinstance(table, Mapping):
        raise SceneError(f"{where}: expected a table, got {table!r}")
    for key in ("name", "type"):
        if key not in table:
            raise SceneError(f"{where}: missing field {key!r}")
    name = _text(f"{where}.name", table["name"])
    kind = table["type"]
    if not isinstance(kind, str) or kind not in SHAPE_FIELDS:
        raise SceneError(
            f"{where}.type: unknown shape {kind!r}; shapes are: {choices(SHAPE_FIELDS)}"
        )
    allowed = set(_COMMON_FIELDS) | set(SHAPE_FIELDS[kind]) | set(_OPTIONAL.get(kind, ()))
    extra = sorted(set(table) - allowed)
    if extra:
        raise SceneError(
            f"{where}: unknown field(s) {choices(extra)} for a {kind}; "
            f"fields are: {choices(sorted(allowed))}"
        )
    for key in SHAPE_FIELDS[kind]:
        if key not in table:
            raise SceneError(f"{where}: missing field {key!r} for a {kind}")
    mesh_file = None
    if kind == "box":
        params = _vector(f"{where}.size", table["size"], 3, positive=True)
    elif kind == "sphere":
        params = np.array([_number(f"{where}.radius", table["radius"], positive=True)])
    elif kind in ("cylinder", "capsule"):
        params = np.array(
            [
                _number(f"{where}.radius", table["radius"], positive=True),
                _number(f"{where}.length", table["length"], positive=True),
            ]
        )
    else:
        mesh_file, params = _mesh(where, table, folder)
    xyz = _vector(f"{where}.xyz", table.get("xyz", [0.0, 0.0, 0.0]), 3)
    rpy = _vector(f"{where}.rpy", table.get("rpy", [0.0, 0.0, 0.0]), 3, bound=1e3)
    color = table.get("color", [0.6, 0.6, 0.65, 1.0])
    rgba = _vector(f"{where}.color", color, 4)
    if np.any((rgba < 0.0) | (rgba > 1.0)):
        raise SceneError(f"{where}.color: expected 4 numbers in [0, 1] (RGBA), got {color!r}")
    role = table.get("role", "obstacle")
    if not isinstance(role, str) or role not in ("target", "obstacle"):
        raise SceneError(f"{where}.role: expected 'target' or 'obstacle', got {role!r}")
    return Shape(
        name=name,
        kind=kind,
        params=readonly(params),
        rotation=readonly(pin.rpy.rpyToMatrix(*rpy)),
        translation=readonly(xyz),
        mesh_file=mesh_file,
        color=(float(rgba[0]), float(rgba[1]), float(rgba[2]), float(rgba[3])),
        role=role,
    )


def parse_scene(data: Mapping[str, Any], source: Path) -> Scene:
    """Build a scene from parsed TOML; ``source`` names the file in error messages.

    Raises:
        SceneError: a missing or invalid field, named as ``file: shapes[i].field``.
    """
    where = str(source)
    allowed = {"name", "description", "safety_distance", "shapes"}
    extra = sorted(set(data) - allowed)
    if extra:
        raise SceneError(
            f"{where}: unknown field(s) {choices(extra)}; fields are: {choices(sorted(allowed))}"
        )
    if "safety_distance" not in data:
        raise SceneError(f"{where}: missing field 'safety_distance' (d_s [m])")
    d_s = _number(f"{where}: safety_distance", data["safety_distance"], positive=True)
    for key in ("name", "description"):
        if key in data and not isinstance(data[key], str):
            raise SceneError(f"{where}: {key}: expected a string, got {data[key]!r}")
    raw = data.get("shapes")
    if not isinstance(raw, list) or not raw:
        raise SceneError(f"{where}: missing field 'shapes' (a non-empty array of tables)")
    shapes = tuple(_shape(f"{where}: shapes[{i}]", t, source.parent) for i, t in enumerate(raw))
    names = [s.name for s in shapes]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise SceneError(f"{where}: shape names repeat: {choices(dup)}")
    return Scene(
        name=str(data.get("name", source.stem)),
        shapes=shapes,
        safety_distance=d_s,
        description=str(data.get("description", "")),
        source=source,
    )


def load_scene(spec: str | os.PathLike[str]) -> Scene:
    """Read a scene: a shipped scene name (``"pa10-paper"``) or a TOML file path.

    Raises:
        SceneError: not a str/path, unknown name, missing or non-UTF-8 file, bad TOML,
            or an invalid field.
    """
    if not isinstance(spec, str | os.PathLike):
        raise SceneError(
            f"scene must be a name or a path, got {type(spec).__name__} {spec!r}; "
            f"shipped scenes are: {choices(builtin_scenes())}"
        )
    data, path = read_toml(spec, builtin_scenes(), "scene", SceneError)
    return parse_scene(data, path)


def scene_from_text(text: str, source: str | os.PathLike[str] = "<scene text>") -> Scene:
    """Build a scene from TOML text, e.g. the scene text embedded in a run file.

    Args:
        text: the TOML text.
        source: the file it stands for: names it in messages; a mesh's ``file`` is
            relative to its folder.

    Raises:
        SceneError: not a string, bad TOML, or an invalid field.
    """
    if not isinstance(text, str):
        raise SceneError(f"{source}: scene text must be a str, got {type(text).__name__}")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{source}: not valid TOML: {exc}") from exc
    return parse_scene(data, Path(source))
