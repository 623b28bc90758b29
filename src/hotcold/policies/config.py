"""Typed, validated policy parameters and their packing into the compiled core's rows."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from hotcold.radio import LinkBudget
from hotcold.registry import ESTIMATORS, HOTCOLD_VARIANTS, POLICIES, SIGNAL_LOSS_RULES

__all__ = ["POLICIES_NEEDING_POSE", "PolicyConfig", "pack_policy"]

#: policies whose decision uses the robot's own position (odometry)
POLICIES_NEEDING_POSE = frozenset({"trilateration"})

PolicyName = Literal[tuple(POLICIES)]  # type: ignore[valid-type]
VariantName = Literal[tuple(HOTCOLD_VARIANTS)]  # type: ignore[valid-type]
EstimatorName = Literal[tuple(ESTIMATORS)]  # type: ignore[valid-type]
SignalLossName = Literal[tuple(SIGNAL_LOSS_RULES)]  # type: ignore[valid-type]


class PolicyConfig(BaseModel):
    """Parameters of a tracker policy (Hot-Cold values from the paper as defaults)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: PolicyName = "hotcold"
    sws: int = Field(4, ge=1, le=1000, description="samples window size")
    phi_deg: float = Field(137.0, gt=0, lt=360, allow_inf_nan=False, description="rotation φ")
    rotation: Literal["ccw", "cw"] = "ccw"
    variant: VariantName = "algorithm1"
    estimator: EstimatorName = "mean"
    kalman_q: float = Field(1.0, gt=0, le=1e6, allow_inf_nan=False)
    kalman_r: float = Field(1.0, gt=0, le=1e6, allow_inf_nan=False)
    halt_distance_m: float = Field(3.0, gt=0, le=1e4, allow_inf_nan=False)
    halt_dbm: float | None = Field(
        None,
        ge=-200,
        le=50,
        allow_inf_nan=False,
        description="halt threshold given directly; overrides halt_distance_m",
    )
    anchors: int = Field(3, ge=3, le=256, description="trilateration: anchors per fix")
    probe_leg: int = Field(2, ge=1, le=1000, description="trilateration: cycles per leg")
    probe_deg: float = Field(
        40.0,
        ge=0,
        lt=90,
        allow_inf_nan=False,
        description="trilateration: zig-zag offset from the estimate's bearing",
    )
    on_signal_loss: SignalLossName = Field(
        "stop",
        description="after signal_loss_cycles missing readings in a row: carry on, stand "
        "until a reading arrives, or turn back 180° (again after every further run)",
    )
    signal_loss_cycles: int = Field(
        1, ge=1, le=100_000, description="consecutive missing readings that make a lost signal"
    )
    range_constrained: bool = Field(
        True,
        description="trilateration: place the fix on the newest measured range, "
        "along the least-squares bearing",
    )

    def halt_threshold_dbm(self, link: LinkBudget) -> float:
        """The halt threshold in dBm: given directly, or the RSS at the halt distance."""
        if self.halt_dbm is not None:
            return float(self.halt_dbm)
        return link.halt_threshold_dbm(self.halt_distance_m)

    def buffer_size(self) -> int:
        """Scratch buffer length needed per robot."""
        return max(self.sws, 3 * self.anchors)

    @property
    def needs_pose(self) -> bool:
        """Whether the policy's decisions use the robot's own position."""
        return self.name in POLICIES_NEEDING_POSE


def pack_policy(cfg: PolicyConfig, link: LinkBudget) -> np.ndarray:
    """The policy parameter record (``PARAMS_DTYPE``, shape ``()``) of ``cfg``."""
    from hotcold.policies.core import PARAMS_DTYPE  # compiled core: imported when used

    p = np.zeros((), dtype=PARAMS_DTYPE)
    sign = 1.0 if cfg.rotation == "ccw" else -1.0
    p["policy"] = POLICIES[cfg.name]
    p["halt_dbm"] = cfg.halt_threshold_dbm(link)
    p["loss_rule"] = SIGNAL_LOSS_RULES[cfg.on_signal_loss]
    p["loss_cycles"] = cfg.signal_loss_cycles
    p["estimator"] = ESTIMATORS[cfg.estimator]
    p["kalman_q"] = cfg.kalman_q
    p["kalman_r"] = cfg.kalman_r
    p["variant"] = HOTCOLD_VARIANTS[cfg.variant]
    p["sws"] = cfg.sws
    p["phi"] = sign * math.radians(cfg.phi_deg)
    p["intercept_dbm"] = link.intercept_dbm
    p["slope_db"] = link.slope_db
    p["probe"] = math.radians(cfg.probe_deg)
    p["anchors"] = cfg.anchors
    p["leg"] = cfg.probe_leg
    p["range_clamp"] = 1 if cfg.range_constrained else 0
    return p
