"""The target mobility models' configuration (``hotcold.mobility`` describes the models and
computes them). This module imports no numba: the command line reads the fields."""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from hotcold.errors import ConfigError
from hotcold.registry import MOBILITY_MODELS

__all__ = ["Coordinate", "MobilityConfig", "ScriptPoint", "script_array", "start_position"]

MobilityName = Literal[tuple(MOBILITY_MODELS)]  # type: ignore[valid-type]


#: a coordinate [m]: finite, within a million metres of the origin
Coordinate = Annotated[float, Field(ge=-1e6, le=1e6, allow_inf_nan=False)]


class ScriptPoint(BaseModel):
    """A timed waypoint of a scripted target."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    t_s: float = Field(ge=0, allow_inf_nan=False)
    x: float = Field(ge=-1e6, le=1e6, allow_inf_nan=False)
    y: float = Field(ge=-1e6, le=1e6, allow_inf_nan=False)


class MobilityConfig(BaseModel):
    """How the monitored target moves (random waypoints at 3.6 km/h by default)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    model: MobilityName = Field(
        "random_waypoint",
        description="target mobility model",
        json_schema_extra={"option": "mobility"},
    )
    speed_kmh: float = Field(
        3.6,
        gt=0,
        le=200,
        allow_inf_nan=False,
        description="target speed",
        json_schema_extra={"option": "target-speed", "unit": "km/h"},
    )
    waypoint_interval: int = Field(100, ge=1, description="cycles between waypoints")
    start: tuple[Coordinate, Coordinate] | None = Field(
        None, description="start [m]; None = centre"
    )
    script: tuple[ScriptPoint, ...] = ()

    @field_validator("script")
    @classmethod
    def _script_times_increase(cls, v: tuple[ScriptPoint, ...]) -> tuple[ScriptPoint, ...]:
        times = [p.t_s for p in v]
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise ValueError("script times must strictly increase")
        return v


def script_array(cfg: MobilityConfig) -> np.ndarray:
    """The scripted waypoints as rows ``t, x, y`` (one dummy row for other models)."""
    if cfg.model != "scripted":
        return np.zeros((1, 3))
    if not cfg.script:
        raise ConfigError("mobility.script: a scripted target needs at least one point")
    return np.array([[p.t_s, p.x, p.y] for p in cfg.script], dtype=float)


def start_position(cfg: MobilityConfig, *, width: float, height: float) -> tuple[float, float]:
    """Where the target starts: the first scripted point, ``start``, or the arena's centre."""
    if cfg.model == "scripted":
        script = script_array(cfg)
        return float(script[0, 1]), float(script[0, 2])
    if cfg.start is not None:
        return float(cfg.start[0]), float(cfg.start[1])
    return width / 2.0, height / 2.0
