from __future__ import annotations

import pytest
from hypothesis import settings

from multipreview import Robot, load_robot

# the same examples on every run (the guide: the same seed gives the same run); a
# failing example is then one anyone can rerun, not a flake of one CI machine
settings.register_profile("multipreview", derandomize=True)
settings.load_profile("multipreview")


@pytest.fixture(scope="session")
def pa10() -> Robot:
    return load_robot("pa10")


@pytest.fixture(scope="session")
def planar4() -> Robot:
    return load_robot("planar4")


@pytest.fixture(scope="session")
def panda() -> Robot:
    return load_robot("panda")


@pytest.fixture(scope="session", params=["pa10", "planar4", "panda"])
def any_robot(request: pytest.FixtureRequest) -> Robot:
    return request.getfixturevalue(request.param)
