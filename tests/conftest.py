from __future__ import annotations

import pytest

from multipreview import Robot, load_robot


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
