"""The ``multipreview`` command line.

Commands:
    info ROBOT [--arg name=value ...] [--json]   the robot's joints, limits and link tips
    urdf ROBOT [--arg name=value ...]            the expanded URDF
    evaluate ROBOT --scene FILE --q ... [--json] AMSIP of configurations (Eqs. 24-26, S)
    map SCENARIO --t 0,3,... --out DIR           AMSIP distributions (Figs. 12-18)
    compare SCENARIO --out DIR                   the four controllers, figures, summary
    view RUN.npz [--html OUT.html]               the run in meshcat (browser), or a replay page
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from multipreview.errors import MultipreviewError, ShapeError
from multipreview.robot import MESH_MODES, Robot, collision_model, collision_summary, load_robot

if TYPE_CHECKING:
    from multipreview.simulation import Run
    from multipreview.viz.viewer import ViewParts

#: Most control steps ``compare`` runs per controller (duration / period).
MAX_STEPS = 10**7


def _xacro_arg(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected name=value, got {text!r}")
    return name, value


def _number(text: str) -> float:
    """A finite number (argparse type)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def _positive(text: str) -> float:
    """A finite number > 0 (argparse type)."""
    value = _number(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def _period(text: str) -> float:
    """A control period in (0, 1] s (argparse type)."""
    value = _positive(text)
    if value > 1.0:
        raise argparse.ArgumentTypeError(f"must be in (0, 1] s, got {text!r}")
    return value


def _integer(text: str, least: int) -> int:
    """An integer >= ``least`` (the argparse types below)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= {least}, got {text!r}") from None
    if value < least:
        raise argparse.ArgumentTypeError(f"must be >= {least}, got {text!r}")
    return value


def _seed(text: str) -> int:
    """A seed: an integer >= 0 (argparse type)."""
    return _integer(text, 0)


def _count(text: str) -> int:
    """A count: an integer >= 1 (argparse type)."""
    return _integer(text, 1)


def _names(text: str) -> list[str]:
    """Comma-separated controller names (argparse type; variants' lists kept); at least one."""
    from multipreview.preview.registry import split_names

    names = split_names(text)
    if not names:
        raise argparse.ArgumentTypeError(f"expected comma-separated names, got {text!r}")
    return names


def check_out_dir(path: str | Path, flag: str) -> Path:
    """An output folder that is not a file and whose nearest existing parent is a folder.

    Raises:
        MultipreviewError: naming the flag and the path at fault.
    """
    out = Path(path)
    for p in (out, *out.parents):
        if p.exists():
            if not p.is_dir():
                what = "is a file" if p == out else f"lies under the file {p}"
                raise MultipreviewError(f"{flag} {out}: {what}; give a folder")
            break
    return out


def check_out_file(path: str | Path, flag: str) -> Path:
    """An output file that is not a folder and whose folder can be made.

    Raises:
        MultipreviewError: naming the flag and the path at fault.
    """
    out = Path(path)
    if out.is_dir():
        raise MultipreviewError(f"{flag} {out}: is a folder; give a file name")
    for p in out.parents:
        if p.exists():
            if not p.is_dir():
                raise MultipreviewError(f"{flag} {out}: lies under the file {p}")
            break
    return out


def _add_robot_arguments(parser: argparse.ArgumentParser, meshes: bool = True) -> None:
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
    parser.add_argument(
        "--trusted",
        action="store_true",
        help="expand a user's xacro file as xacro does, running the Python it holds "
        "(README, Trust); default: refuse it",
    )
    if meshes:  # not for `urdf`: the URDF text is the same either way
        parser.add_argument(
            "--meshes",
            choices=MESH_MODES,
            default="hulls",
            help="mesh collision shapes: their convex hulls (default) or the meshes",
        )


def _robot(args: argparse.Namespace) -> Robot:
    return load_robot(
        args.robot,
        hand=args.hand,
        trusted=args.trusted,
        meshes=getattr(args, "meshes", "hulls"),
        **dict(args.xacro_args),
    )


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
        "collision": collision_summary(robot),
        "collision_model": collision_model(robot),
    }


def _cmd_info(args: argparse.Namespace) -> int:
    robot = _robot(args)
    info = robot_info(robot)
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"robot {info['name']}: {info['nq']} joints, hand frame {info['hand']!r}")
    print(f"source: {info['source']}")
    shapes = ", ".join(f"{n} {k}" for k, n in sorted(info["collision"].items())) or "none"
    print(f"collision shapes of the moving links: {shapes} ({info['collision_model']})")
    print(f"{'joint':<24}{'lower [deg]':>12}{'upper [deg]':>12}{'speed [rad/s]':>15}  link tip")
    for j, tip in zip(robot.joints, robot.tips, strict=True):
        deg = 180.0 / 3.141592653589793
        print(f"{j.name:<24}{j.lower * deg:>12.1f}{j.upper * deg:>12.1f}{j.velocity:>15.3f}  {tip}")
    return 0


def _cmd_urdf(args: argparse.Namespace) -> int:
    sys.stdout.write(_robot(args).urdf)
    return 0


def _parse_q(text: str, nq: int) -> NDArray[np.float64]:
    try:
        values = [float(v) for v in text.replace(" ", ",").split(",") if v]
    except ValueError as exc:
        raise ShapeError(f"--q {text!r}: expected {nq} comma-separated numbers") from exc
    if len(values) != nq:
        raise ShapeError(f"--q {text!r}: expected {nq} values, got {len(values)}")
    return np.array(values)


def load_configurations(path: Path, nq: int) -> NDArray[np.float64]:
    """Configurations ``(N, nq)`` from a ``.npy`` or ``.csv`` file (one per row).

    Raises:
        ShapeError: missing file, unreadable content, or wrong shape.
    """
    if not path.is_file():
        raise ShapeError(f"configuration file not found: {path}")
    try:
        Q = np.load(path) if path.suffix == ".npy" else np.loadtxt(path, delimiter=",", ndmin=2)
    except ValueError as exc:
        raise ShapeError(f"{path}: cannot read configurations: {exc}") from exc
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    if Q.ndim != 2 or Q.shape[1] != nq:
        raise ShapeError(f"{path}: configurations must have shape (N, {nq}), got {Q.shape}")
    return Q


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from multipreview.evaluator import make_evaluator
    from multipreview.scene import load_scene

    robot = _robot(args)
    scene = load_scene(args.scene)
    rows = [_parse_q(q, robot.nq) for q in args.q]
    if args.q_file:
        rows.extend(load_configurations(Path(args.q_file), robot.nq))
    if not rows:
        raise ShapeError("no configuration given: use --q v1,...,vn or --q-file F.npy|F.csv")
    Q = np.array(rows)
    if args.degrees:
        Q = np.radians(Q)
    ev = make_evaluator(robot, args.task, scene, args.backend)
    out = ev.evaluate(Q)
    results = [out.record(k) for k in range(len(out))]
    doc = {
        "robot": robot.name,
        "task": list(ev.task.axes),
        "tips": list(robot.tips),
        "scene": scene.name,
        "backend": ev.name,
        "safety_distance": scene.safety_distance,
        "results": results,
    }
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    print(
        f"{robot.name} task {' '.join(ev.task.axes)} in scene {scene.name!r} "
        f"(d_s = {scene.safety_distance} m), backend {ev.name}"
    )
    for k, rec in enumerate(results):
        s_text = (
            "infeasible (" + rec.get("reason", "") + ")" if rec["S"] is None else f"{rec['S']:.6g}"
        )
        print(f"[{k}] S = {s_text}   AMSI = {rec['amsi']:.6g}   Phi = {rec['potential']:.6g}")
        for i, tip in enumerate(robot.tips[:-1]):
            d = rec["distances"][i]
            d_text = "-" if d is None else f"{d:+.4f}"
            print(
                f"    link {i + 1} ({tip}): V = {rec['volumes'][i]:.6g}  rank {rec['ranks'][i]} "
                f"({rec['kinds'][i]})  d = {d_text} m"
            )
    return 0


def _times(text: str) -> list[float]:
    """Comma-separated finite times >= 0 [s] (argparse type); at least one."""
    try:
        times = [float(v) for v in text.split(",") if v.strip()]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated times [s], got {text!r}"
        ) from exc
    if not times:
        raise argparse.ArgumentTypeError(f"expected at least one time [s], got {text!r}")
    bad = [t for t in times if not (math.isfinite(t) and t >= 0)]
    if bad:
        raise argparse.ArgumentTypeError(f"times must be finite and >= 0 [s], got {bad}")
    return times


def _check_grid(chart: Any, step: float, deg: float, flag: str) -> None:
    """Refuse a grid too fine for the chart's joint ranges, naming the flag."""
    from multipreview.distribution import grid_axes

    try:
        grid_axes(chart, step)
    except MultipreviewError as exc:
        raise MultipreviewError(f"{flag} {deg:g}: {exc}") from exc


def _grid_step(deg: float, flag: str) -> float:
    """A map grid step given in degrees, checked by :func:`~.distribution.check_step` [rad]."""
    from multipreview.distribution import check_step

    try:
        return check_step(math.radians(deg))
    except MultipreviewError as exc:
        raise MultipreviewError(f"{flag} {deg:g}: {exc}") from exc


def _cmd_map(args: argparse.Namespace) -> int:
    from multipreview.distribution import CAUSE_NAMES, amsip_map
    from multipreview.ga import GAConfig, GeneticAlgorithm
    from multipreview.scenario import load_scenario
    from multipreview.viz.figures import map_figure

    out = check_out_dir(args.out, "--out")
    step = _grid_step(args.step, "--step")
    scen = load_scenario(args.scenario)
    outside = [t for t in args.t if not 0.0 <= t <= scen.duration]
    if outside:
        raise ShapeError(f"--t {outside}: outside the path's [0, {scen.duration}] s")
    field = scen.field()
    _check_grid(field.chart, step, args.step, "--step")  # before any map
    out.mkdir(parents=True, exist_ok=True)
    for t in args.t:
        target = scen.path.target(t)
        m = amsip_map(field, target, step=step)
        peaks = []
        if not args.no_ga:
            ga = GeneticAlgorithm(field, GAConfig(seed=args.seed))
            peaks = [p.z for p in ga.solve(target).peaks]
        stem = out / f"map_t{t:g}"
        np.savez_compressed(
            out / f"map_t{t:g}.npz", q1=m.q1, q2=m.q2, S=m.S, cause=m.cause,
            cause_names=np.array(CAUSE_NAMES), peaks=np.array(peaks).reshape(-1, 2), t=t,
        )  # fmt: skip
        map_figure(
            m, f"{scen.name}: AMSIP distribution at t = {t:g} s", stem.with_suffix(".png"), peaks
        )
        counts = ", ".join(f"{n} {k}" for n, k in m.cause_counts().items())
        print(
            f"t = {t:5.2f} s: {m.describe_optimum()}; cells: {counts}; "
            f"{len(peaks)} GA peaks -> {stem}.png"
        )
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from multipreview.compare import check_controllers, compare, comparison_maps
    from multipreview.scenario import load_scenario
    from multipreview.simulation import SimulationConfig
    from multipreview.simulation.loop import check_start

    names = check_controllers(args.controllers)  # every argument checked before any work
    out = check_out_dir(args.out, "--out")
    check_out_dir(out / "runs", "--out")
    step = None if args.no_maps else _grid_step(args.map_step, "--map-step")
    if step is not None and args.map_step > 30:
        raise MultipreviewError(f"--map-step {args.map_step:g}: must be in (0, 30] deg")
    scen = load_scenario(args.scenario)
    base = scen.simulation
    period = base.period if args.period is None else args.period
    if args.duration is not None and args.duration < period:
        source = "--period" if args.period is not None else "the scenario's [simulation].period"
        raise MultipreviewError(
            f"--duration {args.duration:g} s: shorter than the control period {period:g} s "
            f"({source}); give --duration >= {period:g}"
        )
    config = SimulationConfig(
        period=period, duration=args.duration, tracking_tolerance=base.tracking_tolerance
    )
    steps = (config.duration or scen.duration) / period
    if steps > MAX_STEPS:
        raise MultipreviewError(
            f"--duration {config.duration or scen.duration:g} s at a period of {period:g} s "
            f"is {steps:.3g} steps per controller; the limit is {MAX_STEPS:.0e}"
        )
    if step is not None:
        _check_grid(scen.field().chart, step, args.map_step, "--map-step")  # before any run
    field = scen.field()
    check_start(scen, scen.robot, field.evaluator.evaluate(scen.initial_configuration))
    result = compare(
        scen, args.out, names, args.seed, config, progress=not args.quiet,
        log=lambda line: print(line, flush=True), workers=args.workers,
    )  # fmt: skip
    if not args.no_maps:
        comparison_maps(scen, result.runs, out, args.map_step, args.map_every)
    print()
    print(result.table)
    return 0


def _view_parts(args: argparse.Namespace, run: Run) -> ViewParts:
    """What to draw: the ``--scenario`` given, else what the run file embeds.

    A path stored in the run file is never opened: an older run file without an
    embedded robot is viewed only if it names a shipped scenario.
    """
    from multipreview.scenario import builtin_scenarios, load_scenario
    from multipreview.viz.viewer import run_parts, scenario_parts

    if args.scenario:
        parts = scenario_parts(load_scenario(args.scenario))
    elif run.embedded.urdf:
        try:
            parts = run_parts(run)
        except MultipreviewError as exc:
            raise MultipreviewError(f"{args.run}: {exc}") from exc
        if run.embedded.note:
            print(f"note: {run.embedded.note}")
    elif run.scenario in builtin_scenarios():
        parts = scenario_parts(load_scenario(run.scenario))
    else:
        raise MultipreviewError(
            f"{args.run}: the run file embeds no robot (an older run file) and names no "
            f"shipped scenario ({run.scenario!r}); give the scenario with --scenario NAME|FILE"
        )
    if parts.robot.nq != run.q.shape[1]:
        raise MultipreviewError(
            f"{args.run}: the run's q has {run.q.shape[1]} joints, robot {parts.robot.name!r} "
            f"has {parts.robot.nq}"
        )
    return parts


def _cmd_view(args: argparse.Namespace) -> int:
    from multipreview.simulation import Run
    from multipreview.viz.viewer import RunViewer

    html = check_out_file(args.html, "--html") if args.html else None
    if args.screenshot:
        if html is None:
            raise MultipreviewError("--screenshot needs --html (the page it renders)")
        check_out_file(args.screenshot, "--screenshot")
    run = Run.load(args.run)
    parts = _view_parts(args, run)
    viewer = RunViewer(parts, previews=max(1, run.imaginary.shape[1]))
    frames = viewer.animate(run, fps=args.fps)
    mid = run.t.size // 3  # the page opens on a state with its imaginary manipulators
    viewer.show(run.q[mid], run.imaginary[mid])
    start = parts.path[0]
    viewer.set_camera(start + np.array([1.6, -1.6, 1.6]), start)
    if html is not None:
        html.parent.mkdir(parents=True, exist_ok=True)
        html.write_text(viewer.html())
        print(f"{run.controller} on {parts.name}: {frames} frames -> {html} (open it in a browser)")
        if args.screenshot:
            from multipreview.viz.viewer import screenshot

            print(f"screenshot -> {screenshot(html, args.screenshot)}")
        return 0
    print(f"{run.controller} on {parts.name}: {frames} frames at {viewer.vis.url()}")
    print("open the URL, then 'Open Controls' > Animations to play; Ctrl-C to quit")
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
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
        _add_robot_arguments(p, meshes=name != "urdf")
        if name == "info":
            p.add_argument("--json", action="store_true", help="print JSON")
        p.set_defaults(func=func)
    help_text = "evaluate AMSIP S of configurations in a scene"
    p = sub.add_parser("evaluate", help=help_text, description=help_text)
    _add_robot_arguments(p)
    p.add_argument("--scene", required=True, help="scene name (pa10-paper, planar4) or TOML file")
    p.add_argument("--task", default="x y z wy wz", help="task rows U_m (default 'x y z wy wz')")
    p.add_argument("--q", action="append", default=[], help="a configuration v1,...,vn [rad]")
    p.add_argument("--q-file", help="configurations, one per row (.npy or .csv) [rad]")
    p.add_argument("--degrees", action="store_true", help="configurations are in degrees")
    p.add_argument("--backend", default="fast", choices=["fast", "reference"])
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_evaluate)
    help_text = "AMSIP distributions over the redundant joints (paper Figs. 12-18)"
    p = sub.add_parser("map", help=help_text, description=help_text)
    p.add_argument("scenario", help="scenario name (pa10-paper, planar4) or TOML file")
    p.add_argument(
        "--t",
        type=_times,
        default=[0.0, 3.0, 6.0, 9.0, 12.0, 15.0, 18.0],
        help="times on the path [s], comma-separated (default 0,3,...,18)",
    )
    p.add_argument("--out", required=True, help="folder for the figures and .npz arrays")
    p.add_argument("--step", type=_positive, default=0.5, help="grid step [deg] (default 0.5)")
    p.add_argument("--no-ga", action="store_true", help="do not mark the GA's peaks")
    p.add_argument("--seed", type=_seed, default=0, help="GA seed (an integer >= 0)")
    p.set_defaults(func=_cmd_map)
    _add_compare_parser(sub)
    _add_view_parser(sub)
    from multipreview.suite.cli import add_suite_commands

    add_suite_commands(sub)  # suite generate / suite label, sweep, report
    return parser


def _add_compare_parser(sub: Any) -> None:
    """The ``compare`` command's arguments."""
    help_text = "run the four controllers on a scenario; write figures and a summary"
    p = sub.add_parser("compare", help=help_text, description=help_text)
    p.add_argument("scenario", help="scenario name (pa10-paper, planar4) or TOML file")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--controllers",
        type=_names,
        default=None,
        help="comma-separated subset (default: all four)",
    )
    p.add_argument(
        "--duration",
        type=_positive,
        default=None,
        help="simulated time [s], >= the period (default: the path)",
    )
    p.add_argument(
        "--period",
        type=_period,
        default=None,
        help="control period in (0, 1] s (default the scenario's)",
    )
    p.add_argument("--seed", type=_seed, default=None, help="GA seed (default the scenario's)")
    p.add_argument(
        "--map-step", type=_positive, default=1.0, help="map grid step in (0, 30] deg (default 1)"
    )
    p.add_argument("--map-every", type=_positive, default=3.0, help="map interval [s] (default 3)")
    p.add_argument("--no-maps", action="store_true", help="skip the AMSIP maps")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument(
        "--workers", type=_count, default=1, help="runs at once, one process each (default 1)"
    )
    p.set_defaults(func=_cmd_compare)


def _add_view_parser(sub: Any) -> None:
    """The ``view`` command's arguments."""
    help_text = "show a run in meshcat (browser), or write a self-contained replay page"
    p = sub.add_parser("view", help=help_text, description=help_text)
    p.add_argument("run", help="a run file written by compare (runs/NAME.npz)")
    p.add_argument(
        "--scenario",
        help="scenario to draw the run in (default: the robot and scene the run file embeds)",
    )
    p.add_argument("--html", help="write a self-contained HTML replay here instead of serving")
    p.add_argument(
        "--fps", type=_positive, default=25.0, help="animation frames per second of run time"
    )
    p.add_argument(
        "--screenshot", help="with --html: also render it to this PNG (headless Chromium)"
    )
    p.set_defaults(func=_cmd_view)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (2 on a multipreview error)."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except MultipreviewError as exc:
        print(f"multipreview: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file that cannot be written or read (disk full, permissions)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"multipreview: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
