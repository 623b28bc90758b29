"""Benchmark of ``hotcold tune``'s search for one condition: successive halving against the
full search of the same grid, in the same run.

Run: ``.venv/bin/python benchmarks/bench_tune.py [--sigma 2] [--seeds 100] [--step 1]``.

Condition: the paper preset, σ = 2 dB, robot 7.2 km/h, target 3.6 km/h, 2000 cycles.
Grid: SWS 1..10 × φ 90..180° (step 1: 910 candidates) × 100 seeds, the same seeds for every
candidate (common random numbers): 182 M robot-cycles for the full search. Compilation (or
cache loading) is done first, on a small search, and not timed.

Printed: the wall time of each search, the robot-cycles each simulated, their ratio (full /
halving), whether both found the same best (SWS, φ), and the best with its runner-up and
the paired 95 % interval.
"""

from __future__ import annotations

import argparse
import time

from hotcold.experiments.tune import Condition, search
from hotcold.sim import SimConfig


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sigma", type=float, default=2.0)
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--cycles", type=int, default=2000)
    ap.add_argument("--step", type=float, default=1.0, help="φ step [°]")
    args = ap.parse_args()
    base = SimConfig.paper(cycles=args.cycles)
    cond = Condition(args.sigma, 7.2, 3.6)
    sws = list(range(1, 11))
    n_phi = int(round(90 / args.step)) + 1
    phi = [90.0 + i * args.step for i in range(n_phi)]
    seeds = list(range(1, args.seeds + 1))
    search(base.with_(cycles=50), cond, [1, 2], [90.0, 137.0], [1, 2, 3])  # compile
    out = {}
    for halving in (True, False):
        t0 = time.perf_counter()
        res = search(base, cond, sws, phi, seeds, halving=halving)
        out[halving] = (time.perf_counter() - t0, res)
    (th, rh), (tf, rf) = out[True], out[False]
    print(
        f"grid: {len(sws)} SWS x {len(phi)} phi x {len(seeds)} seeds x {args.cycles} cycles, "
        f"sigma {args.sigma:g} dB"
    )
    print(
        f"halving: {th:7.2f} s, {rh.robot_cycles / 1e6:8.1f} M robot-cycles, survivors "
        f"per stage {rh.survivors}"
    )
    print(f"full:    {tf:7.2f} s, {rf.robot_cycles / 1e6:8.1f} M robot-cycles")
    print(f"ratio full/halving: time {tf / th:.2f}x, work {rf.robot_cycles / rh.robot_cycles:.2f}x")
    print(f"engine rate (full): {rf.robot_cycles / tf / 1e6:.1f} M robot-cycles/s")
    print(f"same best: {rh.best == rf.best} (halving {rh.best}, full {rf.best})")
    print(
        f"best {rf.best}: {rf.best_value:.3f} m; runner-up {rf.runner_up}: "
        f"{rf.runner_up_value:.3f} m; difference {rf.diff_mean:+.3f} m, 95 % CI "
        f"[{rf.diff_ci[0]:+.3f}, {rf.diff_ci[1]:+.3f}]"
    )


if __name__ == "__main__":
    main()
