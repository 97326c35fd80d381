"""The ``multipreview`` command line.

Commands:
    info ROBOT [--arg name=value ...] [--json]   the robot's joints, limits and link tips
    urdf ROBOT [--arg name=value ...]            the expanded URDF
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from typing import Any

from multipreview.errors import MultipreviewError
from multipreview.robot import Robot, load_robot


def _xacro_arg(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected name=value, got {text!r}")
    return name, value


def _add_robot_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "robot", help="pa10, planar4, a .urdf/.xacro path, or an example-robot-data name"
    )
    parser.add_argument(
        "--arg",
        dest="xacro_args",
        action="append",
        default=[],
        type=_xacro_arg,
        metavar="NAME=VALUE",
        help="xacro argument, e.g. --arg tool_length=0.2 (repeatable)",
    )
    parser.add_argument("--hand", default=None, help="hand frame (default: the model's last frame)")


def _robot(args: argparse.Namespace) -> Robot:
    return load_robot(args.robot, hand=args.hand, **dict(args.xacro_args))


def robot_info(robot: Robot) -> dict[str, Any]:
    """The ``info --json`` document: name, nq, joints with limits [rad, rad/s], tips, hand."""
    return {
        "name": robot.name,
        "nq": robot.nq,
        "joints": [
            {"name": j.name, "lower": j.lower, "upper": j.upper, "velocity": j.velocity}
            for j in robot.joints
        ],
        "tips": list(robot.tips),
        "hand": robot.hand,
        "source": str(robot.source) if robot.source else None,
    }


def _cmd_info(args: argparse.Namespace) -> int:
    robot = _robot(args)
    info = robot_info(robot)
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"robot {info['name']}: {info['nq']} joints, hand frame {info['hand']!r}")
    print(f"source: {info['source']}")
    print(f"{'joint':<24}{'lower [deg]':>12}{'upper [deg]':>12}{'speed [rad/s]':>15}  link tip")
    for j, tip in zip(robot.joints, robot.tips, strict=True):
        deg = 180.0 / 3.141592653589793
        print(f"{j.name:<24}{j.lower * deg:>12.1f}{j.upper * deg:>12.1f}{j.velocity:>15.3f}  {tip}")
    return 0


def _cmd_urdf(args: argparse.Namespace) -> int:
    sys.stdout.write(_robot(args).urdf)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every command."""
    parser = argparse.ArgumentParser(
        prog="multipreview", description="Multi-preview control of redundant manipulators."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    commands: dict[str, tuple[str, Callable[[argparse.Namespace], int]]] = {
        "info": ("show a robot's joints, limits and link tips", _cmd_info),
        "urdf": ("print a robot's expanded URDF", _cmd_urdf),
    }
    for name, (help_text, func) in commands.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        _add_robot_arguments(p)
        if name == "info":
            p.add_argument("--json", action="store_true", help="print JSON")
        p.set_defaults(func=func)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (2 on a multipreview error)."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except MultipreviewError as exc:
        print(f"multipreview: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
