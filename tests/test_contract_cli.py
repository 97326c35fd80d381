"""Contract of the command line (issue 13): any argument list ends in exit 0 or 2, no traceback.

Hypothesis mutates short, working argument lists of ``info``, ``evaluate``, ``map``
and ``compare``: tokens replaced (bad numbers, NaN, inf, empty, commas, files that
are text, folders, missing paths, other robots and scenarios), removed, or flags
inserted with such values. ``main(argv)`` must return 0 or 2 (argparse's usage
errors exit 2 by ``SystemExit``); any exception fails. Each command keeps a fixed
tail after the mutated part (argparse takes the last value of an option), so that
a run stays short: ``compare ... --duration 0.05 --no-maps --controllers NoPreview``.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from multipreview.cli import main

FILE, FOLDER, MISSING, OUT = "<file>", "<folder>", "<missing>", "<out>"
VALUES = ["0", "-1", "nan", "inf", "-inf", "1e308", "1e-300", "0.05", "15", "100", ",", "",
          "abc", "x y z", "x y", "J1", "planar4", "pa10", "pa10-paper", "--json", "a=b",
          "l1=0.5", "l1=abc", "tool_length=-1", "0,1,2", "0.1,0.2,0.3,0.4", FILE, FOLDER,
          MISSING, OUT]  # fmt: skip
#: Each command's options, and whether they take a value.
FLAGS = {
    "info": {"--arg": 1, "--hand": 1, "--json": 0, "--trusted": 0, "--meshes": 1},
    "evaluate": {
        "--arg": 1,
        "--hand": 1,
        "--scene": 1,
        "--task": 1,
        "--q": 1,
        "--q-file": 1,
        "--degrees": 0,
        "--backend": 1,
        "--json": 0,
        "--trusted": 0,
        "--meshes": 1,
    },
    "map": {"--t": 1, "--out": 1, "--step": 1, "--no-ga": 0, "--seed": 1},
    "compare": {
        "--out": 1,
        "--controllers": 1,
        "--duration": 1,
        "--period": 1,
        "--seed": 1,
        "--map-step": 1,
        "--map-every": 1,
        "--no-maps": 0,
    },
}
BASE = {
    "info": (["info", "planar4", "--json"], []),
    "evaluate": (
        ["evaluate", "planar4", "--scene", "planar4", "--task", "x y", "--q", "0.3,0.6,-1,-1"],
        [],
    ),
    "map": (["map", "planar4", "--t", "0", "--out", OUT, "--step", "15"], ["--no-ga"]),
    "compare": (
        ["compare", "planar4", "--out", OUT],
        ["--duration", "0.05", "--no-maps", "--controllers", "NoPreview", "--quiet"],
    ),
}


@st.composite
def argument_lists(draw: st.DrawFn, command: str) -> list[str]:
    """The command's base list with 1-3 mutations, then its fixed tail."""
    head, tail = BASE[command]
    argv = list(head)
    flags = FLAGS[command]
    for _ in range(draw(st.integers(1, 3))):
        action = draw(st.sampled_from(["replace", "replace", "delete", "insert", "insert"]))
        values = [k for k in range(1, len(argv)) if not argv[k].startswith("--")]
        if action == "replace" and values:
            argv[draw(st.sampled_from(values))] = draw(st.sampled_from(VALUES))
        elif action == "delete" and len(argv) > 1:
            k = draw(st.integers(1, len(argv) - 1))
            width = 2 if flags.get(argv[k]) == 1 and k + 1 < len(argv) else 1
            del argv[k : k + width]
        else:
            flag = draw(st.sampled_from(sorted(flags)))
            pair = [flag, draw(st.sampled_from(VALUES))] if flags[flag] else [flag]
            k = draw(st.integers(2, len(argv))) if len(argv) >= 2 else len(argv)
            while k < len(argv) and flags.get(argv[k - 1]) == 1:  # not between flag and value
                k += 1
            argv[k:k] = pair
    return argv + tail


@pytest.fixture(scope="module")
def paths(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, str]]:
    """The placeholders' paths; the tests run in a scratch folder (a value may be an --out)."""
    root = tmp_path_factory.mktemp("contract_cli")
    (root / "text.npy").write_text("not an array\n")
    (root / "folder").mkdir()
    (root / "cwd").mkdir()
    cwd = Path.cwd()
    os.chdir(root / "cwd")
    try:
        yield {
            FILE: str(root / "text.npy"),
            FOLDER: str(root / "folder"),
            MISSING: str(root / "missing" / "x.toml"),
            OUT: str(root / "out"),
        }
    finally:
        os.chdir(cwd)


def _check(argv: list[str], paths: dict[str, str], capsys: pytest.CaptureFixture[str]) -> None:
    argv = [paths.get(a, a) for a in argv]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            status = main(argv)
    except SystemExit as exc:  # argparse: usage error (2) or --help (0)
        status = exc.code if isinstance(exc.code, int) else 2
        event(f"argparse exit {status}")
    else:
        event(f"exit {status}")
    capsys.readouterr()
    assert status in (0, 2), argv


@pytest.mark.parametrize("command", list(BASE))
def test_the_base_lists_work(command, paths, capsys):
    head, tail = BASE[command]
    assert main([paths.get(a, a) for a in head + tail]) == 0
    capsys.readouterr()


_FAST = settings(
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


@settings(_FAST, max_examples=150)
@given(data=st.data())
def test_info_and_evaluate_exit_0_or_2(data, paths, capsys):
    command = data.draw(st.sampled_from(["info", "evaluate"]))
    _check(data.draw(argument_lists(command)), paths, capsys)


@settings(_FAST, max_examples=50)
@given(argv=argument_lists("map"))
def test_map_exits_0_or_2(argv, paths, capsys):
    _check(argv, paths, capsys)


@settings(_FAST, max_examples=35)
@given(argv=argument_lists("compare"))
def test_compare_exits_0_or_2(argv, paths, capsys):
    _check(argv, paths, capsys)


def test_paths_are_substituted(paths):
    assert Path(paths[FILE]).is_file() and Path(paths[FOLDER]).is_dir()
    assert Path.cwd().name == "cwd"  # relative --out values land in the scratch folder
