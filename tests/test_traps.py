"""The Fig. 3 trap scenarios: basin A best early, closed later; basin B open to the end.

Measured on coarse maps (3-degree grid) of the arm's own inverse-kinematics branch,
the branch the redundancy chart and every controller stay on, by
``benchmarks/trap_check.py`` (which also prints the all-branch maps and the global
reference's plan).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from multipreview.scenario import builtin_scenarios, load_scenario

ROOT = Path(__file__).resolve().parents[1]


def _trap_check() -> ModuleType:
    path = ROOT / "benchmarks" / "trap_check.py"
    spec = importlib.util.spec_from_file_location("trap_check", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["trap_check"] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


TC = _trap_check()


@pytest.fixture(scope="module", params=["planar4-trap", "pa10-trap"])
def report(request: pytest.FixtureRequest):
    trap = TC.TRAPS[request.param]
    scen = load_scenario(ROOT / "scenarios" / f"{request.param}.toml")
    return trap, scen, TC.check(trap, step_deg=3.0, plan=True, scenario=scen, seeds=8)


def test_trap_scenarios_ship_beside_the_originals():
    names = builtin_scenarios()
    for name, base in (("pa10-trap", "pa10-paper"), ("planar4-trap", "planar4")):
        assert base in names and name in names
        trap, orig = load_scenario(name), load_scenario(base)
        assert trap.robot_spec == orig.robot_spec and trap.robot_args == orig.robot_args
        assert trap.task.rows.tolist() == orig.task.rows.tolist()
        assert trap.redundant == orig.redundant
        assert trap.duration <= 18.0


def test_start_is_safe_and_in_basin_A(report):
    trap, _, rep = report
    assert rep.start_S > 0.0, f"{trap.name}: q(0) collides or touches (S = {rep.start_S})"
    assert rep.start_in_A, f"{trap.name}: q(0) should start in basin A, where the myopic pull is"


def test_basin_A_is_best_early(report):
    trap, _, rep = report
    for row in rep.own_rows:
        if row.t in trap.early:
            assert row.best_A > row.best_B > 0.0, f"{trap.name} t = {row.t}: {row}"


def test_basin_A_closes_and_B_stays_open(report):
    trap, _, rep = report
    for row in rep.own_rows:
        assert row.safe_B > 0, f"{trap.name} t = {row.t}: basin B has no safe cell: {row}"
        if row.t >= trap.closed:
            assert row.safe_A == 0, f"{trap.name} t = {row.t}: basin A still open: {row}"
        else:
            assert row.safe_A > 0, f"{trap.name} t = {row.t}: basin A closed early: {row}"


def test_global_reference_completes_through_B(report):
    trap, scen, rep = report
    plan = rep.plan
    assert plan is not None
    assert plan.times[-1] == pytest.approx(scen.duration), "the plan stops before the end"
    assert np.all(plan.S > 0.0), f"{trap.name}: an unsafe stage, min S {plan.S.min()}"
    assert rep.plan_in_A[0] and not rep.plan_in_A[-1], "the plan should leave A for B"
    switch = int(np.argmin(rep.plan_in_A))  # first stage in B
    assert not np.any(rep.plan_in_A[switch:]), "the plan returns to A"
    assert plan.times[switch] <= trap.closed


def test_planar_trap_closes_on_every_branch(report):
    """The planar arm's A is closed on every branch the all-branch map finds too."""
    trap, _, rep = report
    if trap.name != "planar4-trap":
        pytest.skip("the PA10's flipped-wrist branch keeps left-elbow cells (see its scene file)")
    for row in rep.all_rows:
        assert row.safe_B > 0
        if row.t >= trap.closed:
            assert row.safe_A == 0, row
