"""The split with its previewer in a thread: it publishes, the control loop follows, errors surface.

Timing is not asserted (``benchmarks/bench_threaded.py`` measures it); only what must
hold whatever the machine's speed.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from multipreview.errors import MultipreviewError
from multipreview.kinematics import Configuration
from multipreview.preview import SplitConfig, SplitPreview
from multipreview.preview.threaded import ThreadedSplit
from multipreview.scenario import load_scenario


def _loop(ts, q, ticks=100, dt=0.002, timeout=120.0):
    """A kinematic plant at ``dt`` [s] of simulated time per tick: at least ``ticks``
    ticks and 3 new publications (the first call compiles the law: not counted), and
    until a tick used an answer made on a later state than the first (on a loaded
    machine the first previews can all start from t = 0)."""
    t = 0.0
    dq, _ = ts.control(q, t, dt)
    first, start, used = len(ts.publications), time.perf_counter(), []
    while len(used) < ticks or len(ts.publications) < first + 3 or used[-1] <= 0.0:
        assert time.perf_counter() - start < timeout, "the previewer published too little"
        dq, pub = ts.control(q, t, dt)
        assert np.all(np.isfinite(dq))
        q = q + dq * dt
        t += dt
        used.append(pub.t_state)
    return q, t, used


def test_the_thread_publishes_and_the_arm_follows_the_path():
    scen = load_scenario("planar4")
    split = scen.controller("SplitPreview")
    assert isinstance(split, SplitPreview)
    ts = ThreadedSplit(split)
    q0 = scen.initial_configuration
    ts.start(q0, 0.0)
    try:
        q, t, used = _loop(ts, q0)
    finally:
        ts.stop()
    times = [p.t_state for p in ts.publications]
    assert len(times) >= 3 and times == sorted(times) and times[0] == 0.0
    assert used == sorted(used) and used[-1] > 0.0  # later answers, on later states
    hand = Configuration(scen.robot, q).hand_placement().translation
    assert np.linalg.norm(hand - scen.path.position(t)) < 1e-3


def test_misuse_and_a_failing_previewer_are_errors():
    scen = load_scenario("planar4")
    python = SplitPreview(scen.controller("MultiPreview"), SplitConfig(law="python"))
    with pytest.raises(MultipreviewError, match="compiled control law"):
        ThreadedSplit(python)
    ts = ThreadedSplit(scen.controller("SplitPreview"))
    q0 = scen.initial_configuration
    with pytest.raises(MultipreviewError, match="start"):
        ts.control(q0, 0.0, 0.01)
    ts.start(q0, 0.0)
    try:
        with pytest.raises(MultipreviewError, match="already started"):
            ts.start(q0, 0.0)

        def broken(state):
            raise RuntimeError("boom")

        ts.split.previewer.reference = broken  # type: ignore[method-assign]
        deadline = time.perf_counter() + 30.0
        while ts.error is None and time.perf_counter() < deadline:
            time.sleep(0.01)
        with pytest.raises(MultipreviewError, match="boom"):
            ts.control(q0, 0.01, 0.01)
    finally:
        ts.stop()
