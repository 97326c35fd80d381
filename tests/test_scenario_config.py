"""Scenario tables mean what they say: unknown keys and bad values are errors; --seed works."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from multipreview.cli import main
from multipreview.preview import MultiPreview, NoPreview
from multipreview.scenario import ScenarioError, load_scenario
from multipreview.simulation import SimulationConfig, simulate

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
BASE = (SCENARIOS / "planar4.toml").read_text()


def _load(tmp_path: Path, extra: str = "", edit=lambda s: s):
    path = tmp_path / "s.toml"
    path.write_text(edit(BASE) + "\n" + extra)
    return load_scenario(path), path


def sub(old: str, new: str):
    return lambda s: s.replace(old, new)


KEEP = sub("", "")
M, AX, RED = 'model = "planar4"', 'axes = "x y"', 'redundant = ["J1", "J2"]'
DUR, SCN = "duration = 16.0", 'file = "planar4"'
CASES = [
    ("", sub(M, M + "\nmodle = 1"), r"\[robot\]: unknown key\(s\) 'modle'"),
    ("", sub(M, M + '\nargs = "l1=0.4"'), r"\[robot\]\.args: expected a table"),
    ("", sub(M, M + '\nmeshes = "bvh"'), r"\[robot\]\.meshes: expected one of 'hulls', 'meshes'"),
    ("", sub(AX, AX + '\naxis = "x"'), r"\[task\]: unknown key\(s\) 'axis'"),
    ("", sub(RED, 'redundant = "J1"'), r"\[task\]\.redundant: expected a list of joint names"),
    ("", sub(DUR, DUR + "\nspeed = 2"), r"\[path\]: unknown key\(s\) 'speed'"),
    ("", sub(DUR, 'duration = "long"'), r"\[path\]\.duration: expected a finite number"),
    ("", sub(DUR, "duration = inf"), r"\[path\]\.duration: expected a finite number"),
    ("", sub(SCN, SCN + "\nfiles = 2"), r"\[scene\]: unknown key\(s\) 'files'"),
    ("[controller]\nK_v = -1.0\n", KEEP, r"\[controller\]: Gains\.K_v: must be >= 0"),
    ("[controller]\nKv = 2.0\n", KEEP, r"\[controller\]: unknown key\(s\) 'Kv'.*'K_v'"),
    ("[controller.preview]\nprevews = 2\n", KEEP, r"\[controller\.preview\]: unknown key"),
    ("[controller.preview]\nprevious = 2\n", KEEP, r"valid keys are: .*'previews'"),
    ("[controller.preview]\npreviews = 2.5\n", KEEP, r"PreviewConfig\.previews: expected an int"),
    ("[controller.no_preview]\ngain = nan\n", KEEP, r"NoPreviewConfig\.gain: expected a finite"),
    ("[controller.global]\nstep_deg = 0.0\n", KEEP, r"GlobalConfig\.step_deg: must be in"),
    ("[ga]\npopulation = -3\n", KEEP, r"\[ga\]: .*population"),
    ("[ga]\npopulaton = 64\n", KEEP, r"\[ga\]: unknown key\(s\) 'populaton'"),
    ("[simulation]\nperiod = 100.0\n", KEEP, r"\[simulation\]: SimulationConfig\.period: must be"),
    ("[simulation]\nperiods = 0.01\n", KEEP, r"\[simulation\]: unknown key\(s\) 'periods'"),
]


@pytest.mark.parametrize(("extra", "edit", "match"), CASES)
def test_unknown_keys_and_bad_values_name_file_and_key(tmp_path, extra, edit, match):
    with pytest.raises(ScenarioError, match=match) as info:
        _load(tmp_path, extra, edit)
    assert str(tmp_path / "s.toml") in str(info.value)


def test_tables_flow_into_the_controllers(tmp_path):
    extra = (
        "[controller]\nK_v = 5.0\n[controller.preview]\ncandidates = 3\ninterval = 2.0\n"
        "[controller.no_preview]\ngain = 0.25\n[ga]\npopulation = 32\nseed = 9\n"
        "[simulation]\nperiod = 0.02\n"
    )
    scen, _ = _load(tmp_path, extra)
    multi = scen.controller("MultiPreview")
    assert isinstance(multi, MultiPreview)
    assert multi.gains.K_v == 5.0 and multi.config.candidates == 3 and multi.interval == 2.0
    assert [ga.config.seed for ga in multi.gas] == [9, 10, 11]
    assert all(ga.config.population == 32 for ga in multi.gas)
    no = scen.controller("NoPreview")
    assert isinstance(no, NoPreview) and no.config.gain == 0.25
    assert scen.simulation.period == 0.02
    assert [ga.config.seed for ga in scen.controller("MultiPreview", seed=4).gas] == [4, 5, 6]


def test_parsing_does_no_inverse_kinematics(tmp_path):
    scen, _ = _load(tmp_path)
    assert "initial_configuration" not in scen.__dict__  # a cached_property not yet computed
    scen.controller("NoPreview")
    assert "initial_configuration" in scen.__dict__


def test_seed_changes_the_ga_and_repeats_a_run_bit_for_bit(tmp_path):
    def run(seed: int, out: str):
        argv = ["compare", "planar4", "--out", str(tmp_path / out), "--duration", "0.5",
                "--controllers", "SinglePreview", "--no-maps", "--quiet"]  # fmt: skip
        argv += ["--seed", str(seed)]
        assert main(argv) == 0
        doc = json.loads((tmp_path / out / "summary.json").read_text())
        assert doc["seed"] == seed
        return np.load(tmp_path / out / "runs" / "SinglePreview.npz")

    a, b = run(1, "a"), run(1, "b")
    for key in ("q", "q_ref", "S", "imaginary", "sequence"):
        assert np.array_equal(a[key], b[key], equal_nan=True), key
    # the seed reaches the living populations the run is built with
    scen = load_scenario("planar4")
    pops = []
    for seed in (1, 1, 2):
        ctrl = scen.controller("SinglePreview", seed=seed)
        assert isinstance(ctrl, MultiPreview)
        ctrl.reset(scen.initial_configuration, 0.0)
        pops.append(ctrl.gas[0].population.Z)
    assert np.array_equal(pops[0], pops[1]) and not np.array_equal(pops[0], pops[2])


def test_controllers_run_on_the_reference_backend_too():
    scen = load_scenario("planar4")
    fast = simulate(scen, scen.controller("NoPreview"), SimulationConfig(duration=0.05))
    ref = simulate(
        scen, scen.controller("NoPreview", backend="reference"), SimulationConfig(duration=0.05)
    )
    assert scen.field("reference").evaluator.name == "reference"
    assert np.allclose(fast.q, ref.q, atol=1e-9)


def test_controller_variants_override_one_setting_each():
    scen = load_scenario("planar4")
    plain = scen.controller("MultiPreview")
    ctrl = scen.controller("MultiPreview@preview.blend=mean@ga.population=32@controller.K_s=2")
    assert isinstance(ctrl, MultiPreview)
    assert (plain.config.blend, ctrl.config.blend) == ("first", "mean")
    assert ctrl.gas[0].config.population == 32 and ctrl.gains.K_s == 2.0
    # the rest is the scenario's
    assert ctrl.config.previews == plain.config.previews
    assert ctrl.gas[0].config.seed == plain.gas[0].config.seed
    bad = {
        "MultiPreview@preview.blend=avg": r"\[preview\]: PreviewConfig.blend: must be one of",
        "MultiPreview@preview.blnd=mean": r"unknown key\(s\) 'blnd'; valid keys are: 'previews'",
        "MultiPreview@blend=mean": r"not TABLE.key=value with TABLE one of 'controller', 'ga'",
        "Multi@preview.blend=mean": r"unknown controller 'Multi'; controllers are:",
    }
    bad["MultiPreview@preview.weights=abc"] = r"\[preview\]: a value of the wrong kind"
    for name, match in bad.items():
        with pytest.raises(ScenarioError, match=match):
            scen.controller(name)
    # a list value keeps its commas on the command line
    from multipreview.preview.registry import split_names

    names = split_names("NoPreview,MultiPreview@preview.weights=[0.2, 0.3,0.5]")
    assert names == ["NoPreview", "MultiPreview@preview.weights=[0.2, 0.3,0.5]"]
    assert scen.controller(names[1]).config.weights == (0.2, 0.3, 0.5)
