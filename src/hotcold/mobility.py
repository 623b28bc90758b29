"""Target mobility models, compiled, vectorised over a batch of independent targets.

``random_waypoint`` (REFERENCE-SIM.md)
    At cycle 0 and every ``waypoint_interval`` cycles after, a waypoint is drawn uniformly
    in the arena (x then y); each cycle the target moves straight toward the current
    waypoint by its step (or lands on it if it is closer than one step), then waits.
``random_walk``
    Each cycle the target moves one step in a direction drawn uniformly in [0, 2π).
``static``
    The target never moves.
``scripted``
    Piecewise-linear motion through timed waypoints ``(t [s], x [m], y [m])``; before the
    first time the target is at the first point, after the last it stays at the last.

A coordinate that leaves the arena is reflected back across the border. Positions are
reported at the start of each cycle (before that cycle's move).

Random draws come from one ``numpy.random.Generator`` per target, always in cycle order, so
a target's path depends only on its generator, never on how cycles are chunked.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field, field_validator

__all__ = [
    "MOBILITY_MODELS",
    "MobilityConfig",
    "ScriptPoint",
    "TargetBatch",
]

MOB_RANDOM_WAYPOINT = 0
MOB_RANDOM_WALK = 1
MOB_STATIC = 2
MOB_SCRIPTED = 3
MOBILITY_MODELS = {
    "random_waypoint": MOB_RANDOM_WAYPOINT,
    "random_walk": MOB_RANDOM_WALK,
    "static": MOB_STATIC,
    "scripted": MOB_SCRIPTED,
}


class ScriptPoint(BaseModel):
    """A timed waypoint of a scripted target."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    t_s: float = Field(ge=0, allow_inf_nan=False)
    x: float = Field(allow_inf_nan=False)
    y: float = Field(allow_inf_nan=False)


class MobilityConfig(BaseModel):
    """How the monitored target moves (random waypoints at 3.6 km/h by default)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    model: Literal["random_waypoint", "random_walk", "static", "scripted"] = "random_waypoint"
    speed_kmh: float = Field(3.6, gt=0, le=200, allow_inf_nan=False)
    waypoint_interval: int = Field(100, ge=1, description="cycles between waypoints")
    start: tuple[float, float] | None = Field(None, description="start [m]; None = centre")
    script: tuple[ScriptPoint, ...] = ()

    @field_validator("script")
    @classmethod
    def _script_times_increase(cls, v: tuple[ScriptPoint, ...]) -> tuple[ScriptPoint, ...]:
        times = [p.t_s for p in v]
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise ValueError("script times must strictly increase")
        return v


@njit(cache=True, nogil=True, error_model="numpy")
def _reflect(v: float, hi: float) -> float:
    # fold v back into [0, hi] across the borders
    period = 2.0 * hi
    v = v % period
    if v > hi:
        v = period - v
    return v


@njit(cache=True, nogil=True, error_model="numpy")
def advance_targets(
    code: int,
    k0: int,
    nk: int,
    step_m: float,
    interval: int,
    width: float,
    height: float,
    state: np.ndarray,
    draws: np.ndarray,
    script: np.ndarray,
    cycle_s: float,
    out: np.ndarray,
) -> None:
    """Write the positions of cycles ``k0 .. k0+nk-1`` of every target to ``out[n, nk, 2]``.

    ``state[n, 4]`` holds ``x, y, waypoint x, waypoint y`` and is advanced in place.
    ``draws[n, m]`` holds the chunk's uniform draws in cycle order: two per waypoint event
    (random waypoint), one per cycle (random walk). ``script[p, 3]`` rows are ``t, x, y``.
    """
    n = state.shape[0]
    for s in range(n):
        x = state[s, 0]
        y = state[s, 1]
        wx = state[s, 2]
        wy = state[s, 3]
        used = 0
        for j in range(nk):
            k = k0 + j
            if code == MOB_SCRIPTED:
                x, y = _script_position(script, k * cycle_s)
            out[s, j, 0] = x
            out[s, j, 1] = y
            if code == MOB_RANDOM_WAYPOINT:
                if k % interval == 0:
                    wx = draws[s, used] * width
                    wy = draws[s, used + 1] * height
                    used += 2
                dx = wx - x
                dy = wy - y
                dist = math.sqrt(dx * dx + dy * dy)
                if dist <= step_m:
                    x = wx
                    y = wy
                else:
                    x += step_m * dx / dist
                    y += step_m * dy / dist
            elif code == MOB_RANDOM_WALK:
                a = draws[s, used] * 2.0 * math.pi
                used += 1
                x += step_m * math.cos(a)
                y += step_m * math.sin(a)
            x = _reflect(x, width)
            y = _reflect(y, height)
        state[s, 0] = x
        state[s, 1] = y
        state[s, 2] = wx
        state[s, 3] = wy


@njit(cache=True, nogil=True, error_model="numpy")
def _script_position(script: np.ndarray, t: float) -> tuple[float, float]:
    p = script.shape[0]
    if t <= script[0, 0]:
        return script[0, 1], script[0, 2]
    for i in range(1, p):
        if t <= script[i, 0]:
            f = (t - script[i - 1, 0]) / (script[i, 0] - script[i - 1, 0])
            return (
                script[i - 1, 1] + f * (script[i, 1] - script[i - 1, 1]),
                script[i - 1, 2] + f * (script[i, 2] - script[i - 1, 2]),
            )
    return script[p - 1, 1], script[p - 1, 2]


class TargetBatch:
    """The targets of a batch of independent runs, one generator each, advanced by chunks."""

    def __init__(
        self,
        cfg: MobilityConfig,
        generators: list[np.random.Generator],
        *,
        width: float,
        height: float,
        cycle_s: float,
    ) -> None:
        self.cfg = cfg
        self.code = MOBILITY_MODELS[cfg.model]
        self.generators = generators
        self.width = width
        self.height = height
        self.cycle_s = cycle_s
        self.step_m = cfg.speed_kmh / 3.6 * cycle_s
        if cfg.model == "scripted":
            if not cfg.script:
                from hotcold.errors import ConfigError

                raise ConfigError("mobility.script: a scripted target needs at least one point")
            self.script = np.array([[p.t_s, p.x, p.y] for p in cfg.script], dtype=float)
            start = (self.script[0, 1], self.script[0, 2])
        else:
            self.script = np.zeros((1, 3))
            start = cfg.start if cfg.start is not None else (width / 2.0, height / 2.0)
        n = len(generators)
        self.state = np.zeros((n, 4))
        self.state[:, 0] = start[0]
        self.state[:, 1] = start[1]
        self.state[:, 2] = start[0]
        self.state[:, 3] = start[1]
        self.start = (float(start[0]), float(start[1]))
        self.k = 0

    def _draws(self, nk: int) -> np.ndarray:
        n = len(self.generators)
        if self.code == MOB_RANDOM_WAYPOINT:
            interval = self.cfg.waypoint_interval
            events = len(range(-(-self.k // interval) * interval, self.k + nk, interval))
            m = 2 * events
        elif self.code == MOB_RANDOM_WALK:
            m = nk
        else:
            m = 0
        draws = np.empty((n, m))
        if m:
            for s, g in enumerate(self.generators):
                g.random(out=draws[s])
        return draws

    def advance(self, nk: int, out: np.ndarray | None = None) -> np.ndarray:
        """Positions of the next ``nk`` cycles, ``[n, nk, 2]``."""
        n = len(self.generators)
        if out is None:
            out = np.empty((n, nk, 2))
        advance_targets(
            self.code,
            self.k,
            nk,
            self.step_m,
            self.cfg.waypoint_interval,
            self.width,
            self.height,
            self.state,
            self._draws(nk),
            self.script,
            self.cycle_s,
            out,
        )
        self.k += nk
        return out
