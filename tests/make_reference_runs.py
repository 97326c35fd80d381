"""Write ``tests/data/reference_runs.npz``: short runs that ``test_reference_runs`` repeats.

Run it only when a change of behaviour is intended, and say in the commit why the
recorded runs changed: ``python tests/make_reference_runs.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from multipreview.preview import CONTROLLERS
from multipreview.scenario import load_scenario
from multipreview.simulation import SimulationConfig, simulate

OUT = Path(__file__).parent / "data" / "reference_runs.npz"
#: (scenario, duration [s]) of the recorded runs; every controller on each
CASES = (("planar4", 1.0), ("pa10-paper", 0.3))
#: the arrays compared (everything a run records but the step times)
KEYS = ("q", "q_ref", "S", "distances", "imaginary", "sequence", "hand_error")


def reference_runs() -> dict[str, np.ndarray]:
    """The arrays of every case, keyed ``scenario/controller/array``."""
    arrays = {}
    for name, duration in CASES:
        scen = load_scenario(name)
        for ctrl in CONTROLLERS:
            run = simulate(scen, scen.controller(ctrl), SimulationConfig(duration=duration))
            for key in KEYS:
                arrays[f"{name}/{ctrl}/{key}"] = getattr(run, key)
    return arrays


if __name__ == "__main__":
    OUT.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(OUT, **reference_runs())
    print(f"wrote {OUT}")
