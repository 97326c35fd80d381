"""The ``multipreview`` command line.

Commands:
    info ROBOT [--arg name=value ...] [--json]   the robot's joints, limits and link tips
    urdf ROBOT [--arg name=value ...]            the expanded URDF
    evaluate ROBOT --scene FILE --q ... [--json] AMSIP of configurations (Eqs. 24-26, S)
    map SCENARIO --t 0,3,... --out DIR           AMSIP distributions (Figs. 12-18)
    compare SCENARIO --out DIR                   the four controllers, figures, summary
    view RUN.npz [--html OUT.html]                the run in meshcat (browser), or a replay page
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from multipreview.errors import MultipreviewError, ShapeError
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
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated times [s], got {text!r}"
        ) from exc


def _cmd_map(args: argparse.Namespace) -> int:
    from multipreview.distribution import CAUSE_NAMES, amsip_map
    from multipreview.evaluator import make_evaluator
    from multipreview.ga import GAConfig, GeneticAlgorithm
    from multipreview.scenario import load_scenario
    from multipreview.viz.figures import map_figure

    scen = load_scenario(args.scenario)
    chart = scen.chart()
    ev = make_evaluator(scen.robot, scen.task, scen.scene, "fast")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for t in args.t:
        if not 0.0 <= t <= scen.duration:
            raise ShapeError(f"--t {t}: outside the path's [0, {scen.duration}] s")
        target = scen.path.target(t)
        m = amsip_map(chart, ev, target, step=np.radians(args.step))
        peaks = []
        if not args.no_ga:
            ga = GeneticAlgorithm(chart, ev, GAConfig(seed=args.seed))
            peaks = [p.z for p in ga.solve(target).peaks]
        stem = out / f"map_t{t:g}"
        np.savez_compressed(
            out / f"map_t{t:g}.npz", q1=m.q1, q2=m.q2, S=m.S, cause=m.cause,
            cause_names=np.array(CAUSE_NAMES), peaks=np.array(peaks).reshape(-1, 2), t=t,
        )  # fmt: skip
        map_figure(
            m, f"{scen.name}: AMSIP distribution at t = {t:g} s", stem.with_suffix(".png"), peaks
        )
        best, z = m.optimum() if np.isfinite(m.S).any() else (float("nan"), np.full(2, np.nan))
        counts = ", ".join(f"{n} {int(np.sum(m.cause == i))}" for i, n in enumerate(CAUSE_NAMES))
        print(
            f"t = {t:5.2f} s: best S {best:.4f} at ({np.degrees(z[0]):.1f}, "
            f"{np.degrees(z[1]):.1f}) deg; cells: {counts}; {len(peaks)} GA peaks -> {stem}.png"
        )
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from multipreview.distribution import amsip_map
    from multipreview.preview import CONTROLLERS
    from multipreview.scenario import load_scenario
    from multipreview.simulation import SimulationConfig, simulate, summary_table
    from multipreview.viz import figures

    scen = load_scenario(args.scenario)
    names = args.controllers or list(CONTROLLERS)
    unknown = [n for n in names if n not in CONTROLLERS]
    if unknown:
        raise MultipreviewError(
            f"unknown controller(s) {unknown}; controllers are: {list(CONTROLLERS)}"
        )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    config = SimulationConfig(period=args.period, duration=args.duration)
    runs = {}
    for name in names:
        run = simulate(scen, CONTROLLERS[name](scen), config, progress=not args.quiet)
        run.save(out / "runs" / f"{name}.npz")
        runs[name] = run
        s = run.summary()
        stop = f", safe stop at {s['safe_stop']['t']:.2f} s" if s["safe_stop"] else ""
        print(
            f"{name}: mean S {s['mean_S']:.4f}, min S {s['min_S']:.4f}, collisions "
            f"{s['collisions']}{stop}, step {s['step_time_median_s'] * 1e3:.2f} ms",
            flush=True,
        )
    figures.potential_figure(runs, out / "potential.png", ["SinglePreview", "MultiPreview"])
    figures.amsip_time_figure(runs, out / "amsip.png")
    for name, run in runs.items():
        figures.snapshots_figure(run, scen, out / f"snapshots_{name}.png")
    if not args.no_maps:
        from multipreview.evaluator import make_evaluator

        ev = make_evaluator(scen.robot, scen.task, scen.scene, "fast")
        chart = scen.chart()
        red = chart.redundant_index
        end = max(r.t[-1] for r in runs.values())
        for t in np.arange(0.0, end + 1e-9, args.map_every):
            m = amsip_map(chart, ev, scen.path.target(float(t)), step=np.radians(args.map_step))
            marks = []
            for name, marker in (("MultiPreview", "x"), ("SinglePreview", "o")):
                if name in runs and runs[name].t[-1] >= t - 1e-9:
                    k = int(np.argmin(np.abs(runs[name].t - t)))
                    marks.append((runs[name].q[k, red], marker, name))
            figures.map_figure(
                m,
                f"{scen.name}: AMSIP distribution at t = {t:g} s",
                out / f"map_t{t:g}.png",
                markers=marks,
            )
    controllers = {n: r.summary() for n, r in runs.items()}
    doc = {
        "scenario": scen.name,
        "duration_s": config.duration or scen.duration,
        "period_s": config.period,
        "controllers": controllers,
    }
    (out / "summary.json").write_text(json.dumps(doc, indent=2))
    table = summary_table(controllers)
    (out / "summary.md").write_text(f"# {scen.name}\n\n{table}\n")
    print()
    print(table)
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from multipreview.scenario import load_scenario
    from multipreview.simulation import Run
    from multipreview.viz.viewer import RunViewer

    run = Run.load(args.run)
    scen = load_scenario(args.scenario or run.scenario)
    viewer = RunViewer(scen, previews=max(1, run.imaginary.shape[1]))
    frames = viewer.animate(run, fps=args.fps)
    mid = run.t.size // 3  # the page opens on a state with its imaginary manipulators
    viewer.show(run.q[mid], run.imaginary[mid])
    path = scen.path.position(0.0)
    viewer.set_camera(path + np.array([1.6, -1.6, 1.6]), path)
    if args.html:
        out = Path(args.html)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(viewer.html())
        print(f"{run.controller} on {scen.name}: {frames} frames -> {out} (open it in a browser)")
        if args.screenshot:
            from multipreview.viz.viewer import screenshot

            print(f"screenshot -> {screenshot(out, args.screenshot)}")
        return 0
    print(f"{run.controller} on {scen.name}: {frames} frames at {viewer.vis.url()}")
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
        _add_robot_arguments(p)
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
    p.add_argument("--step", type=float, default=0.5, help="grid step [deg] (default 0.5)")
    p.add_argument("--no-ga", action="store_true", help="do not mark the GA's peaks")
    p.add_argument("--seed", type=int, default=0, help="GA seed")
    p.set_defaults(func=_cmd_map)
    help_text = "run the four controllers on a scenario; write figures and a summary"
    p = sub.add_parser("compare", help=help_text, description=help_text)
    p.add_argument("scenario", help="scenario name (pa10-paper, planar4) or TOML file")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--controllers",
        type=lambda v: v.split(","),
        default=None,
        help="comma-separated subset (default: all four)",
    )
    p.add_argument(
        "--duration", type=float, default=None, help="simulated time [s] (default: the path)"
    )
    p.add_argument("--period", type=float, default=0.01, help="control period [s] (default 0.01)")
    p.add_argument("--map-step", type=float, default=1.0, help="map grid step [deg] (default 1)")
    p.add_argument("--map-every", type=float, default=3.0, help="map interval [s] (default 3)")
    p.add_argument("--no-maps", action="store_true", help="skip the AMSIP maps")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=_cmd_compare)
    help_text = "show a run in meshcat (browser), or write a self-contained replay page"
    p = sub.add_parser("view", help=help_text, description=help_text)
    p.add_argument("run", help="a run file written by compare (runs/NAME.npz)")
    p.add_argument("--scenario", help="scenario (default: the one named in the run)")
    p.add_argument("--html", help="write a self-contained HTML replay here instead of serving")
    p.add_argument(
        "--fps", type=float, default=25.0, help="animation frames per second of run time"
    )
    p.add_argument(
        "--screenshot", help="with --html: also render it to this PNG (headless Chromium)"
    )
    p.set_defaults(func=_cmd_view)
    from multipreview.suite.cli import add_suite_commands

    add_suite_commands(sub)  # suite generate / suite label, sweep, report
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
