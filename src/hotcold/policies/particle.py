"""A range-only particle-filter follower: the target's position and velocity as particles.

In the spirit of the radio-collar tracking robots (a robot that localises a tagged animal from
the RSS of its collar with a particle filter and drives to where the posterior puts it). The
robot sees only its readings and its own pose, never the truth. Units: metres, cycles (one
broadcast per cycle), dB.

State: ``N`` particles ``x_i = (px, py, vx, vy)`` [m, m/cycle] with normalised weights
``w_i`` (Σ w_i = 1), kept in the robot's scratch row ``buf`` (rows ``[px, py, vx, vy, w]``,
a copy area for resampling and the log-likelihoods: 10·N floats).

Initialisation, from the first valid reading ``z`` (and again after a collapse): the range it
inverts to, ``d = 10^((A - z)/s)`` (``A``: RSS at 1 m, ``s = 10·n``: the link budget the filter
assumes, ``hotcold.radio``), scattered log-normally as the shadowing scatters it, on a ring of
uniform bearing around the robot ``r``::

    ρ_i = d · 10^(σ_f·ε_i / s),   β_i ~ U[0, 2π),   (px, py)_i = r + ρ_i·(cos β_i, sin β_i)
    v_i = u_i·v_max·(cos γ_i, sin γ_i),  u_i, γ_i uniform

Prediction, every cycle (with or without a reading), near-constant velocity with a random
acceleration (a walker that turns and changes pace; ``q_v`` [m/cycle²], ``q_p`` [m])::

    v_i ← v_i + q_v·η_i,      |v_i| capped at v_max
    p_i ← p_i + v_i + q_p·ξ_i                                   (η, ξ ~ N(0, I₂))

Update with a reading ``z``: log-normal shadowing makes the reading, in dB, Gaussian about the
mean RSS at the particle's range, so with ``ρ_i = max(|p_i - r|, ρ_min)``::

    h(ρ) = A - s·log10(ρ),     ℓ_i = -(z - h(ρ_i))² / (2σ_f²),     w_i ← w_i·exp(ℓ_i - max ℓ)

then normalise. ``σ_f`` is the shadowing σ the filter assumes (a parameter, not the truth).

Collapse: when even the best particle is further than ``c·σ_f`` from the reading
(``min_i |z - h(ρ_i)| > c·σ_f``) the reading is not applied (one deep fade is not allowed
to wipe the cloud out); after ``COLLAPSE_READINGS`` such readings in a row the filter has lost
the target and is re-initialised on the ring of the newest reading.

Resampling: when the effective sample size ``N_eff = 1 / Σ w_i²`` falls below ``f·N``,
systematic resampling (one uniform ``u₀ ~ U[0, 1/N)``, particle ``j`` is the one whose
cumulative weight first exceeds ``u₀ + j/N``), then *roughening* (Gordon, Salmond and Smith
1993) against sample impoverishment: each component ``k`` gets Gaussian jitter of std
``K·E_k·N^(-1/4)``, ``E_k`` the spread (max - min) of component ``k`` over the particles.

Decision: the posterior mean ``m = Σ w_i p_i`` and position covariance ``C``. With ``g = m - r``
and ``u`` the unit vector across ``g``:

* halt when ``|g| ≤ d_halt`` (the halt distance) and the posterior is concentrated,
  ``sqrt(tr C) ≤ d_halt``;
* while the mean lies within the posterior's spread of the robot (``|g| ≤ sqrt(tr C)``: the
  ring of the first reading, an arc of it, or mirror images on both sides of the track) the
  bearing to the mean means little, and the robot steers by the particles' mean bearing
  ``b̄ = Σ w_i (p_i - r)/|p_i - r|`` (towards the heavier part of an arc: driving at a wrong
  hypothesis refutes it quickly); when ``|b̄| < 0.3`` (bearings all round: a full ring, or two
  opposite mirror images) it explores on its current heading;
* otherwise it heads for ``m``. In both cases, while the posterior's spread across the bearing,
  ``σ_⊥ = sqrt(uᵀ C u)``, exceeds ``probe_std_m``, zig-zag at ±ψ about that bearing (sides
  switching every L cycles; a flip turns by at most 2ψ from the current heading), because a
  single antenna moving on a straight line cannot tell a target from its mirror image across
  that line.

Before the first reading the robot drives on its starting heading. A missing reading is a
prediction without an update, then the signal-loss rule of ``hotcold.policies.core``.

Random numbers: ``hotcold.rng`` with the policy's own stream (``rng.STREAM_POLICY`` of the
run's seed, key in the state's ``rng_key``, a running counter ``rng_counter``), so the target
and fading streams, and with them the common random numbers of every other policy, are
unchanged.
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
from hotcold.rng import normal, uniform

__all__ = [
    "COLLAPSE_READINGS",
    "FOLLOWER",
    "PARAM_FIELDS",
    "PARTICLE_COLS",
    "ParticleConfig",
    "STATE_FIELDS",
    "buffer_floats",
    "particle_step",
    "posterior",
    "step",
]

#: a follower's module: compiled into the entry points generated for it
__hotcold_plugin__ = True

#: fields of the policy parameter record owned by the particle filter
PARAM_FIELDS = [
    ("pf_particles", np.int64),  # N
    ("pf_accel", np.float64),  # q_v: velocity noise per cycle [m/cycle²]
    ("pf_jitter", np.float64),  # q_p: position noise per cycle [m]
    ("pf_sigma_db", np.float64),  # σ_f: shadowing the likelihood assumes [dB]
    ("pf_max_speed", np.float64),  # v_max [m/cycle]
    ("pf_resample", np.float64),  # f: resample when N_eff < f·N
    ("pf_roughen", np.float64),  # K of the roughening jitter
    ("pf_collapse", np.float64),  # c: a reading further than c·σ_f from every particle
    ("pf_halt_m", np.float64),  # d_halt: halt distance to the posterior mean [m]
    ("pf_probe_std_m", np.float64),  # zig-zag while σ_⊥ exceeds this [m]
    ("pf_intercept_dbm", np.float64),  # A: RSS at 1 m the filter assumes [dBm]
    ("pf_slope_db", np.float64),  # s = 10·n [dB/decade]
    ("pf_probe", np.float64),  # ψ [rad]
    ("pf_leg", np.int64),  # L [cycles]
]
#: fields of the policy state record owned by the particle filter
STATE_FIELDS = [
    ("pf_init", np.int64),  # 1 once the particles exist
    ("pf_misses", np.int64),  # collapsed readings in a row
    ("pf_resamples", np.int64),  # resampling steps so far
    ("pf_reinits", np.int64),  # re-initialisations so far (the first one included)
    ("pf_mean_x", np.float64),  # posterior mean [m]
    ("pf_mean_y", np.float64),
    ("pf_std_m", np.float64),  # sqrt(tr C) [m]
    ("pf_base_heading", np.float64),  # heading before the first reading [rad]
    ("pf_legcount", np.int64),  # cycles into the current zig-zag leg
    ("pf_side", np.int64),  # side of the current leg (+1/-1)
]

PARTICLE_COLS = 5  # rows [px, py, vx, vy, w]
COLLAPSE_READINGS = 2  # collapsed readings in a row that re-initialise the filter
BEARING_MIN = 0.3  # |b̄| below this: the particles' bearings are spread all round
MIN_RANGE_M = 0.1  # the likelihood is evaluated no closer than this to the robot
LN10 = math.log(10.0)


def buffer_floats(particles: int) -> int:
    """Scratch floats per robot: the particles (5 per), the resampling copy (4 per) and the
    log-likelihoods (1 per)."""
    return (PARTICLE_COLS + 5) * particles


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _normal(s) -> float:
    z = normal(s.rng_key, s.rng_counter)
    s.rng_counter += 1
    return z


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _uniform(s) -> float:
    u = uniform(s.rng_key, s.rng_counter)
    s.rng_counter += 1
    return u


@njit(cache=True, nogil=True, error_model="numpy")
def _initialise(p, s, parts: np.ndarray, reading: float, x: float, y: float) -> None:
    """Particles on the ring of ``reading`` around the robot (module docstring)."""
    n = parts.shape[0]
    slope = p.pf_slope_db
    d = 10.0 ** ((p.pf_intercept_dbm - reading) / slope)
    spread = p.pf_sigma_db / slope
    for i in range(n):
        rho = d * 10.0 ** (spread * _normal(s))
        beta = 2.0 * math.pi * _uniform(s)
        speed = p.pf_max_speed * _uniform(s)
        gamma = 2.0 * math.pi * _uniform(s)
        parts[i, 0] = x + rho * math.cos(beta)
        parts[i, 1] = y + rho * math.sin(beta)
        parts[i, 2] = speed * math.cos(gamma)
        parts[i, 3] = speed * math.sin(gamma)
        parts[i, 4] = 1.0 / n
    s.pf_init = 1
    s.pf_misses = 0
    s.pf_reinits += 1


@njit(cache=True, nogil=True, error_model="numpy")
def _predict(p, s, parts: np.ndarray) -> None:
    """Near-constant velocity with random acceleration, speed capped at v_max."""
    qv = p.pf_accel
    qp = p.pf_jitter
    vmax = p.pf_max_speed
    for i in range(parts.shape[0]):
        vx = parts[i, 2] + qv * _normal(s)
        vy = parts[i, 3] + qv * _normal(s)
        speed = math.hypot(vx, vy)
        if speed > vmax:
            vx *= vmax / speed
            vy *= vmax / speed
        parts[i, 2] = vx
        parts[i, 3] = vy
        px = parts[i, 0] + vx
        py = parts[i, 1] + vy
        if qp > 0.0:
            px += qp * _normal(s)
            py += qp * _normal(s)
        parts[i, 0] = px
        parts[i, 1] = py


@njit(cache=True, nogil=True, error_model="numpy")
def _update(p, parts: np.ndarray, loglik: np.ndarray, reading: float, x: float, y: float):
    """Log-likelihoods of ``reading`` for every particle into ``loglik``; return the
    smallest absolute residual [dB] and the largest log-likelihood."""
    a = p.pf_intercept_dbm
    k = 0.5 * p.pf_slope_db / LN10  # h = A - (s/2)·log10(ρ²) = A - k·ln(ρ²)
    inv2 = 0.5 / (p.pf_sigma_db * p.pf_sigma_db)
    best = math.inf
    top = -math.inf
    for i in range(parts.shape[0]):
        dx = parts[i, 0] - x
        dy = parts[i, 1] - y
        rho2 = max(dx * dx + dy * dy, MIN_RANGE_M * MIN_RANGE_M)
        r = reading - (a - k * math.log(rho2))
        ar = abs(r)
        if ar < best:
            best = ar
        ll = -r * r * inv2
        loglik[i] = ll
        if ll > top:
            top = ll
    return best, top


@njit(cache=True, nogil=True, error_model="numpy")
def _resample(p, s, parts: np.ndarray, copy: np.ndarray, weights: np.ndarray) -> None:
    """Systematic resampling into equal weights, then roughening (``copy``, ``weights``:
    scratch for the particles' states and weights)."""
    n = parts.shape[0]
    for i in range(n):
        for c in range(4):
            copy[i, c] = parts[i, c]
        weights[i] = parts[i, 4]
    step = 1.0 / n
    u = _uniform(s) * step
    cum = weights[0]
    j = 0
    lo = np.full(4, math.inf)
    hi = np.full(4, -math.inf)
    for i in range(n):
        target = u + i * step
        while cum < target and j < n - 1:
            j += 1
            cum += weights[j]
        for c in range(4):
            v = copy[j, c]
            parts[i, c] = v
            lo[c] = min(lo[c], v)
            hi[c] = max(hi[c], v)
        parts[i, 4] = step
    # roughening: std K·E_k·N^(-1/d) per component, d = 4
    scale = p.pf_roughen * n**-0.25
    if scale > 0.0:
        for c in range(4):
            sd = scale * (hi[c] - lo[c])
            if sd > 0.0:
                for i in range(n):
                    parts[i, c] += sd * _normal(s)
        vmax = p.pf_max_speed
        for i in range(n):
            speed = math.hypot(parts[i, 2], parts[i, 3])
            if speed > vmax:
                parts[i, 2] *= vmax / speed
                parts[i, 3] *= vmax / speed
    s.pf_resamples += 1


@njit(cache=True, nogil=True, error_model="numpy")
def posterior(parts: np.ndarray) -> tuple[float, float, float, float, float]:
    """Weighted mean and position covariance of the particles: ``(mx, my, cxx, cxy, cyy)``."""
    mx = my = 0.0
    for i in range(parts.shape[0]):
        w = parts[i, 4]
        mx += w * parts[i, 0]
        my += w * parts[i, 1]
    cxx = cxy = cyy = 0.0
    for i in range(parts.shape[0]):
        w = parts[i, 4]
        dx = parts[i, 0] - mx
        dy = parts[i, 1] - my
        cxx += w * dx * dx
        cxy += w * dx * dy
        cyy += w * dy * dy
    return mx, my, cxx, cxy, cyy


@njit(cache=True, nogil=True, error_model="numpy")
def _mean_bearing(parts: np.ndarray, x: float, y: float) -> tuple[float, float]:
    """``b̄ = Σ w_i (p_i - r)/|p_i - r|``: the weighted mean of the particles' bearings."""
    bx = by = 0.0
    for i in range(parts.shape[0]):
        dx = parts[i, 0] - x
        dy = parts[i, 1] - y
        d = math.hypot(dx, dy)
        if d > 0.0:
            w = parts[i, 4] / d
            bx += w * dx
            by += w * dy
    return bx, by


@njit(cache=True, nogil=True, error_model="numpy")
def _filter(p, s, buf: np.ndarray, reading: float, valid: bool, x: float, y: float) -> None:
    """One cycle of the filter: initialise, or predict and (with a reading) update."""
    n = p.pf_particles
    parts = buf[: PARTICLE_COLS * n].reshape((n, PARTICLE_COLS))
    scratch = buf[PARTICLE_COLS * n : (PARTICLE_COLS + 4) * n].reshape((n, 4))
    loglik = buf[(PARTICLE_COLS + 4) * n : (PARTICLE_COLS + 5) * n]
    if s.pf_init == 0:
        if valid:
            _initialise(p, s, parts, reading, x, y)
        return
    _predict(p, s, parts)
    if not valid:
        return
    best, top = _update(p, parts, loglik, reading, x, y)
    if best > p.pf_collapse * p.pf_sigma_db:
        s.pf_misses += 1
        if s.pf_misses >= COLLAPSE_READINGS:
            _initialise(p, s, parts, reading, x, y)
        return
    s.pf_misses = 0
    total = 0.0
    for i in range(n):
        w = parts[i, 4] * math.exp(loglik[i] - top)
        parts[i, 4] = w
        total += w
    sq = 0.0
    for i in range(n):
        w = parts[i, 4] / total
        parts[i, 4] = w
        sq += w * w
    if 1.0 / sq < p.pf_resample * n:
        _resample(p, s, parts, scratch, loglik)


@njit(cache=True, nogil=True, error_model="numpy")
def particle_step(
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
        s.pf_side = 1
        s.pf_base_heading = heading
    _filter(p, s, buf, reading, valid, x, y)
    if s.pf_init == 0:
        return True, s.pf_base_heading, False, WINDOW_UNUSED, NO_INDICATION
    n = p.pf_particles
    parts = buf[: PARTICLE_COLS * n].reshape((n, PARTICLE_COLS))
    mx, my, cxx, cxy, cyy = posterior(parts)
    s.pf_mean_x = mx
    s.pf_mean_y = my
    spread = math.sqrt(max(cxx + cyy, 0.0))
    s.pf_std_m = spread
    gx = mx - x
    gy = my - y
    dist = math.hypot(gx, gy)
    if dist <= p.pf_halt_m and spread <= p.pf_halt_m:
        s.halted = 1
        return False, heading, True, WINDOW_UNUSED, NO_INDICATION
    s.halted = 0
    if dist > spread:
        bearing = math.atan2(gy, gx)
    else:
        # the mean lies inside the cloud: steer by the particles' bearings instead
        bx, by = _mean_bearing(parts, x, y)
        # bearings all round (a ring, or mirror images on both sides): explore
        bearing = math.atan2(by, bx) if math.hypot(bx, by) >= BEARING_MIN else heading
    ux = -gy / dist if dist > 0.0 else 0.0
    uy = gx / dist if dist > 0.0 else 1.0
    lateral = math.sqrt(max(ux * ux * cxx + 2.0 * ux * uy * cxy + uy * uy * cyy, 0.0))
    if lateral <= p.pf_probe_std_m:
        return True, bearing, False, WINDOW_UNUSED, NO_INDICATION
    # probe: zig-zag about the bearing; a flip turns by at most 2ψ from the current heading
    s.pf_legcount, s.pf_side = next_leg(s.pf_legcount, s.pf_side, p.pf_leg)
    probe = bearing + s.pf_side * p.pf_probe
    turn = (probe - heading + math.pi) % (2.0 * math.pi) - math.pi
    limit = 2.0 * p.pf_probe
    return True, heading + min(max(turn, -limit), limit), False, WINDOW_UNUSED, NO_INDICATION


class ParticleConfig(PolicyConfig):
    """The particle filter's options."""

    name: Literal["particle_filter"] = "particle_filter"
    particles: int = Field(1000, ge=10, le=100_000, description="particles N")
    accel: float = Field(
        0.1,
        ge=0,
        le=100,
        allow_inf_nan=False,
        description="velocity noise per cycle q_v [m/cycle²]",
    )
    jitter: float = Field(
        0.05, ge=0, le=100, allow_inf_nan=False, description="position noise per cycle q_p [m]"
    )
    sigma_db: float = Field(
        4.0,
        gt=0,
        le=50,
        allow_inf_nan=False,
        description="shadowing σ the likelihood assumes [dB]",
    )
    max_speed: float = Field(
        0.75, gt=0, le=1000, allow_inf_nan=False, description="largest target speed [m/cycle]"
    )
    resample: float = Field(
        0.5,
        gt=0,
        le=1,
        allow_inf_nan=False,
        description="resample when N_eff < this fraction of N",
    )
    roughen: float = Field(
        0.2, ge=0, le=10, allow_inf_nan=False, description="roughening constant K (0: none)"
    )
    collapse: float = Field(
        4.0,
        gt=0,
        le=100,
        allow_inf_nan=False,
        description="a reading further than this many σ from every particle is a collapse "
        "(two in a row re-initialise)",
    )
    probe_std_m: float = Field(
        2.0,
        ge=0,
        le=1e4,
        allow_inf_nan=False,
        description="zig-zag while the posterior's std across the bearing exceeds this [m]",
    )
    probe_leg: int = Field(6, ge=1, le=1000, description="cycles per zig-zag leg")
    probe_deg: float = Field(
        30.0,
        ge=0,
        le=45,
        allow_inf_nan=False,
        description="zig-zag offset ψ from the estimate's bearing [°]",
    )


def pack_particle(cfg: ParticleConfig, link, p: np.ndarray) -> None:
    """Fill the particle filter's fields of a parameter record."""
    p["pf_particles"] = cfg.particles
    p["pf_accel"] = cfg.accel
    p["pf_jitter"] = cfg.jitter
    p["pf_sigma_db"] = cfg.sigma_db
    p["pf_max_speed"] = cfg.max_speed
    p["pf_resample"] = cfg.resample
    p["pf_roughen"] = cfg.roughen
    p["pf_collapse"] = cfg.collapse
    p["pf_halt_m"] = cfg.halt_distance(link)
    p["pf_probe_std_m"] = cfg.probe_std_m
    p["pf_intercept_dbm"] = link.intercept_dbm
    p["pf_slope_db"] = link.slope_db
    p["pf_probe"] = math.radians(cfg.probe_deg)
    p["pf_leg"] = cfg.probe_leg


@njit(nogil=True, error_model="numpy", inline="always")
def step(p, s, buf, reading, valid, x, y, h, aux, turning):
    """The follower's step (``hotcold.policies.follower``): :func:`particle_step`."""
    return particle_step(p, s, buf, reading, valid, x, y, h)


#: compute per particle and robot-cycle relative to Hot-Cold's per robot-cycle (measured on
#: one thread: about 100 ns per particle and cycle)
COST_PER_PARTICLE = 4.0

FOLLOWER = register_follower(
    Follower(
        name="particle_filter",
        options=ParticleConfig,
        step=step,
        param_fields=PARAM_FIELDS,
        state_fields=STATE_FIELDS,
        pack=pack_particle,
        buffer_size=lambda cfg: buffer_floats(cfg.particles),
        cost=lambda cfg: max(1, round(COST_PER_PARTICLE * cfg.particles)),
        needs_pose=True,
        summary="a bootstrap particle filter over the target's position and velocity",
    )
)
