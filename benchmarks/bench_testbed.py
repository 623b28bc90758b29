"""Benchmark of the testbed (``hotcold.testbed``): one 60 s iteration, and many iterations of
every scenario and noise level, against the same runs in the open field as the baseline.

Run: ``.venv/bin/python benchmarks/bench_testbed.py [--repeats 5] [--iterations 1000]``
(or ``make bench``).

Cases, each timed from the call to the result (compilation or cache loading first, apart):

  one iteration  ``simulate`` of one 60 s iteration (120 cycles) of scenario 1 under
                 elevated noise: the hall's walls, sub-stepped motion with the ultrasonic
                 avoidance, Wi-Fi interference (aim: under 50 ms)
  all settings   ``run_scenario`` of the three scenarios × two noise levels with
                 ``--iterations`` seeded iterations each, statistics included (aim for
                 1,000 each, 6,000 runs: under 30 s on two cores)

Baseline, measured in the same run right after each repeat: the same runs in the open field
(no walls, no avoidance, no interference), so the ratio is the cost of the testbed's world
and interference model on this machine.
"""

from __future__ import annotations

import argparse
import statistics
import time

from hotcold.sim import simulate
from hotcold.testbed import run_scenario, scenario_config

#: the baseline: the same scenario in the open field, without avoidance or interference
OPEN_FIELD = {"world": None, "robot": {"safety": "none"}}


def time_call(fn, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--iterations", type=int, default=1000)
    args = ap.parse_args()
    cfg = scenario_config(1, "elevated")
    base = scenario_config(1, "normal", **OPEN_FIELD)
    t0 = time.perf_counter()
    simulate([cfg], [1])
    simulate([base], [1])
    run_scenario(1, "elevated", iterations=1, statistics_iterations=400)
    run_scenario(1, "normal", iterations=1, statistics_iterations=400, **OPEN_FIELD)
    print("testbed: Hot-Cold in the 35 m x 40 m hall, 60 s iterations (120 cycles)")
    print(f"  compile / cache load : {time.perf_counter() - t0:.2f} s (not counted below)")

    one, one_base = [], []
    for rep in range(max(args.repeats, 1) * 10):
        one += time_call(lambda rep=rep: simulate([cfg], [rep + 1]), 1)
        one_base += time_call(lambda rep=rep: simulate([base], [rep + 1]), 1)
    m, mb = statistics.median(one), statistics.median(one_base)
    print(
        f"  one iteration        : {1e3 * m:7.2f} ms median of {len(one)} "
        f"(aim < 50 ms); open field {1e3 * mb:.2f} ms: ratio {m / mb:.2f}x"
    )

    n = args.iterations

    def all_settings(world: bool):
        extra = {} if world else OPEN_FIELD
        for number in (1, 2, 3):
            for noise in ("normal", "elevated"):
                run_scenario(
                    number,
                    noise if world else "normal",
                    iterations=4,
                    statistics_iterations=n,
                    **extra,
                )

    full, full_base = [], []
    for _ in range(args.repeats):
        full += time_call(lambda: all_settings(True), 1)
        full_base += time_call(lambda: all_settings(False), 1)
    f, fb = statistics.median(full), statistics.median(full_base)
    print(
        f"  all settings         : {f:7.2f} s median of {args.repeats} for 6 x {n:,} "
        f"iterations ({6 * n / f:,.0f} iterations/s; aim for 6 x 1,000: < 30 s); "
        f"open field {fb:.2f} s: ratio {f / fb:.2f}x"
    )


if __name__ == "__main__":
    main()
