"""Trilateration-based following: the paper's baseline (section 2.4, eq. 1), three designs.

Notation: the robot is at ``r_i = (x_i, y_i)`` when it takes reading ``z_i`` [dBm] at cycle
``t_i``; the noise-free link budget is ``h(d) = A - s·log10(d)`` (``A``: RSS at 1 m,
``s = 10·n``), so a reading inverts to the distance ``d_i = 10^((A - z_i) / s)``. Policies
see only their readings and the robot's own pose, never the true distance. All three designs
halt by the rule of Hot-Cold: a reading at or above the halt threshold.

eq. 1 (linear least squares, ``lls_fix``)
    From anchors ``(x_i, y_i, d_i)``, subtracting the circle of the newest anchor ``k`` from
    the others linearises ``(X - x_i)² + (Y - y_i)² = d_i²`` into ``A·p = b`` with::

        A_i = [2(x_i - x_k), 2(y_i - y_k)]
        b_i = x_i² - x_k² + y_i² - y_k² - d_i² + d_k²

    and ``p̂ = (AᵀA)⁻¹ Aᵀ b``. A fix whose ``AᵀA`` is ill-conditioned (collinear anchors)
    is refused. The *range constraint* moves a fix along its bearing from the robot to the
    newest measured distance ``d_k`` (``_on_range``): its bearing is far more reliable than
    its range when the anchors span a short baseline.

``moving_lsq`` (default; one antenna, one reading per broadcast)
    One antenna collects its anchors one per cycle while the target walks on, so a static
    fix from circles taken at different times cannot agree even without fading. This design
    makes the target's motion part of the model: the unknowns are the target's position
    ``p`` and velocity ``v`` [m/cycle] now (cycle ``t``), the target was at ``p + v·τ_i``
    (``τ_i = t_i - t``) when reading ``i`` was taken, and the fit minimises, over the last
    W readings, ::

        J(p, v) = Σ_i (z_i - h(|p + v·τ_i - r_i|))² / σ_f²
                  + |p - p̂|² / σ_p² + |v - v̂|² / σ_v²

    by Gauss-Newton (``moving_fix``), starting from the prediction ``p̂ = p_prev +
    v_prev·(t - t_prev)``, ``v̂ = v_prev``. The residuals are in dB: with log-normal
    shadowing the reading, not the inverted distance, carries Gaussian noise, so this is the
    maximum-likelihood fit, and a deep fade is not blown up into a range outlier by the
    exponential inversion. The prior terms (``σ_p``, ``σ_v``) keep the fit defined when the
    window alone is degenerate (a halted robot takes all its readings at one point); by
    default they are weak (100 m, 10 m/cycle): the prior's centre comes from fits of the same
    readings, so a strong prior counts them twice and holds on to a wrong prediction.
    Outliers: a reading whose innovation ``z - h(|p̂ - r|)`` exceeds the gate
    (``gate_db``; off by default) is not stored and the prediction stands; after
    ``MAX_REJECTS`` rejections in a row the model, not the readings, is taken to be wrong and
    every reading is used until one passes the gate.

    Starts: Gauss-Newton finds the minimum of the basin it starts in, and the prediction's
    basin can be the wrong one (the mirror image across the robot's track, or a target that
    has stopped while the fit still extrapolates its walk). Every fit therefore also starts
    from a fresh fix, eq. 1 on the window's anchors as if the target stood still,
    range-constrained to the newest reading, with ``v = 0`` (and no prior), and keeps the
    solution with the smaller sum of squared dB residuals. The first estimate is that fresh
    fix, as soon as three anchors are not collinear.

    Probing only as much as the geometry needs: the Gauss-Newton normal matrix of the data
    alone, ``N = JᵀJ / σ_f²`` (4×4), gives the Cramér-Rao standard deviation of the target's
    position across the line of sight, ``σ_⊥ = sqrt(uᵀ N⁻¹ u)`` (u: the unit vector across
    the bearing, in the position block). While ``σ_⊥`` exceeds ``probe_std_m`` the robot
    zig-zags at ±ψ about the bearing (sides switching every L cycles); otherwise it heads
    straight for the target's predicted position ``lead_cycles`` cycles ahead. A probing
    command turns by at most 2ψ from the current heading (ψ = 30° by default: 60°, within the
    90° the default robot steers while driving, so probing costs no standing turns). Before the
    first estimate it zig-zags about its starting heading. The velocity is capped at
    ``max_speed`` (a plausible walker's top speed): without the cap, under fading, an
    estimate "fleeing" at the robot's own speed is consistent with growing ranges and the
    robot chases it away.

``static_lls`` (the previous default, kept for comparison)
    eq. 1 over the last K anchors (``anchors``), optionally range-constrained; a fix
    from collinear anchors is discarded and the previous estimate kept. The robot zig-zags
    permanently at ±ψ about the estimate's bearing, switching sides every L cycles.

``three_probe`` (three antennas: three readings per broadcast)
    What the published simulator's source hints at: the robot carries antenna 0 at its
    centre and antennas 1 and 2 one probe spacing from it and from each other (an equilateral
    triangle pointing along the heading; the simulator places them, see
    ``hotcold.sim.kernel``). Every broadcast gives three simultaneous anchors, so eq. 1
    needs no motion model and no probing: the fix (range-constrained to antenna 0's range
    when ``range_clamp``) is taken afresh every broadcast with all three readings and the
    robot heads straight for it. Antenna 0's reading is the one every other policy gets.

A missing reading adds no anchor and the robot keeps heading for its estimate (the moving
design for its prediction), until the signal-loss rule of ``hotcold.policies.core`` takes
over.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numba import njit
from pydantic import Field

from hotcold.policies.decision import NO_INDICATION, WINDOW_UNUSED
from hotcold.policies.follower import Follower, PolicyConfig, register_follower
from hotcold.policies.mechanics import next_leg
from hotcold.radio import rss_distance
from hotcold.registry import TRILATERATION_DESIGNS

TRI_STATIC_LLS = TRILATERATION_DESIGNS["static_lls"]
TRI_THREE_PROBE = TRILATERATION_DESIGNS["three_probe"]

#: fields of the policy parameter record owned by trilateration
PARAM_FIELDS = [
    ("design", np.int64),  # TRILATERATION_DESIGNS code
    ("intercept_dbm", np.float64),  # the noise-free link budget it inverts: RSS at 1 m
    ("slope_db", np.float64),  # and dB per decade (10·n)
    ("probe", np.float64),  # zig-zag offset ψ from the bearing [rad]
    ("leg", np.int64),  # cycles per zig-zag leg (L)
    ("anchors", np.int64),  # static_lls: anchors per fix (K)
    ("range_clamp", np.int64),  # static_lls, three_probe: 1 = fix on the newest range
    ("window", np.int64),  # moving_lsq: readings per fit (W)
    ("fit_sigma_db", np.float64),  # moving_lsq: fading σ the fit assumes [dB]
    ("prior_m", np.float64),  # moving_lsq: std of the predicted position [m]
    ("prior_v", np.float64),  # moving_lsq: std of the predicted velocity [m/cycle]
    ("gate_db", np.float64),  # moving_lsq: innovation gate [dB]; 0 = off
    ("probe_std_m", np.float64),  # moving_lsq: zig-zag while the lateral std exceeds this
    ("lead_cycles", np.float64),  # moving_lsq: aim at the prediction this many cycles on
    ("max_speed", np.float64),  # moving_lsq: largest target speed accepted [m/cycle]
]
#: fields of the policy state record owned by trilateration
STATE_FIELDS = [
    ("est_x", np.float64),  # target estimate [m]
    ("est_y", np.float64),
    ("est_vx", np.float64),  # moving_lsq: target velocity estimate [m/cycle]
    ("est_vy", np.float64),
    ("base_heading", np.float64),  # heading to zig-zag around before the first fix
    ("ring", np.int64),  # next anchor slot
    ("nanch", np.int64),  # anchors stored
    ("legcount", np.int64),  # cycles into the current leg
    ("side", np.int64),  # side of the current leg (+1/-1)
    ("has_est", np.int64),  # 1 once an estimate exists
    ("clock", np.int64),  # moving_lsq: cycles seen (one per broadcast, read or missed)
    ("est_t", np.int64),  # moving_lsq: the cycle the estimate refers to
    ("rejects", np.int64),  # moving_lsq: readings the gate rejected in a row
]

__all__ = [
    "FOLLOWER",
    "PARAM_FIELDS",
    "STATE_FIELDS",
    "TrilaterationConfig",
    "lateral_std",
    "lls_fix",
    "moving_fix",
    "step",
    "trilateration_step",
]

#: a follower's module: compiled into the entry points generated for it
__hotcold_plugin__ = True

LN10 = math.log(10.0)
GN_ITERATIONS = 6  # Gauss-Newton iterations per fit
MAX_REJECTS = 2  # readings the gate may reject in a row; the next one is used regardless
MIN_RANGE_M = 0.1  # the model is evaluated no closer than this to an anchor
MAX_STEP_M = 20.0  # largest position change one Gauss-Newton iteration may make
ANCHOR_COLS = 4  # moving design's window rows: [x, y, reading, cycle]
AUX_SIZE = 6  # extra antennas of a three-antenna robot: [x1, y1, z1, x2, y2, z2]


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
def _solve(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> bool:
    """Solve the small symmetric system ``a·out = b`` by Gaussian elimination with partial
    pivoting, on copies; false when ``a`` is (numerically) singular."""
    n = b.shape[0]
    m = np.empty((n, n + 1))
    scale = 0.0
    for i in range(n):
        for j in range(n):
            m[i, j] = a[i, j]
            scale = max(scale, abs(a[i, j]))
        m[i, n] = b[i]
    if scale <= 0.0:
        return False
    for c in range(n):
        p = c
        for i in range(c + 1, n):
            if abs(m[i, c]) > abs(m[p, c]):
                p = i
        if abs(m[p, c]) <= 1e-12 * scale:
            return False
        if p != c:
            for j in range(n + 1):
                m[c, j], m[p, j] = m[p, j], m[c, j]
        for i in range(c + 1, n):
            f = m[i, c] / m[c, c]
            for j in range(c, n + 1):
                m[i, j] -= f * m[c, j]
    for i in range(n - 1, -1, -1):
        acc = m[i, n]
        for j in range(i + 1, n):
            acc -= m[i, j] * out[j]
        out[i] = acc / m[i, i]
    return True


@njit(cache=True, nogil=True, error_model="numpy")
def moving_fix(
    window: np.ndarray,
    n: int,
    t_now: float,
    intercept: float,
    slope: float,
    sigma_db: float,
    prior_m: float,
    prior_v: float,
    guess: np.ndarray,
) -> bool:
    """Gauss-Newton fit of the target's position and velocity (module docstring).

    ``window[:n]`` rows are ``[x, y, reading, cycle]``; ``guess`` = ``[px, py, vx, vy]`` is
    the prediction for cycle ``t_now`` on entry (also the prior's centre) and the fit on
    return. Returns false when a normal matrix was singular (``guess`` is then partly
    updated and should be discarded).
    """
    k = slope / LN10
    w = 1.0 / (sigma_db * sigma_db)
    wp = 1.0 / (prior_m * prior_m)
    wv = 1.0 / (prior_v * prior_v)
    centre = guess.copy()
    a = np.empty((4, 4))
    g = np.empty(4)
    step = np.empty(4)
    for _ in range(GN_ITERATIONS):
        a[:] = 0.0
        g[:] = 0.0
        for i in range(n):
            tau = window[i, 3] - t_now
            qx = guess[0] + guess[2] * tau - window[i, 0]
            qy = guess[1] + guess[3] * tau - window[i, 1]
            rho2 = max(qx * qx + qy * qy, MIN_RANGE_M * MIN_RANGE_M)
            resid = window[i, 2] - (intercept - 0.5 * k * math.log(rho2))
            jx = -k * qx / rho2  # ∂h/∂px
            jy = -k * qy / rho2  # ∂h/∂py
            row = (jx, jy, tau * jx, tau * jy)
            for r in range(4):
                g[r] += w * row[r] * resid
                for c in range(4):
                    a[r, c] += w * row[r] * row[c]
        for r in range(4):
            wr = wp if r < 2 else wv
            a[r, r] += wr
            g[r] += wr * (centre[r] - guess[r])
        if not _solve(a, g, step):
            return False
        norm = math.hypot(step[0], step[1])
        f = 1.0 if norm <= MAX_STEP_M else MAX_STEP_M / norm
        for r in range(4):
            guess[r] += f * step[r]
        if norm < 1e-6:
            break
    return True


@njit(cache=True, nogil=True, error_model="numpy")
def fit_cost(
    window: np.ndarray,
    n: int,
    t_now: float,
    intercept: float,
    slope: float,
    est: np.ndarray,
) -> float:
    """Sum of squared dB residuals of ``est = [px, py, vx, vy]`` over ``window[:n]``."""
    k = slope / LN10
    total = 0.0
    for i in range(n):
        tau = window[i, 3] - t_now
        qx = est[0] + est[2] * tau - window[i, 0]
        qy = est[1] + est[3] * tau - window[i, 1]
        rho2 = max(qx * qx + qy * qy, MIN_RANGE_M * MIN_RANGE_M)
        r = window[i, 2] - (intercept - 0.5 * k * math.log(rho2))
        total += r * r
    return total


@njit(cache=True, nogil=True, error_model="numpy")
def lateral_std(
    window: np.ndarray,
    n: int,
    t_now: float,
    slope: float,
    sigma_db: float,
    est: np.ndarray,
    ux: float,
    uy: float,
) -> float:
    """Cramér-Rao std [m] of the position estimate along ``(ux, uy)`` from the window's
    data alone (no prior): ``sqrt(uᵀ N⁻¹ u)``; infinite when ``N`` is singular."""
    k = slope / LN10
    w = 1.0 / (sigma_db * sigma_db)
    a = np.zeros((4, 4))
    for i in range(n):
        tau = window[i, 3] - t_now
        qx = est[0] + est[2] * tau - window[i, 0]
        qy = est[1] + est[3] * tau - window[i, 1]
        rho2 = max(qx * qx + qy * qy, MIN_RANGE_M * MIN_RANGE_M)
        jx = -k * qx / rho2
        jy = -k * qy / rho2
        row = (jx, jy, tau * jx, tau * jy)
        for r in range(4):
            for c in range(4):
                a[r, c] += w * row[r] * row[c]
    u = np.array([ux, uy, 0.0, 0.0])
    x = np.empty(4)
    if not _solve(a, u, x):
        return math.inf
    var = ux * x[0] + uy * x[1]
    return math.sqrt(var) if var > 0.0 else math.inf


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _zigzag_sign(p, s) -> float:
    """Advance the probing leg counter; the side (+1/-1) of the current leg."""
    s.legcount, s.side = next_leg(s.legcount, s.side, p.leg)
    return float(s.side)


@njit(cache=True, nogil=True, error_model="numpy")
def _static_lls_step(
    p,
    s,
    buf: np.ndarray,
    reading: float,
    valid: bool,
    x: float,
    y: float,
) -> float:
    """``static_lls``: store the anchor, refit by eq. 1; return the commanded heading."""
    k_max = p.anchors
    anchors = buf[: 3 * k_max].reshape((k_max, 3))
    if valid:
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
    sign = _zigzag_sign(p, s)
    bearing = math.atan2(s.est_y - y, s.est_x - x) if s.has_est == 1 else s.base_heading
    return bearing + sign * p.probe


@njit(cache=True, nogil=True, error_model="numpy")
def _three_probe_step(
    p,
    s,
    reading: float,
    valid: bool,
    x: float,
    y: float,
    aux: np.ndarray,
) -> float:
    """``three_probe``: eq. 1 on the three simultaneous readings; head for the fix.

    ``aux = [x1, y1, z1, x2, y2, z2]``: positions and readings of antennas 1 and 2
    (NaN: missing). Without all three readings the previous fix stands.
    """
    if valid and aux.shape[0] >= 6 and not (np.isnan(aux[2]) or np.isnan(aux[5])):
        anchors = np.empty((3, 3))
        anchors[0, 0] = aux[0]
        anchors[0, 1] = aux[1]
        anchors[0, 2] = rss_distance(p.intercept_dbm, p.slope_db, aux[2])
        anchors[1, 0] = aux[3]
        anchors[1, 1] = aux[4]
        anchors[1, 2] = rss_distance(p.intercept_dbm, p.slope_db, aux[5])
        anchors[2, 0] = x
        anchors[2, 1] = y
        anchors[2, 2] = rss_distance(p.intercept_dbm, p.slope_db, reading)
        ok, ex, ey = lls_fix(anchors, 3, 2)
        if ok and p.range_clamp == 1:
            ok, ex, ey = _on_range(ex, ey, x, y, anchors[2, 2])
        if ok:
            s.est_x = ex
            s.est_y = ey
            s.has_est = 1
    if s.has_est == 1:
        return math.atan2(s.est_y - y, s.est_x - x)
    return s.base_heading


@njit(cache=True, nogil=True, error_model="numpy")
def _moving_lsq_step(
    p,
    s,
    buf: np.ndarray,
    reading: float,
    valid: bool,
    x: float,
    y: float,
    heading: float,
) -> float:
    """``moving_lsq``: gate, store, refit position and velocity; return the heading."""
    w_max = p.window
    window = buf[: ANCHOR_COLS * w_max].reshape((w_max, ANCHOR_COLS))
    t_now = float(s.clock)
    intercept = p.intercept_dbm
    slope = p.slope_db
    sigma_db = p.fit_sigma_db
    has_est = s.has_est == 1
    # the prediction for this cycle
    est = np.empty(4)
    dt = t_now - s.est_t
    est[0] = s.est_x + s.est_vx * dt
    est[1] = s.est_y + s.est_vy * dt
    est[2] = s.est_vx
    est[3] = s.est_vy
    if valid and has_est and p.gate_db > 0.0:
        rho = max(math.hypot(est[0] - x, est[1] - y), MIN_RANGE_M)
        innovation = reading - (intercept - slope * math.log10(rho))
        if abs(innovation) <= p.gate_db:
            s.rejects = 0
        elif s.rejects < MAX_REJECTS:
            s.rejects += 1
            valid = False
    if valid:
        slot = s.ring
        window[slot, 0] = x
        window[slot, 1] = y
        window[slot, 2] = reading
        window[slot, 3] = t_now
        s.ring = (slot + 1) % w_max
        if s.nanch < w_max:
            s.nanch += 1
        n = s.nanch
        # a fresh start: eq. 1 on the window as if the target stood still, range-constrained
        anchors = np.empty((n, 3))
        for i in range(n):
            anchors[i, 0] = window[i, 0]
            anchors[i, 1] = window[i, 1]
            anchors[i, 2] = rss_distance(p.intercept_dbm, p.slope_db, window[i, 2])
        fresh_ok = False
        ex = ey = 0.0
        if n >= 3:
            fresh_ok, ex, ey = lls_fix(anchors, n, slot)
            if fresh_ok:
                fresh_ok, ex, ey = _on_range(ex, ey, x, y, anchors[slot, 2])
        if not has_est and fresh_ok:
            est[0] = ex
            est[1] = ey
            est[2] = 0.0
            est[3] = 0.0
            has_est = True
        if has_est:
            prior_m = p.prior_m
            prior_v = p.prior_v
            fit = est.copy()
            ok = moving_fix(window, n, t_now, intercept, slope, sigma_db, prior_m, prior_v, fit)
            best = fit_cost(window, n, t_now, intercept, slope, fit) if ok else math.inf
            if fresh_ok:
                # the prediction's basin can be the wrong one (a mirror image, or a motion that
                # stopped): also fit from the fresh start and keep the better of the two
                other = np.array([ex, ey, 0.0, 0.0])
                if moving_fix(window, n, t_now, intercept, slope, sigma_db, 1e3, 1e3, other):
                    cost = fit_cost(window, n, t_now, intercept, slope, other)
                    if cost < best:
                        fit[:] = other
                        best = cost
                        ok = True
            if ok:
                est[:] = fit
            speed = math.hypot(est[2], est[3])
            if speed > p.max_speed:  # no faster than a plausible target
                est[2] *= p.max_speed / speed
                est[3] *= p.max_speed / speed
            s.est_x = est[0]
            s.est_y = est[1]
            s.est_vx = est[2]
            s.est_vy = est[3]
            s.est_t = s.clock
            s.has_est = 1
    if not has_est:
        return s.base_heading + _zigzag_sign(p, s) * p.probe
    lead = p.lead_cycles
    gx = est[0] + est[2] * lead - x
    gy = est[1] + est[3] * lead - y
    bearing = math.atan2(gy, gx)
    norm = math.hypot(gx, gy)
    if norm <= 0.0:
        return bearing
    sigma_perp = lateral_std(window, s.nanch, t_now, slope, sigma_db, est, -gy / norm, gx / norm)
    if sigma_perp <= p.probe_std_m:
        return bearing
    # probe; a flip turns by at most 2ψ from the current heading, whatever the bearing did
    probe = bearing + _zigzag_sign(p, s) * p.probe
    turn = (probe - heading + math.pi) % (2.0 * math.pi) - math.pi
    limit = 2.0 * p.probe
    return heading + min(max(turn, -limit), limit)


@njit(cache=True, nogil=True, error_model="numpy")
def trilateration_step(
    p,
    s,
    buf: np.ndarray,
    reading: float,
    valid: bool,
    x: float,
    y: float,
    heading: float,
    aux: np.ndarray,
) -> tuple[bool, float, bool, int, int]:
    """Feed one reading and the robot's pose; return the decision tuple
    (``hotcold.policies.decision``).

    ``aux`` carries the extra antennas' positions and readings of ``three_probe``
    (``[x1, y1, z1, x2, y2, z2]``); the single-antenna designs ignore it.
    """
    if s.started == 0:
        s.started = 1
        s.side = 1
        s.base_heading = heading
    design = p.design
    if design == TRI_STATIC_LLS:
        new_heading = _static_lls_step(p, s, buf, reading, valid, x, y)
    elif design == TRI_THREE_PROBE:
        new_heading = _three_probe_step(p, s, reading, valid, x, y, aux)
    else:
        new_heading = _moving_lsq_step(p, s, buf, reading, valid, x, y, heading)
    s.clock += 1
    if valid:
        s.halted = 1 if reading >= p.halt_dbm else 0
    halted = s.halted == 1
    return not halted, new_heading, halted, WINDOW_UNUSED, NO_INDICATION


DesignName = Literal[tuple(TRILATERATION_DESIGNS)]  # type: ignore[valid-type]


class TrilaterationConfig(PolicyConfig):
    """Trilateration's options (the paper's baseline and two stronger designs)."""

    name: Literal["trilateration"] = "trilateration"
    design: DesignName = Field(
        "moving_lsq",
        description="one antenna fitting the target's position and velocity (moving_lsq), "
        "one antenna with the paper's eq. 1 over the last anchors (static_lls), or three "
        "antennas, three readings per broadcast (three_probe)",
    )
    anchors: int = Field(3, ge=3, le=256, description="static_lls: anchors per fix")
    window: int = Field(24, ge=3, le=256, description="moving_lsq: readings per fit")
    fit_sigma_db: float = Field(
        2.0, gt=0, le=50, allow_inf_nan=False, description="moving_lsq: fading σ assumed [dB]"
    )
    prior_m: float = Field(
        100.0,
        gt=0,
        le=1e4,
        allow_inf_nan=False,
        description="moving_lsq: predicted position std [m]",
    )
    prior_v: float = Field(
        10.0,
        gt=0,
        le=100,
        allow_inf_nan=False,
        description="moving_lsq: predicted velocity std [m/cycle]",
    )
    gate_db: float = Field(
        0.0,
        ge=0,
        le=100,
        allow_inf_nan=False,
        description="moving_lsq: reject readings this far from the prediction [dB]; 0 = off",
    )
    probe_std_m: float = Field(
        1.0,
        ge=0,
        le=1e4,
        allow_inf_nan=False,
        description="moving_lsq: zig-zag while the lateral position std exceeds this [m]",
    )
    max_speed: float = Field(
        0.75,
        gt=0,
        le=1000,
        allow_inf_nan=False,
        description="moving_lsq: largest target speed the fit accepts [m/cycle]",
    )
    lead_cycles: float = Field(
        1.0, ge=0, le=1000, allow_inf_nan=False, description="moving_lsq: aim this far ahead"
    )
    antenna_spacing_m: float = Field(
        1.0,
        gt=0,
        le=100,
        allow_inf_nan=False,
        description="three_probe: distance between the three antennas [m]",
    )
    probe_leg: int | None = Field(
        None,
        ge=1,
        le=1000,
        description="cycles per zig-zag leg; None = the design's own (moving_lsq 6, static_lls 2)",
    )
    probe_deg: float | None = Field(
        None,
        ge=0,
        le=45,
        allow_inf_nan=False,
        description="zig-zag offset ψ from the estimate's bearing [°]; the flip (2ψ) stays "
        "within the 90° the default robot steers while driving; None = the design's own "
        "(moving_lsq 30°, static_lls 40°)",
    )
    range_constrained: bool = Field(
        True,
        description="static_lls and three_probe: place the fix on the newest measured "
        "range, along the least-squares bearing",
    )

    @property
    def probe_leg_cycles(self) -> int:
        """Cycles per zig-zag leg: ``probe_leg``, or the design's default."""
        if self.probe_leg is not None:
            return self.probe_leg
        return 2 if self.design == "static_lls" else 6

    @property
    def probe_angle_deg(self) -> float:
        """Zig-zag offset ψ [°]: ``probe_deg``, or the design's default."""
        if self.probe_deg is not None:
            return self.probe_deg
        return 40.0 if self.design == "static_lls" else 30.0


def pack_trilateration(cfg: TrilaterationConfig, link, p: np.ndarray) -> None:
    """Fill trilateration's fields of a parameter record."""
    p["intercept_dbm"] = link.intercept_dbm
    p["slope_db"] = link.slope_db
    p["design"] = TRILATERATION_DESIGNS[cfg.design]
    p["probe"] = math.radians(cfg.probe_angle_deg)
    p["leg"] = cfg.probe_leg_cycles
    p["anchors"] = cfg.anchors
    p["range_clamp"] = 1 if cfg.range_constrained else 0
    p["window"] = cfg.window
    p["fit_sigma_db"] = cfg.fit_sigma_db
    p["prior_m"] = cfg.prior_m
    p["prior_v"] = cfg.prior_v
    p["gate_db"] = cfg.gate_db
    p["probe_std_m"] = cfg.probe_std_m
    p["lead_cycles"] = cfg.lead_cycles
    p["max_speed"] = cfg.max_speed


def _buffer_size(cfg: TrilaterationConfig) -> int:
    return {"static_lls": 3 * cfg.anchors, "moving_lsq": ANCHOR_COLS * cfg.window}.get(
        cfg.design, 1
    )


@njit(nogil=True, error_model="numpy", inline="always")
def step(p, s, buf, reading, valid, x, y, h, aux, turning):
    """The follower's step (``hotcold.policies.follower``): :func:`trilateration_step`."""
    return trilateration_step(p, s, buf, reading, valid, x, y, h, aux)


#: compute per robot-cycle relative to Hot-Cold's (measured: 26 ns, moving_lsq 4.9 µs,
#: static_lls 0.17 µs, three_probe 0.32 µs on 2 threads)
COST = {"moving_lsq": 200, "static_lls": 7, "three_probe": 13}

FOLLOWER = register_follower(
    Follower(
        name="trilateration",
        options=TrilaterationConfig,
        step=step,
        param_fields=PARAM_FIELDS,
        state_fields=STATE_FIELDS,
        pack=pack_trilateration,
        buffer_size=_buffer_size,
        cost=lambda cfg: COST[cfg.design],
        needs_pose=True,
        antennas=lambda cfg: (3 if cfg.design == "three_probe" else 1, cfg.antenna_spacing_m),
        summary="locates the target from ranges at several positions, then drives there",
    )
)
