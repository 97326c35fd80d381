"""Short runs repeat the runs recorded in ``tests/data/reference_runs.npz``.

The file was first written from the code before the architecture change (the
first steps of full runs of that code), so a refactoring that changes behaviour
fails here. ``tests/make_reference_runs.py`` rewrites it when a change is meant.

The comparison is to :data:`ROUND_OFF`, not bit for bit: other releases of numpy,
numba or Pinocchio (a clean install takes the newest) move the runs by their
round-off, far below :data:`ROUND_OFF`, while a changed
decision (another GA child, sequence or fallback) moves them by far more. That a
run repeats bit for bit on one install is held by the tests of each controller.
"""

from __future__ import annotations

import numpy as np
import pytest

from make_reference_runs import CASES, KEYS, OUT, reference_runs

#: How far [rad, m, or the unit of S] a recorded value may move between installs.
ROUND_OFF = 1e-9


@pytest.fixture(scope="module")
def runs():
    return reference_runs()


@pytest.mark.parametrize("case", [c[0] for c in CASES])
def test_runs_repeat_the_recorded_ones(runs, case):
    recorded = np.load(OUT)
    names = [k for k in recorded.files if k.startswith(case + "/")]
    assert names, case
    for key in names:
        got, want = runs[key], recorded[key]
        assert np.array_equal(np.isnan(got), np.isnan(want)), key
        np.testing.assert_allclose(got, want, rtol=0, atol=ROUND_OFF, err_msg=key)
    assert {k.split("/")[2] for k in names} == set(KEYS)
