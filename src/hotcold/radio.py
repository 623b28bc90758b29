"""Radio propagation: log-distance path loss with log-normal shadowing.

Two named link budgets, both of the form ``RSS(d) = A - 10·n·log10(d)`` [dBm, d in m]:

``paper``
    The paper's equation (eq. 2, Friis reference at 1 m)::

        PL(d) = 10·n·log10(d) + 20·log10(f) + 20·log10(4π/c)          [dB]
        RSS(d) = P_tx + G_tx + G_rx - PL(d)                           [dBm]

``reference``
    The link budget of the authors' published simulator (``REFERENCE-SIM.md``), where the
    frequency term is weighted by n/2 as well::

        RSS(d) = P_tx - (n/2)·20·log10(d) - (n/2)·20·log10(f) + (n/2)·147.55 + G_tx + G_rx

A reading is ``RSS(d) + σ·N(0, 1)``; readings below the receiver sensitivity are lost
(represented as NaN) when ``drop_below_sensitivity`` is set.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

__all__ = ["RADIO_MODELS", "LinkBudget", "RadioConfig", "SPEED_OF_LIGHT"]

SPEED_OF_LIGHT = 299_792_458.0  # [m/s]
RADIO_MODELS = ("paper", "reference")


class RadioConfig(BaseModel):
    """Parameters of the radio link (the paper's simulation-parameter table as defaults)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    model: Literal["paper", "reference"] = "paper"
    tx_power_dbm: float = Field(0.0, ge=-60, le=40, allow_inf_nan=False)
    tx_gain_dbi: float = Field(0.0, ge=-20, le=30, allow_inf_nan=False)
    rx_gain_dbi: float = Field(2.0, ge=-20, le=30, allow_inf_nan=False)
    frequency_hz: float = Field(2.4e9, gt=0, le=1e12, allow_inf_nan=False)
    path_loss_exponent: float = Field(2.8, gt=0, le=10, allow_inf_nan=False)
    sensitivity_dbm: float = Field(-94.0, ge=-200, le=0, allow_inf_nan=False)
    sigma_db: float = Field(0.0, ge=0, le=50, allow_inf_nan=False)
    drop_below_sensitivity: bool = True

    def link_budget(self) -> LinkBudget:
        """The noise-free link budget of this configuration."""
        return LinkBudget.from_config(self)


class LinkBudget:
    """Noise-free ``RSS(d) = intercept - slope·log10(d)`` with helpers for range and inverse."""

    __slots__ = ("intercept_dbm", "slope_db", "sensitivity_dbm")

    def __init__(self, intercept_dbm: float, slope_db: float, sensitivity_dbm: float) -> None:
        self.intercept_dbm = float(intercept_dbm)  # RSS at 1 m [dBm]
        self.slope_db = float(slope_db)  # dB per decade of distance (10·n)
        self.sensitivity_dbm = float(sensitivity_dbm)

    @classmethod
    def from_config(cls, cfg: RadioConfig) -> LinkBudget:
        n = cfg.path_loss_exponent
        gains = cfg.tx_power_dbm + cfg.tx_gain_dbi + cfg.rx_gain_dbi
        log_f = math.log10(cfg.frequency_hz)
        if cfg.model == "paper":
            # eq. 2 at d = 1 m: PL(1) = 20·log10(f) + 20·log10(4π/c)
            pl_1m = 20.0 * log_f + 20.0 * math.log10(4.0 * math.pi / SPEED_OF_LIGHT)
            intercept = gains - pl_1m
        else:
            intercept = gains - (n / 2.0) * 20.0 * log_f + (n / 2.0) * 147.55
        return cls(intercept, 10.0 * n, cfg.sensitivity_dbm)

    def rss_dbm(self, distance_m: float | np.ndarray) -> float | np.ndarray:
        """Mean received power at ``distance_m`` [dBm] (no fading)."""
        return self.intercept_dbm - self.slope_db * np.log10(distance_m)

    def distance_m(self, rss_dbm: float | np.ndarray) -> float | np.ndarray:
        """Inverse of :meth:`rss_dbm`: the distance at which the mean RSS equals ``rss_dbm``."""
        return 10.0 ** ((self.intercept_dbm - np.asarray(rss_dbm, dtype=float)) / self.slope_db)

    @property
    def range_m(self) -> float:
        """Communication range: the distance where the mean RSS equals the sensitivity."""
        return float(self.distance_m(self.sensitivity_dbm))

    def halt_threshold_dbm(self, halt_distance_m: float) -> float:
        """RSS at the halt distance: readings at or above it mean "too close"."""
        return float(self.rss_dbm(halt_distance_m))

    def __repr__(self) -> str:
        return (
            f"LinkBudget(intercept_dbm={self.intercept_dbm:.3f}, slope_db={self.slope_db:.3f}, "
            f"range_m={self.range_m:.2f})"
        )
