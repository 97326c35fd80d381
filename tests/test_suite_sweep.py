"""Sweeps: the pool and a Dask LocalCluster give the same results; resume; failing runs."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from multipreview.suite.generate import PROFILES, generate_suite
from multipreview.suite.sweep import COLUMNS, TIMING_COLUMNS, read_results, run_sweep

CONTROLLERS = ["NoPreview", "SinglePreview"]
DURATION = 0.5  # [s] of each path


@pytest.fixture(scope="module")
def scenes(tmp_path_factory) -> list[str]:
    out = tmp_path_factory.mktemp("planar4")
    report = generate_suite(PROFILES["planar4"], 3, 7, out)
    # a label beside one scene: the sweep copies it into the rows
    (out / "planar4-s7-000.label.json").write_text(json.dumps({"label": "feasible"}))
    return [str(f) for f in report.files]


def _strip(rows):
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


def _check_pool_rows(rows):
    keys = [(r["scenario"], r["controller"], r["seed"]) for r in rows]
    assert keys == sorted(keys) and len(keys) == 6
    assert all(r["robot"] == "planar4" and r["error"] == "" for r in rows)
    assert {r["feasible"] for r in rows if r["scenario"] == "planar4-s7-000"} == {"feasible"}
    assert {r["feasible"] for r in rows if r["scenario"] != "planar4-s7-000"} == {""}
    assert all(float(r["end_time_s"]) <= DURATION + 1e-9 for r in rows)


def test_pool_and_dask_agree_and_a_cut_sweep_resumes(scenes, tmp_path):
    # one test, so that pytest-xdist does not run the pool sweep twice
    res = run_sweep(scenes, CONTROLLERS, tmp_path / "pool", seeds=[0], workers=2,
                    duration=DURATION)  # fmt: skip
    assert (res.ran, res.skipped, res.failed) == (6, 0, 0)
    pool_rows = read_results(tmp_path / "pool" / "results.csv")
    _check_pool_rows(pool_rows)

    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        res = run_sweep(scenes, CONTROLLERS, tmp_path / "dask", seeds=[0],
                        scheduler=cluster.scheduler_address, duration=DURATION)  # fmt: skip
    assert res.ran == 6
    assert _strip(read_results(tmp_path / "dask" / "results.csv")) == _strip(pool_rows)

    path = tmp_path / "cut" / "results.csv"
    path.parent.mkdir()
    with path.open("w", newline="") as fh:  # as a sweep killed after 4 runs leaves it
        w = csv.DictWriter(fh, COLUMNS, lineterminator="\n")
        w.writeheader()
        w.writerows(pool_rows[:2] + pool_rows[3:5])
    res = run_sweep(scenes, CONTROLLERS, path.parent, seeds=[0], workers=1, duration=DURATION)
    assert (res.ran, res.skipped) == (2, 4)
    rows = read_results(path)
    assert _strip(rows) == _strip(pool_rows)
    assert rows[0]["wall_s"] == pool_rows[0]["wall_s"]  # kept, not redone
    again = run_sweep(scenes, CONTROLLERS, path.parent, seeds=[0], workers=1, duration=DURATION)
    assert (again.ran, again.skipped) == (0, 6)


def test_a_failing_run_is_a_row_with_its_error(scenes, tmp_path):
    good = Path(scenes[0])
    bad = tmp_path / "broken.toml"  # its scene has an unknown shape: loading it raises
    (tmp_path / "scenes").mkdir()
    (tmp_path / "scenes" / "broken.toml").write_text(
        'safety_distance = 0.08\n[[shapes]]\nname = "x"\ntype = "torus"\n'
    )
    text = good.read_text().replace(f'"scenes/{good.stem}.toml"', '"scenes/broken.toml"')
    bad.write_text(text)
    res = run_sweep([str(bad), str(good)], ["NoPreview"], tmp_path / "out", workers=1,
                    duration=0.5)  # fmt: skip
    assert (res.ran, res.failed) == (2, 1)
    rows = {r["scenario"]: r for r in read_results(tmp_path / "out" / "results.csv")}
    assert "ScenarioError" in rows["broken"]["error"] and "torus" in rows["broken"]["error"]
    assert rows[good.stem]["error"] == "" and rows[good.stem]["completed"] == "True"


def test_a_run_that_raises_gives_an_error_row(tmp_path):
    # a box over the base puts link 1 in collision at q(0): simulate raises (StartError)
    from multipreview.suite.sweep import run_one

    shipped = Path(__file__).resolve().parents[1] / "suites/generated/planar4"
    (tmp_path / "scenes").mkdir()
    scene = (shipped / "scenes/planar4-s0-000.toml").read_text()
    blocker = '\n[[shapes]]\nname = "blocker"\ntype = "box"\nsize = [0.3, 0.3, 0.2]\n'
    (tmp_path / "scenes/planar4-s0-000.toml").write_text(scene + blocker)
    scen = tmp_path / "planar4-s0-000.toml"
    scen.write_text((shipped / "planar4-s0-000.toml").read_text())
    row = run_one(str(scen), "NoPreview", 0, 0.5)
    assert row["robot"] == "planar4" and "collision" in row["error"], row["error"]
    assert "completed" not in row and row["wall_s"] > 0


def test_labels_select_the_scenes_to_sweep(scenes):
    from multipreview.suite import SuiteError
    from multipreview.suite.cli import _with_labels

    assert _with_labels(scenes, None) == scenes
    assert _with_labels(scenes, ["feasible"]) == [scenes[0]]
    assert _with_labels(scenes, ["none"]) == scenes[1:]
    with pytest.raises(SuiteError, match=r"unknown label.*labels are: feasible, infeasible"):
        _with_labels(scenes, ["feasable"])
    with pytest.raises(SuiteError, match="none of 3 scenarios"):
        _with_labels(scenes, ["infeasible"])


def test_a_sweep_takes_controller_variants(scenes, tmp_path):
    from multipreview.suite import SuiteError
    from multipreview.suite.sweep import make_jobs

    name = "NoPreview@no_preview.gain=0.5"
    res = run_sweep(scenes[:1], [name], tmp_path, [0], 1, None, 0.1)
    rows = read_results(res.results)
    assert [r["controller"] for r in rows] == [name] and not rows[0]["error"]
    with pytest.raises(SuiteError, match=r"unknown controller\(s\) \['Nope@x.y=1'\]"):
        make_jobs(scenes, ["Nope@x.y=1"], [0])
    # a misspelt setting is refused before any run, not one error row per job
    with pytest.raises(SuiteError, match=r"unknown key\(s\) 'blnd'"):
        make_jobs(scenes, ["MultiPreview@preview.blnd=mean"], [0])


def test_a_run_name_can_set_the_simulations_period(scenes):
    """``@simulation.period=`` runs the controller at that period; its rows keep the name."""
    from multipreview.scenario import ScenarioError, load_scenario, run_variant
    from multipreview.simulation import SimulationConfig, simulate
    from multipreview.suite import SuiteError
    from multipreview.suite.sweep import make_jobs, run_one

    name = "NoPreview@no_preview.gain=0.5@simulation.period=0.005"
    own, config = run_variant(name, SimulationConfig(duration=0.3))
    assert own == "NoPreview@no_preview.gain=0.5"
    assert config == SimulationConfig(period=0.005, duration=0.3)
    row = run_one(scenes[0], name, 0, 0.3)
    assert row["controller"] == name  # the row keeps the whole name
    scen = load_scenario(scenes[0])
    assert scen.simulation.period == 0.01
    run = simulate(scen, scen.controller(own), SimulationConfig(period=0.005, duration=0.3))
    assert not row["error"] and row["mean_S_full"] == run.summary()["mean_S_full"]
    at_10ms = run_one(scenes[0], own, 0, 0.3)
    assert at_10ms["mean_S_full"] != row["mean_S_full"]  # the period did change
    for bad, match in [("simulation.perod=1", r"unknown key\(s\) 'perod'.*period"),
                       ("simulation.period=0", r"period: must be in \(0, 1\]"),
                       ("simulation.duration=1", r"unknown key\(s\) 'duration'"),
                       ("simulation.period", r"not simulation.key=value; keys are .*period"),
                       ("simulation.period=0.1@simulation.period=0.2", "given twice")]:  # fmt: skip
        with pytest.raises(ScenarioError, match=match):
            run_variant(f"NoPreview@{bad}", SimulationConfig())
        with pytest.raises(SuiteError, match=match):  # before any run
            make_jobs(scenes, [f"NoPreview@{bad}"], [0])


def test_sweep_json_records_a_file_once_however_it_is_spelt(tmp_path, monkeypatch):
    from multipreview.suite.sweep import _record_inputs, sweep_inputs

    root = Path(__file__).resolve().parents[1]
    monkeypatch.chdir(root)
    spellings = ["scenarios/planar4.toml", "suites/../scenarios/planar4.toml",
                 str(root / "scenarios" / "planar4.toml")]  # fmt: skip
    _record_inputs(tmp_path, spellings[:2], ["NoPreview"], [0], None)
    _record_inputs(tmp_path, spellings[2:] + ["pa10-paper"], ["NoPreview"], [0], None)
    assert sweep_inputs(tmp_path)["scenarios"] == ["pa10-paper", "scenarios/planar4.toml"]
