"""The radio link's configuration and its noise-free link budget (``hotcold.radio`` describes
the propagation and computes it; ``hotcold.radio_models`` holds the named radio models).
This module imports no numba: the command line reads the fields."""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator
from pydantic_core import PydanticCustomError

from hotcold.fields import ChoicesFrom
from hotcold.interference_config import InterferenceConfig
from hotcold.radio_models import (
    MAX_MODEL_PARAMS,
    RadioModel,
    check_radio_model,
    get_radio_model,
    radio_model_names,
)

__all__ = [
    "MAX_SCHEDULE",
    "MAX_ZONES",
    "MIN_DISTANCE_M",
    "LinkBudget",
    "RadioConfig",
    "RadioModelName",
    "ShadowZone",
    "SigmaSegment",
]

MIN_DISTANCE_M = 1e-3  # below this the mean RSS is evaluated at 1 mm

#: most segments of a σ schedule and most shadowing zones
MAX_SCHEDULE = 32
MAX_ZONES = 16


def _registered(name: str) -> str:
    try:
        return check_radio_model(name)
    except ValueError as exc:  # one message, without pydantic's "Value error," before it
        raise PydanticCustomError("unknown_radio_model", str(exc).replace("{", "(")) from None


#: a registered radio model's name (``hotcold.radio_models``), checked when validated
RadioModelName = Annotated[str, AfterValidator(_registered), ChoicesFrom(radio_model_names)]


class SigmaSegment(BaseModel):
    """A segment of the σ schedule: ``sigma_db`` for the next ``cycles`` cycles."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    cycles: int = Field(ge=1, le=100_000_000)
    sigma_db: float = Field(ge=0, le=50, allow_inf_nan=False)


class ShadowZone(BaseModel):
    """A rectangle ``[x0, x1] × [y0, y1]`` [m] of heavy shadowing with its own σ."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    x0: float = Field(allow_inf_nan=False)
    y0: float = Field(allow_inf_nan=False)
    x1: float = Field(allow_inf_nan=False)
    y1: float = Field(allow_inf_nan=False)
    sigma_db: float = Field(ge=0, le=50, allow_inf_nan=False)

    @model_validator(mode="after")
    def _ordered(self) -> ShadowZone:
        if not (self.x0 < self.x1 and self.y0 < self.y1):
            raise ValueError(
                f"a zone needs x0 < x1 and y0 < y1, got x {self.x0}..{self.x1}, "
                f"y {self.y0}..{self.y1}"
            )
        return self


class RadioConfig(BaseModel):
    """Parameters of the radio link (the paper's simulation-parameter table as defaults)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    model: RadioModelName = Field(
        "paper",
        description="radio model: the link budget, a registered model (hotcold.radio_models)",
        json_schema_extra={"option": "radio-model"},
    )
    tx_power_dbm: float = Field(0.0, ge=-60, le=40, allow_inf_nan=False)
    tx_gain_dbi: float = Field(0.0, ge=-20, le=30, allow_inf_nan=False)
    rx_gain_dbi: float = Field(2.0, ge=-20, le=30, allow_inf_nan=False)
    frequency_hz: float = Field(2.4e9, gt=0, le=1e12, allow_inf_nan=False)
    path_loss_exponent: float = Field(2.8, gt=0, le=10, allow_inf_nan=False)
    sensitivity_dbm: float = Field(-94.0, ge=-200, le=0, allow_inf_nan=False)
    sigma_db: float = Field(
        0.0,
        ge=0,
        le=50,
        allow_inf_nan=False,
        description="shadowing σ",
        json_schema_extra={"option": "sigma", "unit": "dB"},
    )
    drop_below_sensitivity: bool = True
    wall_loss_db: float = Field(
        0.0,
        ge=0,
        le=100,
        allow_inf_nan=False,
        description="loss per wall between robot and target in a world (COST 231 multi-wall)",
    )
    interference: InterferenceConfig = InterferenceConfig()
    sigma_schedule: tuple[SigmaSegment, ...] = Field(
        (),
        max_length=MAX_SCHEDULE,
        description="non-stationary fading: sigma per segment of cycles, in order; after "
        "the last segment its sigma holds; empty = sigma_db throughout",
    )
    shadow_zones: tuple[ShadowZone, ...] = Field(
        (),
        max_length=MAX_ZONES,
        description="non-stationary fading: rectangles with their own sigma, looked up at "
        "the robot's position (the first containing zone wins; overrides the schedule)",
    )

    def link_budget(self) -> LinkBudget:
        """The noise-free link budget of this configuration."""
        return LinkBudget.from_config(self)


class LinkBudget:
    """The noise-free link budget of a radio configuration, with helpers for range and
    inverse: its model's mean RSS and inverse (``hotcold.radio_models``).

    ``intercept_dbm`` and ``slope_db`` are the log-distance line ``intercept - slope·log10(d)``:
    the model itself for a log-distance model; for a compiled model, the log-distance
    approximation that followers invert. ``model`` and ``params`` are a compiled model and
    its packed parameters (``None`` and ``()`` for a log-distance one; the model is kept by
    name, so that a link budget pickles as plain values); :meth:`rss_dbm`,
    :meth:`distance_m`, :attr:`range_m` and :meth:`halt_threshold_dbm` read the model."""

    __slots__ = ("intercept_dbm", "slope_db", "sensitivity_dbm", "model_name", "params")

    def __init__(
        self,
        intercept_dbm: float,
        slope_db: float,
        sensitivity_dbm: float,
        model: RadioModel | None = None,
        params: tuple[float, ...] = (),
    ) -> None:
        self.intercept_dbm = float(intercept_dbm)  # RSS at 1 m [dBm] (log-distance line)
        self.slope_db = float(slope_db)  # dB per decade of distance (10·n)
        self.sensitivity_dbm = float(sensitivity_dbm)
        compiled = model is not None and model.compiled
        self.model_name = model.name if compiled else None
        self.params = tuple(float(v) for v in params) if compiled else ()

    @property
    def model(self) -> RadioModel | None:
        """The compiled radio model (``None``: the log-distance line is the model)."""
        return None if self.model_name is None else get_radio_model(self.model_name)

    @classmethod
    def from_config(cls, cfg: RadioConfig) -> LinkBudget:
        model = get_radio_model(cfg.model)
        lb = cls.of_transmitter(cfg, cfg.tx_power_dbm, cfg.tx_gain_dbi, cfg.frequency_hz)
        if model.compiled:
            params = model.params(cfg, cfg.tx_power_dbm, cfg.tx_gain_dbi, cfg.frequency_hz)
            lb = cls(lb.intercept_dbm, lb.slope_db, lb.sensitivity_dbm, model, params)
        return lb

    @classmethod
    def of_transmitter(
        cls, cfg: RadioConfig, tx_power_dbm: float, tx_gain_dbi: float, frequency_hz: float
    ) -> LinkBudget:
        """The log-distance link budget of ``cfg``'s propagation model and receiver for a
        transmitter of this power, antenna gain and frequency (an interferer's: a compiled
        model's log-distance approximation, its ``link``)."""
        intercept, slope = get_radio_model(cfg.model).link(
            cfg, tx_power_dbm, tx_gain_dbi, frequency_hz
        )
        return cls(intercept, slope, cfg.sensitivity_dbm)

    def model_params(self) -> np.ndarray:
        """The radio record's ``model_params`` vector (zeros for a log-distance model)."""
        out = np.zeros(MAX_MODEL_PARAMS)
        out[: len(self.params)] = self.params
        return out

    def _each(self, fn, values: float | np.ndarray) -> float | np.ndarray:
        params = self.model_params()
        arr = np.asarray(values, dtype=float)
        out = np.array([fn(params, float(v)) for v in arr.ravel()]).reshape(arr.shape)
        return float(out) if out.ndim == 0 else out

    def rss_dbm(self, distance_m: float | np.ndarray) -> float | np.ndarray:
        """Mean received power at ``distance_m`` [dBm] (no fading)."""
        if self.model is None:
            return self.intercept_dbm - self.slope_db * np.log10(distance_m)
        mean, _ = self.model.kernels()
        return self._each(mean, np.maximum(distance_m, MIN_DISTANCE_M))

    def distance_m(self, rss_dbm: float | np.ndarray) -> float | np.ndarray:
        """Inverse of :meth:`rss_dbm`: the distance at which the mean RSS equals ``rss_dbm``."""
        if self.model is None:
            return 10.0 ** ((self.intercept_dbm - np.asarray(rss_dbm, dtype=float)) / self.slope_db)
        _, inverse = self.model.kernels()
        return self._each(inverse, rss_dbm)

    @property
    def range_m(self) -> float:
        """Communication range: the distance where the mean RSS equals the sensitivity."""
        return float(self.distance_m(self.sensitivity_dbm))

    def halt_threshold_dbm(self, halt_distance_m: float) -> float:
        """RSS at the halt distance: readings at or above it mean "too close"."""
        return float(self.rss_dbm(halt_distance_m))

    def __repr__(self) -> str:
        model = f", model={self.model_name!r}" if self.model_name is not None else ""
        return (
            f"LinkBudget(intercept_dbm={self.intercept_dbm:.3f}, slope_db={self.slope_db:.3f}, "
            f"range_m={self.range_m:.2f}{model})"
        )
