import numpy as np

from multipreview import load_robot
from multipreview.chart import RedundancyChart, solve_task
from multipreview.evaluator import make_evaluator
from multipreview.field import ChartField
from multipreview.path import FunctionPath
from multipreview.preview import MultiPreview
from multipreview.scene import load_scene

robot = load_robot("pa10", base_xyz=(-0.5, -0.05, 0.0), tool_length=0.2)
down = np.diag([1.0, -1.0, -1.0])                      # tool pointing down
path = FunctionPath(lambda t: np.array([-0.8, -0.5 + 0.05 * t, 0.6]), down, duration=18.0)
q = solve_task(robot, "x y z wy wz", path.target(0.0), np.radians([-149, 34, 0, 69, 0, 75, 0])).q
chart = RedundancyChart(robot, "x y z wy wz", ["S1", "S2"], home=q)
field = ChartField(chart, make_evaluator(robot, chart.task, load_scene("pa10-paper")))
ctrl = MultiPreview(path, field)                      # or NoPreview, SinglePreview, ...
ctrl.reset(q, 0.0)
for k in range(20):                                   # your loop: 10 ms period
    out = ctrl.step(q, 0.01 * k)
    q = q + 0.01 * out.dq                             # out.q_ref, out.imaginary, out.stop
print(field.evaluator(q[None])[0])                    # S of the arm now
