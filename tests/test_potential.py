from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from helpers import assert_close
from multipreview import ShapeError
from multipreview.potential import (
    configuration_potential,
    evaluation_value,
    link_potential,
    potential_factor,
)


def test_potential_values():
    d_s = 0.1
    assert link_potential(0.2, d_s) == 0.0
    assert link_potential(d_s, d_s) == 0.0
    assert link_potential(0.0, d_s) == pytest.approx(-1000.0)
    assert link_potential(0.05, d_s) == pytest.approx(-250.0)
    assert link_potential(-0.05, d_s) == pytest.approx(-2250.0)
    assert np.signbit(link_potential(0.5, d_s)) == False  # noqa: E712 - no negative zero


@given(st.floats(-1, 1), st.floats(-1, 1))
def test_potential_is_monotone(a, b):
    lo, hi = sorted((a, b))
    assert link_potential(lo, 0.1) <= link_potential(hi, 0.1)


@given(st.floats(-0.5, 0.5))
def test_below_contact_on_penetration(d):
    if abs(d) > 1e-12:
        assert (link_potential(d, 0.1) < -1000.0) == (d < 0)
    # the factor of S keeps the sign of d exactly, however small
    assert (potential_factor(d, 0.1) < 0) == (d < 0)
    assert potential_factor(d, 0.1) == pytest.approx(1 + link_potential(d, 0.1) / 1000, abs=1e-12)


def test_configuration_potential_is_worst_link():
    phi = np.array([[0.0, -10.0, -3.0], [0.0, 0.0, 0.0]])
    assert configuration_potential(phi).tolist() == [-10.0, 0.0]


def test_evaluation_value():
    amsi = np.array([2.0, 2.0, 2.0, 2.0])
    d = np.array([0.3, 0.1 - 0.1 / np.sqrt(2), 0.0, -0.01])
    S = evaluation_value(amsi, potential_factor(d, 0.1))
    Phi = link_potential(d, 0.1)
    assert_close(S, amsi * (1 + Phi / 1000), 1e-12, "S = AMSI (1 + Phi / 1000)")
    assert S[0] == 2.0 and S[2] == 0.0 and S[3] < 0  # AMSI far away, 0 at contact, < 0 inside


def test_bad_safety_distance():
    with pytest.raises(ShapeError, match="d_s must be > 0"):
        link_potential(0.1, 0.0)
