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


#: Test modules that start other Python processes (the benchmark scripts, notebooks,
#: sweeps' workers). Each such process compiles every kernel it calls that numba's
#: on-disk cache does not hold yet; collected last, they run when the test workers
#: have compiled and cached most kernels (on a cold machine the controller benchmark
#: alone compiled for about 200 s when it ran first).
LATE_MODULES = frozenset(
    {"test_benchmarks.py", "test_notebooks.py", "test_suite_kill.py", "test_suite_sweep.py"}
)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Move the tests of :data:`LATE_MODULES` to the end, in their order (a stable sort)."""
    items.sort(key=lambda item: item.path.name in LATE_MODULES)
