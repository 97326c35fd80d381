"""Command-line mistakes: each ends in exit status 2 and a message naming the flag or file.

Every argument is checked before any work: a bad flag writes no output folder and
runs no simulation.
"""

from __future__ import annotations

import json
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from multipreview.chart import RedundancyChart
from multipreview.cli import main
from multipreview.errors import ChartError, MultipreviewError
from multipreview.evaluator import make_evaluator
from multipreview.robot import data_dir
from multipreview.scenario import ScenarioError, load_scenario
from multipreview.scene import load_scene
from multipreview.simulation import SimulationConfig, simulate

QUICK = ["--controllers", "NoPreview", "--duration", "0.05", "--quiet"]


def _exit(argv: list[str]) -> int:
    """main's status; argparse's usage errors (SystemExit) count as their exit code."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


@pytest.fixture(scope="module")
def run_file(tmp_path_factory) -> Path:
    scen = load_scenario("planar4")
    run = simulate(scen, scen.controller("NoPreview"), SimulationConfig(duration=0.05))
    return run.save(tmp_path_factory.mktemp("run") / "NoPreview.npz")


# --- output paths --------------------------------------------------------------------


@pytest.mark.parametrize("command", ["map", "compare"])
@pytest.mark.parametrize("under", [False, True])
def test_out_that_is_a_file(tmp_path, capsys, command, under):
    afile = tmp_path / "afile"
    afile.write_text("x")
    out = afile / "sub" if under else afile
    extra = ["--t", "0", "--no-ga"] if command == "map" else [*QUICK, "--no-maps"]
    assert main([command, "planar4", "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err
    what = f"lies under the file {afile}" if under else "is a file"
    assert f"--out {out}: {what}; give a folder" in err
    assert afile.read_text() == "x"


def test_compare_runs_folder_that_is_a_file(tmp_path, capsys):
    (tmp_path / "runs").write_text("x")
    assert main(["compare", "planar4", "--out", str(tmp_path), *QUICK, "--no-maps"]) == 2
    assert f"--out {tmp_path / 'runs'}: is a file" in capsys.readouterr().err
    assert not (tmp_path / "summary.json").exists()


def test_html_under_a_file_or_a_folder(tmp_path, capsys, run_file):
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert main(["view", str(run_file), "--html", str(afile / "x.html")]) == 2
    assert f"--html {afile / 'x.html'}: lies under the file {afile}" in capsys.readouterr().err
    assert main(["view", str(run_file), "--html", str(tmp_path)]) == 2
    assert f"--html {tmp_path}: is a folder; give a file name" in capsys.readouterr().err
    shot = ["--html", str(tmp_path / "x.html"), "--screenshot", str(afile / "x.png")]
    assert main(["view", str(run_file), *shot]) == 2
    assert "--screenshot" in capsys.readouterr().err
    assert main(["view", str(run_file), "--screenshot", str(tmp_path / "x.png")]) == 2
    assert "--screenshot needs --html" in capsys.readouterr().err


# --- run files that are not run files -------------------------------------------------


def test_truncated_run_file(tmp_path, capsys, run_file):
    cut = tmp_path / "cut.npz"
    data = run_file.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    assert main(["view", str(cut), "--html", str(tmp_path / "x.html")]) == 2
    err = capsys.readouterr().err
    assert f"{cut}: not a readable run file (truncated or damaged?)" in err
    assert not (tmp_path / "x.html").exists()


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (None, "it is a single .npy array"),
        (b"t,q\n0,1\n", "it starts b't,q\\n0,1\\n'"),
        (b"", "it is empty"),
    ],
)
def test_npy_text_or_empty_file_to_view(tmp_path, capsys, content, message):
    path = tmp_path / "run.npz"
    if content is None:
        with path.open("wb") as fh:
            np.save(fh, np.zeros((3, 4)))
    else:
        path.write_bytes(content)
    assert main(["view", str(path), "--html", str(tmp_path / "x.html")]) == 2
    err = capsys.readouterr().err
    assert f"{path}: not a multipreview run file (a .npz written by compare): {message}" in err


def test_foreign_zip_and_pickles_are_refused(tmp_path, capsys, run_file):
    foreign = tmp_path / "foreign.npz"
    with zipfile.ZipFile(foreign, "w") as z:
        z.writestr("readme.txt", "hello")
    assert main(["view", str(foreign), "--html", str(tmp_path / "x.html")]) == 2
    assert f"{foreign}: not a multipreview run: missing" in capsys.readouterr().err
    pickled = tmp_path / "pickled.npz"
    arrays = dict(np.load(run_file))
    arrays["q"] = np.array([object()], dtype=object)
    np.savez(pickled, **arrays)
    assert main(["view", str(pickled), "--html", str(tmp_path / "x.html")]) == 2
    assert "Object arrays cannot be loaded when allow_pickle=False" in capsys.readouterr().err
    shape = tmp_path / "shape.npz"
    arrays = dict(np.load(run_file))
    arrays["S"] = arrays["S"][:-1]
    np.savez(shape, **arrays)
    assert main(["view", str(shape), "--html", str(tmp_path / "x.html")]) == 2
    assert f"{shape}: 'S' has shape" in capsys.readouterr().err


# --- numbers -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--map-every", "0"], "argument --map-every: must be > 0, got '0'"),
        (["--map-every", "-1"], "argument --map-every: must be > 0, got '-1'"),
        (["--map-every", "inf"], "argument --map-every: expected a finite number, got 'inf'"),
        (["--period", "100"], "argument --period: must be in (0, 1] s, got '100'"),
        (["--period", "nan"], "argument --period: expected a finite number, got 'nan'"),
        (["--duration", "-1"], "argument --duration: must be > 0, got '-1'"),
        (["--map-step", "0"], "argument --map-step: must be > 0, got '0'"),
        (["--seed", "-3"], "argument --seed: must be >= 0, got '-3'"),
        (["--seed", "1.5"], "argument --seed: expected an integer >= 0, got '1.5'"),
        (["--controllers", ","], "argument --controllers: expected comma-separated names"),
    ],
)
def test_compare_usage_errors(tmp_path, capsys, argv, message):
    out = tmp_path / "out"
    assert _exit(["compare", "planar4", "--out", str(out), *argv]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_duration_shorter_than_the_period(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["compare", "planar4", "--out", str(out), "--duration", "0.001", "--no-maps"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert (
        "--duration 0.001 s: shorter than the control period 0.01 s "
        "(the scenario's [simulation].period); give --duration >= 0.01"
    ) in err
    assert main([*argv, "--period", "0.1", "--duration", "0.05"]) == 2
    assert "shorter than the control period 0.1 s (--period)" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    ("t", "message"),
    [
        (",", "argument --t: expected at least one time [s], got ','"),
        ("0,nan", "argument --t: times must be finite and >= 0 [s], got [nan]"),
        ("-1", "argument --t: times must be finite and >= 0 [s], got [-1.0]"),
        ("0,x", "argument --t: expected comma-separated times [s], got '0,x'"),
    ],
)
def test_map_times_rejected(tmp_path, capsys, t, message):
    out = tmp_path / "out"
    assert _exit(["map", "planar4", "--t", t, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_map_time_outside_the_path_and_too_fine_a_step(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["map", "planar4", "--t", "0,99", "--out", str(out), "--no-ga"]) == 2
    assert "--t [99.0]: outside the path's [0, 16.0] s" in capsys.readouterr().err
    assert main(["map", "planar4", "--t", "0", "--out", str(out), "--step", "0.0001"]) == 2
    assert "--step 0.0001: grid step" in capsys.readouterr().err
    assert not out.exists()


def test_map_step_rejected_before_any_run(tmp_path, capsys):
    out = tmp_path / "out"
    start = time.perf_counter()
    assert _exit(["compare", "planar4", "--out", str(out), "--map-step", "0"]) == 2
    assert main(["compare", "planar4", "--out", str(out), "--map-step", "0.001"]) == 2
    assert time.perf_counter() - start < 5.0
    err = capsys.readouterr().err
    assert "argument --map-step: must be > 0, got '0'" in err
    assert "--map-step 0.001: grid step 1.75e-05 rad (0.001 deg) gives" in err
    assert main(["compare", "planar4", "--out", str(out), "--map-step", "45"]) == 2
    assert "--map-step 45: must be in (0, 30] deg" in capsys.readouterr().err
    assert not out.exists()


def test_map_prints_the_optimum(tmp_path, capsys):
    argv = ["map", "planar4", "--t", "0", "--out", str(tmp_path), "--no-ga", "--step", "10"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "t =  0.00 s: best S " in out and " at J1 = " in out and ", J2 = " in out
    assert "cells: feasible " in out and (tmp_path / "map_t0.png").is_file()


# --- a short comparison ----------------------------------------------------------------


def test_compare_one_controller_writes_summary_and_figures(tmp_path, capsys):
    argv = ["compare", "planar4", "--out", str(tmp_path), *QUICK, "--map-step", "15"]
    assert main(argv) == 0
    doc = json.loads((tmp_path / "summary.json").read_text())
    assert list(doc["controllers"]) == ["NoPreview"] and doc["duration_s"] == 0.05
    for name in ("summary.md", "potential.png", "amsip.png", "snapshots_NoPreview.png"):
        assert (tmp_path / name).is_file(), name
    assert (tmp_path / "runs" / "NoPreview.npz").is_file()
    assert (tmp_path / "map_t0.png").is_file()
    assert "| NoPreview |" in capsys.readouterr().out


# --- robots, tasks, backends -----------------------------------------------------------


def test_too_many_task_rows(planar4):
    with pytest.raises(ChartError) as info:
        RedundancyChart(planar4, "x y z wx wy", [])
    assert str(info.value) == (
        "task 'x y z wx wy' has m = 5 rows but robot 'planar4' has only n = 4 joints: "
        "no self-motion is left (a chart needs m < n); use at most 3 task rows, e.g. 'x y z'"
    )


def test_too_many_task_rows_in_a_scenario(tmp_path, capsys):
    text = (data_dir("scenarios") / "planar4.toml").read_text()
    text = text.replace('axes = "x y"', 'axes = "x y z wx wy wz"').replace('["J1", "J2"]', "[]")
    path = tmp_path / "six.toml"
    path.write_text(text)
    assert main(["map", str(path), "--t", "0", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"{path}: task 'x y z wx wy wz' has m = 6 rows but robot 'planar4'" in err


def test_backend_must_be_a_name(planar4):
    scene = load_scene("planar4")
    with pytest.raises(MultipreviewError, match=r"backend must be a name \(str\), got list"):
        make_evaluator(planar4, "x y", scene, ["fast"])  # type: ignore[arg-type]
    for threads in (0, 1.5, True, "2"):
        with pytest.raises(MultipreviewError, match=r"threads must be None .* or an integer"):
            make_evaluator(planar4, "x y", scene, "fast", threads=threads)


_PLANAR_EVAL = '<robot name="planar$(eval 2+2)"'


def test_trusted_flag(tmp_path, capsys):
    text = (data_dir("urdf") / "planar4.urdf").read_text()
    path = tmp_path / "p.urdf.xacro"
    path.write_text(text.replace('<robot name="planar4"', _PLANAR_EVAL))
    assert main(["info", str(path)]) == 2
    assert "untrusted xacro: '$(eval ...)' is refused" in capsys.readouterr().err
    for command in ("info", "urdf"):
        assert main([command, str(path), "--trusted"]) == 0
        assert "planar4" in capsys.readouterr().out
    argv = ["evaluate", str(path), "--trusted", "--scene", "planar4", "--task", "x y"]
    assert main([*argv, "--q", "0.3,0.6,-1,-1"]) == 0
    assert "planar4 task x y" in capsys.readouterr().out


def test_scenario_trusted_key(tmp_path):
    text = (data_dir("urdf") / "planar4.urdf").read_text()
    (tmp_path / "p.urdf.xacro").write_text(text.replace('<robot name="planar4"', _PLANAR_EVAL))
    base = (data_dir("scenarios") / "planar4.toml").read_text()
    path = tmp_path / "s.toml"
    path.write_text(base.replace('model = "planar4"', f'model = "{tmp_path}/p.urdf.xacro"'))
    with pytest.raises(ScenarioError, match=r"untrusted xacro"):
        load_scenario(path)
    path.write_text(path.read_text().replace("[robot]\n", "[robot]\ntrusted = true\n"))
    scen = load_scenario(path)
    assert scen.trusted and scen.robot.name == "planar4"
    path.write_text(path.read_text().replace("trusted = true", 'trusted = "yes"'))
    with pytest.raises(
        ScenarioError, match=r"\[robot\]\.trusted: expected true or false, got 'yes'"
    ):
        load_scenario(path)
