"""A sweep killed part-way and started again runs only what is missing."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from multipreview.suite.generate import PROFILES, generate_suite
from multipreview.suite.sweep import read_results, run_sweep


def test_killed_sweep_resumes(tmp_path):
    files = [str(f) for f in generate_suite(PROFILES["planar4"], 3, 5, tmp_path / "s").files]
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "multipreview.cli", "sweep", *files, "--controllers",
           "NoPreview", "--out", str(out), "--workers", "1", "--duration", "1"]  # fmt: skip
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if len(read_results(out / "results.csv")) >= 1:
                break
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its pool, as a kill -9 would
        proc.wait()
    before = read_results(out / "results.csv")
    assert 1 <= len(before) <= 3
    res = run_sweep(files, ["NoPreview"], out, workers=1, duration=1.0)
    assert (res.ran, res.skipped) == (3 - len(before), len(before))
    after = read_results(out / "results.csv")
    assert len(after) == 3 and all(r["error"] == "" for r in after)
    kept = {r["scenario"]: r["wall_s"] for r in before}
    assert all(r["wall_s"] == kept[r["scenario"]] for r in after if r["scenario"] in kept)
