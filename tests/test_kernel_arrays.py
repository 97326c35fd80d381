"""Every kernel wrapper hands its kernel writeable arrays, whatever the caller passes.

numba types a read-only array apart from a writeable one: a read-only ``q`` (a control
state's ``conf.q``, a scenario's start) reaching a kernel compiles it a second time,
tens of seconds for the control law or the transition check. The wrappers copy a
read-only input (``multipreview._arrays.kernel_array``); here each wrapper is called
with read-only inputs and its kernel is watched.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

from multipreview._arrays import kernel_array, readonly
from multipreview.kernels import amsip as KA
from multipreview.kernels import control as KC
from multipreview.kernels import transition as KT
from multipreview.preview.compiled import CompiledLaw
from multipreview.preview.transition import TransitionCheck
from multipreview.scenario import load_scenario


@pytest.fixture(scope="module")
def pa10() -> Any:
    scen = load_scenario("pa10-paper")
    return scen, scen.controller("NoPreview")


def _arrays(args: tuple[Any, ...]) -> Iterator[np.ndarray]:
    """The array arguments of a kernel call (not those in a problem: a problem is built
    once, its arrays' types with it)."""
    return (a for a in args if isinstance(a, np.ndarray))


def _watched(monkeypatch: pytest.MonkeyPatch, module: Any, name: str) -> list[bool]:
    """Replace ``module.name`` by a spy; the list gets, per call, whether every array it
    received was writeable."""
    kernel, seen = getattr(module, name), []

    def spy(*args: Any) -> Any:
        seen.append(all(a.flags.writeable for a in _arrays(args)))
        return kernel(*args)

    monkeypatch.setattr(module, name, spy)
    return seen


def _calls(monkeypatch: pytest.MonkeyPatch, module: Any, name: str, call: Callable[[], Any]):
    seen = _watched(monkeypatch, module, name)
    call()
    return seen


def test_kernel_array_copies_only_a_read_only_or_foreign_array():
    q = np.arange(3.0)
    assert kernel_array(q) is q
    frozen = readonly(q)
    got = kernel_array(frozen)
    assert got.flags.writeable and got is not frozen and np.array_equal(got, q)
    assert kernel_array([1, 2]).dtype == np.float64


def test_the_compiled_law_gets_writeable_arrays_from_a_read_only_state(pa10, monkeypatch):
    scen, ctrl = pa10
    law = CompiledLaw(ctrl.field, ctrl.gains, scen.path.table())
    q = readonly(scen.initial_configuration)
    q_ref = readonly(q + 0.1)
    seen = _calls(monkeypatch, KC, "control_step", lambda: law.step(q, q_ref, 0.3, 0.01))
    p_d, R_d, linear = ctrl.feed_forward(0.3, 0.01)
    hand = (readonly(p_d), readonly(R_d))
    also = _calls(monkeypatch, KC, "control_law", lambda: law.velocities(q, q_ref, hand, linear))
    assert seen == [True] and also == [True]


@pytest.mark.parametrize("chunk", [None, 4])
def test_the_transition_check_gets_writeable_arrays_from_read_only_ends(pa10, monkeypatch, chunk):
    scen, ctrl = pa10
    check = TransitionCheck(ctrl.field, ctrl.path, ctrl.gains.K_v)
    assert check.moves is not None
    q_a = readonly(scen.initial_configuration)
    sol = ctrl.field.configurations(q_a[None, ctrl.field.redundant_index] + 0.05,
                                    scen.path.target(0.5), q_a[None])  # fmt: skip
    q_b = readonly(sol.Q[0])
    names = ["check_move"] if chunk is None else ["move_begin", "move_step"]
    seen = {n: _watched(monkeypatch, KT, n) for n in names}
    ctrl.field.work.chunk = chunk
    try:
        check.moves.check(q_a, 0.0, q_b, 0.5)
    finally:
        ctrl.field.work.chunk = None
    assert all(s and all(s) for s in seen.values()), seen


def test_the_evaluator_gets_writeable_arrays_from_a_read_only_batch(pa10, monkeypatch):
    scen, ctrl = pa10
    Q = readonly(np.repeat(scen.initial_configuration[None], 2, axis=0))
    seen = _calls(monkeypatch, KA, "evaluate_serial", lambda: ctrl.field.evaluator.evaluate(Q))
    assert seen == [True]


def _nested(x: Any) -> Iterator[np.ndarray]:
    if isinstance(x, np.ndarray):
        yield x
    elif isinstance(x, tuple):
        for a in x:
            yield from _nested(a)


def test_every_problem_holds_writeable_arrays_and_keeps_its_type_pickled(pa10):
    """A problem's arrays are its numba type: a read-only one (a robot's limits) became
    writeable in a pickled copy, whose type then compiled the law again (a test pickles
    the law)."""
    import pickle

    import numba

    scen, ctrl = pa10
    law = CompiledLaw(ctrl.field, ctrl.gains, scen.path.table())
    check = TransitionCheck(ctrl.field, ctrl.path, ctrl.gains.K_v)
    assert check.moves is not None and check.points is not None
    problems = {
        "law": law.problem,
        "move": check.moves.problem,
        "chart": ctrl.field.fast.problem,
        "evaluator": ctrl.field.evaluator.problem,
        "points": check.points.evaluator.problem,
    }
    for name, prob in problems.items():
        assert all(a.flags.writeable for a in _nested(prob)), name
        assert numba.typeof(pickle.loads(pickle.dumps(prob))) == numba.typeof(prob), name


def test_the_ga_kernels_get_writeable_arrays_from_a_scenario_s_chart(monkeypatch):
    """A scenario's chart home is read-only; the generation's kernel gets a copy (not
    spied on: ``new_rows``, which ``offspring_rows`` calls, so compiled code names it)."""
    from multipreview.kernels import ga as KG
    from multipreview.kinematics import Configuration
    from multipreview.preview import ControlState

    scen = load_scenario("pa10-paper")
    ctrl = scen.controller("MultiPreview")
    assert not ctrl.gas[0].chart.home.flags.writeable  # the case this test is for
    seen = {"offspring_rows": _watched(monkeypatch, KG, "offspring_rows")}
    state = ControlState(0.0, Configuration(scen.robot, scen.initial_configuration))
    ctrl.prepare(state)
    for k in range(2):
        ctrl.stages(ControlState(0.01 * k, state.conf))
    assert all(s and all(s) for s in seen.values()), seen


def test_the_check_s_budget_has_one_type_whole_or_chunked(pa10):
    """``check_move`` passes ``move_step`` no literal budget (numba would compile it a
    second time, typed ``Literal[int]``): whole and chunked checks share one type."""
    scen, ctrl = pa10
    check = TransitionCheck(ctrl.field, ctrl.path, ctrl.gains.K_v)
    assert check.moves is not None
    q_a = scen.initial_configuration
    sol = ctrl.field.configurations(q_a[None, ctrl.field.redundant_index] + 0.05,
                                    scen.path.target(0.5), q_a[None])  # fmt: skip
    for chunk in (None, 4):
        ctrl.field.work.chunk = chunk
        try:
            check.moves.check(q_a, 0.0, sol.Q[0], 0.5)
        finally:
            ctrl.field.work.chunk = None
    assert {str(sig[-1]) for sig in KT.move_step.signatures} == {"int64"}
