"""An RSS-gradient follower: a plane fitted to the recent readings over the robot's positions,
and the robot climbing it.

In the spirit of the RF-homing drones (a vehicle that estimates the direction in which the
signal strength grows from its own recent track and flies that way). The robot sees only its
readings and its own pose, never the truth. Units: metres, cycles, dB.

The fit: over the last ``N`` readings ``z_i`` [dBm] taken at positions ``p_i`` [m], the plane
``z ≈ a + g·p`` by least squares. With the means ``p̄``, ``z̄`` and the centred scatter::

    S = Σ (p_i - p̄)(p_i - p̄)ᵀ          (2×2)
    b = Σ (p_i - p̄)(z_i - z̄)
    ĝ = S⁻¹ b        [dB/m],            â = z̄ - ĝ·p̄

(the exact least-squares solution; centring makes it well conditioned whatever the
coordinates). The readings are fitted in dB because log-normal shadowing makes the reading,
not the power, Gaussian; near the target the true field is the log-distance cone
``A - s·log10|p - t|``, whose gradient points at the target, so the plane's gradient over a
track short beside the range points (up to fading and the target's motion during the window)
at the target.

Conditioning: ``S`` is singular when the positions are collinear (a straight track says
nothing across itself). A fit is accepted only when the smaller eigenvalue of the position
covariance ``S/n`` is at least ``min_spread_m²``::

    λ_min = (S_xx + S_yy)/(2n) - sqrt(((S_xx - S_yy)/(2n))² + (S_xy/n)²)

otherwise the previous gradient direction stands.

Probing motion: the fit needs positions spread across the track, so the robot never drives
straight: it zig-zags at ±ψ about the estimated gradient's bearing, switching sides every L
cycles (before the first accepted fit, about its starting heading). A window of ``N ≥ 2L``
readings spans a whole zig-zag period, so every window holds both sides (the configuration
enforces it). The cross-track spread the dither makes is about ``step·sin ψ·L/(2√3)`` [m].

Halt: by the rule of the paper's baselines, a reading at or above the halt threshold halts the
robot. A missing reading adds no row; the robot keeps its heading until the signal-loss rule of
``hotcold.policies.core`` takes over.

Not modelled, on purpose: a time term in the plane (``z ≈ a + g·p + c·t`` for a target that
walks); along a track the time and the along-track position are nearly collinear, so the fit
could not tell them apart.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numba import njit
from pydantic import Field, model_validator

from hotcold.policies.decision import NO_INDICATION, WINDOW_UNUSED
from hotcold.policies.follower import Follower, PolicyConfig, register_follower
from hotcold.policies.mechanics import next_leg

__all__ = [
    "FOLLOWER",
    "GradientConfig",
    "PARAM_FIELDS",
    "ROW_COLS",
    "STATE_FIELDS",
    "gradient_step",
    "plane_fit",
    "step",
]

#: a follower's module: compiled into the entry points generated for it
__hotcold_plugin__ = True

#: fields of the policy parameter record owned by the gradient follower
PARAM_FIELDS = [
    ("gr_window", np.int64),  # N: readings per fit
    ("gr_probe", np.float64),  # ψ: dither about the gradient's bearing [rad]
    ("gr_leg", np.int64),  # L: cycles per dither leg
    ("gr_min_spread_m", np.float64),  # smallest accepted sqrt(λ_min) of the positions [m]
]
#: fields of the policy state record owned by the gradient follower
STATE_FIELDS = [
    ("gr_ring", np.int64),  # next row of the window
    ("gr_rows", np.int64),  # rows stored
    ("gr_gx", np.float64),  # last accepted gradient [dB/m]
    ("gr_gy", np.float64),
    ("gr_a", np.float64),  # its intercept [dBm]
    ("gr_has", np.int64),  # 1 once a fit has been accepted
    ("gr_fits", np.int64),  # fits accepted so far
    ("gr_base_heading", np.float64),  # heading to dither about before the first fit [rad]
    ("gr_legcount", np.int64),  # cycles into the current leg
    ("gr_side", np.int64),  # side of the current leg (+1/-1)
]

ROW_COLS = 3  # window rows [x, y, reading]


@njit(cache=True, nogil=True, error_model="numpy")
def plane_fit(rows: np.ndarray, n: int, min_spread_m: float) -> tuple[bool, float, float, float]:
    """Least-squares plane ``z ≈ a + gx·x + gy·y`` over ``rows[:n]`` (``[x, y, z]``):
    ``(ok, a, gx, gy)``; ``ok`` is false when the positions' smaller standard deviation
    (``sqrt(λ_min)``) is below ``min_spread_m`` or ``n < 3``."""
    if n < 3:
        return False, 0.0, 0.0, 0.0
    mx = my = mz = 0.0
    for i in range(n):
        mx += rows[i, 0]
        my += rows[i, 1]
        mz += rows[i, 2]
    mx /= n
    my /= n
    mz /= n
    sxx = sxy = syy = bx = by = 0.0
    for i in range(n):
        dx = rows[i, 0] - mx
        dy = rows[i, 1] - my
        dz = rows[i, 2] - mz
        sxx += dx * dx
        sxy += dx * dy
        syy += dy * dy
        bx += dx * dz
        by += dy * dz
    half = 0.5 * (sxx + syy) / n
    dev = math.hypot(0.5 * (sxx - syy) / n, sxy / n)
    lam_min = half - dev
    if not lam_min >= min_spread_m * min_spread_m or lam_min <= 0.0:
        return False, 0.0, 0.0, 0.0
    det = sxx * syy - sxy * sxy
    gx = (syy * bx - sxy * by) / det
    gy = (sxx * by - sxy * bx) / det
    return True, mz - gx * mx - gy * my, gx, gy


@njit(cache=True, nogil=True, error_model="numpy")
def gradient_step(
    p,
    s,
    buf: np.ndarray,
    reading: float,
    valid: bool,
    x: float,
    y: float,
    heading: float,
) -> tuple[bool, float, bool, int, int]:
    """Feed one reading and the robot's pose; return the decision tuple
    (``hotcold.policies.decision``)."""
    if s.started == 0:
        s.started = 1
        s.gr_side = 1
        s.gr_base_heading = heading
    n_max = p.gr_window
    rows = buf[: ROW_COLS * n_max].reshape((n_max, ROW_COLS))
    if valid:
        slot = s.gr_ring
        rows[slot, 0] = x
        rows[slot, 1] = y
        rows[slot, 2] = reading
        s.gr_ring = (slot + 1) % n_max
        if s.gr_rows < n_max:
            s.gr_rows += 1
        ok, a, gx, gy = plane_fit(rows, s.gr_rows, p.gr_min_spread_m)
        if ok and (gx != 0.0 or gy != 0.0):
            s.gr_a = a
            s.gr_gx = gx
            s.gr_gy = gy
            s.gr_has = 1
            s.gr_fits += 1
        s.halted = 1 if reading >= p.halt_dbm else 0
    halted = s.halted == 1
    bearing = math.atan2(s.gr_gy, s.gr_gx) if s.gr_has == 1 else s.gr_base_heading
    s.gr_legcount, s.gr_side = next_leg(s.gr_legcount, s.gr_side, p.gr_leg)
    new_heading = bearing + s.gr_side * p.gr_probe
    if halted:
        new_heading = heading
    return not halted, new_heading, halted, WINDOW_UNUSED, NO_INDICATION


class GradientConfig(PolicyConfig):
    """The RSS-gradient follower's options."""

    name: Literal["gradient"] = "gradient"
    window: int = Field(16, ge=3, le=4096, description="readings per plane fit N")
    dither_deg: float = Field(
        30.0,
        gt=0,
        le=90,
        allow_inf_nan=False,
        description="dither ψ about the gradient's bearing [°]",
    )
    dither_leg: int = Field(4, ge=1, le=1000, description="cycles per dither leg L")
    min_spread_m: float = Field(
        0.3,
        gt=0,
        le=1e4,
        allow_inf_nan=False,
        description="smallest accepted std of the positions across the track [m]",
    )

    @model_validator(mode="after")
    def _window_spans_a_period(self) -> GradientConfig:
        if self.window < 2 * self.dither_leg:
            raise ValueError(
                f"window ({self.window}) must be at least 2·dither_leg "
                f"({2 * self.dither_leg}): a fit window must span a whole dither period"
            )
        return self


def pack_gradient(cfg: GradientConfig, link, p: np.ndarray) -> None:
    """Fill the gradient follower's fields of a parameter record."""
    p["gr_window"] = cfg.window
    p["gr_probe"] = math.radians(cfg.dither_deg)
    p["gr_leg"] = cfg.dither_leg
    p["gr_min_spread_m"] = cfg.min_spread_m


@njit(nogil=True, error_model="numpy", inline="always")
def step(p, s, buf, reading, valid, x, y, h, aux, turning):
    """The follower's step (``hotcold.policies.follower``): :func:`gradient_step`."""
    return gradient_step(p, s, buf, reading, valid, x, y, h)


#: compute per robot-cycle relative to Hot-Cold's (measured: about 3x, benchmarks/)
GRADIENT_COST = 4

FOLLOWER = register_follower(
    Follower(
        name="gradient",
        options=GradientConfig,
        step=step,
        param_fields=PARAM_FIELDS,
        state_fields=STATE_FIELDS,
        pack=pack_gradient,
        buffer_size=lambda cfg: ROW_COLS * cfg.window,
        cost=lambda cfg: GRADIENT_COST,
        needs_pose=True,
        summary="climbs a plane fitted to the recent readings over the robot's positions",
    )
)
