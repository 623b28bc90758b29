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

from hotcold.policies.decision import NO_INDICATION, WINDOW_UNUSED
from hotcold.radio import rss_distance

__all__ = ["PARAM_FIELDS", "STATE_FIELDS", "lls_fix", "trilateration_step"]

#: fields of the policy parameter record owned by trilateration
PARAM_FIELDS = [
    ("intercept_dbm", np.float64),  # the noise-free link budget it inverts: RSS at 1 m
    ("slope_db", np.float64),  # and dB per decade (10·n)
    ("probe", np.float64),  # zig-zag offset from the estimate's bearing [rad]
    ("anchors", np.int64),  # anchors used in a fix (K)
    ("leg", np.int64),  # cycles per probing leg (L)
    ("range_clamp", np.int64),  # 1: put the fix at the newest measured range
]
#: fields of the policy state record owned by trilateration
STATE_FIELDS = [
    ("est_x", np.float64),  # target estimate [m]
    ("est_y", np.float64),
    ("base_heading", np.float64),  # heading to zig-zag around before the first fix
    ("ring", np.int64),  # next anchor slot
    ("nanch", np.int64),  # anchors stored
    ("legcount", np.int64),  # cycles into the current leg
    ("side", np.int64),  # side of the current leg (+1/-1)
    ("has_est", np.int64),  # 1 once an estimate exists
]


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


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def trilateration_step(
    p, s, buf: np.ndarray, reading: float, valid: bool, x: float, y: float, heading: float
):
    """Feed one reading and the robot's pose; return the decision tuple
    (``hotcold.policies.decision``)."""
    k_max = p.anchors
    anchors = buf[: 3 * k_max].reshape((k_max, 3))
    if s.started == 0:
        s.started = 1
        s.side = 1
        s.base_heading = heading
    if valid:
        halted = reading >= p.halt_dbm
        slot = s.ring
        anchors[slot, 0] = x
        anchors[slot, 1] = y
        anchors[slot, 2] = rss_distance(p.intercept_dbm, p.slope_db, reading)
        s.ring = (slot + 1) % k_max
        if s.nanch < k_max:
            s.nanch += 1
        if s.nanch >= 3:
            ok, ex, ey = lls_fix(anchors, s.nanch, slot)
            if ok and p.range_clamp == 1:
                ok, ex, ey = _on_range(ex, ey, x, y, anchors[slot, 2])
            if ok:
                s.est_x = ex
                s.est_y = ey
                s.has_est = 1
        s.halted = 1 if halted else 0
    else:
        halted = s.halted == 1
    s.legcount += 1
    if s.legcount >= p.leg:
        s.legcount = 0
        s.side = -s.side
    bearing = math.atan2(s.est_y - y, s.est_x - x) if s.has_est == 1 else s.base_heading
    return not halted, bearing + s.side * p.probe, halted, WINDOW_UNUSED, NO_INDICATION
