from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from helpers import PA10_TABLE
from multipreview.cli import main


def test_info_json(capsys):
    assert main(["info", "pa10", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["name"] == "pa10" and info["nq"] == 7 and info["hand"] == "tool_tip"
    assert [j["name"] for j in info["joints"]] == list(PA10_TABLE)
    for j in info["joints"]:
        limit, speed = PA10_TABLE[j["name"]]
        assert j["upper"] == pytest.approx(np.radians(limit))
        assert j["lower"] == pytest.approx(-np.radians(limit))
        assert j["velocity"] == pytest.approx(speed)
    assert len(info["tips"]) == 7 and info["tips"][-1] == "tool_tip"


def test_info_text_with_xacro_args(capsys):
    assert main(["info", "planar4", "--arg", "l1=0.5"]) == 0
    out = capsys.readouterr().out
    assert "J1" in out and "tip" in out


def test_urdf_prints_expanded_xml(capsys):
    assert main(["urdf", "pa10", "--arg", "tool_length=0.35"]) == 0
    root = ET.fromstring(capsys.readouterr().out)
    joint = next(j for j in root.iter("joint") if j.get("name") == "tool_tip_joint")
    assert joint.find("origin").get("xyz") == "0 0 0.35"


def test_errors_exit_2_with_message(capsys):
    assert main(["info", "nosuch"]) == 2
    assert "unknown robot 'nosuch'" in capsys.readouterr().err
    assert main(["info", "pa10", "--arg", "bogus=1"]) == 2
    assert "'bogus'" in capsys.readouterr().err


def test_installed_console_script():
    exe = Path(sys.executable).parent / "multipreview"
    assert exe.is_file(), "the console script is installed with the package"
    out = subprocess.run(
        [exe, "info", "pa10", "--json"], capture_output=True, text=True, check=True
    )
    assert json.loads(out.stdout)["nq"] == 7


PA10_BASE = ["--arg", "base_xyz=-0.5 -0.05 0"]


def _home():
    from multipreview.paper import PA10_PAPER

    return PA10_PAPER.chart().home


def test_evaluate_json(capsys):
    q = ",".join(f"{v:.12f}" for v in _home())
    bad = "0,1.7,0,0,0,0,0"  # S2 = 1.7 rad > 91 deg
    argv = [
        "evaluate",
        "pa10",
        *PA10_BASE,
        "--scene",
        "pa10-paper",
        f"--q={q}",
        f"--q={bad}",
        "--json",
    ]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["robot"] == "pa10" and doc["task"] == ["x", "y", "z", "wy", "wz"]
    assert doc["tips"][-1] == "tool_tip" and len(doc["results"]) == 2
    ok, out = doc["results"]
    assert set(ok) >= {"q", "volumes", "ranks", "amsi", "distances", "potential", "S"}
    assert len(ok["volumes"]) == len(ok["ranks"]) == len(ok["distances"]) == 6
    assert ok["S"] == pytest.approx(ok["amsi"] * (1 + ok["potential"] / 1000))
    assert out["S"] is None and out["reason"] == "joint_limit"


def test_evaluate_from_files_and_text(tmp_path, capsys):
    Q = np.array([[0.3, 0.6, -1.0, -1.0], [0.1, 0.2, 0.3, 0.4]])
    np.save(tmp_path / "q.npy", Q)
    np.savetxt(tmp_path / "q.csv", Q, delimiter=",")
    common = ["evaluate", "planar4", "--scene", "planar4", "--task", "x y"]
    assert main([*common, "--q-file", str(tmp_path / "q.npy"), "--json"]) == 0
    a = json.loads(capsys.readouterr().out)["results"]
    assert (
        main([*common, "--q-file", str(tmp_path / "q.csv"), "--json", "--backend", "reference"])
        == 0
    )
    b = json.loads(capsys.readouterr().out)["results"]
    assert [r["S"] for r in a] == pytest.approx([r["S"] for r in b], abs=1e-9)
    assert main([*common, "--q", "20,40,-60,-60", "--degrees"]) == 0
    assert "link 3" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--q", "1,2"], "expected 4 values"),
        (["--q", "1,a,2,3"], "comma-separated numbers"),
        (["--q-file", "missing.npy"], "not found"),
        ([], "no configuration given"),
        (["--q", "0,0,0,nan"], "NaN"),
    ],
)
def test_evaluate_errors(capsys, extra, message):
    argv = ["evaluate", "planar4", "--scene", "planar4", "--task", "x y", *extra]
    assert main(argv) == 2
    assert message in capsys.readouterr().err
