"""The shipped suite: labelled, at least 20 feasible scenes per robot, reproducible."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from multipreview.suite.cli import expand_scenarios
from multipreview.suite.feasibility import read_label
from multipreview.suite.generate import PROFILES, REJECTION_REASONS, generate_suite

SUITES = Path(__file__).resolve().parents[1] / "suites"


@pytest.mark.parametrize("robot", ["pa10", "planar4", "panda"])
def test_generated_suite_is_labelled_with_20_feasible(robot):
    folder = SUITES / "generated" / robot
    files = sorted(folder.glob("*.toml"))
    gen = json.loads((folder / "generation.json").read_text())
    assert [f.name for f in files] == gen["scenes"] and gen["seed"] == 0
    assert set(gen["rejected"]) == set(REJECTION_REASONS)
    labels = [read_label(f) for f in files]
    assert None not in labels
    assert labels.count("feasible") >= 20


def test_shipped_files_are_what_their_seed_gives(tmp_path):
    # If this fails after a change to the generator, the IK or the models, regenerate
    # suites/generated (and relabel): the shipped files no longer follow from their seed.
    rep = generate_suite(PROFILES["pa10"], 1, 0, tmp_path)
    shipped = SUITES / "generated" / "pa10"
    assert rep.files[0].read_bytes() == (shipped / rep.files[0].name).read_bytes()
    name = rep.files[0].name
    assert (tmp_path / "scenes" / name).read_bytes() == (shipped / "scenes" / name).read_bytes()


def test_designed_list_points_at_labelled_scenarios():
    files = expand_scenarios([str(SUITES / "designed" / "list.txt")])
    names = ["pa10-paper.toml", "planar4.toml", "pa10-trap.toml", "planar4-trap.toml"]
    assert [Path(f).name for f in files] == names
    assert all(Path(f).is_file() and read_label(f) is not None for f in files)


def test_the_dead_end_suite_is_every_passing_scene_labelled():
    """suites/deadend: the 11 scenes the limit search passed (README, "The Fig. 3 traps")."""
    from multipreview.scenario import load_scenario

    files = expand_scenarios([str(SUITES / "deadend" / "list.txt")])
    assert len(files) == 11
    for f in files:  # each loads, with the J3 limit that cuts the basin, and is labelled
        assert load_scenario(f).robot.upper[2] < 3.0
        assert read_label(f) in ("feasible", "infeasible")
