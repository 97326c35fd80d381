"""Sweeps: every scenario x controller x seed, on a local process pool or a Dask cluster.

Results go to ``OUT/results.csv`` (CSV, one row per run, sorted by scenario,
controller and seed, columns :data:`COLUMNS`), rewritten atomically after every
finished run. A sweep started again skips the runs already in the file, so a killed
sweep finishes the rest. A run that raises becomes a row with the exception's last
line in ``error``; the sweep goes on.

Only :func:`run_one` touches the simulation API.
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from multipreview.suite import SuiteError
from multipreview.suite.feasibility import read_label

#: The columns of ``results.csv``, in order.
COLUMNS = (
    "scenario", "robot", "controller", "seed", "feasible", "completed", "collisions",
    "safe_stops", "end_time_s", "mean_S_full", "min_potential", "max_hand_error_m",
    "step_time_median_s", "wall_s", "error",
)  # fmt: skip
#: Columns measured in wall-clock time (they differ between two runs of a sweep).
TIMING_COLUMNS = ("step_time_median_s", "wall_s")
_SUMMARY_KEYS = ("completed", "collisions", "safe_stops", "end_time_s", "mean_S_full",
                 "min_potential", "max_hand_error_m", "step_time_median_s")  # fmt: skip


def run_one(
    scenario_file: str, controller: str, seed: int, duration: float | None = None
) -> dict[str, Any]:
    """Run one controller on one scenario; the row of ``results.csv`` (without ``feasible``).

    The one function that uses the simulation API. Any exception becomes the row's
    ``error`` (the last line of its traceback).

    Args:
        scenario_file: the scenario TOML (or a shipped name).
        controller: a name of :func:`multipreview.preview.registry.available_controllers`
            (ours, and the peers when their extra is installed), ``@simulation.period=``
            or ``@simulation.tracking_tolerance=`` settings in it the simulation's
            (:func:`multipreview.scenario.run_variant`).
        seed: the GA seed (the scenario's ``[ga]`` seed replaced).
        duration: simulated time [s] (default: the scenario's ``[simulation]``, else the
            path's); the period and tracking tolerance are the scenario's unless the
            name sets them.
    """
    import dataclasses

    t0 = time.perf_counter()
    row: dict[str, Any] = {"scenario": scenario_stem(scenario_file), "robot": "",
                           "controller": controller, "seed": seed, "error": ""}  # fmt: skip
    try:
        from multipreview.scenario import load_scenario, run_variant
        from multipreview.simulation import simulate

        scen = load_scenario(scenario_file)
        row["robot"] = scen.robot.name
        config = scen.simulation
        if duration is not None:
            config = dataclasses.replace(config, duration=duration)
        name, config = run_variant(controller, config)
        ctrl = scen.controller(name, seed=seed)
        run = simulate(scen, ctrl, config)
        summary = run.summary()
        row.update({k: summary[k] for k in _SUMMARY_KEYS})
    except Exception as exc:  # recorded in the row: one failed run does not stop a sweep
        row["error"] = traceback.format_exception_only(exc)[-1].strip()
    row["wall_s"] = time.perf_counter() - t0
    return row


def scenario_stem(scenario_file: str | Path) -> str:
    """A scenario's name in the results: the file's stem (or the shipped name)."""
    return Path(scenario_file).stem


@dataclass(frozen=True)
class Job:
    """One run of a sweep.

    Attributes:
        scenario_file: the scenario.
        controller: the controller's name.
        seed: the GA seed.
    """

    scenario_file: str
    controller: str
    seed: int

    @property
    def key(self) -> tuple[str, str, int]:
        """``(scenario, controller, seed)``: what identifies the run in ``results.csv``."""
        return (scenario_stem(self.scenario_file), self.controller, self.seed)


def _check_variants(controllers: Sequence[str]) -> None:
    """A variant's settings checked on the defaults before any run (form, table, key, kind).

    Raises:
        SuiteError: a malformed or unknown setting (values a scenario rejects still give
            error rows).
    """
    from multipreview.preview import ControllerSettings
    from multipreview.preview.registry import split_variant
    from multipreview.scenario import ScenarioError, run_variant, with_overrides
    from multipreview.simulation import SimulationConfig

    for name in controllers:
        try:
            own, _ = run_variant(name, SimulationConfig())
            with_overrides(ControllerSettings(), split_variant(own)[1], name)
        except ScenarioError as exc:
            raise SuiteError(str(exc)) from exc


def make_jobs(
    scenarios: Sequence[str], controllers: Sequence[str], seeds: Sequence[int]
) -> list[Job]:
    """Every scenario x controller x seed, in sorted order.

    Raises:
        SuiteError: no scenarios, controllers or seeds, an unknown controller, or two
            scenario files with the same name.
    """
    from multipreview.preview.registry import (
        available_controllers,
        missing_hint,
        unknown_controllers,
    )

    if not scenarios or not controllers or not seeds:
        raise SuiteError("a sweep needs scenarios, --controllers and --seeds")
    unknown = unknown_controllers(controllers)
    if unknown:
        raise SuiteError(
            f"unknown controller(s) {unknown}; controllers are: {list(available_controllers())}"
            + missing_hint(unknown)
        )
    _check_variants(controllers)
    stems: dict[str, str] = {}
    for f in scenarios:
        other = stems.setdefault(scenario_stem(f), f)
        if other != f:
            raise SuiteError(f"two scenarios are called {scenario_stem(f)!r}: {other} and {f}")
    jobs = [Job(f, c, s) for f in scenarios for c in controllers for s in seeds]
    return sorted(jobs, key=lambda j: j.key)


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value)


def read_results(path: Path) -> list[dict[str, str]]:
    """The rows of a ``results.csv`` (empty if there is none).

    Raises:
        SuiteError: the file's columns are not :data:`COLUMNS`.
    """
    if not path.is_file():
        return []
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        if tuple(reader.fieldnames or ()) != COLUMNS:
            raise SuiteError(f"{path}: columns {reader.fieldnames} are not {list(COLUMNS)}")
        return list(reader)


def write_results(path: Path, rows: Iterable[dict[str, Any]]) -> None:
    """Write rows sorted by (scenario, controller, seed), atomically (temp file + rename)."""
    ordered = sorted(rows, key=lambda r: (r["scenario"], r["controller"], int(r["seed"])))
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(COLUMNS)
        for r in ordered:
            writer.writerow([_cell(r.get(c, "")) for c in COLUMNS])
    os.replace(tmp, path)


def _record_inputs(
    out: Path,
    files: Sequence[str],
    controllers: Sequence[str],
    seeds: Sequence[int],
    duration: float | None,
) -> None:
    """Add this sweep's inputs to ``out/sweep.json`` (read by the report).

    Scenario files are recorded in one spelling each (:func:`canonical_path`), so
    that two lists naming a file by different paths record it once.
    """
    path = out / "sweep.json"
    doc: dict[str, Any] = json.loads(path.read_text()) if path.is_file() else {}
    inputs = (("scenarios", [canonical_path(f) for f in files]), ("controllers", controllers),
              ("seeds", seeds))  # fmt: skip
    for key, new in inputs:
        old = doc.get(key, [])
        doc[key] = sorted(set(map(canonical_path, old) if key == "scenarios" else old) | set(new))
    doc["duration_s"] = duration
    path.write_text(json.dumps(doc, indent=2) + "\n")


def canonical_path(scenario_file: str) -> str:
    """One spelling of a scenario file's path, for ``sweep.json``.

    Relative to the working directory if the file lies inside it, else absolute,
    with ``..`` resolved; a spec that is not a file (a shipped name) is kept.
    """
    p = Path(scenario_file)
    if not p.is_file():
        return scenario_file
    full, here = p.resolve(), Path.cwd().resolve()
    return str(full.relative_to(here)) if full.is_relative_to(here) else str(full)


def sweep_inputs(out: Path) -> dict[str, Any]:
    """The inputs recorded in ``out/sweep.json`` (empty if none)."""
    path = out / "sweep.json"
    return dict(json.loads(path.read_text())) if path.is_file() else {}


@dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` did.

    Attributes:
        results: the ``results.csv`` written.
        ran: runs done now.
        skipped: runs already in the file.
        failed: runs done now that ended with an error.
        seconds: wall time of the sweep [s].
    """

    results: Path
    ran: int
    skipped: int
    failed: int
    seconds: float


def _on_pool(jobs: list[Job], duration: float | None, workers: int) -> Iterator[dict[str, Any]]:
    """Rows as the runs finish, on a local pool of ``workers`` processes (spawned)."""
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
    try:
        futures: dict[Future[dict[str, Any]], Job] = {
            pool.submit(run_one, j.scenario_file, j.controller, j.seed, duration): j for j in jobs
        }
        for fut in as_completed(futures):
            yield _result(fut.result, futures[fut])
    finally:  # on an interrupt, drop the queued runs instead of waiting for them
        pool.shutdown(wait=False, cancel_futures=True)


def _on_dask(jobs: list[Job], duration: float | None, address: str) -> Iterator[dict[str, Any]]:
    """Rows as the runs finish, on the Dask distributed cluster at ``address``."""
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError as exc:
        raise SuiteError("--scheduler needs Dask: pip install 'multipreview[cluster]'") from exc
    with Client(address) as client:
        futures = {
            client.submit(run_one, j.scenario_file, j.controller, j.seed, duration, pure=False): j
            for j in jobs
        }
        for fut in dask_completed(futures):
            yield _result(fut.result, futures[fut])


def _result(get: Callable[[], dict[str, Any]], job: Job) -> dict[str, Any]:
    """The job's row, or an error row if its worker died (run_one itself never raises)."""
    try:
        return get()
    except Exception as exc:
        scenario, controller, seed = job.key
        return {"scenario": scenario, "robot": "", "controller": controller, "seed": seed,
                "error": "worker failed: " + traceback.format_exception_only(exc)[-1].strip(),
                "wall_s": float("nan")}  # fmt: skip


def _check_sweep_arguments(
    seeds: Sequence[int], workers: int | None, duration: float | None
) -> None:
    """Check the numbers before any work.

    Raises:
        SuiteError: a negative or non-integer seed, workers < 1, or a duration that is
            not a finite number > 0 [s].
    """
    bad = [s for s in seeds if isinstance(s, bool) or not isinstance(s, int) or s < 0]
    if bad:
        raise SuiteError(f"--seeds: seeds must be integers >= 0, got {bad}")
    if workers is not None and not workers >= 1:
        raise SuiteError(f"--workers: must be >= 1, got {workers}")
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise SuiteError(f"--duration: must be a finite number > 0 [s], got {duration}")


def _resolve(spec: str) -> str:
    """A scenario file's absolute path (a shipped name's file; else the spec unchanged)."""
    from multipreview.scenario import builtin_scenarios

    path = builtin_scenarios().get(spec, Path(spec))
    return str(path.resolve()) if path.is_file() else spec


def run_sweep(
    scenarios: Sequence[str],
    controllers: Sequence[str],
    out: Path,
    seeds: Sequence[int] = (0,),
    workers: int | None = None,
    scheduler: str | None = None,
    duration: float | None = None,
    retry_errors: bool = False,
) -> SweepResult:
    """Run every scenario x controller x seed not yet in ``out/results.csv``.

    Args:
        scenarios: scenario files (or shipped names).
        controllers: controller names.
        out: the output folder.
        seeds: GA seeds.
        workers: local processes (default: the core count); ignored with ``scheduler``.
        scheduler: a Dask scheduler address (``tcp://host:8786``): run there instead.
        duration: simulated time per run [s] (default: each path's).
        retry_errors: run again the runs recorded with an error.

    Raises:
        SuiteError: bad arguments or a malformed existing ``results.csv``.
    """
    from tqdm import tqdm

    _check_sweep_arguments(seeds, workers, duration)
    t0 = time.perf_counter()
    files = [_resolve(f) for f in scenarios]
    jobs = make_jobs(files, controllers, seeds)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "results.csv"
    rows = {(r["scenario"], r["controller"], int(r["seed"])): r for r in read_results(path)}
    if retry_errors:
        rows = {k: r for k, r in rows.items() if not r["error"]}
    todo = [j for j in jobs if j.key not in rows]
    _record_inputs(out, files, controllers, seeds, duration)
    labels = {f: read_label(f) if Path(f).is_file() else None for f in files}
    if scheduler:
        stream = _on_dask(todo, duration, scheduler)
    else:
        stream = _on_pool(todo, duration, workers or os.cpu_count() or 1)
    failed = 0
    by_key = {j.key: j for j in todo}
    with tqdm(total=len(todo), desc="sweep", unit="run", disable=None) as bar:
        for row in stream if todo else iter(()):
            key = (row["scenario"], row["controller"], int(row["seed"]))
            row["feasible"] = labels[by_key[key].scenario_file] or ""
            failed += bool(row["error"])
            rows[key] = row
            write_results(path, rows.values())
            bar.update(1)
    if not path.is_file():
        write_results(path, rows.values())
    return SweepResult(path, len(todo), len(jobs) - len(todo), failed, time.perf_counter() - t0)
