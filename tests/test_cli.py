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
