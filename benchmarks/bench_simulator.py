"""Benchmark of the batch simulator on the paper's σ × SWS sweep (reference model).

Run: ``.venv/bin/python benchmarks/bench_simulator.py [--seeds 50] [--baseline-seeds 1]``.

Workload: σ 0..6 dB × SWS 1..10 × 50 seeds × 2000 cycles = 7,000,000 robot-cycles, Hot-Cold
in reference-compatible mode. Compilation (or loading the numba cache) is timed separately
from the sweep. The baseline is a straightforward pure-Python per-run, per-cycle loop of the
same reference model (REFERENCE-SIM.md), timed on the first ``--baseline-seeds`` seeds of
every setting right after each sweep repeat (so both see the same machine load); the ratio
compares cycles per second, per repeat, and its median is reported. Memory: peak traced
allocations of a sweep without trajectories, for runs of 2,000 and of 20,000 cycles
(bounded memory means the two are about the same).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
import tracemalloc

from hotcold.sim import SimConfig, run_streams, simulate


def plain_reference_run(seed: int, sws: int, sigma: float, cycles: int) -> float:
    """The reference model as a plain Python loop; returns the average distance."""
    n, f = 2.8, 2.4e9
    a = -(n / 2) * 20 * math.log10(f) + (n / 2) * 147.55 + 2.0  # RSS at 1 m [dBm]
    rng_m = 10 ** ((a + 94.0) / 28.0)
    halt = a - 28.0 * math.log10(3.0)
    mob, radio = run_streams(seed)
    tx = ty = 50.0
    rx, ry, heading = 50.0, 50.0 + rng_m / 2, 0.0
    window, slots, slot, was_halted = [], [0.0, 0.0], 0, False
    wx = wy = total = 0.0
    for cycle in range(cycles):
        d = math.hypot(rx - tx, ry - ty)
        total += d
        z = a - 28.0 * math.log10(max(d, 1e-3)) + sigma * radio.standard_normal()
        halted = cycle > 0 and z >= halt
        window.append(z)
        if len(window) == sws:
            mean = sum(window) / sws
            window = []
            if cycle == 0:
                slots[0] = mean
            else:
                slots[slot] = mean
                if halted:
                    slot = 1 - slot
                elif slot == 1:
                    if slots[1] < slots[0] and not was_halted:
                        heading += math.radians(137.0)
                    slot = 0
                else:
                    slot = 1
        was_halted = halted
        if not halted:
            rx += math.cos(heading)
            ry += math.sin(heading)
        if cycle % 100 == 0:
            wx, wy = 100.0 * mob.random(), 100.0 * mob.random()
        dist = math.hypot(wx - tx, wy - ty)
        if dist <= 0.5:
            tx, ty = wx, wy
        else:
            tx += 0.5 * (wx - tx) / dist
            ty += 0.5 * (wy - ty) / dist
    return total / cycles


def sweep_configs(cycles: int = 2000) -> list[SimConfig]:
    base = SimConfig.reference(cycles=cycles)
    return [
        base.with_(radio={"sigma_db": float(s)}, policy={"sws": w})
        for s in range(7)
        for w in range(1, 11)
    ]


def peak_memory_mb(cycles: int, seeds: int) -> float:
    configs = sweep_configs(cycles)
    simulate(configs, range(1, seeds + 1))  # warm-up: one-time allocations are not counted
    tracemalloc.start()
    simulate(configs, range(1, seeds + 1))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2**20


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--baseline-seeds", type=int, default=1)
    args = ap.parse_args()
    configs = sweep_configs()
    t0 = time.perf_counter()
    simulate(configs[:1], [1], chunk_cycles=16)
    compile_s = time.perf_counter() - t0
    cycles_total = len(configs) * args.seeds * 2000
    # Each repeat times the sweep and then the baseline right after it, so both see the
    # same machine load; the ratio is taken per repeat and its median reported.
    times, base_rates, ratios = [], [], []
    base_cycles = len(configs) * args.baseline_seeds * 2000
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        simulate(configs, range(1, args.seeds + 1))
        times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        for s in range(7):
            for w in range(1, 11):
                for seed in range(1, args.baseline_seeds + 1):
                    plain_reference_run(seed, w, float(s), 2000)
        base_rates.append(base_cycles / (time.perf_counter() - t0))
        ratios.append(cycles_total / times[-1] / base_rates[-1])
    best, median = min(times), statistics.median(times)
    base_rate = statistics.median(base_rates)
    rate = cycles_total / median
    print("batch simulator, paper sigma x SWS sweep, reference model")
    print(
        f"  workload            : {cycles_total:,} robot-cycles "
        f"({len(configs)} settings x {args.seeds} seeds x 2000 cycles)"
    )
    print(f"  compile / cache load: {compile_s:.2f} s (not counted below)")
    print(
        f"  sweep time          : median {median:.3f} s, best {best:.3f} s "
        f"over {args.repeats} repeats"
    )
    print(
        f"  throughput          : {rate / 1e6:.1f} M robot-cycles/s (median), "
        f"{cycles_total / best / 1e6:.1f} M (best)"
    )
    print(
        f"  pure-Python baseline: {base_rate / 1e6:.3f} M robot-cycles/s "
        f"(median; {base_cycles:,} cycles = {args.baseline_seeds} seed(s) per setting, "
        f"timed after each sweep repeat)"
    )
    print(
        f"  ratio               : {statistics.median(ratios):.0f}x the pure-Python loop "
        f"(median of {args.repeats} paired repeats; range {min(ratios):.0f}-{max(ratios):.0f}x)"
    )
    m2k = peak_memory_mb(2000, 10)
    m20k = peak_memory_mb(20000, 10)
    print(
        f"  peak traced memory  : {m2k:.1f} MiB for 2,000-cycle runs, {m20k:.1f} MiB for "
        f"20,000-cycle runs (70 settings x 10 seeds, no trajectories): ratio "
        f"{m20k / m2k:.2f}"
    )


if __name__ == "__main__":
    main()
