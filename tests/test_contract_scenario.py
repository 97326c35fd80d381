"""Contract of the scenario layer (issue 13): any file ends in a valid run or a MultipreviewError.

Hypothesis mutates the shipped ``scenarios/planar4.toml`` (with its optional
``[controller]``, ``[controller.no_preview]``, ``[ga]`` and ``[simulation]``
tables filled in): keys removed, added or retyped (strings, booleans, NaN, inf,
huge numbers, lists, tables), and raw texts (empty, truncated, random bytes,
non-UTF-8). ``load_scenario``, then building a NoPreview controller and a 0.05 s
simulation, must give a run whose arrays have the shapes of a run, or raise a
:class:`~multipreview.errors.MultipreviewError`; any other exception fails.
"""

from __future__ import annotations

import copy
import math
import tomllib
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from multipreview import MultipreviewError
from multipreview.scenario import builtin_scenarios, load_scenario
from multipreview.simulation import Run, SimulationConfig, simulate

BASE = tomllib.loads(builtin_scenarios()["planar4"].read_text())
BASE["controller"] = {"K_p": 20.0, "K_v": 2.0, "no_preview": {"gain": 0.5, "h": 1e-3}}
BASE["ga"] = {"population": 64, "seed": 0}
BASE["simulation"] = {"period": 0.01, "tracking_tolerance": 1e-3}
KEYS = ["name", "description", "robot", "task", "path", "scene", "controller", "ga",
        "simulation", "model", "args", "hand", "trusted", "axes", "redundant",
        "initial_guess_deg", "start", "velocity", "duration", "rpy", "file", "K_p", "K_v",
        "no_preview", "gain", "h", "population", "seed", "period", "tracking_tolerance",
        "l1", "extra"]  # fmt: skip

scalars = st.one_of(
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 0.0, -0.0, 1e-300, 1e308, 0.1, 1.0, 16.0]),
    st.booleans(),
    st.text(max_size=12),
    st.sampled_from(["planar4", "pa10", "pa10-paper", "x y", "x y z", "J1", "J2", "tip", "."]),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5), st.dictionaries(st.sampled_from(KEYS), inner, max_size=3)
    ),
    max_leaves=8,
)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return '"' + "".join(c if c.isprintable() and c not in '"\\' else f"\\u{ord(c):04x}"
                             for c in v) + '"'  # fmt: skip
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def _dump(data: dict[str, Any]) -> str:
    """TOML text: top-level values first, then one ``[table]`` per table (sub-tables inline)."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for key, table in data.items():
        if isinstance(table, dict):
            lines.append(f"[{key}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


numbers = st.one_of(
    st.floats(min_value=-1e6, max_value=1e6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, 1e-9, 1e-3, 0.5, 2.0, 1e3, 1e308]),
)


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _numeric_leaves(table: dict[str, Any]) -> list[tuple[dict[str, Any], str]]:
    """(table, key) of every number or list of numbers, at any depth."""
    found = []
    for key, v in table.items():
        if isinstance(v, dict):
            found += _numeric_leaves(v)
        elif _is_number(v) or (isinstance(v, list) and v and all(map(_is_number, v))):
            found.append((table, key))
    return found


@st.composite
def tweaked_tables(draw: st.DrawFn) -> dict[str, Any]:
    """Values of the right type and shape but odd sizes: most of these files parse."""
    data = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 2))):
        table, key = draw(st.sampled_from(_numeric_leaves(data)))
        old = table[key]
        if isinstance(old, list):
            table[key] = [draw(numbers) for _ in old]
        else:
            table[key] = draw(numbers) if isinstance(old, float) else draw(st.integers(-5, 10**4))
    return data


@st.composite
def mutated_tables(draw: st.DrawFn) -> dict[str, Any]:
    data = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 3))):
        tables = [v for v in data.values() if isinstance(v, dict)]
        nested = [v for t in tables for v in t.values() if isinstance(v, dict)]
        target = draw(st.sampled_from([data, *tables, *nested]))
        action = draw(st.sampled_from(["delete", "set", "set", "add"]))
        if action == "delete" and target:
            del target[draw(st.sampled_from(sorted(target)))]
        elif action == "set" and target:
            target[draw(st.sampled_from(sorted(target)))] = draw(values)
        else:
            target[draw(st.sampled_from(KEYS))] = draw(values)
    return data


raw_texts = st.one_of(
    st.just(b""),
    st.binary(max_size=64),
    st.builds(lambda n: _dump(BASE).encode()[:n], st.integers(0, 900)),
    st.builds(
        lambda b: _dump(BASE).encode() + b, st.sampled_from([b"\xff", b"\xe9t\xe9", b"\x00"])
    ),
    st.text(max_size=40).map(str.encode),
)


def _check_run(run: Run) -> None:
    T, nq = run.q.shape
    assert T >= 1 and run.t.shape == run.S.shape == run.hand_error.shape == (T,)
    assert run.q_ref.shape == (T, nq) and run.distances.shape[0] == T
    assert np.isfinite(run.q).all() and np.isfinite(run.t).all()
    assert all(isinstance(e, dict) and "kind" in e for e in run.events)


def _check(folder: Path, content: bytes) -> None:
    path = folder / "scenario.toml"
    path.write_bytes(content)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a target at 1e308 m overflows
            scen = load_scenario(path)
            ctrl = scen.controller("NoPreview")
            run = simulate(scen, ctrl, SimulationConfig(duration=0.05, tracking_tolerance=1e-3))
    except MultipreviewError as exc:
        event(type(exc).__name__)
        return
    event("ran")
    _check_run(run)


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("contract_scenario")


def test_the_base_runs(folder):
    """The unmutated text is a valid scenario: the contract starts from a working file."""
    path = folder / "base.toml"
    path.write_text(_dump(BASE))
    scen = load_scenario(path)
    run = simulate(scen, scen.controller("NoPreview"), SimulationConfig(duration=0.05))
    _check_run(run)
    assert run.completed()


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=mutated_tables())
def test_mutated_scenario_runs_or_raises_a_multipreview_error(folder, data):
    _check(folder, _dump(data).encode("utf-8"))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=tweaked_tables())
def test_tweaked_scenario_runs_or_raises_a_multipreview_error(folder, data):
    _check(folder, _dump(data).encode("utf-8"))


@settings(max_examples=80, deadline=None)
@given(content=raw_texts)
def test_raw_scenario_bytes_run_or_raise_a_multipreview_error(folder, content):
    _check(folder, content)
