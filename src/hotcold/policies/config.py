"""Typed, validated policy parameters and their packing into the compiled core's rows."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from hotcold import layout as L
from hotcold.errors import ConfigError
from hotcold.estimators import ESTIMATORS
from hotcold.radio import LinkBudget

__all__ = ["LOSS_MODES", "POLICIES", "VARIANTS", "PolicyConfig", "pack_policy"]

#: policy name -> code used by the compiled core
POLICIES = {
    "hotcold": L.POLICY_HOTCOLD,
    "trilateration": L.POLICY_TRILATERATION,
    "static": L.POLICY_STATIC,
}
#: Hot-Cold cycle-logic variant name -> code
VARIANTS = {"algorithm1": L.VARIANT_ALGORITHM1, "reference": L.VARIANT_REFERENCE}
#: signal-loss behaviour name -> code
LOSS_MODES = {"continue": L.LOSS_CONTINUE, "stop": L.LOSS_STOP, "reverse": L.LOSS_REVERSE}


class PolicyConfig(BaseModel):
    """Parameters of a tracker policy (Hot-Cold values from the paper as defaults)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: Literal["hotcold", "trilateration", "static"] = "hotcold"
    sws: int = Field(4, ge=1, le=1000, description="samples window size")
    phi_deg: float = Field(137.0, gt=0, lt=360, allow_inf_nan=False, description="rotation φ")
    rotation: Literal["ccw", "cw"] = "ccw"
    variant: Literal["algorithm1", "reference"] = "algorithm1"
    estimator: Literal["mean", "median", "kalman"] = "mean"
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
    on_signal_loss: Literal["continue", "stop", "reverse"] = Field(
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


def pack_policy(cfg: PolicyConfig, link: LinkBudget) -> tuple[np.ndarray, np.ndarray]:
    """Pack ``cfg`` into the ``(params_f, params_i)`` rows of the compiled core."""
    if cfg.name not in POLICIES:  # pragma: no cover - guarded by the Literal
        raise ConfigError(f"policy: unknown policy {cfg.name!r}; valid: {sorted(POLICIES)}")
    pf = np.zeros(L.PF_SIZE)
    pi = np.zeros(L.PI_SIZE, dtype=np.int64)
    sign = 1.0 if cfg.rotation == "ccw" else -1.0
    pf[L.PF_PHI] = sign * math.radians(cfg.phi_deg)
    pf[L.PF_HALT_DBM] = cfg.halt_threshold_dbm(link)
    pf[L.PF_KF_Q] = cfg.kalman_q
    pf[L.PF_KF_R] = cfg.kalman_r
    pf[L.PF_INTERCEPT] = link.intercept_dbm
    pf[L.PF_SLOPE] = link.slope_db
    pf[L.PF_PROBE] = math.radians(cfg.probe_deg)
    pi[L.PI_POLICY] = POLICIES[cfg.name]
    pi[L.PI_SWS] = cfg.sws
    pi[L.PI_VARIANT] = VARIANTS[cfg.variant]
    pi[L.PI_ESTIMATOR] = ESTIMATORS[cfg.estimator]
    pi[L.PI_ANCHORS] = cfg.anchors
    pi[L.PI_LEG] = cfg.probe_leg
    pi[L.PI_RANGE_CLAMP] = 1 if cfg.range_constrained else 0
    pi[L.PI_LOSS_MODE] = LOSS_MODES[cfg.on_signal_loss]
    pi[L.PI_LOSS_CYCLES] = cfg.signal_loss_cycles
    return pf, pi
