"""Adaptive Hot-Cold: Hot-Cold whose window size SWS (and rotation φ) follow the fading it
measures, one robot per call.

The decision itself is Hot-Cold's (``hotcold.policies.hotcold.hotcold_window_step``, the same
window logic and estimator); this module adds two things around it:

σ estimator
    Readings are grouped into blocks of ``M`` (``BLOCK_READINGS``) valid readings. Within a
    block the mean RSS is modelled as linear in time and in the robot's own position from
    odometry, ``z_k = a + b·k + g·(x_k, y_k) + σ·ε_k``: the position term absorbs the change
    of the mean RSS caused by the robot's own motion (whatever its turns and stops), the time
    term the target's. The residual sum of squares of the least-squares fit (rank-aware: a
    robot on a straight line makes ``x``, ``y`` collinear with ``k``) estimates
    ``(M - rank)·σ²``; the mean RSS is not linear, and its curvature along the path adds
    ``E[q²]·K(M)`` with ``K(M) = M(M²-1)(M²-4)/180`` (the squared norm of the quadratic
    orthogonal polynomial over ``M`` points) and ``E[q²] = (10n/ln 10)²·E|v|⁴/(8·d⁴)``, for a
    relative velocity ``v`` (robot step ``s`` from odometry, target step ``t`` assumed) at a
    uniformly random angle to the line of sight, ``E|v|⁴ = (s²+t²)² + 2s²t²``, and the
    distance ``d`` from the block's mean RSS through the link budget. That term is
    subtracted; blocks where ``(s + t)/d`` exceeds ``ad_max_ratio`` (too close for the
    correction to hold) are not used, nor blocks with a lost reading or a mean RSS within
    ``ad_margin``·σ̂ of the sensitivity (there the readings that remain are a truncated
    sample, with less spread than σ). Block estimates are averaged (running mean, then an
    exponential average over ``ad_tau`` blocks). ``docs/adaptive.md`` derives it and gives
    its measured bias.

table and hysteresis
    The parameter record holds a table ``(robot step × σ) → (SWS, φ)`` (from ``hotcold
    tune``). The robot's step is measured from odometry (the last non-zero displacement);
    the σ column changes only once the estimate has passed the midpoint between two
    columns by ``ad_hyst_db``, after ``ad_min_blocks`` blocks, and only between window pairs
    (no window or pair is half filled), so that a window is always reduced with the SWS it
    was filled with.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numba import njit
from pydantic import Field, field_validator

from hotcold.policies import hotcold as _hotcold
from hotcold.policies.adaptive_table import (
    MAX_SIGMAS,
    MAX_SPEEDS,
    AdaptiveEntry,
    check_table,
    default_table,
    pack_table,
)
from hotcold.policies.follower import Follower, register_follower
from hotcold.policies.hotcold import VARIANT_ALGORITHM1, hotcold_window_step

__all__ = [
    "AdaptiveConfig",
    "BLOCK_READINGS",
    "FOLLOWER",
    "MAX_SIGMAS",
    "MAX_SPEEDS",
    "PARAM_FIELDS",
    "STATE_FIELDS",
    "adaptive_step",
    "curvature_norm",
    "estimate_sigma_series",
    "select_column",
    "sigma_add",
    "sigma_value",
    "step",
]

#: a follower's module: compiled into the entry points generated for it
__hotcold_plugin__ = True

#: valid readings per block of the σ estimator
BLOCK_READINGS = 6
LN10 = math.log(10.0)

#: fields of the policy parameter record owned by adaptive Hot-Cold
PARAM_FIELDS = [
    ("ad_nspeed", np.int64),  # rows of the table in use
    ("ad_nsigma", np.int64),  # columns of the table in use
    ("ad_speed", np.float64, (MAX_SPEEDS,)),  # robot step of each row [m/cycle], ascending
    ("ad_sigma", np.float64, (MAX_SIGMAS,)),  # σ of each column [dB], ascending
    ("ad_sws", np.int64, (MAX_SPEEDS, MAX_SIGMAS)),  # SWS per (row, column)
    ("ad_phi", np.float64, (MAX_SPEEDS, MAX_SIGMAS)),  # signed φ [rad] per (row, column)
    ("ad_col0", np.int64),  # column used until the estimate is ready
    ("ad_hyst_db", np.float64),  # hysteresis beyond a midpoint between columns [dB]
    ("ad_tau", np.float64),  # blocks of the exponential average of σ²
    ("ad_min_blocks", np.int64),  # blocks before the first change of column
    ("ad_target_step_m", np.float64),  # the target's step assumed [m/cycle]
    ("ad_max_ratio", np.float64),  # blocks with (s + t)/d above this are not used
    ("ad_floor_dbm", np.float64),  # the receiver's sensitivity [dBm]
    ("ad_margin", np.float64),  # blocks nearer the sensitivity than this many σ are not used
    # the noise-free link budget the σ estimator inverts: RSS at 1 m [dBm], dB per decade
    ("intercept_dbm", np.float64),
    ("slope_db", np.float64),
]
#: fields of the policy state record owned by adaptive Hot-Cold
STATE_FIELDS = [
    ("ad_init", np.int64),  # 1 once the table's first entry is in use
    ("ad_k", np.int64),  # cycles seen by the estimator
    ("ad_n", np.int64),  # valid readings in the current block
    ("ad_k0", np.int64),  # cycle of the block's first reading
    ("ad_x0", np.float64),  # position and reading of the block's first reading
    ("ad_y0", np.float64),
    ("ad_z0", np.float64),
    ("ad_path", np.float64),  # distance driven within the block [m]
    ("ad_px", np.float64),  # position at the last valid reading
    ("ad_py", np.float64),
    ("ad_a", np.float64, (10,)),  # the block's normal equations (upper triangle of 4×4)
    ("ad_g", np.float64, (4,)),  # and right-hand side
    ("ad_zz", np.float64),  # and sum of squared readings (about the first)
    ("ad_var", np.float64),  # estimate of σ² [dB²]
    ("ad_blocks", np.int64),  # blocks used
    ("ad_step", np.float64),  # the robot's step from odometry [m/cycle]
    ("ad_row", np.int64),  # table row and column in use
    ("ad_col", np.int64),
    ("ad_sws_now", np.int64),  # SWS and φ in use
    ("ad_phi_now", np.float64),
    ("ad_switches", np.int64),  # changes of (row, column) so far
]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _tri(i: int, j: int) -> int:
    """Index of element (i, j), i <= j, of a 4×4 upper triangle stored by rows."""
    return i * 4 - (i * (i - 1)) // 2 + (j - i)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def curvature_norm(m: int) -> float:
    """``K(m) = m(m²-1)(m²-4)/180``: the squared norm of the quadratic orthogonal polynomial
    over ``m`` equally spaced points (what a unit ``k²`` leaves after a straight-line fit)."""
    return m * (m * m - 1.0) * (m * m - 4.0) / 180.0


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _block_rss(s) -> tuple[float, int]:
    """Residual sum of squares and rank of the block's fit on (1, k, x, y): a Cholesky
    factorisation of the normal equations that leaves out dependent columns."""
    a = s.ad_a
    g = s.ad_g
    low = np.zeros((4, 4))
    keep = np.zeros(4, dtype=np.bool_)
    y = np.zeros(4)
    rank = 0
    explained = 0.0
    for j in range(4):
        diag = a[_tri(j, j)]
        d = diag
        for m in range(j):
            if keep[m]:
                d -= low[j, m] * low[j, m]
        if diag <= 0.0 or d <= 1e-9 * diag:
            continue
        keep[j] = True
        rank += 1
        ljj = math.sqrt(d)
        low[j, j] = ljj
        for i in range(j + 1, 4):
            v = a[_tri(j, i)]
            for m in range(j):
                if keep[m]:
                    v -= low[i, m] * low[j, m]
            low[i, j] = v / ljj
        v = g[j]
        for m in range(j):
            if keep[m]:
                v -= low[j, m] * y[m]
        y[j] = v / ljj
        explained += y[j] * y[j]
    return s.ad_zz - explained, rank


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def sigma_add(p, s, reading: float, valid: bool, x: float, y: float) -> None:
    """Feed one cycle (its reading, whether valid, the robot's position [m]) to the σ
    estimator in the state record ``s`` (parameters ``p``: the link budget and ``ad_*``)."""
    k = s.ad_k
    s.ad_k = k + 1
    if not valid:
        return
    if s.ad_n > 0:
        dx = x - s.ad_px
        dy = y - s.ad_py
        moved = math.sqrt(dx * dx + dy * dy)
        if moved > 1e-9:
            s.ad_step = moved
        s.ad_path += moved
    else:
        s.ad_k0 = k
        s.ad_x0 = x
        s.ad_y0 = y
        s.ad_z0 = reading
        s.ad_path = 0.0
        s.ad_zz = 0.0
        for i in range(10):
            s.ad_a[i] = 0.0
        for i in range(4):
            s.ad_g[i] = 0.0
    s.ad_px = x
    s.ad_py = y
    f1 = float(k - s.ad_k0)
    f2 = x - s.ad_x0
    f3 = y - s.ad_y0
    z = reading - s.ad_z0
    a = s.ad_a
    a[0] += 1.0
    a[1] += f1
    a[2] += f2
    a[3] += f3
    a[4] += f1 * f1
    a[5] += f1 * f2
    a[6] += f1 * f3
    a[7] += f2 * f2
    a[8] += f2 * f3
    a[9] += f3 * f3
    g = s.ad_g
    g[0] += z
    g[1] += f1 * z
    g[2] += f2 * z
    g[3] += f3 * z
    s.ad_zz += z * z
    s.ad_n += 1
    if s.ad_n < BLOCK_READINGS:
        return
    n = s.ad_n
    s.ad_n = 0
    rss, rank = _block_rss(s)
    dof = n - rank
    span = float(k - s.ad_k0)
    if dof < 1 or span + 1.0 != n:  # a reading of the block was lost
        return
    level = s.ad_z0 + g[0] / n  # the block's mean reading [dBm]
    if level - p.ad_floor_dbm < p.ad_margin * max(sigma_value(s), 1.0):
        return  # near the sensitivity the readings that remain are a truncated sample
    dist = 10.0 ** ((p.intercept_dbm - level) / p.slope_db)
    step = s.ad_path / span if span > 0 else 0.0  # robot displacement per cycle
    t = p.ad_target_step_m
    if dist <= 0.0 or (step + t) / dist > p.ad_max_ratio:
        return
    v4 = (step * step + t * t) ** 2 + 2.0 * step * step * t * t
    grad = p.slope_db / LN10
    bias = grad * grad * v4 / (8.0 * dist**4) * curvature_norm(n)
    if rank > 2:  # position columns beyond the straight line absorb part of the curvature
        bias *= (n - rank) / (n - 2.0)
    est = (rss - bias) / dof
    blocks = s.ad_blocks + 1
    s.ad_blocks = blocks
    alpha = max(1.0 / blocks, 1.0 / p.ad_tau)
    s.ad_var += alpha * (est - s.ad_var)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def sigma_value(s) -> float:
    """The current estimate of σ [dB] (0 while the variance estimate is not positive)."""
    return math.sqrt(s.ad_var) if s.ad_var > 0.0 else 0.0


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def select_column(p, col: int, sigma: float) -> int:
    """The table column for estimate ``sigma`` [dB] when column ``col`` is in use: the
    nearest column, but only once ``sigma`` is ``ad_hyst_db`` past the midpoint between
    ``col`` and its neighbour on that side (otherwise ``col``)."""
    n = p.ad_nsigma
    best = 0
    for j in range(1, n):
        if abs(p.ad_sigma[j] - sigma) < abs(p.ad_sigma[best] - sigma):
            best = j
    h = p.ad_hyst_db
    if best > col and sigma > 0.5 * (p.ad_sigma[col] + p.ad_sigma[col + 1]) + h:
        return best
    if best < col and sigma < 0.5 * (p.ad_sigma[col - 1] + p.ad_sigma[col]) - h:
        return best
    return col


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _nearest_row(p, step: float) -> int:
    best = 0
    for i in range(1, p.ad_nspeed):
        if abs(p.ad_speed[i] - step) < abs(p.ad_speed[best] - step):
            best = i
    return best


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _between_pairs(p, s) -> bool:
    if s.count != 0:
        return False
    if p.variant == VARIANT_ALGORITHM1:
        return s.pair == 0
    return s.slot == 0


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def adaptive_step(
    p,
    s,
    window: np.ndarray,
    reading: float,
    valid: bool,
    x: float,
    y: float,
    heading: float,
    turning: bool,
):
    """Feed one reading [dBm] and the robot's position [m] to one robot; return the
    decision tuple of ``hotcold.policies.decision`` (Hot-Cold's, with the SWS and φ of the
    table entry in use)."""
    if s.ad_init == 0:
        s.ad_init = 1
        s.ad_col = p.ad_col0
        s.ad_row = 0
        s.ad_sws_now = p.ad_sws[0, p.ad_col0]
        s.ad_phi_now = p.ad_phi[0, p.ad_col0]
    sigma_add(p, s, reading, valid, x, y)
    if valid and _between_pairs(p, s):
        row = _nearest_row(p, s.ad_step) if s.ad_step > 0.0 else s.ad_row
        col = s.ad_col
        if s.ad_blocks >= p.ad_min_blocks:
            col = select_column(p, col, sigma_value(s))
        if row != s.ad_row or col != s.ad_col:
            s.ad_row = row
            s.ad_col = col
            s.ad_sws_now = p.ad_sws[row, col]
            s.ad_phi_now = p.ad_phi[row, col]
            s.ad_switches += 1
    return hotcold_window_step(
        p, s, window, reading, valid, heading, turning, s.ad_sws_now, s.ad_phi_now
    )


@njit(cache=True, nogil=True, error_model="numpy")
def estimate_sigma_series(
    p, s, readings: np.ndarray, x: np.ndarray, y: np.ndarray, out: np.ndarray
) -> None:
    """Run the σ estimator alone over one robot's cycles (NaN readings are missing);
    ``out[k]``: the estimate after cycle ``k`` [dB]."""
    for k in range(readings.shape[0]):
        z = readings[k]
        sigma_add(p, s, z, not np.isnan(z), x[k], y[k])
        out[k] = sigma_value(s)


class AdaptiveConfig(_hotcold.HotColdConfig):
    """Adaptive Hot-Cold's options: Hot-Cold's, and how it picks SWS and φ as it runs."""

    name: Literal["adaptive"] = "adaptive"  # type: ignore[assignment]
    table: tuple[AdaptiveEntry, ...] | None = Field(
        None,
        description="the (robot step, sigma) -> (SWS, phi) table; None = the package's "
        "(hotcold.policies.adaptive_table.default_table); load a hotcold tune file with "
        "hotcold.policies.adaptive_table.load_table",
    )
    hysteresis_db: float = Field(
        0.3,
        ge=0,
        le=50,
        allow_inf_nan=False,
        description="the sigma estimate must pass a midpoint between two table columns by "
        "this much before the column changes [dB]",
    )
    tau: float = Field(
        50.0,
        ge=1,
        le=1e6,
        allow_inf_nan=False,
        description="blocks of 6 readings the sigma estimate averages over",
    )
    min_blocks: int = Field(10, ge=0, le=1_000_000, description="blocks before the first change")
    initial_sigma_db: float = Field(
        2.0,
        ge=0,
        le=50,
        allow_inf_nan=False,
        description="the table column used until the estimate is ready [dB]",
    )
    target_step_m: float = Field(
        0.0,
        ge=0,
        le=1000,
        allow_inf_nan=False,
        description="the target's step assumed by the sigma estimator [m/cycle]",
    )
    max_ratio: float = Field(
        0.4,
        gt=0,
        le=100,
        allow_inf_nan=False,
        description="blocks where (robot step + target step) / distance exceeds this are "
        "not used by the sigma estimator",
    )
    margin: float = Field(
        2.0,
        ge=0,
        le=100,
        allow_inf_nan=False,
        description="blocks whose mean RSS is within this many sigma of the receiver "
        "sensitivity are not used by the sigma estimator",
    )

    @field_validator("table")
    @classmethod
    def _table_ok(cls, v: tuple[AdaptiveEntry, ...] | None) -> tuple[AdaptiveEntry, ...] | None:
        return None if v is None else check_table(v)

    def entries(self) -> tuple[AdaptiveEntry, ...]:
        """The table in use: ``table`` or the package's."""
        return default_table() if self.table is None else self.table


def pack_adaptive(cfg: AdaptiveConfig, link, p: np.ndarray) -> None:
    """Fill Hot-Cold's and adaptive Hot-Cold's fields of a parameter record."""
    _hotcold.pack_hotcold(cfg, link, p)
    sign = 1.0 if cfg.rotation == "ccw" else -1.0
    pack_table(cfg.entries(), p, sign, cfg.initial_sigma_db)
    p["ad_hyst_db"] = cfg.hysteresis_db
    p["ad_tau"] = cfg.tau
    p["ad_min_blocks"] = cfg.min_blocks
    p["ad_target_step_m"] = cfg.target_step_m
    p["ad_max_ratio"] = cfg.max_ratio
    p["ad_floor_dbm"] = link.sensitivity_dbm
    p["ad_margin"] = cfg.margin
    p["intercept_dbm"] = link.intercept_dbm
    p["slope_db"] = link.slope_db


@njit(nogil=True, error_model="numpy", inline="always")
def step(p, s, buf, reading, valid, x, y, h, aux, turning):
    """The follower's step (``hotcold.policies.follower``): :func:`adaptive_step`."""
    return adaptive_step(p, s, buf, reading, valid, x, y, h, turning)


FOLLOWER = register_follower(
    Follower(
        name="adaptive",
        options=AdaptiveConfig,
        step=step,
        param_fields=_hotcold.FOLLOWER.param_fields + PARAM_FIELDS,
        state_fields=_hotcold.FOLLOWER.state_fields + STATE_FIELDS,
        pack=pack_adaptive,
        buffer_size=lambda cfg: (
            max(cfg.sws, max(e.sws for e in cfg.entries())) + _hotcold.window_memory(cfg)
        ),
        cost=lambda cfg: 1,
        needs_pose=True,
        summary="Hot-Cold choosing SWS and φ from a tuned table by the fading it measures",
    )
)
