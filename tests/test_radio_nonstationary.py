"""Non-stationary fading: σ by schedule and by shadowing zone, against a plain reference;
off, the radio stage and the engine's results are those of the stationary model."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from hotcold.radio import (
    RadioConfig,
    ShadowZone,
    SigmaSegment,
    pack_radio,
    sample,
    sample_at,
    sigma_at,
)
from hotcold.sim import SimConfig, simulate


def reference_sigma(cfg: RadioConfig, k: int, x: float, y: float) -> float:
    """σ of a reading at cycle k received at (x, y), written plainly from the definition."""
    for z in cfg.shadow_zones:
        if z.x0 <= x <= z.x1 and z.y0 <= y <= z.y1:
            return z.sigma_db
    if not cfg.sigma_schedule:
        return cfg.sigma_db
    start = 0
    for seg in cfg.sigma_schedule:
        if start <= k < start + seg.cycles:
            return seg.sigma_db
        start += seg.cycles
    return cfg.sigma_schedule[-1].sigma_db


CFG = RadioConfig(
    sigma_db=1.5,
    sigma_schedule=[
        {"cycles": 100, "sigma_db": 0.0},
        {"cycles": 50, "sigma_db": 4.0},
        {"cycles": 1, "sigma_db": 2.5},
    ],
    shadow_zones=[
        {"x0": 0, "y0": 0, "x1": 10, "y1": 10, "sigma_db": 6.0},
        {"x0": 5, "y0": 5, "x1": 20, "y1": 8, "sigma_db": 3.0},  # overlaps: first wins
    ],
)


def test_sigma_at_matches_the_reference():
    rec = pack_radio(CFG)[()]  # the record itself (numba: a record, not a 0-d array)
    rng = np.random.default_rng(0)
    ks = np.concatenate([np.arange(0, 160), rng.integers(0, 10_000, 200)])
    pts = np.concatenate(
        [rng.uniform(-5, 25, (360, 2)), [[0, 0], [10, 10], [10.0001, 5], [20, 8], [5, 5]]]
    )
    for k, (x, y) in zip(np.resize(ks, len(pts)), pts, strict=True):
        assert sigma_at(rec, int(k), float(x), float(y)) == reference_sigma(
            CFG, int(k), float(x), float(y)
        )


def test_schedule_only_and_zones_only():
    sched = RadioConfig(sigma_db=9.0, sigma_schedule=[{"cycles": 3, "sigma_db": 1.0}])
    rec = pack_radio(sched)[()]
    assert [sigma_at(rec, k, 0.0, 0.0) for k in (0, 2, 3, 1000)] == [1.0, 1.0, 1.0, 1.0]
    zones = RadioConfig(
        sigma_db=2.0, shadow_zones=[{"x0": 0, "y0": 0, "x1": 1, "y1": 1, "sigma_db": 7.0}]
    )
    rec = pack_radio(zones)[()]
    assert sigma_at(rec, 5, 0.5, 0.5) == 7.0
    assert sigma_at(rec, 5, 1.5, 0.5) == 2.0


def test_off_is_the_stationary_sample():
    rec = pack_radio(RadioConfig(sigma_db=3.7))[()]
    rng = np.random.default_rng(1)
    for d, z, k, x, y in zip(
        rng.uniform(0, 80, 200),
        rng.normal(size=200),
        rng.integers(0, 1e6, 200),
        rng.normal(size=200),
        rng.normal(size=200),
        strict=True,
    ):
        assert sample_at(rec, d, z, int(k), x, y) == sample(rec, d, z)


def test_engine_readings_use_the_sigma_of_cycle_and_position():
    """Each reading of a non-stationary run is mean RSS + σ(k, robot position)·z_k, with
    z_k the seed's fading draw of cycle k (read off a σ = 1 run of the same seed)."""
    base = SimConfig.paper(cycles=400, radio={"drop_below_sensitivity": False})
    unit = base.with_(radio={"sigma_db": 1.0})
    ns = base.with_(radio=CFG.model_dump() | {"drop_below_sensitivity": False})
    # put a zone where the robot goes: around its start
    start_x, start_y = 50.0, 50.0 + base.radio.link_budget().range_m / 2
    ns = ns.with_(
        radio={
            "shadow_zones": [
                {
                    "x0": start_x - 3,
                    "y0": start_y - 30,
                    "x1": start_x + 3,
                    "y1": start_y + 3,
                    "sigma_db": 6.0,
                }
            ]
        }
    )
    res = simulate([unit, ns], [7], trajectories=True)
    link = base.radio.link_budget()
    tu, tn = res.trajectories[(0, 7)], res.trajectories[(1, 7)]
    z = tu["rssi_dbm"].to_numpy() - link.rss_dbm(tu["distance_m"].to_numpy())
    sig = np.array(
        [
            reference_sigma(ns.radio, k, x, y)
            for k, x, y in zip(tn["cycle"], tn["robot_x"], tn["robot_y"], strict=True)
        ]
    )
    want = link.rss_dbm(tn["distance_m"].to_numpy()) + sig * z
    np.testing.assert_allclose(tn["rssi_dbm"].to_numpy(), want, rtol=0, atol=1e-9)
    assert {0.0, 4.0, 2.5, 6.0} <= set(sig)  # every source of σ was exercised


def test_off_results_are_identical_to_the_stationary_model():
    """An empty schedule and no zones (the default) change nothing; a one-segment schedule
    of the base σ and a zone nobody enters give bit-identical runs."""
    base = SimConfig.paper(cycles=500, radio={"sigma_db": 3.0})
    same = base.with_(
        radio={
            "sigma_schedule": [{"cycles": 10, "sigma_db": 3.0}],
            "shadow_zones": [{"x0": 1e5, "y0": 1e5, "x1": 1e5 + 1, "y1": 1e5 + 1, "sigma_db": 9}],
        }
    )
    res = simulate([base, same], range(1, 6))
    n = 5
    for name, col in res.columns.items():
        if name != "config":
            assert np.array_equal(col[:n], col[n:]), name
    assert pack_radio(base.radio)["sigma_varies"] == 0


def test_validation():
    with pytest.raises(ValidationError, match="x0 < x1"):
        ShadowZone(x0=1, y0=0, x1=1, y1=2, sigma_db=1)
    with pytest.raises(ValidationError):
        SigmaSegment(cycles=0, sigma_db=1)
    with pytest.raises(ValidationError):
        RadioConfig(sigma_schedule=[{"cycles": 1, "sigma_db": 1}] * 33)
