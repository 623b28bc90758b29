"""Benchmark of the batch engine in a world with walls against the open field, same run.

Run: ``.venv/bin/python benchmarks/bench_world.py [--repeats 5]`` (or ``make bench``).

Model: Hot-Cold (the paper's preset, SWS 4, φ 137°, σ 4 dB) at 10 km/h, turns of 5 cycles
(2.5 s), the testbed's zigzag target (scenario 3: (5, 5) → (5, 11.5) in 10 s → (30, 25) in
20 s → (5, 35) in 20.5 s), robot from (30, 5), 120 cycles (60 s) a run, 2,000 seeds a call
(240,000 robot-cycles). Cases, each timed from the call to the result, interleaved per
repeat (same machine load), compilation or cache loading timed apart first:

  open field   no world: one step per cycle (``motion.drive``)
  empty world  a world with no walls: the sub-stepped drive (10 steps per cycle) alone
  hall         the 35 m × 40 m hall (4 walls), ultrasonic avoidance
  hall+walls   the hall with two partitions and two pillars (14 wall segments)

Each world case is reported as its rate and as the ratio of the open field's rate to it
(how many times slower), median over the repeats.
"""

from __future__ import annotations

import argparse
import statistics
import time

from hotcold.sim import SimConfig, simulate

SEEDS = range(1, 2001)
CYCLES = 120
ZIGZAG = [
    {"t_s": 0.0, "x": 5.0, "y": 5.0},
    {"t_s": 10.0, "x": 5.0, "y": 11.5},
    {"t_s": 30.0, "x": 30.0, "y": 25.0},
    {"t_s": 50.5, "x": 5.0, "y": 35.0},
]
HALL = {"width_m": 35.0, "height_m": 40.0}
WALLS = [[(20.0, 0.0), (20.0, 8.0)], [(0.0, 20.0), (3.0, 20.0)]]
PILLARS = [
    [(10.0, 25.0), (11.0, 25.0), (11.0, 26.0), (10.0, 26.0)],
    [(25.0, 10.0), (26.0, 10.0), (26.0, 11.0), (25.0, 11.0)],
]


def cases() -> dict[str, SimConfig]:
    base = SimConfig.paper(
        cycles=CYCLES,
        radio={"sigma_db": 4.0},
        robot={"start": (30.0, 5.0), "speed_kmh": 10.0, "turn_cycles": 5},
        mobility={"model": "scripted", "script": ZIGZAG},
    )
    ultra = {"safety": "ultrasonic"}
    return {
        "open field": base,
        "empty world": base.with_(world={}, robot=ultra),
        "hall": base.with_(world={"hall": HALL}, robot=ultra),
        "hall+walls": base.with_(
            world={"hall": HALL, "walls": WALLS, "obstacles": PILLARS}, robot=ultra
        ),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    configs = cases()
    work = len(SEEDS) * CYCLES
    t0 = time.perf_counter()
    for cfg in configs.values():
        simulate(cfg, SEEDS)  # parallel kernels
        simulate(cfg, [1])  # serial kernels
    print(f"batch engine in a world, Hot-Cold at 10 km/h, {CYCLES}-cycle runs x {len(SEEDS)}")
    print(f"  compile / cache load : {time.perf_counter() - t0:.2f} s (not counted below)")
    rates: dict[str, list[float]] = {name: [] for name in configs}
    for _ in range(args.repeats):
        for name, cfg in configs.items():
            t0 = time.perf_counter()
            simulate(cfg, SEEDS)
            rates[name].append(work / (time.perf_counter() - t0))
    open_rates = rates["open field"]
    for name, r in rates.items():
        slower = statistics.median(o / w for o, w in zip(open_rates, r, strict=True))
        print(
            f"  {name:12s}: {statistics.median(r) / 1e6:7.2f} M robot-cycles/s median "
            f"({min(r) / 1e6:.2f}-{max(r) / 1e6:.2f}); the open field is {slower:.1f}x this"
        )


if __name__ == "__main__":
    main()
