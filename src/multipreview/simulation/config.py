"""Simulation settings (the scenario's ``[simulation]`` table)."""

from __future__ import annotations

from dataclasses import dataclass

from multipreview.config import check_fields, require


@dataclass(frozen=True)
class SimulationConfig:
    """Simulation settings.

    Attributes:
        period: control period [s] (default 10 ms).
        duration: simulated time [s]; default the path's duration.
        tracking_tolerance: hand position error above which the hand has lost the
            path [m]; a run that exceeds it is not ``completed``.
    """

    period: float = 0.01
    duration: float | None = None
    tracking_tolerance: float = 1e-3

    def __post_init__(self) -> None:
        check_fields(self)
        require(0 < self.period <= 1.0, self, "period", "in (0, 1] [s]", self.period)
        if self.duration is not None:
            d = self.duration
            ok = isinstance(d, int | float) and not isinstance(d, bool) and 0 < d < 1e6
            require(ok, self, "duration", "a number in (0, 1e6) [s]", d)
            require(d >= self.period, self, "duration", f">= the period {self.period} s", d)
        require(
            self.tracking_tolerance > 0,
            self,
            "tracking_tolerance",
            "> 0 [m]",
            self.tracking_tolerance,
        )
