"""The Fig. 3 trap scenarios: basin A best early, closed later; basin B open to the end.

Measured on coarse maps (3-degree grid) by ``benchmarks/trap_check.py``: the maps of
the arm's own inverse-kinematics branch followed from q(0) (``branch_maps``, which the
global reference plans on) and the all-branch maps of ``amsip_map``. pa10-trap closes
its basin A on the first only (an expected failure below, explained in its file).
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
    return trap, scen, TC.check(trap, step_deg=3.0, plan=True, scenario=scen, seeds=24)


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


def test_basin_B_stays_open(report):
    trap, _, rep = report
    for row in rep.own_rows + rep.all_rows:
        assert row.safe_B > 0, f"{trap.name} t = {row.t}: basin B has no safe cell: {row}"


def test_basin_A_closes_on_the_own_branch_maps(report):
    trap, _, rep = report
    for row in rep.own_rows:
        if row.t >= trap.closed:
            assert row.safe_A == 0, f"{trap.name} t = {row.t}: basin A still open: {row}"
        else:
            assert row.safe_A > 0, f"{trap.name} t = {row.t}: basin A closed early: {row}"


def test_basin_A_closes_on_every_branch(report):
    """Closed means closed on the all-branch map too, not only on the flood from q(0)."""
    trap, _, rep = report
    still_open = [row for row in rep.all_rows if row.t >= trap.closed and row.safe_A > 0]
    if trap.name == "pa10-trap":  # a known gap, kept visible
        if still_open:
            pytest.xfail(
                "pa10-trap: the all-branch map (and a SinglePreview run) keep left-elbow "
                f"configurations safe to the end ({still_open[-1]}); see scenarios/pa10-trap.toml"
            )
        pytest.fail("pa10-trap now closes A on every branch: drop the xfail, update the file")
    assert not still_open, f"{trap.name}: basin A still open: {still_open}"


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
