"""The benchmark scripts run and end with their JSON line (numbers are not asserted)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _run(script: str, *args: str) -> dict:
    out = subprocess.run(
        [sys.executable, str(BENCH / script), "--quick", *args],
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_controller_benchmark_runs():
    result = _run("bench_controller.py")
    assert result["bench"] == "controller"
    # the installed peers (both, with the dev extras: tests/test_peers.py) are timed in
    # the same run; they solve no chart rows
    from multipreview.peers import missing_peers, peer_controllers

    peers = set(peer_controllers())
    assert result["missing_peers"] == missing_peers()
    assert peers <= set(result["step_median_s"]) and not peers & set(result["rows_per_step"])
    ours = {"NoPreview", "SinglePreview", "MultiPreview", "GlobalReference"}
    assert ours <= set(result["step_median_s"]) and set(result["rows_per_step"]) == ours
    # a preview solves more rows a step than the local method, which solves a few
    rows = result["rows_per_step"]
    assert rows["MultiPreview"] > rows["SinglePreview"] > rows["NoPreview"] > 0
    split = result["split"]
    assert split["delay_periods"] >= 2 and split["control_step_median_s"] > 0
    assert split["law"] == "compiled" and split["control_step_back_to_back_median_s"] > 0
    assert split["law_call_back_to_back_median_s"] > 0  # times are compared by no test
    assert result["split_python_law"]["control_step_median_s"] > 0
    assert split["previewer_hz"] == 1 / (0.01 * split["delay_periods"])
    # the delay comes from the synchronous step's p95, so the schedule is no faster
    # than the previewer runs (its median)
    assert split["previewer_hz"] <= split["previewer_hz_measured"]
    sliced = {(r["rows"], r["gc"]): r for r in result["sliced"]}
    assert set(sliced) == {(64, True), (16, True), (1, True)}  # --quick: no collector A/B
    assert all(r["period_s"] == 1e-3 for r in sliced.values())
    for r in sliced.values():  # a preview spans periods; its answer is older than one
        assert r["preview_periods_median"] > 1 and r["q_ref_age_max_s"] > r["period_s"]
        assert r["previewer_hz"] == pytest.approx(1 / (r["preview_periods_median"] * 1e-3))
        assert 0 < r["step_median_s"] <= r["step_p95_s"] <= r["step_max_s"]
        assert r["step_mean_s"] <= r["step_max_s"]
        assert r["seconds_per_preview"] > r["step_mean_s"]  # a preview spans periods
    assert set(result["step_mean_s"]) == set(result["step_median_s"])
    # fewer rows a period: a preview spans more periods
    assert sliced[1, True]["preview_periods_median"] > sliced[64, True]["preview_periods_median"]
    # the slices end at about their rows (the calls are cut at the rows left)
    assert all(r["rows"] <= r["slice_rows_max"] <= r["rows"] + 8 for r in sliced.values())


def test_compile_profile_counts_one_signature_a_kernel():
    """``profile_compile.py --quick``: the clearing kernel compiled once, on a cold cache."""
    result = _run("profile_compile.py")
    assert result["bench"] == "compile" and result["workload"] == "clearing"
    name = "multipreview.kernels.clearing.clearing_kernel"
    assert result["signatures"] == {name: 1} and 0 < result["compile_s"] <= result["wall_s"]


def test_step_profile_splits_the_whole_step():
    out = subprocess.run(
        [sys.executable, str(BENCH / "profile_step.py"), "--duration", "0.1"],
        capture_output=True, text=True, check=True, timeout=600,
    )  # fmt: skip
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["bench"] == "profile_step" and result["steps"] == 11
    share = result["share"]
    assert sum(share.values()) == pytest.approx(1.0)
    assert all(v > 0 for v in share.values()), share  # every part ran, none counted twice


def test_budget_benchmark_runs():
    result = _run("bench_budgets.py")
    assert result["bench"] == "budgets" and result["ratio"]["MultiPreview"] == 1.0
    rows = result["rows_per_step"]
    assert rows["MultiPreview@preview.rotate=true"] < rows["MultiPreview"]


def test_mesh_benchmark_runs():
    result = _run("bench_meshes.py")
    models = {"pa10 (primitives)", "panda primitives", "panda hulls", "panda meshes"}
    assert result["bench"] == "meshes" and set(result["evaluator_row_s"]) == models
    assert set(result["step_median_s"]["panda hulls"]) == {"NoPreview"}
    assert set(result["rows_per_step"]) == models
    assert set(result["to_pa10"]) == models and all(
        v > 0 for v in result["evaluator_row_s"].values()
    )


def test_threaded_benchmark_runs():
    result = _run("bench_threaded.py")
    variants = result["variants"]
    assert result["bench"] == "threaded" and len(variants) == 3
    assert variants["control alone"]["previewer_hz"] == 0.0
    assert all(v["previewer_hz"] > 0 for k, v in variants.items() if k != "control alone")
    for k, v in variants.items():
        assert v["ticks"] > 0 and v["control_median_s"] > 0 and 0 <= v["late_share"] <= 1
        assert v["from_tick_median_s"] >= v["control_median_s"] > 0
        assert 0 <= v["previewer_states_hz"] <= v["previewer_hz"]
        assert (v["previewer_states_hz"] > 0) == (k != "control alone")


def test_label_check_finds_the_scene_one_start_mislabels():
    designed = BENCH.parent / "suites" / "designed" / "list.txt"
    out = subprocess.run(
        [sys.executable, str(BENCH / "label_check.py"), str(designed), "--starts", "1"],
        capture_output=True, text=True, check=True, timeout=600,
    )  # fmt: skip
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["bench"] == "label_check" and result["scenarios"] == 4
    # one start loses pa10-paper's branch at 15 s (the labels are planned with 20)
    assert {f["scenario"]: f["new"] for f in result["flips"]} == {"pa10-paper": "infeasible"}


def test_ga_benchmark_runs():
    result = _run("bench_ga.py")
    assert result["bench"] == "ga" and set(result["generation_s"]) == {"16", "64"}
    assert set(result["evals_to_1pct"]) == {"0"} and "evals_to_1pct_after_move" in result
    parts = result["generation_parts_s"]
    assert parts["chart"] > 0 and parts["evaluator"] > 0
    assert parts["total"] >= parts["chart"] + parts["evaluator"]


@pytest.mark.parametrize("script", ["bench_evaluator.py"])
def test_benchmark_runs_and_prints_json(script, tmp_path, capsys, monkeypatch):
    result = _run(script)
    assert result["bench"] == "evaluator"
    for key in ("fast_1thread_per_s", "reference_1thread_per_s", "fast_all_cores_per_s"):
        assert set(result[key]) == {"1", "64"}
    assert result["loop_1thread_per_s"] > 0 and result["warm_first_call_s"] > 0
    # --baseline: the scripts' shared end (benchmarks/_common.finish), on this run's line
    # in-process (a second run of the script took as long as the first)
    baseline = tmp_path / "old.json"
    baseline.write_text(json.dumps(result))
    sys.path.insert(0, str(BENCH))
    from _common import arguments, finish

    monkeypatch.setattr(sys, "argv", [script, "--quick", "--baseline", str(baseline)])
    finish(result, arguments(__doc__, "quick").baseline)
    printed = capsys.readouterr().out
    assert "A/B against" in printed and json.loads(printed.strip().splitlines()[-1]) == result


def test_transition_benchmark_runs():
    result = _run("bench_transition.py")
    assert result["bench"] == "transition" and set(result["check_median_s"]) == {"pa10-paper"}
    assert set(result["check_median_s"]["pa10-paper"]) == {"whole", "rounds", "python"}
    assert result["moves"]["pa10-paper"] > 0


def test_global_gap_takes_the_scenes_where_the_global_reference_is_furthest_below(monkeypatch):
    from multipreview.suite.report import results_with_labels

    sys.path.insert(0, str(BENCH))
    from global_gap import worst_scenes

    monkeypatch.chdir(BENCH.parent)  # the sweep's paths are relative to the repository
    suite = BENCH.parent / "docs" / "suite-full"
    rows = results_with_labels(suite)
    S = {(r["scenario"], r["controller"]): float(r["mean_S_full"]) for r in rows}
    feasible = {r["scenario"] for r in rows if r["feasible"] == "feasible"}
    gaps = sorted(S[s, "GlobalReference"] - S[s, "MultiPreview"] for s in feasible)
    worst = worst_scenes(suite, 3)
    assert [g for _, _, g in worst] == gaps[:3] and gaps[0] < 0
    assert all(path.exists() and path.stem == name for name, path, _ in worst)


def test_seed_spread_compares_two_sweeps_of_the_same_scenes():
    docs = BENCH.parent / "docs"
    out = subprocess.run(
        [sys.executable, str(BENCH / "seed_spread.py"), "docs/suite-full", "docs/suite-seed1"],
        capture_output=True, text=True, check=True, timeout=600, cwd=BENCH.parent,
    )  # fmt: skip
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert set(result["controllers"]) == {"MultiPreview", "SinglePreview"}  # seed 1's two
    multi = result["controllers"]["MultiPreview"]
    assert multi["scenes"] == 101 and sum(multi["higher_same_lower"]) == 101
    sys.path.insert(0, str(BENCH))
    from seed_spread import by_controller, compare

    same = compare(*[by_controller(docs / "suite-seed1")["MultiPreview"]] * 2)
    assert same["difference"] == 0.0 and same["higher_same_lower"] == [0, 101, 0]


def test_evaluator_profile_runs():
    result = _run("profile_evaluator.py")
    assert result["bench"] == "profile_evaluator"
    parts = result["us_per_row"]
    assert len(parts) == 5 and all(v > 0 for v in parts.values())


def test_global_gap_lists_a_pair_of_controllers_from_the_sweep():
    out = subprocess.run(
        [sys.executable, str(BENCH / "global_gap.py"), "--list",
         "GlobalReference@global.replan=true,GlobalReference", "--worst", "2"],
        capture_output=True, text=True, check=True, timeout=600, cwd=BENCH.parent,
    )  # fmt: skip
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["pair"] == ["GlobalReference@global.replan=true", "GlobalReference"]
    ends = list(result["ends"].values())
    assert len(ends) == 4 and ends == sorted(ends) and ends[0] < 0 < ends[-1]
    same = subprocess.run(
        [sys.executable, str(BENCH / "global_gap.py"), "--list",
         "GlobalReference,GlobalReference", "--worst", "1"],
        capture_output=True, text=True, check=True, timeout=600, cwd=BENCH.parent,
    )  # fmt: skip
    assert json.loads(same.stdout.strip().splitlines()[-1])["median"] == 0.0


def test_call_profile_runs_and_the_chunk_bounds_the_gas_calls():
    """``profile_calls.py``: with the counter's chunk the GA's calls shrink to about it
    (a climb round or a candidate's tests over it), the transition checks to it plus a
    point's retry."""
    whole, cut = _run("profile_calls.py"), _run("profile_calls.py", "--chunk", "4")
    assert whole["bench"] == cut["bench"] == "calls" and cut["chunk"] == 4

    def by_caller(result: dict) -> dict[str, int]:  # the outermost frame of the four
        out: dict[str, int] = {}
        for k, v in result["max_rows"].items():
            out[k.split(" < ")[-1]] = max(out.get(k.split(" < ")[-1], 0), v)
        return out

    w, c = by_caller(whole), by_caller(cut)
    ga = ("climb", "peaks", "offspring")
    assert all(c[k] <= 4 - 1 + 3 * 8 for k in ga) and max(w[k] for k in ga) > 4 - 1 + 3 * 8
    assert c["check"] <= 4 + 1 < w["check"]
