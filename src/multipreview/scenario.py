"""Scenarios: a robot, its task, a hand path and a scene, read from a TOML file.

A scenario names everything a run needs, so that a user can write their own::

    name = "pa10-paper"
    [robot]
    model = "pa10"                       # built-in, URDF/xacro path, example-robot-data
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

Errors name the file and the key (``pa10-paper.toml: [path].start: ...``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from multipreview._toml import read_toml
from multipreview.chart import RedundancyChart, solve_task
from multipreview.errors import MultipreviewError, choices
from multipreview.kinematics import TaskSpace
from multipreview.path import HandPath, LinePath, PathError, parse_path

__all__ = ["LinePath", "Scenario", "ScenarioError", "load_scenario", "parse_scenario"]
from multipreview.robot import Robot, data_dir, load_robot
from multipreview.scene import Scene, builtin_scenes, load_scene


class ScenarioError(MultipreviewError):
    """A scenario file is missing or malformed."""


def _get(table: Mapping[str, Any], key: str, where: str) -> Any:
    if key not in table:
        raise ScenarioError(f"{where}: missing key {key!r}")
    return table[key]


_SECTIONS = {"name", "description", "robot", "task", "path", "scene", "controller", "ga"}


@dataclass(frozen=True, eq=False)
class Scenario:
    """A robot, task, path and scene, with the controller settings of the file.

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
        controller: the ``[controller]`` table (read by the simulation).
        ga: the ``[ga]`` table (read by the controllers).
        source: the file.
        description: what the scenario is for.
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
    controller: dict[str, Any] = field(default_factory=dict)
    ga: dict[str, Any] = field(default_factory=dict)
    source: Path | None = None
    description: str = ""

    @cached_property
    def robot(self) -> Robot:
        """The robot (loaded once)."""
        return load_robot(self.robot_spec, hand=self.hand, **self.robot_args)

    @cached_property
    def scene(self) -> Scene:
        """The scene (loaded once)."""
        return load_scene(self.scene_spec)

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
        return res.q

    def chart(self) -> RedundancyChart:
        """The redundancy chart, warm-started from q(0)."""
        return RedundancyChart(
            self.robot, self.task, self.redundant, home=self.initial_configuration
        )

    @property
    def duration(self) -> float:
        """Length of the path [s]."""
        return self.path.duration


def builtin_scenarios() -> dict[str, Path]:
    """Scenarios shipped in ``scenarios/``, by name."""
    return {p.stem: p for p in sorted(data_dir("scenarios").glob("*.toml"))}


def parse_scenario(data: Mapping[str, Any], source: Path) -> Scenario:
    """Build a scenario from parsed TOML (``source`` names the file in errors).

    Raises:
        ScenarioError: a missing or invalid key.
    """
    f = str(source)
    extra = sorted(set(data) - _SECTIONS)
    if extra:
        raise ScenarioError(
            f"{f}: unknown key(s) {choices(extra)}; keys are: {choices(sorted(_SECTIONS))}"
        )
    robot = _get(data, "robot", f)
    task = _get(data, "task", f)
    path = _get(data, "path", f)
    scene = _get(data, "scene", f)
    for name, table in (("robot", robot), ("task", task), ("path", path), ("scene", scene)):
        if not isinstance(table, Mapping):
            raise ScenarioError(f"{f}: [{name}] must be a table")
    args = dict(robot.get("args", {}))
    try:
        task_space = TaskSpace(_get(task, "axes", f"{f}: [task]"))
    except MultipreviewError as exc:
        raise ScenarioError(f"{f}: [task].axes: {exc}") from exc
    redundant = tuple(_get(task, "redundant", f"{f}: [task]"))
    try:
        line = parse_path(path, f"{f}: [path]")
    except PathError as exc:
        raise ScenarioError(str(exc)) from exc
    guess = np.radians(np.asarray(_get(task, "initial_guess_deg", f"{f}: [task]"), dtype=float))
    scene_file = str(_get(scene, "file", f"{f}: [scene]"))
    if scene_file not in builtin_scenes():
        scene_file = str((source.parent / scene_file).resolve())
    scen = Scenario(
        name=str(data.get("name", source.stem)),
        robot_spec=str(_get(robot, "model", f"{f}: [robot]")),
        robot_args=args,
        hand=robot.get("hand"),
        task=task_space,
        redundant=redundant,
        initial_guess=guess,
        path=line,
        scene_spec=scene_file,
        controller=dict(data.get("controller", {})),
        ga=dict(data.get("ga", {})),
        source=source,
        description=str(data.get("description", "")),
    )
    try:  # load now, so that every mistake is reported with this file's name
        robot_model = scen.robot
        _ = scen.scene
        if guess.shape != (robot_model.nq,):
            raise ScenarioError(
                f"{f}: [task].initial_guess_deg: expected {robot_model.nq} values, got {guess.size}"
            )
        scen.chart()
    except ScenarioError:
        raise
    except MultipreviewError as exc:
        raise ScenarioError(f"{f}: {exc}") from exc
    return scen


def load_scenario(spec: str | os.PathLike[str]) -> Scenario:
    """Read a scenario: a shipped name (``"pa10-paper"``, ``"planar4"``) or a TOML path.

    Raises:
        ScenarioError: unknown name, missing file, bad TOML or an invalid key.
    """
    data, path = read_toml(spec, builtin_scenarios(), "scenario", ScenarioError)
    return parse_scenario(data, path)
