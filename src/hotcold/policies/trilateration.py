"""Trilateration-based following: the paper's baseline (section 2.4, eq. 1).

Each valid reading is turned into a distance with the noise-free link budget,
``d = 10^((A - RSS) / (10·n))``, and stored as an anchor together with the robot's own
position at that cycle. From the last K anchors (x_i, y_i, d_i), subtracting the equation of
the newest anchor k from the others linearises the circles
(X - x_i)² + (Y - y_i)² = d_i² into ``A·p = b`` with::

    A_i = [2(x_i - x_k), 2(y_i - y_k)]
    b_i = x_i² - x_k² + y_i² - y_k² - d_i² + d_k²

and the target estimate is the linear least-squares solution (eq. 1)
``p̂ = (AᵀA)⁻¹ Aᵀ b``. A fix whose ``AᵀA`` is ill-conditioned (collinear anchors) is
discarded and the previous estimate is kept.

Range constraint (on by default): the fix is moved along its bearing from the robot to the
newest measured distance ``d_k``, so the estimate is never farther than the newest reading
says. The target keeps moving while the anchors are collected, so without fading the circles
still disagree slightly, and over a short baseline the least-squares point can land tens or
hundreds of metres away; its bearing is far more reliable than its range.

Probing motion: a robot heading straight at its estimate would lay its anchors on a line,
which makes ``AᵀA`` singular. The robot therefore zig-zags: it heads at the bearing of the
estimate offset by ±ψ (ψ = 40° by default), switching sides every L cycles (L = 2). With
K = 3 anchors (the minimum for a 2-D fix, and the shortest time for the target to move
while they are collected) every second window of three positions spans a corner of the
zig-zag; the others are collinear, fail the conditioning test and keep the previous
estimate. The zig-zag flips the heading by 2ψ = 80°, under the 90° that the default motion
model steers while driving, so probing costs no standing turns. Before the first fix the
zig-zag runs around the starting heading. Halting uses the same rule as Hot-Cold (a reading
at or above the halt threshold); a missing reading adds no anchor and the robot keeps
heading for its estimate, until the signal-loss rule of ``hotcold.policies.core`` takes over.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hotcold.layout import (
    PF_HALT_DBM,
    PF_INTERCEPT,
    PF_PROBE,
    PF_SLOPE,
    PI_ANCHORS,
    PI_LEG,
    PI_RANGE_CLAMP,
    SF_BASE_HEADING,
    SF_EST_X,
    SF_EST_Y,
    SI_HALTED,
    SI_HAS_EST,
    SI_LEGCOUNT,
    SI_NANCH,
    SI_RING,
    SI_SIGN,
    SI_STARTED,
)

__all__ = ["lls_fix", "trilateration_step"]


@njit(cache=True, nogil=True, error_model="numpy")
def lls_fix(anchors: np.ndarray, n: int, newest: int) -> tuple[bool, float, float]:
    """Least-squares position from ``n`` anchors stored as rows ``[x, y, d]`` (eq. 1).

    Returns ``(ok, x, y)``; ``ok`` is false when the anchors are (nearly) collinear.
    """
    xk = anchors[newest, 0]
    yk = anchors[newest, 1]
    dk = anchors[newest, 2]
    a11 = a12 = a22 = b1 = b2 = 0.0
    for i in range(n):
        if i == newest:
            continue
        xi = anchors[i, 0]
        yi = anchors[i, 1]
        di = anchors[i, 2]
        ax = 2.0 * (xi - xk)
        ay = 2.0 * (yi - yk)
        bi = xi * xi - xk * xk + yi * yi - yk * yk - di * di + dk * dk
        a11 += ax * ax
        a12 += ax * ay
        a22 += ay * ay
        b1 += ax * bi
        b2 += ay * bi
    det = a11 * a22 - a12 * a12
    trace = a11 + a22
    if trace <= 0.0 or det <= 1e-6 * trace * trace:
        return False, 0.0, 0.0
    return True, (a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _on_range(ex: float, ey: float, x: float, y: float, d: float) -> tuple[bool, float, float]:
    """The point at distance ``d`` from ``(x, y)`` along the bearing of ``(ex, ey)``."""
    dx = ex - x
    dy = ey - y
    norm = math.hypot(dx, dy)
    if norm <= 0.0:
        return False, 0.0, 0.0
    return True, x + d * dx / norm, y + d * dy / norm


@njit(cache=True, nogil=True, error_model="numpy")
def trilateration_step(
    params_f: np.ndarray,
    params_i: np.ndarray,
    state_f: np.ndarray,
    state_i: np.ndarray,
    buf: np.ndarray,
    reading: float,
    valid: bool,
    x: float,
    y: float,
    heading: float,
) -> tuple[bool, float, bool]:
    """Feed one reading and the robot's pose; return ``(move, new_heading, halted)``."""
    k_max = params_i[PI_ANCHORS]
    anchors = buf[: 3 * k_max].reshape((k_max, 3))
    if state_i[SI_STARTED] == 0:
        state_i[SI_STARTED] = 1
        state_i[SI_SIGN] = 1
        state_f[SF_BASE_HEADING] = heading
    if valid:
        halted = reading >= params_f[PF_HALT_DBM]
        slot = state_i[SI_RING]
        anchors[slot, 0] = x
        anchors[slot, 1] = y
        anchors[slot, 2] = 10.0 ** ((params_f[PF_INTERCEPT] - reading) / params_f[PF_SLOPE])
        state_i[SI_RING] = (slot + 1) % k_max
        if state_i[SI_NANCH] < k_max:
            state_i[SI_NANCH] += 1
        if state_i[SI_NANCH] >= 3:
            ok, ex, ey = lls_fix(anchors, state_i[SI_NANCH], slot)
            if ok and params_i[PI_RANGE_CLAMP] == 1:
                ok, ex, ey = _on_range(ex, ey, x, y, anchors[slot, 2])
            if ok:
                state_f[SF_EST_X] = ex
                state_f[SF_EST_Y] = ey
                state_i[SI_HAS_EST] = 1
        state_i[SI_HALTED] = 1 if halted else 0
    else:
        halted = state_i[SI_HALTED] == 1
    state_i[SI_LEGCOUNT] += 1
    if state_i[SI_LEGCOUNT] >= params_i[PI_LEG]:
        state_i[SI_LEGCOUNT] = 0
        state_i[SI_SIGN] = -state_i[SI_SIGN]
    if state_i[SI_HAS_EST] == 1:
        bearing = math.atan2(state_f[SF_EST_Y] - y, state_f[SF_EST_X] - x)
    else:
        bearing = state_f[SF_BASE_HEADING]
    return not halted, bearing + state_i[SI_SIGN] * params_f[PF_PROBE], halted
