"""The sweep report: Wilson intervals, per-controller and per-robot stats, paired comparisons."""

from __future__ import annotations

import json

import pytest

from multipreview.cli import main
from multipreview.suite.report import paired, wilson
from multipreview.suite.sweep import write_results


def test_wilson_known_values():
    lo, hi = wilson(8, 10)
    assert (round(lo, 3), round(hi, 3)) == (0.490, 0.943)
    assert wilson(0, 10).low == 0.0 and wilson(10, 10).high == 1.0
    assert round(wilson(10, 10).low, 3) == 0.722
    assert wilson(0, 0).low != wilson(0, 0).low  # nan


def _row(scenario, robot, controller, feasible, completed, s, error=""):
    return {"scenario": scenario, "robot": robot, "controller": controller, "seed": 0,
            "feasible": feasible, "completed": completed, "collisions": 0, "safe_stops": 0,
            "end_time_s": 1.0, "mean_S_full": s, "min_potential": 0.0, "max_hand_error_m": 0.0,
            "step_time_median_s": 0.001, "wall_s": 1.0, "error": error}  # fmt: skip


ROWS = [
    _row("a", "pa10", "MultiPreview", "feasible", True, 0.5),
    _row("a", "pa10", "NoPreview", "feasible", False, 0.2),
    _row("b", "pa10", "MultiPreview", "feasible", True, 0.3),
    _row("b", "pa10", "NoPreview", "feasible", True, 0.3),
    _row("c", "planar4", "MultiPreview", "infeasible", False, 0.1),
    _row("c", "planar4", "NoPreview", "infeasible", False, 0.4),
    _row("d", "planar4", "MultiPreview", "feasible", "", "", error="ValueError: boom"),
    _row("d", "planar4", "NoPreview", "feasible", True, 0.6),
]


def test_paired_wins_ties_losses():
    rows = [{k: str(v) for k, v in r.items()} for r in ROWS]
    p = paired(rows, "MultiPreview", "NoPreview")
    assert p["pairs"] == 3  # d is left out: MultiPreview raised there
    assert p["completion"] == {"wins": 1, "ties": 1, "losses": 0}  # c is not feasible
    assert p["mean_S_full"] == {"wins": 1, "ties": 1, "losses": 1}


def test_report_command_writes_json_markdown_and_figures(tmp_path, capsys):
    write_results(tmp_path / "results.csv", ROWS)
    assert main(["report", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "report.json").read_text())
    mp = doc["controllers"]["MultiPreview"]
    assert (mp["runs"], mp["feasible_runs"], mp["completed"], mp["errors"]) == (4, 3, 2, 1)
    assert mp["completion_rate"] == pytest.approx(2 / 3)
    assert (mp["ci_low"], mp["ci_high"]) == pytest.approx(tuple(wilson(2, 3)))
    assert mp["mean_S_full"] == pytest.approx(0.3)  # the run with an error is left out
    assert doc["by_robot"]["planar4"]["NoPreview"]["completed"] == 1
    assert set(doc["by_robot"]) == {"pa10", "planar4"}
    assert doc["labels"] == {"feasible": 3, "infeasible": 1}
    for robot in ("pa10", "planar4"):
        assert (tmp_path / f"mean_S_full_{robot}.png").stat().st_size > 1000
    md = (tmp_path / "report.md").read_text()
    assert "| pa10 | MultiPreview | 2 | 2 | 2 | 1.000 |" in md
    assert "| all | MultiPreview vs NoPreview | 3 | 1 / 1 / 0 | 1 / 1 / 1 |" in md
    assert "| pa10 | MultiPreview vs NoPreview | 2 | 1 / 1 / 0 | 1 / 1 / 0 |" in md
    assert doc["paired_by_robot"]["planar4"]["MultiPreview vs NoPreview"]["pairs"] == 1
    assert "# Sweep report" in capsys.readouterr().out
    assert mp["runs_with_collision"] == 0 and mp["step_median_s"] == pytest.approx(0.001)


def test_a_variant_is_paired_with_its_base_and_safety_columns_are_reported(tmp_path):
    rows = [dict(r) for r in ROWS[:4]]
    rows += [{**r, "controller": "MultiPreview@preview.blend=mean", "mean_S_full": 0.4,
              "collisions": 2, "min_potential": -1200.0} for r in ROWS[:4:2]]  # fmt: skip
    write_results(tmp_path / "results.csv", rows)
    assert main(["report", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "report.json").read_text())
    pair = doc["paired"]["MultiPreview@preview.blend=mean vs MultiPreview"]
    assert pair["pairs"] == 2 and pair["mean_S_full"] == {"wins": 1, "ties": 0, "losses": 1}
    v = doc["controllers"]["MultiPreview@preview.blend=mean"]
    assert v["runs_with_collision"] == 2 and v["min_potential"] == -1200.0


def test_report_without_results_is_an_error(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    assert "no results" in capsys.readouterr().err


def test_sweep_command_skips_what_is_done(tmp_path, capsys):
    from multipreview.suite.sweep import read_results, run_one

    row = run_one("planar4", "NoPreview", 0, 0.05)
    assert row["error"] == "" and row["robot"] == "planar4"
    out = tmp_path / "out"
    out.mkdir()
    write_results(out / "results.csv", [{**row, "feasible": ""}])
    argv = ["sweep", "planar4", "--controllers", "NoPreview", "--out", str(out), "--seeds", "0"]
    assert main(argv) == 0
    assert "0 run(s) done (0 with an error), 1 already done" in capsys.readouterr().out
    assert len(read_results(out / "results.csv")) == 1
    assert main(argv[:3] + ["Nope"] + argv[4:]) == 2
    assert "unknown controller(s) ['Nope']" in capsys.readouterr().err


def test_report_reads_labels_stored_after_the_sweep(tmp_path):
    from multipreview.suite.report import build_report

    scen = tmp_path / "a.toml"
    scen.write_text("")
    (tmp_path / "a.label.json").write_text(json.dumps({"label": "feasible", "reason": "plan"}))
    rows = [{**r, "feasible": ""} for r in ROWS if r["scenario"] == "a"]
    write_results(tmp_path / "results.csv", rows)
    (tmp_path / "sweep.json").write_text(json.dumps({"scenarios": [str(scen)]}))
    doc = build_report(tmp_path)
    assert doc["controllers"]["MultiPreview"]["feasible_runs"] == 1
    assert doc["label_reasons"] == {"a": {"label": "feasible", "reason": "plan"}}


def test_a_recorded_scenario_not_found_is_an_error_not_a_stale_label(tmp_path, monkeypatch):
    """sweep.json's paths are relative to the sweep's folder: from elsewhere, say so."""
    from multipreview.errors import MultipreviewError
    from multipreview.suite.report import build_report

    (tmp_path / "scenes").mkdir()
    (tmp_path / "scenes" / "a.toml").write_text("")
    write_results(tmp_path / "results.csv", [r for r in ROWS if r["scenario"] == "a"])
    (tmp_path / "sweep.json").write_text(json.dumps({"scenarios": ["scenes/a.toml"]}))
    monkeypatch.chdir(tmp_path)
    assert build_report(tmp_path)["runs"] >= 1  # from the sweep's folder: found
    monkeypatch.chdir(tmp_path / "scenes")
    with pytest.raises(MultipreviewError, match=r"not found .*'scenes/a.toml'.*folder the sweep"):
        build_report(tmp_path)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--duration", "nan"], "--duration: must be a finite number > 0"),
        (["--duration", "-1"], "--duration: must be a finite number > 0"),
        (["--workers", "0"], "--workers: must be >= 1"),
        (["--seeds", "-1"], "--seeds: seeds must be integers >= 0"),
    ],
)
def test_sweep_arguments_are_checked_before_any_work(tmp_path, capsys, extra, message):
    argv = ["sweep", "planar4", "--controllers", "NoPreview", "--out", str(tmp_path / "o")]
    assert main(argv + extra) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
