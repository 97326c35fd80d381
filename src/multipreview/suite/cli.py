"""The suite's commands: ``suite generate``, ``suite label``, ``sweep`` and ``report``.

Registered into the ``multipreview`` command line by :func:`add_suite_commands`.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from multipreview.suite import SuiteError


def _names(text: str) -> list[str]:
    return [v.strip() for v in text.split(",") if v.strip()]


def _controller_names(text: str) -> list[str]:
    from multipreview.preview.registry import split_names

    return split_names(text)


def _ints(text: str) -> list[int]:
    try:
        return [int(v) for v in _names(text)]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated integers, got {text!r}"
        ) from exc


def _pair(text: str) -> tuple[str, str]:
    names = _names(text)
    if len(names) != 2:
        raise argparse.ArgumentTypeError(f"expected two joint names J1,J2, got {text!r}")
    return names[0], names[1]


def _range(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in _names(text))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected lo,hi [m], got {text!r}") from exc
    if not lo <= hi:
        raise argparse.ArgumentTypeError(f"expected lo <= hi, got {text!r}")
    return lo, hi


def expand_scenarios(specs: list[str]) -> list[str]:
    """Scenario files from the arguments: files, folders (their ``*.toml``) and ``.txt`` lists.

    A list file holds one scenario per line (a path relative to the list, or a shipped
    name); ``#`` starts a comment.

    Raises:
        SuiteError: a folder without scenarios, or nothing at all.
    """
    from multipreview.scenario import builtin_scenarios

    out: list[str] = []
    for spec in specs:
        p = Path(spec)
        if p.is_dir():
            found = sorted(str(f) for f in p.glob("*.toml"))
            if not found:
                raise SuiteError(f"{p}: no scenario files (*.toml) in this folder")
            out += found
        elif p.suffix == ".txt" and p.is_file():
            for line in p.read_text().splitlines():
                item = line.split("#", 1)[0].strip()
                if item:
                    rel = p.parent / item
                    out.append(item if item in builtin_scenarios() else str(rel))
        else:
            out.append(spec)
    if not out:
        raise SuiteError("no scenarios given")
    return out


def _cmd_generate(args: argparse.Namespace) -> int:
    from multipreview.suite.generate import check_written, generate_suite, profile_for

    prof = profile_for(args.robot, args.redundant, args.task, args.radius, args.height)
    t0 = time.perf_counter()
    rep = generate_suite(prof, args.n, args.seed, Path(args.out), args.max_attempts)
    check_written(rep.files)
    dt = time.perf_counter() - t0
    rejected = ", ".join(f"{k} {v}" for k, v in rep.rejected.items())
    print(
        f"{prof.name}: {len(rep.files)} scenarios from {sum(rep.attempts)} candidates in "
        f"{dt:.1f} s -> {args.out}; rejected {sum(rep.rejected.values())}: {rejected}"
    )
    if args.label:
        _label(rep.files, args.timeout, args.workers, False)
    return 0


def _label(files: Any, timeout: float, workers: int, force: bool) -> None:
    from multipreview.suite.feasibility import label_suite, read_label

    t0 = time.perf_counter()
    new = label_suite([str(f) for f in files], timeout, workers, force)
    counts: dict[str, int] = {}
    for f in new:
        lab = read_label(f) or "none"
        counts[lab] = counts.get(lab, 0) + 1
    fresh = sum(v is not None for v in new.values())
    print(
        f"labels ({fresh} new, {time.perf_counter() - t0:.1f} s): "
        + ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
    )


def _cmd_label(args: argparse.Namespace) -> int:
    _label(expand_scenarios(args.scenarios), args.timeout, args.workers, args.force)
    return 0


def _with_labels(files: list[str], labels: list[str] | None) -> list[str]:
    """The scenarios whose stored label is one of ``labels`` (``none``: unlabelled); all if None.

    Raises:
        SuiteError: a label that is not one of the labels or ``none``; nothing left.
    """
    from multipreview.suite.feasibility import LABELS, read_label

    if labels is None:
        return files
    valid = (*LABELS, "none")
    bad = [x for x in labels if x not in valid]
    if bad:
        raise SuiteError(f"--labels: unknown label(s) {bad}; labels are: {', '.join(valid)}")
    kept = [f for f in files if (read_label(f) or "none") in labels]
    if not kept:
        raise SuiteError(f"--labels {','.join(labels)}: none of {len(files)} scenarios has them")
    print(f"--labels {','.join(labels)}: {len(kept)} of {len(files)} scenarios")
    return kept


def _cmd_sweep(args: argparse.Namespace) -> int:
    from multipreview.suite.sweep import run_sweep

    files = _with_labels(expand_scenarios(args.scenarios), args.labels)
    res = run_sweep(
        files, args.controllers, Path(args.out), args.seeds,
        args.workers, args.scheduler, args.duration, args.retry_errors,
    )  # fmt: skip
    where = args.scheduler or f"{args.workers or 'all'} local worker(s)"
    print(
        f"sweep on {where}: {res.ran} run(s) done ({res.failed} with an error), "
        f"{res.skipped} already done, {res.seconds:.1f} s -> {res.results}"
    )
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from multipreview.suite.report import write_report

    out = Path(args.out)
    doc = write_report(out)
    print((out / "report.md").read_text() if not args.json else json.dumps(doc, indent=2))
    return 0


def add_suite_commands(sub: Any) -> None:
    """Register ``suite generate``, ``suite label``, ``sweep`` and ``report`` on ``sub``."""
    help_text = "generated scenario suites: generate and label scenes"
    suite = sub.add_parser("suite", help=help_text, description=help_text)
    ss = suite.add_subparsers(dest="suite_command", required=True)
    help_text = "write random scenario + scene TOML pairs (documented ranges, fixed seed)"
    p = ss.add_parser("generate", help=help_text, description=help_text)
    p.add_argument("--robot", required=True, help="pa10, planar4, panda or a .urdf/.xacro path")
    p.add_argument("--n", type=int, required=True, help="number of scenarios")
    p.add_argument("--seed", type=int, default=0, help="suite seed (default 0)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--redundant", type=_pair, help="two redundant joints J1,J2 (URDF robots)")
    p.add_argument("--task", help="task rows (default: the robot's, 'x y z wy wz' for a URDF)")
    p.add_argument("--radius", type=_range, help="path start's distance from the base lo,hi [m]")
    p.add_argument("--height", type=_range, help="path height lo,hi [m] (3-D arms)")
    p.add_argument("--max-attempts", type=int, default=200, help="candidates per scene at most")
    p.add_argument("--label", action="store_true", help="also label feasibility")
    p.add_argument("--timeout", type=float, default=300.0, help="labelling time-out [s]")
    p.add_argument("--workers", type=int, default=1, help="labellings at once (default 1)")
    p.set_defaults(func=_cmd_generate)
    help_text = "label scenarios feasible / infeasible / unknown with the global reference"
    p = ss.add_parser("label", help=help_text, description=help_text)
    p.add_argument("scenarios", nargs="+", help="scenario files, folders or .txt lists")
    p.add_argument("--timeout", type=float, default=300.0, help="per scenario [s] (default 300)")
    p.add_argument("--workers", type=int, default=1, help="labellings at once (default 1)")
    p.add_argument("--force", action="store_true", help="relabel labelled scenarios")
    p.set_defaults(func=_cmd_label)
    help_text = "run every scenario x controller x seed (local pool or Dask), resumable"
    p = sub.add_parser("sweep", help=help_text, description=help_text)
    p.add_argument("scenarios", nargs="+", help="scenario files, folders or .txt lists")
    p.add_argument(
        "--controllers", type=_controller_names, required=True, help="comma-separated names"
    )
    p.add_argument("--out", required=True, help="output folder (results.csv)")
    p.add_argument("--seeds", type=_ints, default=[0], help="GA seeds, e.g. 0,1,2 (default 0)")
    p.add_argument("--workers", type=int, default=None, help="local processes (default: cores)")
    p.add_argument("--scheduler", help="Dask scheduler address: run on that cluster")
    p.add_argument("--duration", type=float, help="simulated time per run [s] (default: path)")
    p.add_argument("--retry-errors", action="store_true", help="redo runs that failed")
    help_text = "only scenarios with these labels, e.g. feasible (none: unlabelled)"
    p.add_argument("--labels", type=_names, help=help_text)
    p.set_defaults(func=_cmd_sweep)
    help_text = "write OUT/report.md, report.json and box plots from OUT/results.csv"
    p = sub.add_parser("report", help=help_text, description=help_text)
    p.add_argument("out", help="a sweep's output folder")
    p.add_argument("--json", action="store_true", help="print report.json instead")
    p.set_defaults(func=_cmd_report)
