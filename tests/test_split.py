"""The simulated real-time split: q_ref published ``delay`` periods after its state."""

from __future__ import annotations

import numpy as np
import pytest

from multipreview.kinematics import Configuration
from multipreview.preview import ControlState, MultiPreview, SplitConfig, SplitPreview
from multipreview.scenario import ScenarioError, load_scenario
from multipreview.simulation import SimulationConfig, simulate


@pytest.fixture(scope="module")
def planar():
    return load_scenario("planar4")


def _states(scen, n):
    """States along a recorded NoPreview run (any sequence of states will do)."""
    run = simulate(scen, scen.controller("NoPreview"), SimulationConfig(duration=n * 0.01))
    pairs = zip(run.t, run.q, strict=True)
    return [ControlState(float(t), Configuration(scen.robot, q)) for t, q in pairs]


@pytest.mark.parametrize("delay", [1, 3])
def test_q_ref_is_the_previewers_answer_published_delay_periods_later(planar, delay):
    states = _states(planar, 10)
    split = planar.controller(f"SplitPreview@split.delay={delay}")
    assert isinstance(split, SplitPreview) and split.config.delay == delay
    alone = planar.controller("MultiPreview")
    assert isinstance(alone, MultiPreview)
    alone.prepare(states[0])
    first = alone.reference(states[0]).q_ref  # published before the start
    answers = {n: alone.reference(s).q_ref for n, s in enumerate(states) if n % delay == 0}
    split.prepare(states[0])
    for n, s in enumerate(states):
        got = split.reference(s).q_ref
        want = first if n < delay else answers[(n // delay - 1) * delay]
        assert np.array_equal(got, want), n
    assert split.previewer_periods == sorted(answers)
    assert len(split.previewer_seconds) == len(answers)


def test_a_split_run_repeats_bit_for_bit(planar):
    cfg = SimulationConfig(duration=1.0)
    a, b = (simulate(planar, planar.controller("SplitPreview@split.delay=4"), cfg) for _ in "ab")
    assert np.array_equal(a.q, b.q) and np.array_equal(a.q_ref, b.q_ref)


def test_split_config_is_validated(planar):
    with pytest.raises(ScenarioError, match=r"\[split\]: SplitConfig.delay: must be >= 1"):
        planar.controller("SplitPreview@split.delay=0")
    with pytest.raises(Exception, match="delay"):
        SplitConfig(delay=0)


def test_a_published_fallback_is_the_local_method_at_the_present_state(planar):
    """The local reference is relative to q: used late, it would pull the arm back."""
    from multipreview.preview import ControlOutput
    from multipreview.preview.no_preview import gradient_reference

    class NoSequence(MultiPreview):
        def reference(self, state):
            q = np.asarray(state.conf.q)
            return ControlOutput(q.copy(), fallback="no safe reachable sequence (test)")

    multi = planar.controller("MultiPreview")
    previewer = NoSequence(multi.path, multi.field, multi.gains, multi.config, None, multi.local)
    split = SplitPreview(previewer, SplitConfig(delay=4, law="python"))
    states = _states(planar, 8)
    split.prepare(states[0])
    for s in states[1:]:
        out = split.reference(s)
        assert out.fallback
        want = gradient_reference(split.field, split.path, s, previewer.local)
        assert np.array_equal(out.q_ref, want)


def test_the_law_named_is_the_law_given(planar):
    """The settings' law and the law object agree (the default follows the law given)."""
    from multipreview.errors import MultipreviewError

    multi = planar.controller("MultiPreview")
    with pytest.raises(MultipreviewError, match="law = 'compiled' but the law given is 'python'"):
        SplitPreview(multi, SplitConfig(delay=2))
    assert SplitPreview(multi).config == SplitConfig(law="python")
    split = planar.controller("SplitPreview")  # the table's default: compiled, and built
    assert split.config.law == "compiled" and split.law is not None
    assert planar.controller("SplitPreview@split.law=python").law is None


def test_the_compiled_law_must_follow_the_previewers_path(planar):
    """A law built on another path's table is refused; the Python law has no compiled call."""
    from multipreview.errors import MultipreviewError
    from multipreview.path import LinePath
    from multipreview.preview.compiled import CompiledLaw

    split = planar.controller("SplitPreview")
    assert isinstance(split, SplitPreview) and split.law is not None
    other = LinePath(np.zeros(3), np.array([0.1, 0.0, 0.0]), 3.0, np.eye(3))
    law = CompiledLaw(split.field, split.gains, other.table())
    with pytest.raises(MultipreviewError, match="not the previewer's path's"):
        SplitPreview(split.previewer, split.config, law)
    same = CompiledLaw(split.field, split.gains, planar.path.table())
    assert SplitPreview(split.previewer, split.config, same).law is same
    python = planar.controller("SplitPreview@split.law=python")
    q = planar.initial_configuration
    with pytest.raises(MultipreviewError, match="needs the compiled law"):
        python.compiled_velocities(q, q, 0.0, 0.01)


def test_a_path_without_a_kernel_table_takes_the_feed_forward_in_python(planar):
    """planar4's line as a Python function (no table): the split's run is the table's
    (the law's feed-forward in Python, then its kernel call) to 1e-9 rad: the first
    step's tangent is the function path's numerical one (2e-14 rad apart after it)."""
    from multipreview.path import FunctionPath

    line = planar.path
    fn = FunctionPath(lambda t: line.start + t * line.velocity, line.rotation, line.duration)
    assert fn.table() is None
    table = planar.controller("SplitPreview@split.delay=2")
    assert isinstance(table, SplitPreview) and table.law is not None
    prev = table.previewer
    mp = MultiPreview(fn, prev.field, prev.gains, prev.config, prev.gas[0].config, prev.local)
    law = type(table.law)(prev.field, prev.gains, None)
    python = SplitPreview(mp, table.config, law)
    cfg = SimulationConfig(duration=0.3)
    a, b = simulate(planar, table, cfg), simulate(planar, python, cfg)
    assert a.t.size == b.t.size and np.max(np.abs(a.q - b.q)) < 1e-9
