"""Comparing controllers on one scenario: runs, figures and ``summary.json`` (paper Sec. 6).

The library function behind ``multipreview compare`` and the notebooks.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from multipreview.errors import MultipreviewError, choices
from multipreview.preview import CONTROLLERS
from multipreview.preview.registry import (
    available_controllers,
    missing_hint,
    unknown_controllers,
)
from multipreview.scenario import Scenario
from multipreview.simulation import Run, SimulationConfig, simulate, summary_table


class Comparison(NamedTuple):
    """What :func:`compare` produced.

    Attributes:
        runs: the runs, by controller name.
        summary: the ``summary.json`` document.
        table: its markdown table.
    """

    runs: dict[str, Run]
    summary: dict[str, Any]
    table: str


def check_controllers(names: Sequence[str] | None) -> list[str]:
    """The controller names to run (default all), checked.

    Raises:
        MultipreviewError: an unknown name (the valid ones listed).
    """
    chosen = list(names) if names else list(CONTROLLERS)
    unknown = unknown_controllers(chosen)
    if unknown or not chosen:
        raise MultipreviewError(
            f"unknown controller(s) {choices(unknown)}; "
            f"controllers are: {choices(available_controllers())}" + missing_hint(unknown)
        )
    return chosen


def run_line(name: str, run: Run) -> str:
    """One line about a run, for the console."""
    s = run.summary()
    stop = f", safe stop at {s['safe_stop']['t']:.2f} s" if s["safe_stop"] else ""
    return (
        f"{name}: mean S {s['mean_S']:.4f} (full {s['mean_S_full']:.4f}), min S {s['min_S']:.4f}, "
        f"collisions {s['collisions']}{stop}, completed {s['completed']}, "
        f"step {s['step_time_median_s'] * 1e3:.2f} ms"
    )


def compare(
    scenario: Scenario,
    out: str | Path,
    controllers: Sequence[str] | None = None,
    seed: int | None = None,
    config: SimulationConfig | None = None,
    progress: bool = False,
    log: Callable[[str], None] | None = None,
    workers: int = 1,
) -> Comparison:
    """Run controllers on a scenario; write their runs, figures and summary to ``out``.

    Args:
        scenario: the scenario.
        out: output folder (``runs/NAME.npz``, ``potential.png``, ``amsip.png``,
            ``snapshots_NAME.png``, ``summary.json``, ``summary.md``).
        controllers: names (default all of :data:`~multipreview.preview.CONTROLLERS`).
        seed: GA seed (default the scenario's ``[ga]`` seed).
        config: period and duration (default the scenario's ``[simulation]``).
        progress: progress bars on a terminal.
        log: called with one line per finished run.
        workers: runs at once, each in its own (spawned) process: the runs are the
            same, their step times are measured under each other's load; a script that
            calls this with workers > 1 needs an ``if __name__ == "__main__":`` guard.

    Raises:
        MultipreviewError: workers < 1, or an unknown controller.
    """
    from multipreview.viz import figures

    names = check_controllers(controllers)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise MultipreviewError(f"workers must be an integer >= 1, got {workers!r}")
    cfg = config or scenario.simulation
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs: dict[str, Run] = {}
    for name, run in _runs(scenario, names, seed, cfg, progress, workers):
        run.save(out / "runs" / f"{name}.npz")
        runs[name] = run
        if log is not None:
            log(run_line(name, run))
    runs = {n: runs[n] for n in names}
    previewing: list[str] = [n for n in ("SinglePreview", "MultiPreview") if n in runs]
    figures.potential_figure(runs, out / "potential.png", previewing or list(runs))
    figures.amsip_time_figure(runs, out / "amsip.png")
    for name, run in runs.items():
        figures.snapshots_figure(run, scenario, out / f"snapshots_{name}.png")
    summaries = {n: r.summary() for n, r in runs.items()}
    doc = {
        "scenario": scenario.name,
        "duration_s": cfg.duration or scenario.duration,
        "period_s": cfg.period,
        "seed": scenario.settings.ga.seed if seed is None else seed,
        "controllers": summaries,
    }
    (out / "summary.json").write_text(json.dumps(doc, indent=2))
    table = summary_table(summaries)
    (out / "summary.md").write_text(f"# {scenario.name}\n\n{table}\n")
    return Comparison(runs, doc, table)


def _simulate(
    scenario: Scenario, name: str, seed: int | None, cfg: SimulationConfig, progress: bool = False
) -> Run:
    """One run (in this process, or the work of a process of :func:`_runs`)."""
    return simulate(scenario, scenario.controller(name, seed), cfg, progress=progress)


def _runs(
    scenario: Scenario,
    names: Sequence[str],
    seed: int | None,
    cfg: SimulationConfig,
    progress: bool,
    workers: int,
) -> Iterator[tuple[str, Run]]:
    """``(name, run)`` as the runs finish: in order, or on a pool of ``workers`` processes."""
    if workers == 1 or len(names) == 1:
        for name in names:
            yield name, _simulate(scenario, name, seed, cfg, progress)
        return
    import multiprocessing
    import pickle

    from tqdm import tqdm

    fresh = dataclasses.replace(scenario)  # its fields only: the loaded parts do not pickle
    try:
        pickle.dumps(fresh)
    except Exception as exc:
        raise MultipreviewError(
            f"workers > 1: scenario {scenario.name!r} cannot be sent to another process "
            f"({type(exc).__name__}: {exc}); a path made from a Python function needs "
            "workers = 1"
        ) from exc
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(min(workers, len(names)), mp_context=ctx)
    try:
        futures = {pool.submit(_simulate, fresh, n, seed, cfg): n for n in names}
        with tqdm(total=len(names), desc=scenario.name, unit="run", disable=not progress) as bar:
            for fut in as_completed(futures):
                bar.update(1)
                yield futures[fut], fut.result()
    finally:  # on an error or an interrupt, drop the runs not started
        pool.shutdown(wait=True, cancel_futures=True)


def comparison_maps(
    scenario: Scenario, runs: dict[str, Run], out: str | Path, step_deg: float, every: float
) -> list[Path]:
    """AMSIP maps every ``every`` s with the single (circle) and multi (cross) preview arms."""
    from multipreview.distribution import amsip_map
    from multipreview.viz.figures import map_figure

    field = scenario.field()
    red = field.redundant_index
    end = max(r.t[-1] for r in runs.values())
    written = []
    for t in np.arange(0.0, end + 1e-9, every):
        m = amsip_map(field, scenario.path.target(float(t)), step=np.radians(step_deg))
        marks = []
        for name, marker in (("MultiPreview", "x"), ("SinglePreview", "o")):
            if name in runs and runs[name].t[-1] >= t - 1e-9:
                k = int(np.argmin(np.abs(runs[name].t - t)))
                marks.append((runs[name].q[k, red], marker, name))
        title = f"{scenario.name}: AMSIP distribution at t = {t:g} s"
        written.append(map_figure(m, title, Path(out) / f"map_t{t:g}.png", markers=marks))
    return written
