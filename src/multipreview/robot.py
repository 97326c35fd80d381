"""Robot models: xacro expansion, URDF loading into Pinocchio, collision geometry.

A :class:`Robot` is a serial chain of 1-DoF joints from its base to a hand frame.
It holds the Pinocchio model, the collision and visual geometry models, and the
ordered *link-tip* frames: the tip of link i is the origin of joint i+1, and the
tip of the last link is the hand point (formulation Sec. 1).

Specs understood by :func:`load_robot`:

- ``"pa10"``, ``"planar4"``: the xacro models shipped in ``urdf/``;
- a path to a ``.urdf`` or ``.xacro`` file;
- an ``example-robot-data`` robot name (``"panda"``, ``"ur5"``, ``"z1"``, ...).

Trust: a xacro file is code. xacro evaluates ``${...}`` with Python's ``eval``
(its "no builtins, no ``__`` names" check is escapable through ``python.vars``
and ``python.type``), ``$(eval ...)`` with Python's full builtins, and
``$(env ...)`` / ``$(optenv ...)`` copy environment variables into the URDF.
:func:`load_robot` therefore expands a xacro file that is not a built-in model
in *untrusted* mode unless ``trusted=True`` is given (see :func:`expand_xacro`
and :data:`SAFE_XACRO_CALLS` for what that mode allows).
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import tempfile
import xml.dom.minidom
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import NamedTuple

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from multipreview._arrays import as_batch, as_vector, readonly
from multipreview._xacro_safety import trusted_expansion, untrusted_expansion
from multipreview.errors import FrameError, ModelLoadError, ShapeError, choices

XACRO_NS = "http://www.ros.org/wiki/xacro"
_HERE = Path(__file__).resolve().parent

#: Robots shipped with multipreview, by name -> xacro file in ``urdf/``.
BUILTIN_ROBOTS: dict[str, str] = {"pa10": "pa10.urdf.xacro", "planar4": "planar4.urdf.xacro"}

#: Joint types whose single coordinate is an angle or a length (nq = nv = 1).
_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
_PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")


def data_dir(name: str) -> Path:
    """Folder of shipped data (``urdf``, ``scenes``): in the wheel or in a source checkout.

    Raises:
        ModelLoadError: the folder is in neither place.
    """
    for root in (_HERE / "data", _HERE.parents[1]):
        path = root / name
        if path.is_dir():
            return path
    raise ModelLoadError(
        f"data folder {name!r} not found under {_HERE / 'data'} or {_HERE.parents[1]}"
    )


#: example-robot-data's name suffix of a robot's primitive collision model (``panda_collision``)
PRIMITIVE_SUFFIX = "_collision"


def collision_summary(robot: Robot) -> dict[str, int]:
    """The moving links' collision shapes counted by kind (``mesh``, ``convex``, ``sphere``, ...).

    ``convex`` shapes are the convex hulls of meshes (:data:`MESH_MODES`) or convex
    shapes of the file.
    """
    kinds: dict[str, int] = {}
    for obj in robot.collision_model.geometryObjects:
        if obj.parentJoint == 0:
            continue
        name = type(obj.geometry).__name__.lower()
        kind = "mesh" if name.startswith("bvh") else "convex" if "convex" in name else name
        kinds[kind] = kinds.get(kind, 0) + 1
    return kinds


def collision_model(robot: Robot) -> str:
    """Which collision model was taken, in words (``info`` prints it).

    ``"primitive shapes"``, ``"convex hulls of the meshes"`` (or with primitives),
    ``"meshes"`` (as Coal BVHs), or ``"none"``.
    """
    kinds = collision_summary(robot)
    if not kinds:
        return "none"
    parts = {
        "convex": "convex hulls of the meshes" if robot.meshes == "hulls" else "convex shapes",
        "mesh": "meshes",
    }
    named = [parts[k] for k in ("convex", "mesh") if k in kinds]
    if len(named) < len(kinds):
        named.append("primitive shapes")
    return " and ".join(named)


def erd_robots_dir() -> Path:
    """The ``robots`` folder installed by ``example-robot-data`` (files only, no module).

    Raises:
        ModelLoadError: ``example-robot-data`` is not installed.
    """
    candidates = [Path(p) for p in sys.path if p] + [Path(sys.prefix) / "share"]
    for base in candidates:
        for sub in ("cmeel.prefix/share/example-robot-data/robots", "example-robot-data/robots"):
            path = base / sub
            if path.is_dir():
                return path
    raise ModelLoadError("example-robot-data is not installed (pip install example-robot-data)")


def erd_robot_names() -> dict[str, Path]:
    """Map each example-robot-data URDF name (``panda``, ``ur5``, ...) to its file."""
    names: dict[str, Path] = {}
    for urdf in sorted(erd_robots_dir().glob("*/urdf/*.urdf")):
        stem = urdf.stem
        names.setdefault(stem, urdf)
        if stem.endswith("_robot"):
            names.setdefault(stem[: -len("_robot")], urdf)
    return names


def read_utf8(path: Path, what: str = "file") -> str:
    """The text of ``path``, decoded as UTF-8.

    Raises:
        ModelLoadError: the file cannot be read or is not UTF-8 (names the byte offset).
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ModelLoadError(f"{path}: cannot read the {what}: {exc.strerror or exc}") from exc
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelLoadError(
            f"{path}: the {what} is not UTF-8 text (byte {exc.start}: "
            f"{data[exc.start : exc.start + 1]!r}); save it as UTF-8"
        ) from exc


def xacro_args(path: Path) -> dict[str, str | None]:
    """The ``<xacro:arg>`` names declared in a xacro file, with their defaults.

    Raises:
        ModelLoadError: the file is not UTF-8 or not well-formed XML.
    """
    text = read_utf8(path, "xacro file")
    try:
        root = ET.fromstring(text.encode("utf-8"))
    except ET.ParseError as exc:
        raise ModelLoadError(f"{path}: not well-formed XML: {exc}") from exc
    return {el.attrib["name"]: el.attrib.get("default") for el in root.iter(f"{{{XACRO_NS}}}arg")}


class ArgRule(NamedTuple):
    """What a built-in model's xacro argument accepts.

    Attributes:
        size: how many numbers (3 for ``base_xyz``).
        low: exclusive lower bound of each number.
        high: exclusive upper bound of each number.
        meaning: what the argument is, for messages.
    """

    size: int
    low: float
    high: float
    meaning: str


_LENGTH = ArgRule(1, 0.0, 10.0, "a length [m]")
_XYZ = ArgRule(3, -1000.0, 1000.0, "a position 'x y z' [m]")

#: Rules for the xacro arguments of the built-in models (checked before expansion).
BUILTIN_ARG_RULES: dict[str, dict[str, ArgRule]] = {
    "pa10": {
        "tool_length": _LENGTH,
        "base_xyz": _XYZ,
        "s3_offset": ArgRule(1, 0.0, 0.45, "S3's height above S2 [m], within the upper arm"),
        "e2_offset": ArgRule(1, 0.0, 0.48, "E2's distance beyond E1 [m], within the forearm"),
    },
    "planar4": {
        **{f"l{i}": _LENGTH for i in range(1, 5)},
        "radius": ArgRule(1, 0.0, 1.0, "the link radius [m]"),
        "base_xyz": _XYZ,
        **{
            f"j{i}_{end}": ArgRule(
                1, -math.pi - 1e-9, math.pi + 1e-9, f"J{i}'s {end} limit [rad], in [-pi, pi]"
            )
            for i in range(1, 5)
            for end in ("lower", "upper")
        },
    },
}


def _arg_numbers(where: str, value: object) -> list[float]:
    """The numbers in an argument value: a number, a sequence, or text ``"x y z"``."""
    parts: list[object]
    if isinstance(value, str):
        parts = list(value.replace(",", " ").split())
    elif isinstance(value, Sequence | np.ndarray):
        parts = list(value)
    else:
        parts = [value]
    numbers = []
    for part in parts:
        if isinstance(part, bool) or not isinstance(part, str | int | float | np.number):
            raise ModelLoadError(f"{where}: expected numbers, got {value!r}")
        try:
            numbers.append(float(part))
        except ValueError:
            raise ModelLoadError(f"{where}: expected numbers, got {value!r}") from None
    return numbers


def check_builtin_args(robot: str, args: dict[str, object]) -> None:
    """Check the xacro arguments of built-in model ``robot`` against :data:`BUILTIN_ARG_RULES`.

    Raises:
        ModelLoadError: a value that is not the right count of finite numbers in range,
            naming the argument, what it is, and the value.
    """
    rules = BUILTIN_ARG_RULES.get(robot, {})
    for name, value in args.items():
        rule = rules.get(name)
        if rule is None:
            continue  # unknown names are reported by expand_xacro with the valid ones
        where = f"{robot}: xacro argument {name} ({rule.meaning})"
        numbers = _arg_numbers(where, value)
        if len(numbers) != rule.size:
            raise ModelLoadError(f"{where}: expected {rule.size} number(s), got {value!r}")
        for x in numbers:
            if not (math.isfinite(x) and rule.low < x < rule.high):
                raise ModelLoadError(
                    f"{where}: expected finite number(s) in ({rule.low:g}, {rule.high:g}), "
                    f"got {value!r}"
                )


def _format_arg(path: Path, name: str, value: object) -> str:
    """A xacro argument as text; numbers must be finite, strings must not read as nan/inf."""
    where = f"{path}: xacro argument {name}"
    if isinstance(value, str):
        with contextlib.suppress(ValueError):
            if not math.isfinite(float(value)):
                raise ModelLoadError(f"{where}: expected a finite value, got {value!r}")
        return value
    numbers = _arg_numbers(where, value)
    bad = [x for x in numbers if not math.isfinite(x)]
    if bad:
        raise ModelLoadError(f"{where}: expected finite numbers, got {value!r}")
    return " ".join(repr(x) for x in numbers)


def expand_xacro(path: str | os.PathLike[str], *, trusted: bool = False, **args: object) -> str:
    """Expand a xacro file with the ``xacro`` Python package (no ROS) into URDF text.

    Args:
        path: the ``.xacro`` file.
        trusted: expand as xacro does, running any Python the file holds. When False
            (the default), ``$(eval)``, ``$(env)``, ``$(optenv)`` and any ``${...}``
            beyond plain arithmetic are refused (:mod:`multipreview._xacro_safety`).
        **args: values for its ``<xacro:arg>`` (numbers, strings, or sequences such as
            ``base_xyz=(x, y, z)`` [m]).

    Returns:
        The URDF as text, without xacro's banner comment.

    Raises:
        ModelLoadError: missing or non-UTF-8 file, malformed XML, unknown or non-finite
            argument, a construct refused in untrusted mode, or a xacro error.
    """
    import xacro  # imported here: it is slow to import and only this function needs it

    if not isinstance(path, str | os.PathLike):
        raise ModelLoadError(f"xacro path must be a str or os.PathLike, got {path!r}")
    path = Path(path)
    if not path.is_file():
        raise ModelLoadError(f"xacro file not found: {path}")
    declared = xacro_args(path)
    unknown = sorted(set(args) - set(declared))
    if unknown:
        raise ModelLoadError(
            f"{path}: unknown xacro argument(s) {choices(unknown)}; "
            f"arguments are: {choices(declared) or '(none)'}"
        )
    mappings = {k: _format_arg(path, k, v) for k, v in args.items()}
    guard = trusted_expansion if trusted else untrusted_expansion
    with guard() as refusals:
        try:
            doc = xacro.process_file(str(path), mappings=mappings)
        except Exception as exc:  # xacro raises XacroException, NameError, xml errors...
            if refusals:
                raise ModelLoadError(
                    f"{path}: untrusted xacro: {refusals[0]}. A xacro file is code: load it with "
                    "trusted=True (CLI: --trusted) only if you trust its author"
                ) from exc
            raise ModelLoadError(f"{path}: xacro expansion failed: {exc}") from exc
    for node in list(doc.childNodes):
        if node.nodeType == xml.dom.minidom.Node.COMMENT_NODE and (
            "by xacro" in node.data or "BY HAND" in node.data or set(node.data.strip()) <= {"="}
        ):
            doc.removeChild(node)
    return str(doc.toprettyxml(indent="  "))


@dataclass(frozen=True)
class JointInfo:
    """One actuated joint of the chain.

    Attributes:
        name: joint name in the URDF.
        index: its index in q.
        lower: lower position limit [rad] or [m].
        upper: upper position limit [rad] or [m].
        velocity: speed limit [rad/s] or [m/s].
    """

    name: str
    index: int
    lower: float
    upper: float
    velocity: float


@dataclass(frozen=True, eq=False)
class Robot:
    """A serial arm: Pinocchio model, geometry, link tips and limits.

    Build it with :func:`load_robot`. The models belong to the Robot: treat them as
    read-only (make a copy before changing one).

    Attributes:
        name: robot name (URDF ``<robot name>``).
        model: the Pinocchio model, ``nq`` = number of links n.
        collision_model: Pinocchio/Coal collision geometry.
        visual_model: Pinocchio visual geometry.
        urdf: the URDF text the models were built from.
        hand: name of the hand frame (tip of link n).
        tips: names of the link-tip frames, one per link, the hand last.
        source: the file the model came from, if any.
        meshes: how the links' mesh collision shapes are used, one of
            :data:`MESH_MODES` (``"hulls"``: replaced by their convex hulls).
    """

    name: str
    model: pin.Model
    collision_model: pin.GeometryModel
    visual_model: pin.GeometryModel
    urdf: str
    hand: str
    tips: tuple[str, ...]
    source: Path | None = None
    meshes: str = "hulls"

    @property
    def nq(self) -> int:
        """Number of joints (= links) n."""
        return int(self.model.nq)

    @cached_property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in q order."""
        return tuple(self.model.names[1:])

    @cached_property
    def tip_frame_ids(self) -> tuple[int, ...]:
        """Pinocchio frame ids of :attr:`tips`."""
        return tuple(int(self.model.getFrameId(t)) for t in self.tips)

    @cached_property
    def lower(self) -> NDArray[np.float64]:
        """Lower joint limits, ``(nq,)`` [rad]."""
        return readonly(self.model.lowerPositionLimit)

    @cached_property
    def upper(self) -> NDArray[np.float64]:
        """Upper joint limits, ``(nq,)`` [rad]."""
        return readonly(self.model.upperPositionLimit)

    @cached_property
    def velocity_limit(self) -> NDArray[np.float64]:
        """Joint speed limits, ``(nq,)`` [rad/s]."""
        return readonly(self.model.velocityLimit)

    @cached_property
    def joints(self) -> tuple[JointInfo, ...]:
        """The joints with their limits, in q order."""
        return tuple(
            JointInfo(
                n, i, float(self.lower[i]), float(self.upper[i]), float(self.velocity_limit[i])
            )
            for i, n in enumerate(self.joint_names)
        )

    def joint_index(self, name: str) -> int:
        """Index in q of the joint ``name``.

        Raises:
            FrameError: no such joint.
        """
        if name not in self.joint_names:
            raise FrameError(
                f"unknown joint {name!r} in robot {self.name!r}; "
                f"joints are: {choices(self.joint_names)}"
            )
        return self.joint_names.index(name)

    def frame_id(self, name: str) -> int:
        """Pinocchio id of the frame ``name``.

        Raises:
            FrameError: no such frame.
        """
        if not self.model.existFrame(name):
            frames = [f.name for f in self.model.frames]
            raise FrameError(
                f"unknown frame {name!r} in robot {self.name!r}; frames are: {choices(frames)}"
            )
        return int(self.model.getFrameId(name))

    def check_q(self, q: ArrayLike) -> NDArray[np.float64]:
        """Return ``q`` as a finite ``(nq,)`` float array [rad].

        Raises:
            ShapeError: wrong shape, NaN or inf.
        """
        return as_vector(q, self.nq, "q")

    def check_batch(self, Q: ArrayLike) -> NDArray[np.float64]:
        """Return ``Q`` as a finite ``(N, nq)`` float array [rad].

        Raises:
            ShapeError: wrong shape, NaN or inf.
        """
        return as_batch(Q, self.nq, "Q")

    def within_limits(self, Q: ArrayLike) -> NDArray[np.bool_]:
        """Whether each configuration lies inside the joint limits: ``(N,)``."""
        Q = self.check_batch(Q)
        return np.all((self.lower <= Q) & (self.upper >= Q), axis=1)

    def random_configurations(self, n: int, rng: np.random.Generator) -> NDArray[np.float64]:
        """``n`` configurations drawn uniformly within the joint limits: ``(n, nq)``.

        Raises:
            ShapeError: ``n`` is not an int >= 0.
        """
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
            raise ShapeError(f"number of configurations must be an int >= 0, got {n!r}")
        return rng.uniform(self.lower, self.upper, size=(n, self.nq))

    def neutral(self) -> NDArray[np.float64]:
        """The zero configuration, clipped into the limits: ``(nq,)``."""
        return np.clip(np.zeros(self.nq), self.lower, self.upper)


def _resolve(spec: object) -> tuple[Path, str]:
    """Find the file for ``spec``; return it and its default hand frame name ('' = last frame)."""
    if not isinstance(spec, str | os.PathLike):
        raise ModelLoadError(
            f"robot spec must be a name or a path (str or os.PathLike), got "
            f"{type(spec).__name__} {spec!r}; built-in robots are: {choices(BUILTIN_ROBOTS)}"
        )
    text = os.fspath(spec)
    if not isinstance(text, str) or not text.strip():
        raise ModelLoadError(
            f"robot spec must be a non-empty name or path, got {text!r}; "
            f"built-in robots are: {choices(BUILTIN_ROBOTS)}"
        )
    if text in BUILTIN_ROBOTS:
        return data_dir("urdf") / BUILTIN_ROBOTS[text], ""
    path = Path(text)
    if path.suffix in (".urdf", ".xacro") or os.sep in text or path.exists():
        if not path.is_file():
            raise ModelLoadError(f"robot file not found: {path}")
        return path, ""
    try:
        erd = erd_robot_names()
    except ModelLoadError:
        erd = {}
    if text in erd:
        # a robot that ships a primitive collision model (example-robot-data's
        # panda_collision) is loaded from it: Coal on meshes is ~100x slower
        return erd.get(f"{text}{PRIMITIVE_SUFFIX}", erd[text]), ""
    raise ModelLoadError(
        f"unknown robot {text!r}; give a .urdf/.xacro path, a built-in robot "
        f"({choices(BUILTIN_ROBOTS)}), or an example-robot-data name ({choices(sorted(erd))})"
    )


@contextlib.contextmanager
def _captured_stderr() -> Iterator[list[str]]:
    """Redirect file descriptor 2 (where urdfdom and Pinocchio print) into a list."""
    captured: list[str] = []
    sys.stderr.flush()
    with tempfile.TemporaryFile() as tmp:
        saved = os.dup(2)
        os.dup2(tmp.fileno(), 2)
        try:
            yield captured
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            captured.append(tmp.read().decode("utf-8", "replace").strip())


def _check_joints(model: pin.Model, where: str) -> None:
    """Each joint: 1-DoF revolute/prismatic, finite lower < upper, speed > 0, finite origin."""
    for j in range(1, model.njoints):
        name, kind = model.names[j], model.joints[j].shortname()
        if kind not in _REVOLUTE + _PRISMATIC or model.joints[j].nq != 1:
            raise ModelLoadError(
                f"{where}: joint {name!r} is {kind}; multipreview supports 1-DoF "
                "revolute and prismatic joints (a 'continuous' URDF joint is not one: "
                "give it limits)"
            )
        i = model.joints[j].idx_q
        lo, hi = float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i])
        speed = float(model.velocityLimit[model.joints[j].idx_v])
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ModelLoadError(
                f"{where}: joint {name!r} limits must be finite with lower < upper, got "
                f"lower = {lo}, upper = {hi}"
            )
        if not (math.isfinite(speed) and speed > 0.0):
            raise ModelLoadError(
                f"{where}: joint {name!r} velocity limit must be finite and > 0, got {speed}"
            )
        placement = model.jointPlacements[j]
        if not np.all(np.isfinite(placement.homogeneous)):
            raise ModelLoadError(f"{where}: joint {name!r} origin is not finite: {placement}")


def _check_urdf_limits(root: ET.Element, where: str) -> None:
    """The ``<limit>`` of each joint: numbers, finite, lower <= upper, velocity >= 0.

    Checked on the XML, before the URDF parser (which names no joint), so that the
    message names the joint and the attribute.
    """
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if limit is None:
            continue
        name = joint.attrib.get("name", "?")
        values: dict[str, float] = {}
        for key in ("lower", "upper", "velocity", "effort"):
            if key not in limit.attrib:
                continue
            try:
                values[key] = float(limit.attrib[key])
            except ValueError:
                values[key] = math.nan
            if not math.isfinite(values[key]):
                raise ModelLoadError(
                    f"{where}: joint {name!r} <limit {key}>: expected a finite number, "
                    f"got {limit.attrib[key]!r}"
                )
        if values.get("lower", 0.0) > values.get("upper", 0.0):
            raise ModelLoadError(
                f"{where}: joint {name!r} limits must have lower < upper, got "
                f"lower = {values['lower']}, upper = {values['upper']}"
            )
        if values.get("velocity", 0.0) < 0.0:
            raise ModelLoadError(
                f"{where}: joint {name!r} velocity limit must be finite and > 0, got "
                f"{values['velocity']}"
            )


def _shape_sizes(geom: object) -> dict[str, float]:
    """The size parameters of a Coal primitive, by name (empty for a mesh)."""
    import coal

    if isinstance(geom, coal.Box):
        return {f"size[{k}]": 2.0 * float(v) for k, v in enumerate(geom.halfSide)}
    if isinstance(geom, coal.Sphere):
        return {"radius": float(geom.radius)}
    if isinstance(geom, coal.Cylinder | coal.Capsule | coal.Cone):
        return {"radius": float(geom.radius), "length": 2.0 * float(geom.halfLength)}
    return {}


def _check_geometry(collision: pin.GeometryModel, where: str) -> None:
    """Every collision primitive has finite sizes > 0 and a finite placement."""
    for obj in collision.geometryObjects:
        for key, value in _shape_sizes(obj.geometry).items():
            if not (math.isfinite(value) and value > 0.0):
                raise ModelLoadError(
                    f"{where}: collision geometry {obj.name!r}: {key} must be finite and > 0 "
                    f"[m], got {value}"
                )
        if not np.all(np.isfinite(obj.placement.homogeneous)):
            raise ModelLoadError(
                f"{where}: collision geometry {obj.name!r} placement is not finite"
            )


def _build_models(
    urdf: str, where: str, package_dirs: list[str]
) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]:
    """Pinocchio model, collision and visual geometry from URDF text; parser output kept."""
    try:
        root = ET.fromstring(urdf.encode("utf-8"))
    except ET.ParseError as exc:
        raise ModelLoadError(f"{where}: not well-formed URDF: {exc}") from exc
    _check_urdf_limits(root, where)
    with _captured_stderr() as noise:
        try:
            model = pin.buildModelFromXML(urdf)
            collision = pin.buildGeomFromUrdfString(
                model, urdf, pin.GeometryType.COLLISION, package_dirs=package_dirs
            )
            visual = pin.buildGeomFromUrdfString(
                model, urdf, pin.GeometryType.VISUAL, package_dirs=package_dirs
            )
        except (RuntimeError, ValueError) as exc:
            error: Exception | None = exc
        else:
            error = None
    if error is not None:
        detail = " ".join(line.strip() for line in noise[0].splitlines() if line.strip())
        raise ModelLoadError(
            f"{where}: not a valid URDF model: {error}"
            + (f" (URDF parser: {detail})" if detail else "")
        ) from error
    return model, collision, visual


#: How the links' mesh collision shapes are used: ``"hulls"`` replaces each by its convex
#: hull (Coal's qhull; a hull contains its mesh, so a distance to it is never larger:
#: conservative, and Coal's convex-convex distance is much faster than a mesh's BVH),
#: ``"meshes"`` keeps the meshes.
MESH_MODES = ("hulls", "meshes")


def _mesh_hulls(collision: pin.GeometryModel, where: str) -> None:
    """Replace every mesh (BVH) shape of ``collision`` (ours, just built) by its convex hull.

    Raises:
        ModelLoadError: Coal cannot build a shape's hull (the message names it).
    """
    for obj in collision.geometryObjects:
        geom = obj.geometry
        if not isinstance(geom, coal.BVHModelBase):
            continue
        try:
            geom.buildConvexHull(True, "Qt")
        except (RuntimeError, ValueError) as exc:
            raise ModelLoadError(
                f"{where}: collision shape {obj.name!r}: Coal could not build the convex hull "
                f"of its mesh ({exc}); load the robot with meshes='meshes'"
            ) from exc
        obj.geometry = geom.convex


def _serial_chain(model: pin.Model, hand_id: int) -> list[int]:
    """Joint ids from the base to the hand's parent joint."""
    chain = []
    j = int(model.frames[hand_id].parentJoint)
    while j > 0:
        chain.append(j)
        j = int(model.parents[j])
    return chain[::-1]


def _add_tip_frames(model: pin.Model) -> tuple[str, ...]:
    """Add to ``model`` (ours, just built) a frame at the tip of each link but the last.

    The tip of link i is the origin of joint i+1, but a frame attached to joint i, so
    that its angular velocity is link i's (Eq. 10) and columns j > i of its Jacobian
    are zero (Eq. 5). Named ``<body of joint i>_tip``.
    """
    names = []
    for j in range(1, model.njoints - 1):
        body = next(
            (f.name for f in model.frames if f.parentJoint == j and f.type == pin.FrameType.BODY),
            model.names[j],
        )
        name = f"{body}_tip"
        while model.existFrame(name):
            name += "_"
        parent_frame = int(model.getFrameId(model.names[j], pin.FrameType.JOINT))
        model.addFrame(
            pin.Frame(name, j, parent_frame, model.jointPlacements[j + 1], pin.FrameType.OP_FRAME)
        )
        names.append(name)
    return tuple(names)


def load_robot(
    spec: str | os.PathLike[str],
    hand: str | None = None,
    *,
    trusted: bool = False,
    meshes: str = "hulls",
    **xacro_args: object,
) -> Robot:
    """Load a serial arm from a built-in name, a URDF/xacro path or example-robot-data.

    Joints not on the chain from the base to the hand (a gripper's fingers) are
    locked at zero. Mesh files are found through ``package://`` URIs relative to the
    file's folder and to example-robot-data. The joints must have finite limits
    ``lower < upper`` and a finite speed limit > 0; collision primitives finite
    sizes > 0.

    Args:
        spec: ``"pa10"``, ``"planar4"``, a ``.urdf``/``.xacro`` path, or an
            example-robot-data robot name.
        hand: the hand frame (tip of the last link); default: the model's last frame.
        trusted: expand a user's xacro file as xacro does, running the Python it
            holds (see :func:`expand_xacro`); the built-in models are always trusted.
        meshes: how mesh collision shapes are used, one of :data:`MESH_MODES`
            (a robot that ships a primitive collision model is loaded from that).
        **xacro_args: arguments for a xacro file (e.g. ``tool_length=0.2`` [m],
            ``base_xyz=(-0.5, -0.05, 0)`` [m]); a built-in model's are checked first
            against :data:`BUILTIN_ARG_RULES`.

    Returns:
        The robot.

    Raises:
        ModelLoadError: unknown name, missing, non-UTF-8 or malformed file, bad xacro
            argument, a xacro construct refused in untrusted mode, invalid limits or
            geometry, or a chain with joints other than 1-DoF revolute/prismatic.
        FrameError: unknown hand frame.
    """
    _check_mesh_mode(meshes)
    path, default_hand = _resolve(spec)
    if hand is not None and not (isinstance(hand, str) and hand):
        raise FrameError(f"{path}: hand must be a frame name, got {hand!r}")
    builtin = next((k for k, v in BUILTIN_ROBOTS.items() if spec == k), None)
    if path.name.endswith(".xacro"):
        if builtin:
            check_builtin_args(builtin, xacro_args)
        urdf = expand_xacro(path, trusted=trusted or builtin is not None, **xacro_args)
    elif xacro_args:
        raise ModelLoadError(
            f"{path}: xacro arguments {choices(xacro_args)} given for a plain URDF"
        )
    else:
        urdf = read_utf8(path, "URDF file")
    return robot_from_urdf(urdf, hand=hand or default_hand or None, source=path, meshes=meshes)


def _package_dirs(path: Path | None) -> list[str]:
    """Folders searched for ``package://`` meshes.

    The file's folder and its parent, and example-robot-data's share folder when installed.
    """
    dirs = [] if path is None else [str(path.parent.resolve()), str(path.parent.parent.resolve())]
    with contextlib.suppress(ModelLoadError):
        dirs.append(str(erd_robots_dir().parent.parent))
    return dirs


def _hand_frame(model: pin.Model, hand: str | None, where: str) -> str:
    """The hand frame's name (default: the model's last frame).

    Raises:
        FrameError: unknown frame (the message lists the model's frames).
    """
    name = hand or model.frames[len(model.frames) - 1].name
    if not model.existFrame(name):
        frames = [f.name for f in model.frames]
        raise FrameError(f"{where}: unknown hand frame {name!r}; frames are: {choices(frames)}")
    return name


def _check_mesh_mode(meshes: object) -> None:
    """Raises: ModelLoadError: ``meshes`` is not one of :data:`MESH_MODES`."""
    if meshes not in MESH_MODES:
        raise ModelLoadError(f"meshes must be one of {choices(MESH_MODES)}, got {meshes!r}")


def robot_from_urdf(
    urdf: str,
    hand: str | None = None,
    source: str | os.PathLike[str] | None = None,
    meshes: str = "hulls",
) -> Robot:
    """Build a robot from URDF text (no xacro: nothing in it is run).

    This is how a run file's embedded URDF is loaded back.

    Args:
        urdf: the URDF text.
        hand: the hand frame; default: the model's last frame.
        source: the file the text came from: names it in messages, and its folder
            (and that folder's parent) is searched for ``package://`` meshes.
        meshes: how mesh collision shapes are used, one of :data:`MESH_MODES`.

    Raises:
        ModelLoadError: not a valid URDF, invalid limits or geometry, unsupported
            joints, an unknown ``meshes`` mode, or a mesh whose hull Coal cannot build.
        FrameError: unknown hand frame.
    """
    if not isinstance(urdf, str) or not urdf.strip():
        raise ModelLoadError(f"URDF text must be a non-empty string, got {urdf!r:.80}")
    _check_mesh_mode(meshes)
    path = Path(source) if source is not None else None
    where = str(path) if path is not None else "URDF text"
    model, collision, visual = _build_models(urdf, where, _package_dirs(path))
    hand_name = _hand_frame(model, hand, where)
    chain = _serial_chain(model, int(model.getFrameId(hand_name)))
    if not chain:
        raise ModelLoadError(f"{where}: hand frame {hand_name!r} is not moved by any joint")
    to_lock = [j for j in range(1, model.njoints) if j not in chain]
    if to_lock:
        model, (collision, visual) = pin.buildReducedModel(
            model, [collision, visual], to_lock, pin.neutral(model)
        )
    _check_joints(model, where)
    _check_geometry(collision, where)
    if meshes == "hulls":
        _mesh_hulls(collision, where)
    tips = (*_add_tip_frames(model), hand_name)
    default_name = path.stem if path is not None else "robot"
    return Robot(
        name=ET.fromstring(urdf.encode("utf-8")).attrib.get("name", default_name),
        model=model,
        collision_model=collision,
        visual_model=visual,
        urdf=urdf,
        hand=hand_name,
        tips=tips,
        source=path,
        meshes=meshes,
    )
