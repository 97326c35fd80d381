"""Feasibility labels from the global reference: ``feasible``, ``infeasible`` or ``unknown``.

A scenario is ``feasible`` when the offline dynamic programme of
:func:`multipreview.preview.global_reference.plan_global` (stages every 1 s and at the
path's end, grid 2 deg, the global reference's flood starts per stage map) finds a
sequence of safe cells (S > 0), joined by safe moves within the speed limits, on the
arm's branch to the end of the path (``plan.complete``);
``infeasible`` when it raises (the start's cell is not safe, or q(0) is not found) or
ends early;
``unknown`` when it does not finish within the time-out (it runs
in a child process, which is then ended). The label is stored beside the scenario
as ``NAME.label.json`` with its reason.
"""

from __future__ import annotations

import json
import multiprocessing
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, Literal, NamedTuple

from multipreview.errors import MultipreviewError
from multipreview.suite import SuiteError

LabelName = Literal["feasible", "infeasible", "unknown"]
LABELS: tuple[LabelName, ...] = ("feasible", "infeasible", "unknown")


class Label(NamedTuple):
    """A scenario's feasibility label.

    Attributes:
        label: ``feasible``, ``infeasible`` or ``unknown``.
        reason: why (the planner's message, where the plan ends, or the time-out).
        seconds: how long the labelling took [s].
    """

    label: LabelName
    reason: str
    seconds: float


def default_starts() -> int:
    """The flood starts of the labels' stage maps: the global reference's default."""
    from multipreview.preview.global_reference import GlobalConfig

    return GlobalConfig().branch_starts


def plan_outcome(scenario_file: str, starts: int | None = None) -> tuple[LabelName, str]:
    """Plan the whole path with the global reference; the label and its reason.

    The one place that uses the planner (the lead adapts it when the planner gains
    move checks). ``starts``: the stage maps' flood starts
    (:func:`~multipreview.preview.global_reference.branch_maps`; None:
    :func:`default_starts`, with which the stored labels are planned).
    """
    from multipreview.preview.global_reference import plan_global
    from multipreview.scenario import load_scenario

    starts = default_starts() if starts is None else starts
    scen = load_scenario(scenario_file)
    try:
        plan = plan_global(scen.field(), scen.path, scen.initial_configuration, starts=starts)
    except MultipreviewError as exc:
        return "infeasible", f"no global plan: {exc}"
    if not plan.complete:
        return "infeasible", (
            f"the global plan ends at t = {plan.times[-1]:.1f} s of {scen.duration:.1f} s: "
            "no safe move to a safe cell on the arm's branch after it"
        )
    return "feasible", f"global plan to t = {plan.times[-1]:.1f} s, min S {plan.S.min():.4f}"


def _child(scenario_file: str, queue: Any) -> None:
    try:
        queue.put(plan_outcome(scenario_file))
    except Exception as exc:  # reported to the parent, which raises it as a SuiteError
        queue.put(("error", f"{type(exc).__name__}: {exc}"))


def _wait(proc: Any, queue: Any, deadline: float) -> tuple[str, str]:
    """The child's outcome, ``("unknown", "")`` past the deadline, or an error if it died."""
    import queue as queues

    while time.perf_counter() < deadline:
        try:
            label, reason = queue.get(timeout=0.2)
            return str(label), str(reason)
        except queues.Empty:
            if not proc.is_alive() and queue.empty():
                return "error", f"the planning process exited with code {proc.exitcode}"
    return "unknown", ""


def feasibility(scenario_file: str | Path, timeout_s: float) -> Label:
    """Label a scenario, planning in a child process that is ended after ``timeout_s`` [s].

    Raises:
        SuiteError: the scenario does not load, or the planner fails unexpectedly.
    """
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    t0 = time.perf_counter()
    proc = ctx.Process(target=_child, args=(str(scenario_file), queue), daemon=True)
    proc.start()
    try:
        label, reason = _wait(proc, queue, t0 + timeout_s)
    finally:
        if proc.is_alive():
            proc.terminate()
        proc.join()
    if label == "unknown":
        reason = f"the global plan did not finish in {timeout_s:g} s"
    seconds = time.perf_counter() - t0
    if label == "error":
        raise SuiteError(f"{scenario_file}: labelling failed: {reason}")
    return Label(label, reason, seconds)  # type: ignore[arg-type]


def label_feasibility(
    scenario_file: str, timeout_s: float
) -> Literal["feasible", "infeasible", "unknown"]:
    """The feasibility label of a scenario (see :func:`feasibility`)."""
    return feasibility(scenario_file, timeout_s).label


def label_path(scenario_file: str | Path) -> Path:
    """Where a scenario's label is stored: ``NAME.label.json`` beside it."""
    p = Path(scenario_file)
    return p.with_name(p.stem + ".label.json")


def read_label(scenario_file: str | Path) -> LabelName | None:
    """The stored label of a scenario, or None when it has none.

    Raises:
        SuiteError: the label file is malformed.
    """
    path = label_path(scenario_file)
    if not path.is_file():
        return None
    try:
        label = json.loads(path.read_text())["label"]
    except (ValueError, KeyError, TypeError) as exc:
        raise SuiteError(f"{path}: not a label file: {exc}") from exc
    if label not in LABELS:
        raise SuiteError(f"{path}: label {label!r} is not one of {LABELS}")
    return label


def label_suite(
    files: Sequence[str | Path], timeout_s: float, workers: int = 1, force: bool = False
) -> dict[str, Label | None]:
    """Label scenarios and store each label beside its file; existing labels are kept.

    Args:
        files: the scenario files.
        timeout_s: per scenario [s].
        workers: labellings at once (each in its own process).
        force: relabel scenarios that have a label.

    Returns:
        The new labels by file (None where one existed and was kept).

    Raises:
        SuiteError: a time-out that is not a finite number > 0 [s], or workers < 1.
    """
    if not (timeout_s > 0 and timeout_s < float("inf")) or workers < 1:
        raise SuiteError(
            f"--timeout must be a finite number > 0 [s] and --workers >= 1, got {timeout_s}, "
            f"{workers}"
        )

    def one(f: str | Path) -> Label | None:
        if not force and label_path(f).is_file():
            return None
        lab = feasibility(f, timeout_s)
        doc = {"scenario": Path(f).stem, "label": lab.label, "reason": lab.reason,
               "seconds": round(lab.seconds, 2), "timeout_s": timeout_s,
               "planner": "plan_global, stage 1 s and the path end, grid 2 deg, "
                          f"{default_starts()} flood starts per stage map"}  # fmt: skip
        tmp = label_path(f).with_suffix(".tmp")
        tmp.write_text(json.dumps(doc, indent=2) + "\n")
        tmp.replace(label_path(f))
        return lab

    with ThreadPoolExecutor(max(1, workers)) as pool:
        return dict(zip((str(f) for f in files), pool.map(one, files), strict=True))
