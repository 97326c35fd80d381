"""Write the notebooks from these cell lists (run: python notebooks/make_notebooks.py).

With ``MULTIPREVIEW_QUICK=1`` in the environment the notebooks use short settings;
the test suite runs them that way.
"""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

QUICK = 'import os\nQUICK = os.environ.get("MULTIPREVIEW_QUICK") == "1"  # short settings for tests'

QUICKSTART = [
    new_markdown_cell(
        "# multipreview quick start\n\nLoad the PA10 of the paper's scenario, evaluate its "
        "avoidance manipulability (AMSIP), draw an AMSIP map, run multi-preview control for a "
        "moment, and look at it in 3-D."
    ),
    new_code_cell(QUICK),
    new_code_cell(
        "import numpy as np\n"
        "from multipreview.scenario import load_scenario\n"
        "from multipreview.evaluator import make_evaluator\n\n"
        'scen = load_scenario("pa10-paper")\n'
        "robot = scen.robot\n"
        "print(robot.joint_names)\n"
        "print(robot.tips)"
    ),
    new_markdown_cell("## AMSIP of the initial configuration (Eqs. 24-26, S)"),
    new_code_cell(
        'ev = make_evaluator(robot, scen.task, scen.scene, "fast")\n'
        "ev.evaluate(scen.initial_configuration).record(0)"
    ),
    new_markdown_cell("## An AMSIP distribution over S1, S2 (Figs. 12-18)"),
    new_code_cell(
        "from IPython.display import Image, display\n"
        "from multipreview.distribution import amsip_map\n"
        "from multipreview.field import ChartField\n"
        "from multipreview.viz.figures import map_figure\n\n"
        "m = amsip_map(ChartField(scen.chart(), ev), scen.path.target(9.0), step=np.radians(4 if QUICK else 1))\n"
        'display(Image(filename=str(map_figure(m, "AMSIP at t = 9 s", "map_t9.png"))))\n'
        "m.optimum()"
    ),
    new_markdown_cell("## A short run of multi-preview control"),
    new_code_cell(
        "from multipreview.simulation import SimulationConfig, simulate\n\n"
        'ctrl = scen.controller("MultiPreview")\n'
        "run = simulate(scen, ctrl, SimulationConfig(duration=0.3 if QUICK else 3.0))\n"
        "run.summary()"
    ),
    new_markdown_cell(
        "## In 3-D\n\nThe actual arm, the imaginary arms (translucent), the workpiece with its "
        "potential shell, and the hand path; 'Open Controls' > Animations plays the run."
    ),
    new_code_cell(
        "from multipreview.viz.viewer import RunViewer\n\n"
        "viewer = RunViewer(scen)\n"
        "viewer.animate(run)\n"
        "viewer.set_camera([1.0, -1.6, 2.2], [-0.6, 0.0, 0.5])\n"
        "viewer.vis.jupyter_cell()"
    ),
]

REPRODUCE = [
    new_markdown_cell(
        "# Reproducing the paper\n\nThe four controllers on the PA10 scenario of Sec. 6 "
        "(Eq. 29), as `multipreview compare pa10-paper` runs them."
    ),
    new_code_cell(QUICK),
    new_code_cell(
        "from IPython.display import Image, Markdown, display\n"
        "from multipreview.compare import compare\n"
        "from multipreview.scenario import load_scenario\n"
        "from multipreview.simulation import SimulationConfig\n"
        "from multipreview.viz import figures\n\n"
        'scen = load_scenario("pa10-paper")\n'
        "config = SimulationConfig(duration=0.5 if QUICK else None)\n"
        'result = compare(scen, "out/pa10-paper", config=config)\n'
        "runs = result.runs\n"
        "display(Markdown(result.table))"
    ),
    new_markdown_cell("## AMSIP of the actual arm, and the potential (Figs. 9, 11)"),
    new_code_cell(
        'display(Image(filename=str(figures.amsip_time_figure(runs, "amsip.png"))))\n'
        "display(Image(filename=str(figures.potential_figure(\n"
        '    runs, "potential.png", ["SinglePreview", "MultiPreview"]))))'
    ),
    new_markdown_cell("## Configurations every 3 s (Figs. 8, 10)"),
    new_code_cell(
        'for name in ("SinglePreview", "MultiPreview"):\n'
        '    display(Image(filename=str(figures.snapshots_figure(runs[name], scen, f"snap_{name}.png"))))'
    ),
]


def write(name: str, cells: list) -> Path:
    nb = new_notebook(
        cells=cells,
        metadata={
            "kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}
        },
    )
    path = HERE / name
    nbformat.write(nb, path)
    return path


if __name__ == "__main__":
    print(write("01_quickstart.ipynb", QUICKSTART))
    print(write("02_reproduce_paper.ipynb", REPRODUCE))
