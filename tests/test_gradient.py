"""The RSS-gradient follower (hotcold.policies.gradient): the plane fit is exact least
squares, it refuses collinear tracks, the robot reaches a static target, and the engine and
the Controller run the same step."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from hotcold.policies import Controller, PolicyConfig, Pose
from hotcold.policies.gradient import plane_fit
from hotcold.radio import RadioConfig
from hotcold.sim import SimConfig
from replay_helpers import replay_through_controller

LINK = RadioConfig().link_budget()


@pytest.mark.parametrize("seed", range(5))
def test_plane_fit_recovers_a_known_plane_exactly(seed: int) -> None:
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-50, 50, (16, 2)) + rng.uniform(-1e3, 1e3, 2)  # far from the origin
    a, g = rng.uniform(-90, -30), rng.uniform(-3, 3, 2)
    rows = np.column_stack([pos, a + pos @ g])
    ok, a_hat, gx, gy = plane_fit(rows, 16, 0.1)
    assert ok
    np.testing.assert_allclose([a_hat, gx, gy], [a, *g], rtol=1e-9, atol=1e-8)


def test_plane_fit_is_the_least_squares_solution_on_noisy_readings() -> None:
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 5, (12, 2))
    z = -60 + pos @ [1.5, -0.5] + rng.normal(0, 4, 12)
    ok, a, gx, gy = plane_fit(np.column_stack([pos, z]), 12, 0.1)
    ref, *_ = np.linalg.lstsq(np.column_stack([np.ones(12), pos]), z, rcond=None)
    assert ok
    np.testing.assert_allclose([a, gx, gy], ref, rtol=1e-9)


def test_plane_fit_refuses_collinear_and_too_narrow_tracks() -> None:
    line = np.array([[t, 2.0 * t, -50.0 - t] for t in range(8)], dtype=float)
    assert not plane_fit(line, 8, 0.01)[0]
    narrow = line.copy()
    narrow[::2, 1] += 0.1  # 0.05 m across the track
    assert plane_fit(narrow, 8, 0.01)[0]
    assert not plane_fit(narrow, 8, 0.3)[0]
    assert not plane_fit(line, 2, 0.0)[0]


def test_window_must_span_a_dither_period() -> None:
    with pytest.raises(ValidationError, match=r"window \(6\) must be at least 2·dither_leg"):
        PolicyConfig(name="gradient", window=6, dither_leg=4)


@pytest.mark.parametrize("start", [(0.0, 0.0), (40.0, 30.0), (-10.0, 25.0)])
def test_robot_reaches_a_static_target(start: tuple[float, float]) -> None:
    target = np.array([15.0, 10.0])
    cfg = PolicyConfig(name="gradient")
    ctl = Controller(cfg, LINK)
    ctl.reset(seed=0, heading=1.0)
    r, h = np.array(start), 1.0
    for _ in range(200):
        d = ctl.step(float(LINK.rss_dbm(np.linalg.norm(target - r))), Pose(r[0], r[1], h))
        h = d.heading
        if d.halted:
            break
        if d.move:
            r = r + np.array([math.cos(h), math.sin(h)])
    assert d.halted
    assert np.linalg.norm(target - r) <= cfg.halt_distance_m


def test_engine_and_controller_run_the_same_step() -> None:
    cfg = SimConfig.paper(
        cycles=200, radio={"sigma_db": 3.0}, robot={"turn_cycles": 0}, policy={"name": "gradient"}
    )
    replay_through_controller(cfg, 4)
