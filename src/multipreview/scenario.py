"""Scenarios: a robot, its task, a hand path and a scene, read from a TOML file.

A scenario names everything a run needs, so that a user can write their own::

    name = "pa10-paper"
    [robot]
    model = "pa10"                       # built-in, URDF/xacro path, example-robot-data
    trusted = false                      # optional: run the Python of a user's xacro file
    meshes = "hulls"                     # optional: mesh collision shapes as convex hulls
    args = { base_xyz = [-0.5, -0.05, 0.0], tool_length = 0.2 }   # xacro arguments
    [task]
    axes = "x y z wy wz"                 # U_m
    redundant = ["S1", "S2"]
    initial_guess_deg = [...]            # start of the IK that gives q(0)
    [path]                               # hand path: a straight line at constant speed
    start = [-0.8, -0.5, 0.6]            # [m]
    velocity = [0.0, 0.05, 0.0]          # [m/s]
    duration = 18.0                      # [s]
    rpy = [3.14159, 0.0, 0.0]            # hand orientation [rad]
    [scene]
    file = "pa10-paper"                  # shipped scene or a path relative to this file
    [controller]                         # optional: Gains (K_p, K_v) ...
    [controller.preview]                 # ... and per-controller tables: preview (PreviewConfig),
    [controller.no_preview]              #     no_preview (NoPreviewConfig), global (GlobalConfig)
    [ga]                                 # optional: GAConfig (population, seed, ...)
    [simulation]                         # optional: SimulationConfig (period, tracking_tolerance)

Every table's keys are checked: an unknown key or a bad value is an error naming
the file and the key (``pa10-paper.toml: [path].start: ...``). Parsing loads the
robot and the scene but solves no inverse kinematics; that happens when a
controller or a simulation is built (:attr:`Scenario.initial_configuration`).
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from multipreview._toml import check_keys, read_toml, vector
from multipreview.chart import RedundancyChart, solve_task
from multipreview.config import ConfigError, from_table
from multipreview.errors import MultipreviewError, choices
from multipreview.evaluator import make_evaluator
from multipreview.field import ChartField
from multipreview.ga import GAConfig
from multipreview.kinematics import TaskSpace
from multipreview.path import HandPath, LinePath, PathError, parse_path
from multipreview.preview import OPTION_TABLES, Controller, ControllerSettings, Gains
from multipreview.preview.registry import (
    VARIANT_MARK,
    available_controllers,
    missing_hint,
    split_variant,
)
from multipreview.robot import MESH_MODES, Robot, data_dir, load_robot
from multipreview.scene import Scene, builtin_scenes, load_scene
from multipreview.simulation.config import SimulationConfig

__all__ = ["LinePath", "Scenario", "ScenarioError", "load_scenario", "parse_scenario"]

#: The ``[controller]`` table's own keys (the rest are per-controller tables).
GAIN_KEYS = tuple(f.name for f in dataclasses.fields(Gains))


class ScenarioError(MultipreviewError):
    """A scenario file is missing or malformed."""


def _get(table: Mapping[str, Any], key: str, where: str) -> Any:
    if key not in table:
        raise ScenarioError(f"{where}: missing key {key!r}")
    return table[key]


_SECTIONS = (
    "name",
    "description",
    "robot",
    "task",
    "path",
    "scene",
    "controller",
    "ga",
    "simulation",
)
_ROBOT_KEYS = ("model", "args", "hand", "trusted", "meshes")
_TASK_KEYS = ("axes", "redundant", "initial_guess_deg")


@dataclass(frozen=True, eq=False)
class Scenario:
    """A robot, task, path and scene, with the settings of the file; a factory of runs' parts.

    Attributes:
        name: scenario name.
        robot_spec: what :func:`~multipreview.robot.load_robot` gets.
        robot_args: its xacro arguments.
        hand: hand frame, or None for the default.
        task: the task rows.
        redundant: the redundant joints.
        initial_guess: ``(nq,)`` start of the IK that gives the initial configuration [rad].
        path: the hand path.
        scene_spec: the scene name or file.
        settings: the ``[controller]``, ``[controller.*]`` and ``[ga]`` tables, validated.
        simulation: the ``[simulation]`` table, validated.
        source: the file.
        description: what the scenario is for.
        trusted: ``[robot].trusted``: expand the robot's xacro file as xacro does,
            running the Python it holds (see :func:`~multipreview.robot.load_robot`).
        meshes: ``[robot].meshes``: how mesh collision shapes are used
            (:data:`~multipreview.robot.MESH_MODES`).
        text: the scenario file's TOML text, as read (embedded in run files).
    """

    name: str
    robot_spec: str
    robot_args: dict[str, Any]
    hand: str | None
    task: TaskSpace
    redundant: tuple[str, ...]
    initial_guess: NDArray[np.float64]
    path: HandPath
    scene_spec: str
    settings: ControllerSettings = field(default_factory=ControllerSettings)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    source: Path | None = None
    description: str = ""
    trusted: bool = False
    meshes: str = "hulls"
    text: str = ""

    @cached_property
    def robot(self) -> Robot:
        """The robot (loaded once)."""
        return load_robot(
            self.robot_spec,
            hand=self.hand,
            trusted=self.trusted,
            meshes=self.meshes,
            **self.robot_args,
        )

    @cached_property
    def scene(self) -> Scene:
        """The scene (loaded once)."""
        return load_scene(self.scene_spec)

    @cached_property
    def scene_text(self) -> str:
        """The scene file's TOML text (read when the scenario is parsed; "" if no file)."""
        source = self.scene.source
        if source is None or not source.is_file():
            return ""
        try:
            return source.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError(
                f"{self.source}: cannot read the scene file {source}: {exc}"
            ) from exc

    @cached_property
    def initial_configuration(self) -> NDArray[np.float64]:
        """q(0): the full IK on the t = 0 target from the initial guess.

        Raises:
            ScenarioError: the IK does not converge.
        """
        res = solve_task(self.robot, self.task, self.path.target(0.0), self.initial_guess)
        if not res.success:
            raise ScenarioError(
                f"{self.source}: [task].initial_guess_deg does not lead to the t = 0 target "
                f"(residual {res.residual:.2e}); give a guess closer to it"
            )
        q = res.q
        q.flags.writeable = False
        return q

    def chart(self) -> RedundancyChart:
        """The redundancy chart, warm-started from q(0)."""
        return RedundancyChart(
            self.robot, self.task, self.redundant, home=self.initial_configuration
        )

    def field(self, backend: str = "fast") -> ChartField:
        """The chart field with an evaluator of ``backend`` (built once per backend).

        Everything built from one scenario shares it: one evaluator per run.
        """
        fields: dict[str, ChartField] = self.__dict__.setdefault("_fields", {})
        if backend not in fields:
            ev = make_evaluator(self.robot, self.task, self.scene, backend)
            fields[backend] = ChartField(self.chart(), ev)
        return fields[backend]

    def controller(self, name: str, seed: int | None = None, backend: str = "fast") -> Controller:
        """The named controller built from this scenario's parts and settings.

        Args:
            name: one of :func:`~multipreview.preview.registry.available_controllers`, or
                a variant of one, ``NAME@table.key=value`` (``@`` again for more): the
                setting overrides this scenario's ``[table]`` (``controller``, ``ga``, or
                a ``controller.*`` table by its last name), e.g.
                ``MultiPreview@preview.blend=mean``. The value is read as TOML, and as
                a string when it is not TOML.
            seed: GA seed (default the ``[ga]`` table's).
            backend: evaluator backend (``"fast"`` or ``"reference"``).

        Raises:
            ScenarioError: unknown controller name (the valid ones listed), or a
                variant setting that is malformed, unknown or invalid.
        """
        controllers = available_controllers()
        base, overrides = split_variant(name)
        if base not in controllers:
            raise ScenarioError(
                f"unknown controller {base!r}; controllers are: {choices(controllers)}"
                + missing_hint([base])
            )
        settings = with_overrides(self.settings, overrides, name)
        if seed is not None:
            settings = dataclasses.replace(settings, ga=dataclasses.replace(settings.ga, seed=seed))
        return controllers[base].from_settings(self.path, self.field(backend), settings)

    @property
    def duration(self) -> float:
        """Length of the path [s]."""
        return self.path.duration


def builtin_scenarios() -> dict[str, Path]:
    """Scenarios shipped in ``scenarios/``, by name."""
    return {p.stem: p for p in sorted(data_dir("scenarios").glob("*.toml"))}


def _settings(data: Mapping[str, Any], f: str) -> tuple[ControllerSettings, SimulationConfig]:
    """The ``[controller]``, ``[controller.*]``, ``[ga]`` and ``[simulation]`` tables."""
    ctrl = check_keys(
        data.get("controller", {}),
        [*GAIN_KEYS, *OPTION_TABLES],
        f"{f}: [controller]",
        ScenarioError,
    )
    try:
        gains = from_table(
            Gains, {k: v for k, v in ctrl.items() if k in GAIN_KEYS}, f"{f}: [controller]"
        )
        options: dict[str, Any] = {
            key: from_table(cls, ctrl[key], f"{f}: [controller.{key}]")
            for key, cls in OPTION_TABLES.items()
            if key in ctrl
        }
        ga = from_table(GAConfig, data.get("ga", {}), f"{f}: [ga]")
        sim = from_table(SimulationConfig, data.get("simulation", {}), f"{f}: [simulation]")
    except ConfigError as exc:
        raise ScenarioError(str(exc)) from exc
    return ControllerSettings(gains, ga, options), sim


def _override_value(text: str) -> Any:
    """A variant's value: TOML (``2``, ``false``, ``[1, 2]``, ``"x"``), else the bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def with_overrides(
    settings: ControllerSettings, overrides: list[str], name: str
) -> ControllerSettings:
    """``settings`` with a controller variant's ``table.key=value`` settings applied.

    Raises:
        ScenarioError: a setting not of that form, an unknown table or key, a bad value.
    """
    tables: dict[str, type] = {"controller": Gains, "ga": GAConfig, **OPTION_TABLES}
    for item in overrides:
        key, eq, text = item.partition("=")
        table, dot, field_name = key.partition(".")
        if not (eq and dot and table in tables):
            raise ScenarioError(
                f"controller {name!r}: {item!r} is not TABLE.key=value with TABLE one of "
                f"{choices(tables)}"
            )
        current: Any = {"controller": settings.gains, "ga": settings.ga}.get(
            table, settings.options.get(table)
        )
        values = {} if current is None else {
            f.name: getattr(current, f.name) for f in dataclasses.fields(current)
        }  # fmt: skip
        try:
            new: Any = from_table(
                tables[table], {**values, field_name: _override_value(text)},
                f"controller {name!r}: [{table}]",
            )  # fmt: skip
        except ConfigError as exc:
            raise ScenarioError(str(exc)) from exc
        if table == "controller":
            settings = dataclasses.replace(settings, gains=new)
        elif table == "ga":
            settings = dataclasses.replace(settings, ga=new)
        else:
            settings = dataclasses.replace(settings, options={**settings.options, table: new})
    return settings


#: A sweep's controller setting that is the simulation's: ``NAME@simulation.period=0.001``.
SIMULATION_SETTING = "simulation."


def run_variant(name: str, config: SimulationConfig) -> tuple[str, SimulationConfig]:
    """A run's name split into the controller's and the simulation's settings.

    ``"SlicedPreview@sliced.rows=64@simulation.period=0.001"`` gives
    ``"SlicedPreview@sliced.rows=64"`` and ``config`` with a 1 ms period: a sweep runs
    a controller at another period (or tracking tolerance) than the scenario's, and
    its rows are told apart by the name. The duration is the sweep's.

    Raises:
        ScenarioError: a simulation setting not of the form ``key=value``, an unknown
            key (the valid ones listed) or a bad value.
    """
    base, settings = split_variant(name)
    keys = [f.name for f in dataclasses.fields(SimulationConfig) if f.name != "duration"]
    own: list[str] = []
    given: dict[str, Any] = {}
    for item in settings:
        if not item.startswith(SIMULATION_SETTING):
            own.append(item)
            continue
        key, eq, text = item.removeprefix(SIMULATION_SETTING).partition("=")
        if not eq or key in given:
            why = "is given twice" if eq else "is not simulation.key=value"
            raise ScenarioError(f"run {name!r}: {item!r} {why}; keys are {choices(keys)}")
        given[key] = _override_value(text)
    values = {k: getattr(config, k) for k in keys} | given
    try:
        where = f"run {name!r}: [simulation]"
        new = from_table(SimulationConfig, values, where, duration=config.duration)
    except ConfigError as exc:
        raise ScenarioError(str(exc)) from exc
    return VARIANT_MARK.join([base, *own]), new


def _text_list(value: Any, where: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ScenarioError(f"{where}: expected a list of joint names, got {value!r}")
    return tuple(value)


def parse_scenario(data: Mapping[str, Any], source: Path, text: str = "") -> Scenario:
    """Build a scenario from parsed TOML (``source`` names the file in errors).

    Loads the robot and the scene (so that every mistake is reported with this
    file's name) and checks the redundant joints; solves no inverse kinematics.
    ``text`` is the file's TOML text, kept for run files.

    Raises:
        ScenarioError: a missing, unknown or invalid key.
    """
    f = str(source)
    check_keys(dict(data), _SECTIONS, f, ScenarioError)
    robot = check_keys(_get(data, "robot", f), _ROBOT_KEYS, f"{f}: [robot]", ScenarioError)
    task = check_keys(_get(data, "task", f), _TASK_KEYS, f"{f}: [task]", ScenarioError)
    scene = check_keys(_get(data, "scene", f), ("file",), f"{f}: [scene]", ScenarioError)
    args = robot.get("args", {})
    if not isinstance(args, Mapping):
        raise ScenarioError(f"{f}: [robot].args: expected a table of xacro arguments, got {args!r}")
    try:
        task_space = TaskSpace(_get(task, "axes", f"{f}: [task]"))
    except MultipreviewError as exc:
        raise ScenarioError(f"{f}: [task].axes: {exc}") from exc
    redundant = _text_list(_get(task, "redundant", f"{f}: [task]"), f"{f}: [task].redundant")
    try:
        line = parse_path(_get(data, "path", f), f"{f}: [path]")
    except PathError as exc:
        raise ScenarioError(str(exc)) from exc
    guess_raw = _get(task, "initial_guess_deg", f"{f}: [task]")
    if not isinstance(guess_raw, list):
        raise ScenarioError(
            f"{f}: [task].initial_guess_deg: expected a list of angles [deg], got {guess_raw!r}"
        )
    guess = np.radians(
        vector(guess_raw, len(guess_raw), f"{f}: [task].initial_guess_deg", ScenarioError)
    )
    trusted, meshes = _robot_options(robot, f)
    scene_file = str(_get(scene, "file", f"{f}: [scene]"))
    if scene_file not in builtin_scenes():
        scene_file = str((source.parent / scene_file).resolve())
    settings, sim = _settings(data, f)
    scen = Scenario(
        name=str(data.get("name", source.stem)),
        robot_spec=str(_get(robot, "model", f"{f}: [robot]")),
        robot_args=dict(args),
        hand=robot.get("hand"),
        task=task_space,
        redundant=redundant,
        initial_guess=guess,
        path=line,
        scene_spec=scene_file,
        settings=settings,
        simulation=sim,
        source=source,
        description=str(data.get("description", "")),
        trusted=trusted,
        meshes=meshes,
        text=text,
    )
    _check_parts(scen, f)
    return scen


def _robot_options(robot: Mapping[str, Any], f: str) -> tuple[bool, str]:
    """``[robot].trusted`` and ``[robot].meshes``, checked.

    Raises:
        ScenarioError: not a bool, or not one of the mesh modes (the valid ones listed).
    """
    trusted = robot.get("trusted", False)
    if not isinstance(trusted, bool):
        raise ScenarioError(f"{f}: [robot].trusted: expected true or false, got {trusted!r}")
    meshes = robot.get("meshes", "hulls")
    if meshes not in MESH_MODES:
        raise ScenarioError(
            f"{f}: [robot].meshes: expected one of {choices(MESH_MODES)}, got {meshes!r}"
        )
    return trusted, str(meshes)


def _check_parts(scen: Scenario, f: str) -> None:
    """Load the robot and the scene and build the chart (no IK), naming the file on errors."""
    try:
        robot_model = scen.robot
        _ = scen.scene_text  # loads the scene and reads its text now
        if scen.initial_guess.shape != (robot_model.nq,):
            raise ScenarioError(
                f"{f}: [task].initial_guess_deg: expected {robot_model.nq} values, "
                f"got {scen.initial_guess.size}"
            )
        RedundancyChart(robot_model, scen.task, scen.redundant)
    except ScenarioError:
        raise
    except MultipreviewError as exc:
        raise ScenarioError(f"{f}: {exc}") from exc


def load_scenario(spec: str | os.PathLike[str]) -> Scenario:
    """Read a scenario: a shipped name (``"pa10-paper"``, ``"planar4"``) or a TOML path.

    Raises:
        ScenarioError: unknown name, missing file, bad TOML or an invalid key.
    """
    data, path = read_toml(spec, builtin_scenarios(), "scenario", ScenarioError)
    return parse_scenario(data, path, path.read_text(encoding="utf-8"))
