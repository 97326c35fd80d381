"""Work budgets of the preview controllers: what each one skips, and that it skips only that."""

from __future__ import annotations

import numpy as np

from multipreview.kinematics import Configuration
from multipreview.preview import ControlState, MultiPreview
from multipreview.scenario import load_scenario


def test_rotate_steps_one_ga_a_period_and_keeps_the_others_peaks():
    scen = load_scenario("planar4")
    ctrl = scen.controller("MultiPreview@preview.rotate=true")
    plain = scen.controller("MultiPreview")
    assert isinstance(ctrl, MultiPreview) and isinstance(plain, MultiPreview)
    state = ControlState(0.0, Configuration(scen.robot, scen.initial_configuration))
    ctrl.prepare(state)
    plain.prepare(state)
    p = ctrl.previews
    gens0 = [ga.generations for ga in ctrl.gas]
    rows0 = ctrl.field.evaluations
    ctrl.stages(state)  # period 0: every GA steps once (no peaks yet)
    assert [ga.generations for ga in ctrl.gas] == [g + 1 for g in gens0]
    for n in range(1, 2 * p + 1):
        before = [ga.generations for ga in ctrl.gas]
        kept = list(ctrl._peaks)
        ctrl.stages(ControlState(0.01 * n, state.conf))
        stepped = [a != b for a, b in zip(before, [ga.generations for ga in ctrl.gas], strict=True)]
        assert stepped == [i == n % p for i in range(p)], n
        for i in range(p):
            if i != n % p:
                assert ctrl._peaks[i] is kept[i]
    # the budget's point: fewer chart rows than stepping every GA every period
    rows_rotate = ctrl.field.evaluations - rows0
    rows1 = plain.field.evaluations
    for n in range(2 * p + 1):
        plain.stages(ControlState(0.01 * n, state.conf))
    assert rows_rotate < 0.8 * (plain.field.evaluations - rows1)
    assert np.all([ga.generations for ga in plain.gas] == np.array(gens0) + 2 * p + 1)
