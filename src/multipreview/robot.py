"""Robot models: xacro expansion, URDF loading into Pinocchio, collision geometry.

A :class:`Robot` is a serial chain of 1-DoF joints from its base to a hand frame.
It holds the Pinocchio model, the collision and visual geometry models, and the
ordered *link-tip* frames: the tip of link i is the origin of joint i+1, and the
tip of the last link is the hand point (formulation Sec. 1).

Specs understood by :func:`load_robot`:

- ``"pa10"``, ``"planar4"``: the xacro models shipped in ``urdf/``;
- a path to a ``.urdf`` or ``.xacro`` file;
- an ``example-robot-data`` robot name (``"panda"``, ``"ur5"``, ``"z1"``, ...).
"""

from __future__ import annotations

import contextlib
import os
import sys
import xml.dom.minidom
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from multipreview._arrays import as_batch, as_vector, readonly
from multipreview.errors import FrameError, ModelLoadError, choices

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


def xacro_args(path: Path) -> dict[str, str | None]:
    """The ``<xacro:arg>`` names declared in a xacro file, with their defaults.

    Raises:
        ModelLoadError: the file is not well-formed XML.
    """
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ModelLoadError(f"{path}: not well-formed XML: {exc}") from exc
    return {el.attrib["name"]: el.attrib.get("default") for el in root.iter(f"{{{XACRO_NS}}}arg")}


def _format_arg(value: object) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, Sequence | np.ndarray):
        return " ".join(repr(float(v)) for v in value)
    return repr(float(value))  # type: ignore[arg-type]


def expand_xacro(path: str | os.PathLike[str], **args: object) -> str:
    """Expand a xacro file with the ``xacro`` Python package (no ROS) into URDF text.

    Args:
        path: the ``.xacro`` file.
        **args: values for its ``<xacro:arg>`` (numbers, strings, or sequences such as
            ``base_xyz=(x, y, z)`` [m]).

    Returns:
        The URDF as text, without xacro's banner comment.

    Raises:
        ModelLoadError: missing file, malformed XML, unknown argument, or xacro error.
    """
    import xacro  # imported here: it is slow to import and only this function needs it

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
    mappings = {k: _format_arg(v) for k, v in args.items()}
    try:
        doc = xacro.process_file(str(path), mappings=mappings)
    except Exception as exc:  # xacro raises XacroException, NameError, xml errors...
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
    """

    name: str
    model: pin.Model
    collision_model: pin.GeometryModel
    visual_model: pin.GeometryModel
    urdf: str
    hand: str
    tips: tuple[str, ...]
    source: Path | None = None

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
        """``n`` configurations drawn uniformly within the joint limits: ``(n, nq)``."""
        return rng.uniform(self.lower, self.upper, size=(n, self.nq))

    def neutral(self) -> NDArray[np.float64]:
        """The zero configuration, clipped into the limits: ``(nq,)``."""
        return np.clip(np.zeros(self.nq), self.lower, self.upper)


def _resolve(spec: str | os.PathLike[str]) -> tuple[Path, str]:
    """Find the file for ``spec``; return it and its default hand frame name ('' = last frame)."""
    text = os.fspath(spec)
    if text in BUILTIN_ROBOTS:
        return data_dir("urdf") / BUILTIN_ROBOTS[text], ""
    path = Path(text)
    if path.suffix in (".urdf", ".xacro") or os.sep in text or path.exists():
        if not path.is_file():
            raise ModelLoadError(f"robot file not found: {path}")
        return path, ""
    erd = erd_robot_names()
    if text in erd:
        return erd[text], ""
    raise ModelLoadError(
        f"unknown robot {text!r}; give a .urdf/.xacro path, a built-in robot "
        f"({choices(BUILTIN_ROBOTS)}), or an example-robot-data name ({choices(sorted(erd))})"
    )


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
    spec: str | os.PathLike[str], hand: str | None = None, **xacro_args: object
) -> Robot:
    """Load a serial arm from a built-in name, a URDF/xacro path or example-robot-data.

    Joints not on the chain from the base to the hand (a gripper's fingers) are
    locked at zero. Mesh files are found through ``package://`` URIs relative to the
    file's folder and to example-robot-data.

    Args:
        spec: ``"pa10"``, ``"planar4"``, a ``.urdf``/``.xacro`` path, or an
            example-robot-data robot name.
        hand: the hand frame (tip of the last link); default: the model's last frame.
        **xacro_args: arguments for a xacro file (e.g. ``tool_length=0.2`` [m],
            ``base_xyz=(-0.5, -0.05, 0)`` [m]).

    Returns:
        The robot.

    Raises:
        ModelLoadError: unknown name, missing or malformed file, bad xacro argument,
            or a chain with joints other than 1-DoF revolute/prismatic.
        FrameError: unknown hand frame.
    """
    path, default_hand = _resolve(spec)
    if path.name.endswith(".xacro"):
        urdf = expand_xacro(path, **xacro_args)
    elif xacro_args:
        raise ModelLoadError(
            f"{path}: xacro arguments {choices(xacro_args)} given for a plain URDF"
        )
    else:
        urdf = path.read_text()
    try:
        ET.fromstring(urdf.encode())
    except ET.ParseError as exc:
        raise ModelLoadError(f"{path}: not well-formed URDF: {exc}") from exc

    package_dirs = [str(path.parent.resolve()), str(path.parent.parent.resolve())]
    with contextlib.suppress(ModelLoadError):  # meshes of example-robot-data, when installed
        package_dirs.append(str(erd_robots_dir().parent.parent))
    try:
        model = pin.buildModelFromXML(urdf)
        collision = pin.buildGeomFromUrdfString(
            model, urdf, pin.GeometryType.COLLISION, package_dirs=package_dirs
        )
        visual = pin.buildGeomFromUrdfString(
            model, urdf, pin.GeometryType.VISUAL, package_dirs=package_dirs
        )
    except (RuntimeError, ValueError) as exc:
        raise ModelLoadError(f"{path}: Pinocchio could not build the model: {exc}") from exc

    hand_name = hand or default_hand or model.frames[len(model.frames) - 1].name
    if not model.existFrame(hand_name):
        frames = [f.name for f in model.frames]
        raise FrameError(f"{path}: unknown hand frame {hand_name!r}; frames are: {choices(frames)}")
    chain = _serial_chain(model, int(model.getFrameId(hand_name)))
    if not chain:
        raise ModelLoadError(f"{path}: hand frame {hand_name!r} is not moved by any joint")
    to_lock = [j for j in range(1, model.njoints) if j not in chain]
    if to_lock:
        model, (collision, visual) = pin.buildReducedModel(
            model, [collision, visual], to_lock, pin.neutral(model)
        )
    for j in range(1, model.njoints):
        kind = model.joints[j].shortname()
        if kind not in _REVOLUTE + _PRISMATIC or model.joints[j].nq != 1:
            raise ModelLoadError(
                f"{path}: joint {model.names[j]!r} is {kind}; multipreview supports 1-DoF "
                "revolute and prismatic joints (a 'continuous' URDF joint is not one: "
                "give it limits)"
            )
    tips = (*_add_tip_frames(model), hand_name)
    return Robot(
        name=ET.fromstring(urdf.encode()).attrib.get("name", path.stem),
        model=model,
        collision_model=collision,
        visual_model=visual,
        urdf=urdf,
        hand=hand_name,
        tips=tips,
        source=path,
    )
