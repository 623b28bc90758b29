"""Trilateration designs: the moving-target fit, the gate, probing, three antennas, and
following in the simulator (hotcold.policies.trilateration)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hotcold.policies import ControllerBatch, PolicyConfig
from hotcold.policies.trilateration import lateral_std, moving_fix
from hotcold.radio import RadioConfig
from hotcold.rng import STREAM_FADING, normal, stream_key
from hotcold.sim import SimConfig, simulate

LINK = RadioConfig(model="reference").link_budget()


def exact_window(p, v, robot, t_now):
    """Window rows ``[x, y, reading, cycle]`` of noise-free readings of a target at
    ``p + v·(t - t_now)`` taken from the robot positions ``robot[t]``."""
    rows = []
    for t, r in enumerate(robot):
        d = np.linalg.norm(p + v * (t - t_now) - r)
        rows.append([r[0], r[1], float(LINK.rss_dbm(d)), float(t)])
    return np.array(rows)


@pytest.mark.parametrize("seed", range(8))
def test_moving_fix_recovers_position_and_velocity_from_exact_ranges(seed: int) -> None:
    rng = np.random.default_rng(seed)
    robot = np.cumsum(rng.uniform(-1, 1, (12, 2)), axis=0)  # a wandering robot
    t_now = 11.0
    p = robot[-1] + rng.uniform(4, 20) * np.array([math.cos(a := rng.uniform(0, 6.3)), 0.0])
    p[1] = robot[-1][1] + rng.uniform(4, 20) * math.sin(a)
    v = rng.uniform(-0.5, 0.5, 2)
    window = exact_window(p, v, robot, t_now)
    guess = np.array([*(p + rng.uniform(-2, 2, 2)), 0.0, 0.0])  # off by metres, no velocity
    # a weak prior (1 km, 1 km/cycle); the policy refits every cycle from its last fit, so
    # three calls (3 × GN_ITERATIONS Gauss-Newton steps) are what three cycles would do
    for _ in range(3):
        ok = moving_fix(window, 12, t_now, LINK.intercept_dbm, LINK.slope_db, 2.0, 1e3, 1e3, guess)
        assert ok
    np.testing.assert_allclose(guess[:2], p, atol=1e-4)
    np.testing.assert_allclose(guess[2:], v, atol=1e-5)


def test_lateral_std_is_infinite_for_a_robot_that_stands_and_finite_when_it_moves() -> None:
    p, v = np.array([10.0, 5.0]), np.array([0.2, 0.1])
    est = np.array([*p, *v])
    still = exact_window(p, v, np.zeros((8, 2)), 7.0)
    ux, uy = -5 / math.hypot(10, 5), 10 / math.hypot(10, 5)  # across the line of sight
    assert lateral_std(still, 8, 7.0, LINK.slope_db, 2.0, est, ux, uy) == math.inf
    zigzag = np.array([[i, (-1) ** (i // 2)] for i in range(8)], dtype=float)
    moving = exact_window(p, v, zigzag, 7.0)
    assert math.isfinite(lateral_std(moving, 8, 7.0, LINK.slope_db, 2.0, est, ux, uy))


def feed(ctl: ControllerBatch, p0, v, path, outlier_at=None, outlier_db=25.0):
    """Feed exact readings of a target at ``p0 + v·t`` seen from ``path[t]``; return the
    estimate ``(x, y, vx, vy)`` after each cycle."""
    out = []
    for t, r in enumerate(path):
        z = float(LINK.rss_dbm(np.linalg.norm(p0 + v * t - r)))
        if t == outlier_at:
            z += outlier_db
        ctl.step([z], x=[r[0]], y=[r[1]])
        st = ctl._state[0]
        out.append([st["est_x"], st["est_y"], st["est_vx"], st["est_vy"]])
    return np.array(out)


def test_gate_rejects_a_constructed_outlier() -> None:
    p0, v = np.array([12.0, 3.0]), np.array([0.3, -0.2])
    path = np.array([[0.5 * t, 0.8 * ((t // 2) % 2)] for t in range(40)])  # a zig-zag
    cfg = PolicyConfig(name="trilateration", gate_db=6.0, halt_dbm=0.0)
    clean = feed(ControllerBatch(cfg, LINK), p0, v, path)
    gated = feed(ControllerBatch(cfg, LINK), p0, v, path, outlier_at=25)
    ungated = feed(ControllerBatch(cfg.model_copy(update={"gate_db": 0.0}), LINK), p0, v, path, 25)
    truth = np.array([*(p0 + v * 25), *v])
    np.testing.assert_allclose(clean[25], truth, atol=1e-2)  # the fit has converged
    # the outlier is not used: it leaves the estimate as it was, which stays on the truth
    np.testing.assert_array_equal(gated[25], clean[24])
    later = np.array([[*(p0 + v * t), *v] for t in range(25, 40)])
    np.testing.assert_allclose(gated[26:], later[1:], atol=1e-2)
    # without the gate the same reading pulls the fix away by metres
    assert np.linalg.norm(ungated[25, :2] - truth[:2]) > 1.0


def test_probing_flips_stay_within_the_free_turn_limit() -> None:
    """Before a fix and while the geometry is poor the robot zig-zags at ±ψ: consecutive
    commands differ by at most 2ψ, within the 90° the motion model steers while driving."""
    cfg = PolicyConfig(name="trilateration", halt_dbm=0.0)
    assert 2 * cfg.probe_angle_deg <= SimConfig().robot.free_turn_deg
    ctl = ControllerBatch(cfg, LINK)
    target = np.array([30.0, 40.0])
    x = y = 0.0
    headings = []
    for _ in range(40):
        z = float(LINK.rss_dbm(math.hypot(target[0] - x, target[1] - y)))
        d = ctl.step([z], x=[x], y=[y])
        h = float(d.heading[0])
        headings.append(h)
        x, y = x + math.cos(h), y + math.sin(h)
    turns = np.abs((np.diff(headings) + math.pi) % (2 * math.pi) - math.pi)
    assert turns.max() <= math.radians(2 * cfg.probe_angle_deg) + 1e-9  # (heading wrap)
    assert (turns > 0).any()  # it did probe


def test_three_probe_fix_is_exact_from_simultaneous_readings() -> None:
    cfg = PolicyConfig(name="trilateration", design="three_probe", halt_dbm=0.0)
    ctl = ControllerBatch(cfg, LINK)
    rng = np.random.default_rng(4)
    for _ in range(5):
        target = rng.uniform(-40, 40, 2)
        ants = np.array([[0.0, 0.0], [math.cos(0.5), math.sin(0.5)], [math.cos(-0.5), 0.3]])
        z = [float(LINK.rss_dbm(np.linalg.norm(target - a))) for a in ants]
        d = ctl.step([z[0]], x=[0.0], y=[0.0], antennas=[[*ants[1], z[1], *ants[2], z[2]]])
        st = ctl._state[0]
        np.testing.assert_allclose([st["est_x"], st["est_y"]], target, atol=1e-6)
        bearing = math.atan2(target[1], target[0]) % (2 * math.pi)
        assert float(d.heading[0]) == pytest.approx(bearing)


def test_three_antennas_leave_the_common_random_numbers_of_antenna_0_alone() -> None:
    base = SimConfig.reference(cycles=300, radio={"sigma_db": 2.0})
    hc = base.with_(policy={"sws": 3})
    three = base.with_(policy={"name": "trilateration", "design": "three_probe"})
    alone = simulate(hc, [1, 2]).runs
    beside = simulate([hc, three], [1, 2]).runs
    np.testing.assert_array_equal(alone.avg_distance_m, beside[beside.config == 0].avg_distance_m)
    keys = [np.uint64(stream_key(1, STREAM_FADING + a)) for a in range(3)]
    draws = [[normal(k, i) for i in range(4)] for k in keys]
    assert draws[0] != draws[1] and draws[1] != draws[2]


@pytest.fixture(scope="module", params=["reference", "paper"])
def default_sigma0(request):
    base = getattr(SimConfig, request.param)(radio={"sigma_db": 0.0})
    cfgs = [
        base.with_(policy={"name": "trilateration", "design": t})
        for t in ("moving_lsq", "static_lls")
    ]
    return base, simulate(cfgs, range(1, 25)).runs


def test_default_follows_closely_without_fading(default_sigma0) -> None:
    """Issue 7, item 3: one reading per broadcast, σ = 0: at most 7.5 m on average, every
    cycle in range, in both radio models, and clearly better than the zig-zag design."""
    base, runs = default_sigma0
    moving = runs[runs.config == 0]
    assert moving.avg_distance_m.mean() <= 7.5
    assert (moving.cycles_in_range == base.cycles).all()
    assert moving.avg_distance_m.mean() < 0.75 * runs[runs.config == 1].avg_distance_m.mean()
