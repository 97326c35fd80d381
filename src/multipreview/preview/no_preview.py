"""No preview: the classic local method (paper Sec. 4, "blind without any reference")."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from multipreview.config import check_fields, require
from multipreview.field import ChartField
from multipreview.path import HandPath
from multipreview.preview.base import (
    Controller,
    ControllerSettings,
    ControlOutput,
    ControlState,
    Gains,
)


@dataclass(frozen=True)
class NoPreviewConfig:
    """Settings of :class:`NoPreview` (the scenario's ``[controller.no_preview]`` table).

    Attributes:
        gain: ``q_ref - q`` per unit of S gradient [rad^2].
        h: central-difference step [rad].
    """

    gain: float = 0.5
    h: float = 1e-3

    def __post_init__(self) -> None:
        check_fields(self)
        require(self.gain >= 0, self, "gain", ">= 0", self.gain)
        require(0 < self.h < 0.1, self, "h", "in (0, 0.1) [rad]", self.h)


class NoPreview(Controller):
    """Null-space gradient ascent of S at the current configuration (l of Eq. 21).

    The gradient of S with respect to the redundant joints along the chart (the
    hand held on its current target) is taken by central differences; the
    reference is ``q_ref = q + gain * grad S`` in the redundant rows.
    """

    name = "NoPreview"

    def __init__(
        self,
        path: HandPath,
        field: ChartField,
        gains: Gains | None = None,
        config: NoPreviewConfig | None = None,
    ) -> None:
        """Args: path, field, gains: see :class:`Controller`; config: the gradient step."""
        super().__init__(path, field, gains)
        self.config = config or NoPreviewConfig()

    @classmethod
    def from_settings(
        cls, path: HandPath, field: ChartField, settings: ControllerSettings
    ) -> NoPreview:
        """Build with the ``[controller.no_preview]`` settings."""
        return cls(path, field, settings.gains, settings.options.get("no_preview"))

    def reference(self, state: ControlState) -> ControlOutput:
        """``q_ref = q + gain * grad_z S`` (zero where a difference point is infeasible)."""
        return ControlOutput(gradient_reference(self.field, self.path, state, self.config))


def gradient_reference(
    field: ChartField, path: HandPath, state: ControlState, config: NoPreviewConfig
) -> NDArray[np.float64]:
    """The local method's ``q_ref = q + gain * grad_z S`` at the current target.

    The gradient is taken along the chart by central differences; a difference whose
    points are not both feasible counts as zero.
    """
    q = np.asarray(state.conf.q)
    red = field.redundant_index
    z = q[red]
    k, h = z.size, config.h
    Z = np.concatenate([z + h * np.eye(k), z - h * np.eye(k)])
    S = field.solve_from(Z, path.target(state.t), q).S
    both = np.isfinite(S[:k]) & np.isfinite(S[k:])
    grad = np.where(both, (S[:k] - np.where(both, S[k:], 0.0)) / (2 * h), 0.0)
    q_ref = q.copy()
    q_ref[red] += config.gain * grad
    return q_ref


def with_local_step(
    q_ref: NDArray[np.float64],
    weight: float,
    field: ChartField,
    path: HandPath,
    state: ControlState,
    config: NoPreviewConfig,
) -> NDArray[np.float64]:
    """``q_ref + weight (gradient_reference - q)``: a reference plus the local method's step.

    The ``local`` term of the preview controllers and of the global reference (a
    departure from Eq. 27: the reference chooses where to go, the gradient of S climbs
    where the arm is). ``weight = 0`` returns ``q_ref`` itself, with no gradient taken.
    """
    if weight <= 0:
        return q_ref
    step = gradient_reference(field, path, state, config) - np.asarray(state.conf.q)
    return q_ref + weight * step
