"""Benchmark of the section-4 analyses: numba exhaustive solver vs. a plain NumPy loop.

Run: ``.venv/bin/python benchmarks/bench_analysis.py [--baseline-runs N] [--whole-range]``.
Prints the time of the full default exhaustive analysis (7,534,800 walks; numba compile/cache
load timed separately), of phi 90-179 (with ``--whole-range`` also of phi 1-359), of the full
numerical analysis, and the speed-up over a plain loop over runs that uses NumPy scalars per
walk. The baseline runs on a random subset of the walks and is extrapolated to the full count
(said so in the output).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from hotcold.analysis.exhaustive import degree_table, run_exhaustive
from hotcold.analysis.numerical import run_numerical


def numpy_walk(
    phi: int,
    beta: int,
    rho: float,
    tau: float,
    cos_t: np.ndarray,
    sin_t: np.ndarray,
    cap: int = 10_000,
) -> int:
    """One walk, same conventions as the numba kernel, with NumPy arrays and math."""
    target = rho * np.array([cos_t[beta], sin_t[beta]])
    pos = np.zeros(2)
    heading = 0
    d = float(np.linalg.norm(target - pos))
    if d <= tau:
        return 0
    for n in range(1, cap + 1):
        pos = pos + np.array([cos_t[heading], sin_t[heading]])
        d_new = float(np.linalg.norm(target - pos))
        if d_new <= tau:
            return n
        if d_new > d:
            heading = (heading + phi) % 360
        d = d_new
    return -1


def main() -> None:
    """Time the analyses and the baseline; print the results."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--baseline-runs", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--whole-range", action="store_true", help="also time phi 1-359 (about a minute)"
    )
    args = parser.parse_args()
    print(f"cpus: {os.cpu_count()}, numba threads: {os.environ.get('NUMBA_NUM_THREADS', 'all')}")

    t0 = time.perf_counter()
    run_exhaustive(121, 121, 0, 1, 10, 11, 1, 2)  # compile or load the numba cache
    print(f"numba compile / cache load: {time.perf_counter() - t0:.2f} s")
    times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        res = run_exhaustive()
        times.append(time.perf_counter() - t0)
    fast = min(times)
    print(
        f"exhaustive (numba), {res.runs:,} walks: best of {args.repeats} = {fast:.2f} s "
        f"(runs: {', '.join(f'{t:.2f}' for t in times)}); best phi {res.best_phi}, "
        f"{res.best_mean:.5f} mean steps, capped {int(res.capped.sum())}"
    )
    for lo, hi in ((90, 179),) + (((1, 359),) if args.whole_range else ()):
        t0 = time.perf_counter()
        wide = run_exhaustive(lo, hi)
        print(
            f"exhaustive phi {lo}-{hi}, {wide.runs:,} walks: {time.perf_counter() - t0:.2f} s; "
            f"best phi {wide.best_phi} ({wide.best_mean:.5f}), never halt "
            f"{int(wide.non_converging.sum()):,}, capped {int(wide.capped.sum()):,}"
        )

    t0 = time.perf_counter()
    num = run_numerical()
    print(
        f"numerical (NumPy), 23 x 31 x 360 trials: {time.perf_counter() - t0:.2f} s; "
        f"best phi {num.best_phi}, {num.best_mean:.4f} mean rotations"
    )

    rng = np.random.default_rng(0)
    n = args.baseline_runs
    sample = np.column_stack(
        [
            rng.integers(121, 144, n),
            rng.integers(0, 360, n),
            rng.integers(10, 101, n),
            rng.integers(1, 11, n),
        ]
    )
    cos_t, sin_t = degree_table()
    t0 = time.perf_counter()
    steps = [numpy_walk(int(p), int(b), float(r), float(t), cos_t, sin_t) for p, b, r, t in sample]
    base = time.perf_counter() - t0
    extrapolated = base / n * res.runs
    print(
        f"plain NumPy loop baseline: {n} random walks in {base:.2f} s "
        f"(mean {np.mean(steps):.2f} steps), EXTRAPOLATED to {res.runs:,} walks: "
        f"{extrapolated:.0f} s"
    )
    print(f"speed-up numba / plain NumPy loop: {extrapolated / fast:.0f}x")
    print(f"target: full exhaustive < 10 s: {'OK' if fast < 10 else 'MISSED'}")


if __name__ == "__main__":
    main()
