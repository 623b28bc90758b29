"""The reference-compatible mode against a plain per-cycle transcription of REFERENCE-SIM.md."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hotcold.rng import STREAM_FADING, STREAM_MOBILITY, normal, stream_key, uniform
from hotcold.sim import SimConfig, simulate

W = H = 100.0
CYCLES = 600


def rss_reference(d: float) -> float:
    # RSS(d) = P_tx - (n/2)·20·log10(d) - (n/2)·20·log10(f) + (n/2)·147.55 + G_tx + G_rx
    n, f = 2.8, 2.4e9
    return (
        0.0 - (n / 2) * 20 * math.log10(d) - (n / 2) * 20 * math.log10(f) + (n / 2) * 147.55 + 0 + 2
    )


def reference_run(
    seed: int,
    sws: int,
    sigma: float,
    policy: str,
    robot_step: float = 1.0,
    cycles: int = CYCLES,
    phi_deg: float = 137.0,
) -> dict[str, float]:
    """One run of the published simulator's model, written plainly, one cycle at a time, in
    its order of events (REFERENCE-SIM.md): book the KPIs, move the target, take the reading,
    run the Hot-Cold logic, move the robot."""
    mob = np.uint64(stream_key(seed, STREAM_MOBILITY))
    radio = np.uint64(stream_key(seed, STREAM_FADING))
    # R: where RSS(d) equals the sensitivity; halt threshold: RSS at 3 m
    lo, hi = 1e-3, 1e6
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if rss_reference(mid) > -94.0 else (lo, mid)
    rng_m = lo
    halt_thr = rss_reference(3.0)
    tx, ty = W / 2, H / 2
    rx, ry = tx, ty + rng_m / 2
    heading = 0.0  # degrees, from +x toward +y
    window: list[float] = []
    slots = [0.0, 0.0]
    slot = 0
    halted_prev = False
    wx = wy = 0.0
    sum_d = 0.0
    in_range = in_halt = 0
    measured = [0.0, 0.0]  # distances of the readings of the last two cycles
    for cycle in range(cycles):
        # 1. KPIs from the distance as it stands, before anything moves; the average skips
        # cycle 0's distance; "in range" uses the distance measured two cycles earlier
        d = math.hypot(rx - tx, ry - ty)
        if cycle > 0:
            sum_d += d
        in_range += (measured[0] if cycle >= 2 else 0.0) < rng_m
        # 2. the target moves: random waypoint, a new waypoint at cycle 0 and every 100
        if cycle % 100 == 0:
            e = cycle // 100
            wx = W * uniform(mob, 2 * e)
            wy = H * uniform(mob, 2 * e + 1)
        step = 0.5
        dist = math.hypot(wx - tx, wy - ty)
        if dist <= step:
            tx, ty = wx, wy
        else:
            tx += step * (wx - tx) / dist
            ty += step * (wy - ty) / dist
        # 3. the reading, at the distance after the target's move, and the Hot-Cold logic
        d_read = math.hypot(rx - tx, ry - ty)
        measured = [measured[1], d_read]
        reading = rss_reference(d_read) + sigma * normal(radio, cycle)
        halted = False
        if policy == "static":
            halted = reading >= halt_thr
        elif cycle == 0:
            window.append(reading)
            if len(window) == sws:
                slots[0] = sum(window) / sws
                window = []
        else:
            halted = reading >= halt_thr
            window.append(reading)
            if len(window) == sws:
                mean = sum(window) / sws
                window = []
                slots[slot] = mean
                if halted:
                    slot = 1 - slot
                elif slot == 1:
                    if slots[1] < slots[0] and not halted_prev:
                        heading += phi_deg
                    slot = 0
                else:
                    slot = 1
        in_halt += halted
        halted_prev = halted
        # 4. the robot moves (or stays halted)
        if policy != "static" and not halted:
            rx += robot_step * math.cos(math.radians(heading))
            ry += robot_step * math.sin(math.radians(heading))
    return {
        "avg_distance_m": sum_d / cycles,
        "cycles_in_range": in_range,
        "cycles_in_halt": in_halt,
    }


@pytest.mark.parametrize(
    ("sws", "sigma", "policy"),
    [
        (1, 0.0, "hotcold"),
        (3, 2.0, "hotcold"),
        (4, 0.0, "hotcold"),
        (5, 4.0, "hotcold"),
        (7, 1.0, "hotcold"),
        (2, 3.0, "static"),
    ],
)
def test_reference_mode_matches_transcription(sws: int, sigma: float, policy: str) -> None:
    base = SimConfig.reference(cycles=CYCLES)
    own = {"sws": sws} if policy == "hotcold" else {}  # the control has no window
    cfg = base.with_(radio={"sigma_db": sigma}, policy={"name": policy, **own})
    seeds = [1, 2, 3, 11]
    got = simulate(cfg, seeds).runs
    for row in got.itertuples():
        want = reference_run(row.seed, sws, sigma, policy)
        assert row.avg_distance_m == pytest.approx(want["avg_distance_m"], rel=1e-9)
        assert row.cycles_in_range == want["cycles_in_range"]
        assert row.cycles_in_halt == want["cycles_in_halt"]


def test_reference_mode_robot_speed_sweep_matches() -> None:
    cfg = SimConfig.reference(
        cycles=CYCLES, robot={"speed_kmh": 18.0}, radio={"sigma_db": 2.0}, policy={"sws": 3}
    )
    row = simulate(cfg, [5]).runs.iloc[0]
    want = reference_run(5, 3, 2.0, "hotcold", robot_step=2.5)
    assert row.avg_distance_m == pytest.approx(want["avg_distance_m"], rel=1e-9)
    assert row.cycles_in_halt == want["cycles_in_halt"]


def test_static_control_averages_about_30_m() -> None:
    cfg = SimConfig.reference(policy={"name": "static"})
    runs = simulate(cfg, range(1, 51)).runs
    assert 26.0 < runs.avg_distance_m.mean() < 34.0
    # the control almost never halts
    assert runs.cycles_in_halt.mean() < 0.02 * cfg.cycles


def test_radio_noise_is_shared_by_configurations_of_a_seed() -> None:
    """Common random numbers: a run does not depend on what else is in the batch."""
    base = SimConfig.reference(cycles=400, radio={"sigma_db": 3.0})
    alone = simulate(base, [9]).runs.iloc[0]
    crowd = simulate([base.with_(policy={"sws": s}) for s in (1, 2)] + [base], [1, 9, 4]).runs
    row = crowd[(crowd.config == 2) & (crowd.seed == 9)].iloc[0]
    assert row.avg_distance_m == alone.avg_distance_m
    assert row.cycles_in_halt == alone.cycles_in_halt
    assert np.isfinite(row.avg_distance_m)
