"""No preview: the classic local method (paper Sec. 4, "blind without any reference")."""

from __future__ import annotations

import numpy as np

from multipreview.chart import FastChart
from multipreview.evaluator import make_evaluator
from multipreview.fastkin import CONVERGED
from multipreview.preview.base import Controller, ControlOutput, ControlState, Gains
from multipreview.scenario import Scenario


class NoPreview(Controller):
    """Null-space gradient ascent of S at the current configuration (l of Eq. 21).

    The gradient of S with respect to the redundant joints along the chart (the
    hand held on its current target) is taken by central differences; the
    reference is ``q_ref = q + gain * grad S`` in the redundant rows.
    """

    name = "NoPreview"

    def __init__(
        self, scenario: Scenario, gains: Gains | None = None, gain: float = 0.5, h: float = 1e-3
    ) -> None:
        """Args: gain: [rad^2] per unit of S gradient; h: difference step [rad]."""
        super().__init__(scenario, gains)
        self.gain, self.h = gain, h
        self.fast = FastChart(self.chart)
        self.evaluator = make_evaluator(self.robot, self.task, scenario.scene, "fast")

    def reference(self, state: ControlState) -> ControlOutput:
        """``q_ref = q + gain * grad_z S`` (zero where a difference point is infeasible)."""
        q = np.asarray(state.conf.q)
        z = q[self.chart.redundant_index]
        k = z.size
        Z = np.concatenate([z + self.h * np.eye(k), z - self.h * np.eye(k)])
        Q, status, _ = self.fast.solve_raw(
            Z, self.scenario.path.target(state.t), np.repeat(q[None], 2 * k, 0)
        )
        S = np.full(2 * k, -np.inf)
        ok = status == CONVERGED
        if ok.any():
            S[ok] = self.evaluator(Q[ok])
        grad = (S[:k] - S[k:]) / (2 * self.h)
        grad[~np.isfinite(grad)] = 0.0
        q_ref = q.copy()
        q_ref[self.chart.redundant_index] += self.gain * grad
        return ControlOutput(q_ref)
