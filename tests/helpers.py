"""Shared tolerances and checks for the test suite."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

#: Finite-difference Jacobian checks (central difference, step FD_STEP).
FD_STEP = 1e-6
FD_TOL = 1e-6
#: Agreement of two exact computations of the same quantity.
EXACT_TOL = 1e-9

PA10_TABLE = {  # formulation Sec. 6: limit [deg], speed [rad/s]
    "S1": (177, 1.0),
    "S2": (91, 1.0),
    "S3": (174, 2.0),
    "E1": (137, 2.0),
    "E2": (255, 2 * np.pi),
    "W1": (165, 2 * np.pi),
    "W2": (255, 2 * np.pi),
}


def assert_close(actual: ArrayLike, expected: ArrayLike, tol: float, what: str = "") -> None:
    """Assert max |actual - expected| <= tol, naming the quantity and the worst error."""
    a, e = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    assert a.shape == e.shape, f"{what}: shape {a.shape} != {e.shape}"
    err = float(np.max(np.abs(a - e))) if a.size else 0.0
    assert err <= tol, f"{what}: max error {err:.3e} > {tol:.1e}"


def blocked_planar_scenario(tmp_path, extra: str = "", name: str = "blocked-scenario.toml"):
    """planar4's scenario with a wall round the upper end of the path: blocked from there.

    The wall (x 0.6 - 1.2 m, y 0.1 - 0.7 m) holds every point within 0.2 m (link 4's
    length) of the hand once the hand is above y = 0.3 m (t = 14 s), so joint J4, the
    tip of link 3, is inside it whatever the configuration: no safe way to the end.
    (The wall before 2026-12-15, x 0.5 - 1.2, y 0.25 - 0.75 m, left a way under it that
    every controller took; only the one-start planner's maps missed it.)

    Args:
        tmp_path: where to write the scene and scenario files.
        extra: TOML appended to the scenario (e.g. a ``[controller.preview]`` table).
        name: the scenario file's name.

    Returns:
        The scenario file's path.
    """
    from pathlib import Path

    scene = Path(tmp_path) / "blocked.toml"
    scene.write_text(
        "safety_distance = 0.08\n"
        '[[shapes]]\nname = "target"\ntype = "box"\nsize = [0.3, 1.2, 0.2]\n'
        "xyz = [1.05, 0.0, 0.0]\n"
        '[[shapes]]\nname = "wall"\ntype = "box"\nsize = [0.6, 0.6, 0.2]\nxyz = [0.9, 0.4, 0.0]\n'
    )
    scenarios = Path(__file__).resolve().parents[1] / "scenarios"
    text = (scenarios / "planar4.toml").read_text().replace('file = "planar4"', f'file = "{scene}"')
    path = Path(tmp_path) / name
    path.write_text(text + "\n" + extra)
    return path
