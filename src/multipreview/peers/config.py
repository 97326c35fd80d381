"""Settings of the peer controllers: the ``[controller.pink]`` and ``[controller.mink]`` tables.

These dataclasses import neither pink nor mink, so a scenario file with these
tables is read and checked even where the ``peers`` extra is not installed.

The defaults are the libraries' documented defaults (their class signatures and
the examples they ship), except where a scenario of ours needs otherwise; each
such choice is named in its attribute's description. Nothing is tuned per scene.
"""

from __future__ import annotations

from dataclasses import dataclass

from multipreview.config import check_fields, require

#: QP solvers the peers accept (through ``qpsolvers``); ``daqp`` comes with the extra.
QP_SOLVERS = ("daqp", "quadprog", "osqp", "proxqp", "clarabel", "highs", "piqp")


def _check_common(cfg: PinkConfig | MinkConfig) -> None:
    """Ranges shared by both configs."""
    require(cfg.position_cost > 0, cfg, "position_cost", "> 0 [cost/m]", cfg.position_cost)
    require(
        cfg.orientation_cost >= 0, cfg, "orientation_cost", ">= 0 [cost/rad]", cfg.orientation_cost
    )
    require(cfg.posture_cost >= 0, cfg, "posture_cost", ">= 0 [cost/rad]", cfg.posture_cost)
    require(cfg.damping >= 0, cfg, "damping", ">= 0", cfg.damping)
    require(cfg.solver in QP_SOLVERS, cfg, "solver", f"one of {', '.join(QP_SOLVERS)}", cfg.solver)
    require(0 < cfg.period <= 1.0, cfg, "period", "in (0, 1] [s]", cfg.period)


@dataclass(frozen=True)
class PinkConfig:
    """Settings of :class:`~multipreview.peers.pink_barrier.PinkBarrier` (``[controller.pink]``).

    Attributes:
        position_cost: hand task cost of a position error [cost/m] (pink's examples: 1).
        orientation_cost: hand task cost of an orientation error in the task's rotation
            rows [cost/rad] (pink's examples: 1). Free rotation rows cost nothing.
        posture_cost: posture task cost towards q(0) [cost/rad] (pink's examples: 1e-3).
        barrier_gain: collision barrier gain [1/s]: ``dh/dt >= -gain * h`` (pink's default 1).
        d_min: barrier margin [m] (pink's default 0.02, kept: a margin of ``d_s`` would
            be a per-scene choice, and a start inside ``d_s`` (the tests' box scene:
            3.4 cm with ``d_s`` = 0.1 m) would make the barrier push a link out at once).
        safe_displacement_gain: weight of pink's "safe displacement" term (pink's
            default 1; set to 0 here: that term damps every joint velocity by
            ``gain / |J_h|^2``, which pulls the hand off its path by millimetres).
        damping: Tikhonov damping of the QP (pink's default 1e-12).
        solver: the ``qpsolvers`` backend.
        period: control period [s] assumed at the first step of a run, before the
            second step's time shows the real one (10 ms: our scenarios' period).
    """

    position_cost: float = 1.0
    orientation_cost: float = 1.0
    posture_cost: float = 1e-3
    barrier_gain: float = 1.0
    d_min: float = 0.02
    safe_displacement_gain: float = 0.0
    damping: float = 1e-12
    solver: str = "daqp"
    period: float = 0.01

    def __post_init__(self) -> None:
        check_fields(self)
        _check_common(self)
        require(self.barrier_gain > 0, self, "barrier_gain", "> 0 [1/s]", self.barrier_gain)
        require(self.d_min >= 0, self, "d_min", ">= 0 [m]", self.d_min)
        require(
            self.safe_displacement_gain >= 0,
            self,
            "safe_displacement_gain",
            ">= 0",
            self.safe_displacement_gain,
        )


@dataclass(frozen=True)
class MinkConfig:
    """Settings of :class:`~multipreview.peers.mink_avoid.MinkAvoid` (``[controller.mink]``).

    Attributes:
        position_cost: hand task cost of a position error [cost/m] (mink's examples: 1).
        orientation_cost: hand task cost of an orientation error in the task's rotation
            rows [cost/rad] (mink's examples: 1). Free rotation rows cost nothing.
        posture_cost: posture task cost towards q(0) [cost/rad] (mink's examples: 1e-3).
        collision_gain: ``CollisionAvoidanceLimit`` gain in (0, 1] (mink's default 0.85).
        minimum_distance: minimum link-object distance [m] (mink's default 0.005; 0.02
            here, the same margin as pink's barrier, so that both peers keep one margin).
        detection_distance: distance at which a pair enters the QP [m] (mink's default
            0.01; 0.15 here: at 10 ms and up to ~1 m/s of link speed, a 1 cm detection
            band is crossed in one step; 0.15 m exceeds our largest ``d_s`` (0.1 m)).
        configuration_gain: ``ConfigurationLimit`` gain in (0, 1] (mink's default 0.95).
        damping: Tikhonov damping of the QP (mink's default 1e-12).
        solver: the ``qpsolvers`` backend.
        period: control period [s] assumed at the first step of a run (as for pink).
    """

    position_cost: float = 1.0
    orientation_cost: float = 1.0
    posture_cost: float = 1e-3
    collision_gain: float = 0.85
    minimum_distance: float = 0.02
    detection_distance: float = 0.15
    configuration_gain: float = 0.95
    damping: float = 1e-12
    solver: str = "daqp"
    period: float = 0.01

    def __post_init__(self) -> None:
        check_fields(self)
        _check_common(self)
        require(
            0 < self.collision_gain <= 1, self, "collision_gain", "in (0, 1]", self.collision_gain
        )
        require(
            self.detection_distance > self.minimum_distance,
            self,
            "detection_distance",
            f"> minimum_distance ({self.minimum_distance} m)",
            self.detection_distance,
        )
        require(
            0 < self.configuration_gain <= 1,
            self,
            "configuration_gain",
            "in (0, 1]",
            self.configuration_gain,
        )


#: The peers' ``[controller.NAME]`` tables (merged into ``multipreview.preview.OPTION_TABLES``).
PEER_OPTION_TABLES: dict[str, type] = {"pink": PinkConfig, "mink": MinkConfig}
