"""The particle-filter follower (hotcold.policies.particle): the posterior converges on a
static target, systematic resampling and the likelihood match plain references, collapses
re-initialise, the robot reaches a static target, and the engine runs the very same filter
with a random stream of its own."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from hotcold.policies import Controller, ControllerBatch, PolicyConfig, Pose, pack_policy
from hotcold.policies.particle import FOLLOWER as PARTICLE
from hotcold.policies.particle import _resample, _update
from hotcold.radio import RadioConfig
from hotcold.rng import STREAM_POLICY, stream_key, uniform
from hotcold.sim import SimConfig, simulate
from replay_helpers import replay_through_controller

LINK = RadioConfig().link_budget()
SHARP = {"sigma_db": 1.0, "accel": 0.01, "jitter": 0.01}


@pytest.mark.parametrize("seed", range(4))
def test_posterior_mean_converges_to_a_static_target_seen_from_a_circle(seed: int) -> None:
    # exact readings (σ = 0) of a target at (12, 4) from a robot driven round a 5 m circle
    target = np.array([12.0, 4.0])
    ctl = ControllerBatch(PolicyConfig(name="particle_filter", **SHARP), LINK)
    ctl.reset(seed=seed)
    errors = []
    for k in range(200):
        a = 2 * math.pi * k / 40
        r = 5.0 * np.array([math.cos(a), math.sin(a)])
        z = float(LINK.rss_dbm(np.linalg.norm(target - r)))
        ctl.step([z], x=[r[0]], y=[r[1]], heading=[a + math.pi / 2])
        st = ctl._state[0]
        errors.append(math.hypot(st["pf_mean_x"] - target[0], st["pf_mean_y"] - target[1]))
    assert errors[0] > 5.0  # the first reading gives a ring: its mean is far off
    assert np.mean(errors[-50:]) < 0.5
    assert ctl._state[0]["pf_reinits"] == 1  # no collapse on exact readings


@njit
def _resample_rows(params, state, parts):
    n = parts.shape[0]
    copy = np.empty((n, 4))
    weights = np.empty(n)
    _resample(params[0], state[0], parts, copy, weights)


def test_systematic_resampling_matches_a_plain_reference() -> None:
    cfg = PolicyConfig(name="particle_filter", particles=50, roughen=0.0)
    params = pack_policy(cfg, LINK)[None]
    state = np.zeros(1, dtype=PARTICLE.state_dtype())
    state["rng_key"] = stream_key(7, STREAM_POLICY)
    rng = np.random.default_rng(0)
    parts = np.empty((50, 5))
    parts[:, :4] = rng.normal(size=(50, 4))
    w = rng.exponential(size=50) ** 3
    parts[:, 4] = w / w.sum()
    before = parts.copy()
    _resample_rows(params, state, parts)
    # reference: u0 = U·(1/N) from the policy's stream, particle j = first cumsum ≥ u0 + j/N
    u0 = uniform(np.uint64(stream_key(7, STREAM_POLICY)), 0) / 50
    cum = np.cumsum(before[:, 4])
    idx = np.minimum(np.searchsorted(cum, u0 + np.arange(50) / 50), 49)
    np.testing.assert_array_equal(parts[:, :4], before[idx, :4])
    np.testing.assert_allclose(parts[:, 4], 1 / 50)
    assert state[0]["rng_counter"] == 1


@njit
def _loglik(params, parts, reading, x, y):
    out = np.empty(parts.shape[0])
    best, top = _update(params[0], parts, out, reading, x, y)
    return out, best, top


def test_likelihood_is_the_log_normal_shadowing_density_in_db() -> None:
    cfg = PolicyConfig(name="particle_filter", sigma_db=3.0)
    params = pack_policy(cfg, LINK)[None]
    parts = np.zeros((4, 5))
    parts[:, 0] = [2.0, 5.0, 10.0, 40.0]
    z = float(LINK.rss_dbm(9.0)) + 1.0
    ll, best, top = _loglik(params, parts, z, 0.0, 0.0)
    h = LINK.intercept_dbm - LINK.slope_db * np.log10(parts[:, 0])
    np.testing.assert_allclose(ll, -((z - h) ** 2) / (2 * 9.0))
    assert best == pytest.approx(np.min(np.abs(z - h)))
    assert top == pytest.approx(ll.max())


def test_one_deep_fade_is_skipped_and_two_in_a_row_reinitialise() -> None:
    ctl = ControllerBatch(PolicyConfig(name="particle_filter", particles=200), LINK)
    ctl.reset(seed=1)
    z = float(LINK.rss_dbm(10.0))
    for k in range(5):
        ctl.step([z], x=[float(k)], y=[0.0], heading=[0.0])
    assert ctl._state[0]["pf_reinits"] == 1
    ctl.step([z + 80.0], x=[5.0], y=[0.0], heading=[0.0])  # far beyond c·σ of every particle
    assert ctl._state[0]["pf_reinits"] == 1 and ctl._state[0]["pf_misses"] == 1
    ctl.step([z], x=[6.0], y=[0.0], heading=[0.0])
    assert ctl._state[0]["pf_misses"] == 0
    ctl.step([z + 80.0], x=[7.0], y=[0.0], heading=[0.0])
    ctl.step([z + 80.0], x=[8.0], y=[0.0], heading=[0.0])
    assert ctl._state[0]["pf_reinits"] == 2


@pytest.mark.parametrize("seed", range(4))
def test_robot_reaches_a_static_target_and_halts_near_it(seed: int) -> None:
    target = np.array([20.0, 5.0])
    cfg = PolicyConfig(name="particle_filter")
    ctl = Controller(cfg, LINK)
    ctl.reset(seed=seed)
    r, h = np.zeros(2), 0.0
    for _ in range(150):
        d = ctl.step(float(LINK.rss_dbm(np.linalg.norm(target - r))), Pose(r[0], r[1], h))
        h = d.heading
        if d.halted:
            break
        if d.move:
            r = r + np.array([math.cos(h), math.sin(h)])
    assert d.halted
    assert np.linalg.norm(target - r) < cfg.halt_distance_m + 2.0


def test_engine_and_controller_run_the_same_filter() -> None:
    cfg = SimConfig.paper(
        cycles=120,
        radio={"sigma_db": 3.0},
        robot={"turn_cycles": 0},
        policy={"name": "particle_filter", "particles": 200},
    )
    replay_through_controller(cfg, 5)


def test_the_filter_draws_from_its_own_stream() -> None:
    base = SimConfig.paper(cycles=150, radio={"sigma_db": 4.0})
    pf = base.with_(policy={"name": "particle_filter", "particles": 100})
    alone = simulate(base, range(1, 5)).columns
    mixed = simulate([base, pf], range(1, 5)).columns
    for col in ("avg_distance_m", "cycles_in_range", "decisions"):
        np.testing.assert_array_equal(alone[col], mixed[col][:4])
    again = simulate(pf, range(1, 5), block_runs=1).columns
    np.testing.assert_array_equal(again["avg_distance_m"], mixed["avg_distance_m"][4:])
    other = simulate(pf, range(11, 15)).columns
    assert not np.array_equal(other["avg_distance_m"], again["avg_distance_m"])
