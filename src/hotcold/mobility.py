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

Random draws are counter-based (``hotcold.rng``, the run's mobility stream): waypoint ``e``
(drawn at cycle ``e·waypoint_interval``) uses uniforms ``2e`` (x) and ``2e + 1`` (y); the
random walk's direction at cycle ``k`` uses uniform ``k``. A target's path is therefore a
function of its seed alone, never of how cycles are chunked or targets batched, and the
targets of a batch are advanced in parallel (``prange`` over targets) with no per-seed
Python work.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hotcold.mobility_config import (
    Coordinate,
    MobilityConfig,
    ScriptPoint,
    script_array,
    start_position,
)
from hotcold.registry import MOBILITY_MODELS
from hotcold.rng import STREAM_MOBILITY, stream_keys, uniform

__all__ = [
    "MOBILITY_DTYPE",
    "MOBILITY_MODELS",
    "Coordinate",
    "MobilityConfig",
    "ScriptPoint",
    "TargetBatch",
    "advance_target",
    "initial_target_state",
    "pack_mobility",
    "script_array",
    "start_position",
]

MOB_RANDOM_WAYPOINT = MOBILITY_MODELS["random_waypoint"]
MOB_RANDOM_WALK = MOBILITY_MODELS["random_walk"]
MOB_STATIC = MOBILITY_MODELS["static"]
MOB_SCRIPTED = MOBILITY_MODELS["scripted"]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _reflect(v: float, hi: float) -> float:
    # fold v back into [0, hi] across the borders
    if 0.0 <= v <= hi:
        return v
    period = 2.0 * hi
    v = v % period
    if v > hi:
        v = period - v
    return v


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


@njit(cache=True, nogil=True, error_model="numpy")
def advance_target(
    p, script: np.ndarray, key: np.uint64, state: np.ndarray, k0: int, nk: int, out: np.ndarray
) -> None:
    """Write one target's positions at the start of cycles ``k0 .. k0+nk`` to ``out[nk+1, 2]``.

    ``p`` is its ``MOBILITY_DTYPE`` record, ``key`` its mobility stream key. ``nk + 1``
    positions: the last one is where the target is after cycle ``k0+nk-1``'s move (the start
    of the next chunk). ``state[8]`` holds ``x, y``, the waypoint, and the start point,
    start cycle and length of the leg toward it, at the start of cycle ``k0``; it is
    advanced by ``nk`` cycles in place. ``script[p, 3]`` rows are ``t, x, y``.
    """
    code = p.model
    step_m = p.step_m
    interval = p.waypoint_interval
    width = p.width_m
    height = p.height_m
    x = state[0]
    y = state[1]
    wx = state[2]
    wy = state[3]
    # random waypoint: the leg from (ex, ey), left at cycle ek, toward the waypoint
    ex = state[4]
    ey = state[5]
    ek = state[6]
    leg = state[7]
    next_event = -(-k0 // interval) * interval  # first waypoint cycle >= k0
    for j in range(nk + 1):
        k = k0 + j
        if code == MOB_SCRIPTED:
            x, y = _script_position(script, k * p.cycle_s)
        out[j, 0] = x
        out[j, 1] = y
        if j == nk:
            break
        if code == MOB_RANDOM_WAYPOINT:
            if k == next_event:
                e = k // interval
                wx = uniform(key, 2 * e) * width
                wy = uniform(key, 2 * e + 1) * height
                next_event += interval
                ex = x
                ey = y
                ek = k
                leg = math.sqrt((wx - x) ** 2 + (wy - y) ** 2)
            # after n moves along a leg of length L the target is n·step along it, or
            # on the waypoint once n·step >= L (where a step-by-step walk lands on it)
            travelled = step_m * (k + 1 - ek)
            if travelled >= leg:
                x = wx
                y = wy
            else:
                f = travelled / leg
                x = ex + f * (wx - ex)
                y = ey + f * (wy - ey)
            x = _reflect(x, width)  # only a start outside the arena can leave it
            y = _reflect(y, height)
        elif code == MOB_RANDOM_WALK:
            a = uniform(key, k) * 2.0 * math.pi
            x = _reflect(x + step_m * math.cos(a), width)
            y = _reflect(y + step_m * math.sin(a), height)
    state[0] = x
    state[1] = y
    state[2] = wx
    state[3] = wy
    state[4] = ex
    state[5] = ey
    state[6] = ek
    state[7] = leg


@njit(cache=True, nogil=True, error_model="numpy")
def _advance_targets(params, script, keys, state, k0, nk, out) -> None:
    p = params[0]
    for s in range(state.shape[0]):
        advance_target(p, script, keys[s], state[s], k0, nk, out[s])


#: per-run parameters of the target's mobility
MOBILITY_DTYPE = np.dtype(
    [
        ("model", np.int64),  # MOBILITY_MODELS code
        ("step_m", np.float64),  # distance moved in one cycle
        ("waypoint_interval", np.int64),  # cycles between waypoints
        ("width_m", np.float64),  # the arena the target is kept in
        ("height_m", np.float64),
        ("cycle_s", np.float64),  # cycle length (scripted targets)
    ]
)


def pack_mobility(cfg: MobilityConfig, *, width: float, height: float, cycle_s: float):
    """The ``MOBILITY_DTYPE`` record (shape ``()``) of a target in a ``width × height`` arena."""
    rec = np.zeros((), dtype=MOBILITY_DTYPE)
    rec["model"] = MOBILITY_MODELS[cfg.model]
    rec["step_m"] = cfg.speed_kmh / 3.6 * cycle_s
    rec["waypoint_interval"] = cfg.waypoint_interval
    rec["width_m"] = width
    rec["height_m"] = height
    rec["cycle_s"] = cycle_s
    return rec


def initial_target_state(start: tuple[float, float], n: int) -> np.ndarray:
    """The ``state[n, 8]`` of :func:`advance_target` for ``n`` targets at ``start``: at the
    start point, with no waypoint yet (the first is drawn at cycle 0)."""
    state = np.zeros((n, 8))
    state[:, [0, 2, 4]] = start[0]  # x, waypoint x, leg start x
    state[:, [1, 3, 5]] = start[1]
    return state


class TargetBatch:
    """The targets of a batch of independent runs, one seed each, advanced by chunks."""

    def __init__(
        self,
        cfg: MobilityConfig,
        seeds: np.ndarray | list[int],
        *,
        width: float,
        height: float,
        cycle_s: float,
    ) -> None:
        self.cfg = cfg
        seeds = np.asarray(seeds, dtype=np.int64)
        self.keys = np.empty(seeds.shape[0], dtype=np.uint64)
        stream_keys(seeds, STREAM_MOBILITY, self.keys)
        self.script = script_array(cfg)
        start = start_position(cfg, width=width, height=height)
        self.state = initial_target_state(start, seeds.shape[0])
        self.start = (float(start[0]), float(start[1]))
        self.params = pack_mobility(cfg, width=width, height=height, cycle_s=cycle_s)[None]
        self.k = 0

    def advance(self, nk: int, out: np.ndarray | None = None) -> np.ndarray:
        """Positions at the start of the next ``nk`` cycles and after them, ``[n, nk+1, 2]``."""
        n = self.keys.shape[0]
        if out is None:
            out = np.empty((n, nk + 1, 2))
        _advance_targets(self.params, self.script, self.keys, self.state, self.k, nk, out)
        self.k += nk
        return out
