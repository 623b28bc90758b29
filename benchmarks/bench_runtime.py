"""Benchmark of the robot runtime's decision latency per broadcast, against the period.

Run: ``.venv/bin/python benchmarks/bench_runtime.py [--periods 20000]`` (or ``make bench``).

What is timed: one broadcast period of the loop (``hotcold.runtime.loop.Follower``), from the
poll of the RSSI source to the last drive command of the period: poll, validation, the
compiled controller step, the range sensors and the avoidance rule, the drive commands
and (in the ``logged`` case) the CSV row written and flushed. The adapters are the simulated
ones (``hotcold.runtime.adapters.sim``: the radio stage and the target's mobility are part of
the poll), on a simulated clock, so nothing waits; each period's latency is taken with
``time.perf_counter`` by the loop itself (``Follower.latencies_s``).

Baselines, measured in the same run: the bare ``Controller.step`` on the same readings (the
decision core alone, its Python wrapper included), and the broadcast period (0.5 s), the
budget a real robot has. Reported: median and p99 per period, their ratio to the bare
step, and p99 as a fraction of the period.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from hotcold.policies import Controller
from hotcold.runtime.adapters.sim import SimRadio, SimWorld
from hotcold.runtime.clock import SimClock
from hotcold.runtime.log import ReadingLog
from hotcold.runtime.loop import Follower, LoopConfig
from hotcold.safety import pack_safety
from hotcold.sim import SimConfig


def loop_latencies(cfg: SimConfig, periods: int, log_path: Path | None) -> np.ndarray:
    clock = SimClock()
    world = SimWorld(cfg, 1, clock)
    ctl = Controller(cfg.policy, world.link)
    ctl.reset(1, 0.0)
    loop = Follower(
        ctl,
        SimRadio(world),
        world.drive,
        clock=clock,
        safety=pack_safety("ultrasonic"),
        rangers=world.rangers(),
        odometry=world.drive,
        config=LoopConfig(
            period_s=cfg.cycle_s, speed_mps=cfg.robot.speed_kmh / 3.6, stale_periods=10**6
        ),
        log=ReadingLog(log_path) if log_path is not None else None,
        truth=world.distance,
    )
    loop.run(periods * cfg.cycle_s)
    return np.array(loop.latencies_s)


def step_latencies(cfg: SimConfig, periods: int) -> np.ndarray:
    ctl = Controller(cfg.policy, cfg.radio.link_budget())
    ctl.reset(1, 0.0)
    z = np.random.default_rng(1).normal(-70.0, 4.0, periods)
    out = np.empty(periods)
    for k in range(periods):
        t0 = time.perf_counter()
        ctl.step(float(z[k]))
        out[k] = time.perf_counter() - t0
    return out


def describe(name: str, lat: np.ndarray, base: np.ndarray, period: float) -> None:
    med, p99 = float(np.median(lat)), float(np.percentile(lat, 99))
    bmed, bp99 = float(np.median(base)), float(np.percentile(base, 99))
    print(
        f"{name:28s} median {med * 1e6:8.1f} µs  p99 {p99 * 1e6:8.1f} µs  "
        f"max {lat.max() * 1e3:6.2f} ms  ×step {med / bmed:5.1f} (p99 {p99 / bp99:5.1f})  "
        f"p99/period {p99 / period:.2e}"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--periods", type=int, default=20_000)
    n = ap.parse_args().periods
    print(f"{n} broadcast periods per case; latencies per period")
    for preset in ("paper", "prototype"):
        cfg = SimConfig.preset(preset, radio={"sigma_db": 4.0})
        loop_latencies(cfg, 50, None)  # compile or load the cache first
        step_latencies(cfg, 50)
        base = step_latencies(cfg, n)
        print(f"-- preset {preset}")
        describe("Controller.step (baseline)", base, base, cfg.cycle_s)
        describe("loop period", loop_latencies(cfg, n, None), base, cfg.cycle_s)
        with tempfile.TemporaryDirectory() as d:
            lat = loop_latencies(cfg, n, Path(d) / "log.csv")
        describe("loop period, CSV log", lat, base, cfg.cycle_s)
    print(f"broadcast period: {SimConfig().cycle_s} s")


if __name__ == "__main__":
    main()
