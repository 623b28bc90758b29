"""Adaptive Hot-Cold: the σ estimator against known σ, the block fit against a plain
least-squares reference, hysteresis, the equivalence with plain Hot-Cold for a one-entry
table, the table file, and the controller."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hotcold.errors import ConfigError, ReadingError
from hotcold.policies import Controller, ControllerBatch, PolicyConfig, Pose
from hotcold.policies.adaptive import (
    BLOCK_READINGS,
    curvature_norm,
    estimate_sigma_series,
    select_column,
)
from hotcold.policies.adaptive import FOLLOWER as ADAPTIVE
from hotcold.policies.adaptive_table import AdaptiveEntry, default_table, load_table
from hotcold.policies.config import pack_policy
from hotcold.sim import SimConfig, simulate

SPEEDS_KMH = (3.6, 7.2, 10.8, 14.4, 18.0)
SIGMAS_DB = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)


def _params(policy: PolicyConfig, link) -> np.ndarray:
    p = np.zeros(1, dtype=ADAPTIVE.params_dtype())
    p[0] = pack_policy(policy, link)
    return p


def _estimate(p, z, x, y) -> np.ndarray:
    st = np.zeros(1, dtype=ADAPTIVE.state_dtype())
    out = np.zeros(z.shape[0])
    estimate_sigma_series(p[0], st[0], z, x, y, out)
    return out


def test_curvature_norm_is_what_a_line_fit_leaves_of_k_squared():
    for m in range(3, 12):
        k = np.arange(m, dtype=float)
        design = np.column_stack([np.ones(m), k])
        coef, *_ = np.linalg.lstsq(design, k * k, rcond=None)
        rss = float(np.sum((k * k - design @ coef) ** 2))
        assert curvature_norm(m) == pytest.approx(rss, rel=1e-9)


def test_block_fit_equals_plain_least_squares_with_its_rank():
    """One block of readings with turns: the estimate after the block equals
    RSS/(M - rank) of numpy's least squares on (1, k, x, y) (no correction: target step 0,
    a far-away mean RSS)."""
    rng = np.random.default_rng(5)
    cfg = SimConfig.paper()
    link = cfg.radio.link_budget()
    p = _params(PolicyConfig(name="adaptive", target_step_m=0.0), link)
    for case in range(20):
        m = BLOCK_READINGS
        heading = np.cumsum(rng.choice([0.0, 2.4], size=m))
        step = rng.choice([0.0, 1.0, 2.0])
        x = 30.0 + np.concatenate([[0.0], np.cumsum(step * np.cos(heading[1:]))])
        y = 40.0 + np.concatenate([[0.0], np.cumsum(step * np.sin(heading[1:]))])
        z = -85.0 + 0.3 * x - 0.2 * y + rng.normal(0, 2.0, m)
        if case % 3 == 0:  # straight line: x, y collinear with k
            x = 30.0 + 1.5 * np.arange(m)
            y = np.full(m, 40.0)
        out = _estimate(p, z, x, y)
        k = np.arange(m, dtype=float)
        design = np.column_stack([np.ones(m), k, x - x[0], y - y[0]])
        coef, _, rank, _ = np.linalg.lstsq(design, z - z[0], rcond=None)
        rss = float(np.sum((z - z[0] - design @ coef) ** 2))
        # the correction term is zero only for a standing robot; otherwise it is tiny at
        # the mean RSS of -85 dBm (about 50 m)
        assert out[-1] ** 2 == pytest.approx(rss / (m - rank), rel=0.02, abs=1e-9)


@pytest.fixture(scope="module")
def tracked_runs():
    """Plain Hot-Cold (SWS 4) at every σ and speed; the estimator sees what it saw."""
    cfgs = [
        SimConfig.paper(
            cycles=2000, radio={"sigma_db": s}, robot={"speed_kmh": v}, policy={"sws": 4}
        )
        for v in SPEEDS_KMH
        for s in SIGMAS_DB
    ]
    seeds = [11, 12, 13, 14, 15, 16]
    return cfgs, seeds, simulate(cfgs, seeds, trajectories=True)


def test_sigma_estimate_is_unbiased_within_ten_percent(tracked_runs):
    """Property over σ 1-6 dB and robot speeds 3.6-18 km/h: the mean over seeds of the
    final estimate is within 10 % of the σ the readings were drawn with."""
    cfgs, seeds, res = tracked_runs
    link = cfgs[0].radio.link_budget()
    p = _params(PolicyConfig(name="adaptive"), link)
    worst = 0.0
    for i, cfg in enumerate(cfgs):
        finals = []
        for s in seeds:
            tr = res.trajectories[(i, s)]
            out = _estimate(
                p,
                tr["rssi_dbm"].to_numpy(),
                tr["robot_x"].to_numpy(),
                tr["robot_y"].to_numpy(),
            )
            finals.append(out[-1])
        rel = np.mean(finals) / cfg.radio.sigma_db - 1.0
        worst = max(worst, abs(rel))
        assert abs(rel) <= 0.10, (cfg.robot.speed_kmh, cfg.radio.sigma_db, rel)
    assert worst > 0.0


def _raw_block_sigma(z, x, y, m=BLOCK_READINGS):
    """Plain reference without the drift correction: blocks of m readings, numpy's least
    squares on (1, k, x, y), RSS/(m - rank) averaged over the blocks."""
    raw = []
    k = np.arange(m, dtype=float)
    for b in range(0, z.shape[0] - m + 1, m):
        sl = slice(b, b + m)
        design = np.column_stack([np.ones(m), k, x[sl] - x[b], y[sl] - y[b]])
        coef, _, rank, _ = np.linalg.lstsq(design, z[sl] - z[b], rcond=None)
        raw.append(np.sum((z[sl] - z[b] - design @ coef) ** 2) / (m - rank))
    return math.sqrt(np.mean(raw))


def test_drift_correction_removes_the_bias_of_a_fast_robot_near_its_target():
    """A robot driving back and forth at 2.5 m a cycle along a line 5 m from a standing
    target, σ = 1 dB: the uncorrected fit overestimates σ by more than 15 % (the curvature
    of the mean RSS along the path); the corrected estimate is within 5 %."""
    link = SimConfig.paper().radio.link_budget()
    rng = np.random.default_rng(3)
    n, leg, step = 6000, 40, 2.5
    t = np.arange(n)
    x = step * (t % leg) - step * leg / 2
    x = np.where((t // leg) % 2 == 0, x, -x)
    y = np.full(n, 5.0)
    z = link.rss_dbm(np.hypot(x, y)) + rng.normal(0, 1.0, n)
    raw = _raw_block_sigma(z, x, y)
    assert raw > 1.15
    p = _params(PolicyConfig(name="adaptive", max_ratio=1.0), link)
    assert _estimate(p, z, x, y)[-1] == pytest.approx(1.0, rel=0.05)


def _table(*rows):
    return tuple(AdaptiveEntry(robot_step_m=a, sigma_db=b, sws=c, phi_deg=d) for a, b, c, d in rows)


def test_select_column_hysteresis():
    table = _table((1.0, 0.0, 1, 137.0), (1.0, 2.0, 3, 137.0), (1.0, 4.0, 6, 137.0))
    link = SimConfig.paper().radio.link_budget()
    p = _params(PolicyConfig(name="adaptive", table=table, hysteresis_db=0.3), link)[0]
    # from column 1 (σ 2): midpoints 1 and 3, so switching needs < 0.7 or > 3.3
    assert select_column(p, 1, 3.2) == 1
    assert select_column(p, 1, 3.31) == 2
    assert select_column(p, 1, 0.75) == 1
    assert select_column(p, 1, 0.65) == 0
    assert select_column(p, 1, 9.0) == 2
    assert select_column(p, 0, 5.0) == 2  # a jump goes straight to the nearest column
    # an estimate wandering within ±0.29 dB of a midpoint never changes the column
    col = 1
    for v in 3.0 + 0.29 * np.sin(np.arange(200)):
        col = select_column(p, col, v)
        assert col == 1


def _switches(hyst: float, tau: float, sigma_true: float, seed: int = 0) -> tuple[int, int]:
    """Feed a standing robot readings of fading ``sigma_true``; return how often its table
    entry changed and the SWS it ended with."""
    table = _table((1.0, 1.0, 2, 137.0), (1.0, 3.0, 6, 137.0))
    link = SimConfig.paper().radio.link_budget()
    pol = PolicyConfig(
        name="adaptive",
        table=table,
        hysteresis_db=hyst,
        min_blocks=5,
        tau=tau,
    )
    batch = ControllerBatch(pol, link, 1)
    rng = np.random.default_rng(seed)
    for _ in range(6000):
        batch.step([-70.0 + rng.normal(0, sigma_true)], x=[0.0], y=[0.0], heading=[0.0])
    return int(batch._state["ad_switches"][0]), int(batch._state["ad_sws_now"][0])


def test_hysteresis_prevents_thrashing():
    """σ = 2 dB, exactly the midpoint of the table's columns 1 and 3 dB, so that the
    estimate wanders across the midpoint: without hysteresis the entry changes dozens of
    times in 6000 readings; with the default 0.3 dB never (three seeds); with a very short
    average (5 blocks) hysteresis still cuts the changes tenfold. A clear σ (4 dB) is
    followed with one change."""
    for seed in range(3):
        assert _switches(0.0, 50.0, 2.0, seed)[0] >= 20
        assert _switches(0.3, 50.0, 2.0, seed)[0] == 0
        assert _switches(0.5, 5.0, 2.0, seed)[0] * 10 <= _switches(0.0, 5.0, 2.0, seed)[0]
    assert _switches(0.3, 50.0, 4.0) == (1, 6)


@pytest.mark.parametrize("variant", ["algorithm1", "reference"])
def test_one_entry_table_equals_plain_hotcold(variant):
    """Adaptive Hot-Cold with a one-entry table is plain Hot-Cold with that SWS and φ, run
    for run and column for column, whatever its σ estimate says."""
    make = SimConfig.paper if variant == "algorithm1" else SimConfig.reference
    table = _table((2.0, 3.0, 5, 128.0))
    configs = []
    for sigma in (0.0, 2.0, 5.0):
        base = make(cycles=600, radio={"sigma_db": sigma}, robot={"speed_kmh": 10.8})
        configs.append(base.with_(policy={"sws": 5, "phi_deg": 128.0, "rotation": "cw"}))
        configs.append(
            base.with_(
                policy={
                    "name": "adaptive",
                    "table": [e.model_dump() for e in table],
                    "rotation": "cw",
                }
            )
        )
    res = simulate(configs, range(1, 7), trajectories=[(1, 3), (0, 3)])
    cols = res.columns
    n = 6
    for c in range(0, len(configs), 2):
        for name in (
            "avg_distance_m",
            "cycles_in_range",
            "cycles_in_halt",
            "decisions",
            "correct_decisions",
        ):
            assert np.array_equal(
                cols[name][c * n : (c + 1) * n], cols[name][(c + 1) * n : (c + 2) * n]
            ), name
    assert res.trajectories[(0, 3)].equals(res.trajectories[(1, 3)])


def test_adaptive_follows_its_table_in_a_simulation():
    """At σ 0 and 6 dB the robot ends on the table's entries for those σ (2 entries, far
    apart), which plain Hot-Cold with those SWS reproduces after the switch."""
    table = _table((1.0, 0.0, 1, 137.0), (1.0, 6.0, 8, 137.0))
    link = SimConfig.paper().radio.link_budget()
    for sigma, want in ((0.0, 1), (6.0, 8)):
        pol = PolicyConfig(
            name="adaptive",
            table=table,
            initial_sigma_db=3.1 if sigma == 0.0 else 2.9,
        )
        batch = ControllerBatch(pol, link, 1)
        rng = np.random.default_rng(1)
        x = y = 0.0
        heading = 0.0
        for _ in range(3000):
            d = math.hypot(x - 40.0, y)
            z = float(link.rss_dbm(max(d, 0.5))) + rng.normal(0, sigma)
            dec = batch.step([z], x=[x], y=[y], heading=[heading])
            heading = float(dec.heading[0])
            if dec.move[0]:
                x += math.cos(heading)
                y += math.sin(heading)
        assert int(batch._state["ad_sws_now"][0]) == want


def test_controller_runs_adaptive_and_needs_a_pose():
    link = SimConfig.paper().radio.link_budget()
    ctl = Controller(PolicyConfig(name="adaptive"), link)
    with pytest.raises(ReadingError, match="needs the robot's position"):
        ctl.step(-60.0)
    ctl.reset()
    d = ctl.step(-60.0, Pose(0.0, 0.0, 0.0))
    assert d.move is True


def test_default_table_is_a_full_grid_from_tune():
    table = default_table()
    steps = {e.robot_step_m for e in table}
    sigmas = {e.sigma_db for e in table}
    assert len(table) == len(steps) * len(sigmas) >= 2
    assert all(1 <= e.sws <= 10 for e in table)


def test_load_table_errors(tmp_path):
    good = tmp_path / "t.csv"
    good.write_text("robot_step_m,sigma_db,sws,phi_deg,extra\n1,0,1,137,x\n1,2,4,130,y\n")
    entries = load_table(good)
    assert [(e.sigma_db, e.sws, e.phi_deg) for e in entries] == [(0, 1, 137), (2, 4, 130)]
    cases = {
        "robot_step_m,sigma_db,sws\n1,0,1\n": "missing column.*phi_deg",
        "robot_step_m,sigma_db,sws,phi_deg\n1,0,1.5,137\n": "row 2: sws must be an integer",
        "robot_step_m,sigma_db,sws,phi_deg\n1,0,1,137\n1,0,2,137\n": "two entries",
        "robot_step_m,sigma_db,sws,phi_deg\n1,0,1,137\n2,1,2,137\n": "not a full grid",
        "robot_step_m,sigma_db,sws,phi_deg\n1,-1,1,137\n": "row 2: sigma_db",
        "robot_step_m,sigma_db,sws,phi_deg\n": "no rows",
    }
    for text, msg in cases.items():
        bad = tmp_path / "bad.csv"
        bad.write_text(text)
        with pytest.raises(ConfigError, match=msg):
            load_table(bad)
    with pytest.raises(ConfigError, match="cannot read"):
        load_table(tmp_path / "absent.csv")
