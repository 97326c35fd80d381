"""Short runs repeat bit for bit the runs recorded in ``tests/data/reference_runs.npz``.

The file was first written from the code before the architecture change (the
first steps of full runs of that code), so a refactoring that changes behaviour
fails here. ``tests/make_reference_runs.py`` rewrites it when a change is meant.
"""

from __future__ import annotations

import numpy as np
import pytest

from make_reference_runs import CASES, KEYS, OUT, reference_runs


@pytest.fixture(scope="module")
def runs():
    return reference_runs()


@pytest.mark.parametrize("case", [c[0] for c in CASES])
def test_runs_repeat_the_recorded_ones(runs, case):
    recorded = np.load(OUT)
    names = [k for k in recorded.files if k.startswith(case + "/")]
    assert names, case
    for key in names:
        assert np.array_equal(runs[key], recorded[key], equal_nan=True), key
    assert {k.split("/")[2] for k in names} == set(KEYS)
