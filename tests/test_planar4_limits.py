"""planar4's optional joint-limit arguments (j1_lower .. j4_upper)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from multipreview import ModelLoadError, load_robot
from multipreview.robot import data_dir, expand_xacro


def test_default_limits_are_plus_minus_pi():
    robot = load_robot("planar4")
    assert np.array_equal(robot.lower, np.full(4, -math.pi))
    assert np.array_equal(robot.upper, np.full(4, math.pi))
    assert (
        expand_xacro(data_dir("urdf") / "planar4.urdf.xacro")
        == (data_dir("urdf") / "planar4.urdf").read_text()
    )


def test_limits_from_arguments():
    robot = load_robot("planar4", j3_upper=1.5, j4_lower=-2.0, j4_upper=-0.25, j1_lower=-math.pi)
    assert np.allclose(robot.lower, [-math.pi, -math.pi, -math.pi, -2.0])
    assert np.allclose(robot.upper, [math.pi, math.pi, 1.5, -0.25])


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ({"j3_upper": 4.0}, "j3_upper"),
        ({"j2_lower": "nan"}, "j2_lower"),
        ({"j4_lower": "a"}, "j4_lower"),
    ],
)
def test_bad_limit_names_the_argument(args, name):
    with pytest.raises(ModelLoadError, match=rf"xacro argument {name} \(J\d's (lower|upper) limit"):
        load_robot("planar4", **args)


def test_lower_above_upper_is_refused():
    with pytest.raises(ModelLoadError, match="J4"):
        load_robot("planar4", j4_lower=0.5, j4_upper=-0.5)
