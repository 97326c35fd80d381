"""The 1-step GA on the PA10 paper scenario: generation time, evaluations to 1 %, peaks.

- time of one generation (chart IK + S for the children and immigrants, selection,
  clearing) against population size, on a population already converged at t = 0,
  for the compiled generation (the default, ``GAConfig.fused``) and the Python one,
  and where a generation of 64 spends its time on each path (the compiled one:
  the random draws, the one kernel call that makes, solves and evaluates the new
  rows, and the rest: selection fitness, survivors and clearing);
- rows and field calls of ``peaks()`` and of a climb;
- evaluations (one = chart IK + S of one individual) until the GA's best comes
  within 1 % of the optimum of the 0.5-degree grid (``multipreview map``), from
  scratch at t = 0, 6, 12, 18 s, median over seeds;
- the same after the target moves 3 s along the path (t = 0 -> 3 s), counted
  from the move, with the living population;
- the GA's peaks against the grid's local maxima (S >= half the optimum).

Usage: ``python benchmarks/bench_ga.py [--quick] [--baseline OLD.json]``
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from _common import arguments, finish, print_table, time_call
from multipreview.distribution import amsip_map
from multipreview.evaluator import make_evaluator
from multipreview.field import ChartField
from multipreview.ga import GAConfig, GeneticAlgorithm, fused
from multipreview.kernels import ga as kernels_ga
from multipreview.scenario import load_scenario

POPULATIONS = (16, 32, 64, 128, 256, 512)
TIMES = (0.0, 6.0, 12.0, 18.0)
CAP = 20_000


class Timed:
    """Wraps a callable and adds up the time spent in it."""

    def __init__(self, func) -> None:
        self.func, self.seconds = func, 0.0

    def __call__(self, *args, **kwargs):
        """Call the wrapped function, timing it."""
        t0 = time.perf_counter()
        try:
            return self.func(*args, **kwargs)
        finally:
            self.seconds += time.perf_counter() - t0


def generation_parts(ga: GeneticAlgorithm, target, reps: int) -> dict[str, float]:
    """Mean split of one generation [s]: the chart's IK, the evaluator, the rest (Python)."""
    field = ga.field
    chart, evaluator = Timed(field.fast.solve_raw), Timed(field.evaluator)
    field.fast.solve_raw, field.evaluator = chart, evaluator  # type: ignore[method-assign]
    t0 = time.perf_counter()
    for _ in range(reps):
        ga._generation(target)
    total = (time.perf_counter() - t0) / reps
    field.fast.solve_raw, field.evaluator = chart.func, evaluator.func  # type: ignore[method-assign]
    c, e = chart.seconds / reps, evaluator.seconds / reps
    return {"chart": c, "evaluator": e, "rest": total - c - e, "total": total}


def fused_generation_parts(ga: GeneticAlgorithm, target, reps: int) -> dict[str, float]:
    """Mean split of one compiled generation [s]: draws, the kernel call, the rest."""
    draws, kernel = Timed(fused.draws), Timed(kernels_ga.offspring_rows)
    fused.draws, kernels_ga.offspring_rows = draws, kernel  # type: ignore[assignment]
    t0 = time.perf_counter()
    for _ in range(reps):
        ga._generation(target)
    total = (time.perf_counter() - t0) / reps
    fused.draws, kernels_ga.offspring_rows = draws.func, kernel.func  # type: ignore[assignment]
    d, k = draws.seconds / reps, kernel.seconds / reps
    return {"draws": d, "kernel": k, "rest": total - d - k, "total": total}


def peaks_work(ga: GeneticAlgorithm, target, reps: int) -> dict[str, float]:
    """Time [s], rows and field calls of ``peaks()`` and of one climb (h = 0.02)."""
    calls = Timed(ga.field.solve)
    ga.field.solve = calls  # type: ignore[method-assign]
    out: dict[str, float] = {}
    best = ga.peaks()[0]
    for name, work in (
        ("peaks", lambda: ga.peaks()),
        ("climb", lambda: ga.climb(best, target, h=0.02)),
    ):
        rows0, n0, t0 = ga.field.evaluations, 0, time.perf_counter()
        calls.seconds, count = 0.0, [0]
        inner = calls.func

        def counted(*a, inner=inner, count=count, **k):
            count[0] += 1
            return inner(*a, **k)

        calls.func = counted
        for _ in range(reps):
            work()
        calls.func = inner
        out[f"{name}_s"] = (time.perf_counter() - t0) / reps
        out[f"{name}_rows"] = (ga.field.evaluations - rows0) / reps
        out[f"{name}_field_calls"] = (count[0] - n0) / reps
    ga.field.solve = calls.func  # type: ignore[method-assign]
    return out


def evals_to(ga: GeneticAlgorithm, target, goal: float, start_evals: int = 0) -> int | None:
    """Evaluations from ``start_evals`` until the best S >= goal (None if not within CAP)."""
    assert ga.population is not None
    while ga.evaluations - start_evals < CAP:
        if float(np.max(ga.population.S)) >= goal:
            return ga.evaluations - start_evals
        ga._generation(target)
    return None


def main() -> None:
    args = arguments(__doc__, "fewer sizes and seeds (tests)")
    pops = (16, 64) if args.quick else POPULATIONS
    times = (0.0,) if args.quick else TIMES
    seeds = range(2 if args.quick else 7)
    step = np.radians(2.0 if args.quick else 0.5)

    scen = load_scenario("pa10-paper")
    chart = scen.chart()
    ev = make_evaluator(scen.robot, scen.task, scen.scene, "fast")

    gen_rows, generation_s, python_s = [], {}, {}
    for P in pops:
        target = scen.path.target(0.0)
        per_path = {}
        for use_fused in (True, False):
            ga = GeneticAlgorithm(
                ChartField(chart, ev), GAConfig(population=P, seed=0, fused=use_fused)
            )
            ga.solve(target, max_generations=60)
            per_path[use_fused] = time_call(
                lambda ga=ga, target=target: ga._generation(target),
                min_time=0.1 if args.quick else 1.0,
            )
        t, tp = per_path[True], per_path[False]
        generation_s[str(P)] = t["median"]
        python_s[str(P)] = tp["median"]
        gen_rows.append(
            [
                str(P),
                f"{t['median'] * 1e3:.3f}",
                f"{t['p95'] * 1e3:.3f}",
                f"{t['median'] / P * 1e6:.1f}",
                f"{tp['median'] * 1e3:.3f}",
                f"x{tp['median'] / t['median']:.2f}",
            ]
        )
    print_table(
        "One generation, chart IK + S included (1 thread): compiled (default) and Python",
        ["population", "median ms", "p95 ms", "us / individual", "Python ms", "speed-up"],
        gen_rows,
    )
    reps = 50 if args.quick else 500
    ga = GeneticAlgorithm(ChartField(chart, ev), GAConfig(population=64, seed=0, fused=False))
    ga.solve(scen.path.target(0.0), max_generations=60)
    parts = generation_parts(ga, scen.path.target(0.0), reps)
    split = ", ".join(f"{k} {v * 1e3:.3f} ms" for k, v in parts.items())
    print(
        f"One Python generation of 64, mean split (1 thread): {split}; "
        f"chart {parts['chart'] / 64 * 1e6:.1f} us per individual"
    )
    ga = GeneticAlgorithm(ChartField(chart, ev), GAConfig(population=64, seed=0))
    ga.solve(scen.path.target(0.0), max_generations=60)
    fparts = fused_generation_parts(ga, scen.path.target(0.0), reps)
    split = ", ".join(f"{k} {v * 1e3:.3f} ms" for k, v in fparts.items())
    print(f"One compiled generation of 64, mean split (1 thread): {split}")
    work = peaks_work(ga, scen.path.target(0.0), 5 if args.quick else 50)
    print(
        f"peaks(): {work['peaks_s'] * 1e3:.3f} ms, {work['peaks_rows']:.0f} rows in "
        f"{work['peaks_field_calls']:.0f} field call(s); climb (h = 0.02): "
        f"{work['climb_s'] * 1e3:.3f} ms, {work['climb_rows']:.0f} rows in "
        f"{work['climb_field_calls']:.0f} field call(s) besides its kernel\n"
    )

    maps = {
        t: amsip_map(ChartField(chart, ev), scen.path.target(t), step=step) for t in (*times, 3.0)
    }
    evals, rows = {}, []
    for t in times:
        goal = 0.99 * maps[t].optimum()[0]
        runs = []
        for s in seeds:
            ga = GeneticAlgorithm(ChartField(chart, ev), GAConfig(seed=s))
            ga.step(scen.path.target(t), 0)
            runs.append(evals_to(ga, scen.path.target(t), goal))
        done = [r for r in runs if r is not None]
        evals[str(t).rstrip("0").rstrip(".")] = (
            statistics.median(done) if len(done) == len(runs) else None
        )
        rows.append(
            [
                f"{t:g}",
                f"{maps[t].optimum()[0]:.4f}",
                f"{len(done)}/{len(runs)}",
                str(evals[str(t).rstrip("0").rstrip(".")]),
                str(max(done) if done else "-"),
            ]
        )
    print_table(
        f"Evaluations to within 1 % of the {np.degrees(step):g}-degree grid optimum, "
        f"from scratch (population 64, {len(seeds)} seeds)",
        ["t [s]", "grid optimum", "reached", "median evals", "max evals"],
        rows,
    )

    moved = []
    for s in seeds:
        ga = GeneticAlgorithm(ChartField(chart, ev), GAConfig(seed=s))
        ga.solve(scen.path.target(0.0))
        before = ga.evaluations
        ga.step(scen.path.target(3.0), 0)
        moved.append(evals_to(ga, scen.path.target(3.0), 0.99 * maps[3.0].optimum()[0], before))
    done = [m for m in moved if m is not None]
    after_move = statistics.median(done) if len(done) == len(moved) else None
    print(
        f"After the target moves 3 s (t = 0 -> 3 s): median {after_move} evaluations "
        f"to within 1 % ({len(done)}/{len(moved)} seeds reached it)\n"
    )

    peak_rows, matched_total, maxima_total = [], 0, 0
    for t in times:
        m = maps[t]
        best = m.optimum()[0]
        cells = m.local_maxima(min_S=0.5 * best)
        maxima = (
            np.stack([m.q1[cells[:, 0]], m.q2[cells[:, 1]]], axis=1)
            if cells.size
            else np.zeros((0, 2))
        )
        ga = GeneticAlgorithm(ChartField(chart, ev), GAConfig(seed=0))
        peaks = ga.solve(scen.path.target(t)).peaks
        Zp = np.array([p.z for p in peaks]).reshape(-1, 2)
        near = [
            bool(Zp.size) and float(np.min(np.max(np.abs(Zp - z), axis=1))) < ga.config.niche_radius
            for z in maxima
        ]
        matched_total += sum(near)
        maxima_total += len(maxima)
        peak_rows.append([f"{t:g}", str(len(maxima)), str(len(peaks)), str(sum(near))])
    print_table(
        "GA peaks against the grid's local maxima (S >= half the optimum)",
        ["t [s]", "grid maxima", "GA peaks", "maxima with a GA peak within the niche radius"],
        peak_rows,
    )

    result = {
        "bench": "ga",
        "scenario": scen.name,
        "generation_s": generation_s,
        "generation_parts_s": parts,
        "generation_python_s": python_s,
        "generation_fused_parts_s": fparts,
        "peaks_and_climb": work,
        "evals_to_1pct": evals,
        "evals_to_1pct_after_move": after_move,
        "grid_step_deg": float(np.degrees(step)),
        "grid_maxima_matched": [matched_total, maxima_total],
    }
    finish(result, args.baseline)


if __name__ == "__main__":
    main()
