"""Benchmark of the batch engine on three batch shapes, against two baselines of the same model.

Run: ``.venv/bin/python benchmarks/bench_simulator.py [--repeats 5]`` (or ``make bench``).

Model: Hot-Cold in the reference-compatible mode (REFERENCE-SIM.md), 2000 cycles a run.
Shapes, 7,000,000 robot-cycles each, timed from the call to the result (stream preparation,
target mobility and KPIs included; compilation or cache loading is timed apart, first):

  A  one call, 70 settings (σ 0..6 dB × SWS 1..10) × the same 50 seeds (the paper's sweep)
  B  one call, 1 setting × 3,500 distinct seeds
  C  70 calls, each 1 setting × its own 50 seeds

Baselines, measured in the same run right after each repeat of each shape (same machine
load), each on the same model and order of events:

  numpy   a plain NumPy batch implementation: all runs of a call as arrays, one vectorised
          step per cycle (numpy's own generator for the random draws)
  python  a plain per-run, per-cycle Python loop, timed on a sample of runs (its rate is
          per robot-cycle, so the sample size does not matter)

Each timed engine call follows an untimed one (steady state, as in a sweep, whose calls run
back to back). On the 2-core VM this is measured on, the first parallel call after a
single-threaded phase (the baselines, or an idle second) was up to 15 % slower in some runs
and not at all in others (the second core has to wake). That first call is timed too and
reported on its own line.

Ratios are per repeat (steady engine rate / baseline rate) and their median is reported. Then the
engine alone on shape B's batch at SWS 1, 4 and 10 (the cost per robot-cycle depends on the
setting: a small window turns more often), the whole-process timings of the command line
(median of 5 runs, warm cache) and the peak traced memory of 2,000 against 100,000 runs
(bounded memory: about the same).
"""

from __future__ import annotations

import argparse
import math
import statistics
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

from hotcold.sim import SimConfig, simulate

CYCLES = 2000
N_EXP = 2.8
A_1M = -(N_EXP / 2) * 20 * math.log10(2.4e9) + (N_EXP / 2) * 147.55 + 2.0  # RSS at 1 m
SLOPE = 10 * N_EXP
RANGE_M = 10 ** ((A_1M + 94.0) / SLOPE)
HALT_DBM = A_1M - SLOPE * math.log10(3.0)
PHI = math.radians(137.0)


def numpy_batch(sws: np.ndarray, sigma: np.ndarray, seed: int, cycles: int = CYCLES) -> float:
    """The reference model for every run at once with NumPy; returns the mean distance."""
    n = sws.shape[0]
    rng = np.random.default_rng(seed)
    tx = np.full(n, 50.0)
    ty = np.full(n, 50.0)
    rx = np.full(n, 50.0)
    ry = np.full(n, 50.0 + RANGE_M / 2)
    heading = np.zeros(n)
    wsum = np.zeros(n)
    count = np.zeros(n, dtype=np.int64)
    slots = np.zeros((n, 2))
    slot = np.zeros(n, dtype=np.int64)
    was_halted = np.zeros(n, dtype=bool)
    wx = np.zeros(n)
    wy = np.zeros(n)
    total = np.zeros(n)
    rows = np.arange(n)
    for k in range(cycles):
        if k > 0:
            total += np.hypot(rx - tx, ry - ty)
        if k % 100 == 0:
            wx, wy = 100.0 * rng.random(n), 100.0 * rng.random(n)
        dist = np.hypot(wx - tx, wy - ty)
        f = np.minimum(1.0, 0.5 / np.maximum(dist, 1e-300))
        tx = tx + f * (wx - tx)
        ty = ty + f * (wy - ty)
        d = np.maximum(np.hypot(rx - tx, ry - ty), 1e-3)
        z = A_1M - SLOPE * np.log10(d) + sigma * rng.standard_normal(n)
        halted = (z >= HALT_DBM) if k > 0 else np.zeros(n, dtype=bool)
        wsum += z
        count += 1
        full = count == sws
        mean = np.where(full, wsum / sws, 0.0)
        if k == 0:
            slots[full, 0] = mean[full]
        else:
            slots[rows[full], slot[full]] = mean[full]
            compare = full & ~halted & (slot == 1)
            turn = compare & (slots[:, 1] < slots[:, 0]) & ~was_halted
            heading = heading + np.where(turn, PHI, 0.0)
            slot = np.where(full & halted, 1 - slot, np.where(full & (slot == 0), 1, slot))
            slot = np.where(compare, 0, slot)
        wsum = np.where(full, 0.0, wsum)
        count = np.where(full, 0, count)
        was_halted = halted
        go = ~halted
        rx = rx + np.where(go, np.cos(heading), 0.0)
        ry = ry + np.where(go, np.sin(heading), 0.0)
    return float(total.mean() / cycles)


def python_run(seed: int, sws: int, sigma: float, cycles: int = CYCLES) -> float:
    """The reference model as a plain Python loop, one run; returns the average distance."""
    rng = np.random.default_rng(seed)
    tx = ty = 50.0
    rx, ry, heading = 50.0, 50.0 + RANGE_M / 2, 0.0
    window, slots, slot, was_halted = [], [0.0, 0.0], 0, False
    wx = wy = total = 0.0
    for k in range(cycles):
        if k > 0:
            total += math.hypot(rx - tx, ry - ty)
        if k % 100 == 0:
            wx, wy = 100.0 * rng.random(), 100.0 * rng.random()
        dist = math.hypot(wx - tx, wy - ty)
        if dist <= 0.5:
            tx, ty = wx, wy
        else:
            tx += 0.5 * (wx - tx) / dist
            ty += 0.5 * (wy - ty) / dist
        d = math.hypot(rx - tx, ry - ty)
        z = A_1M - SLOPE * math.log10(max(d, 1e-3)) + sigma * rng.standard_normal()
        halted = k > 0 and z >= HALT_DBM
        window.append(z)
        if len(window) == sws:
            mean = sum(window) / sws
            window = []
            if k == 0:
                slots[0] = mean
            else:
                slots[slot] = mean
                if halted:
                    slot = 1 - slot
                elif slot == 1:
                    if slots[1] < slots[0] and not was_halted:
                        heading += PHI
                    slot = 0
                else:
                    slot = 1
        was_halted = halted
        if not halted:
            rx += math.cos(heading)
            ry += math.sin(heading)
    return total / cycles


def sweep_configs() -> list[SimConfig]:
    base = SimConfig.reference()
    return [
        base.with_(radio={"sigma_db": float(s)}, policy={"sws": w})
        for s in range(7)
        for w in range(1, 11)
    ]


def shapes() -> dict[str, tuple[str, object, np.ndarray, np.ndarray]]:
    configs = sweep_configs()
    one = SimConfig.reference(radio={"sigma_db": 2.0}, policy={"sws": 4})
    sws_a = np.array([c.policy.sws for c in configs for _ in range(50)])
    sig_a = np.array([c.radio.sigma_db for c in configs for _ in range(50)])

    def shape_a():
        simulate(configs, range(1, 51))

    def shape_b():
        simulate(one, range(1, 3501))

    def shape_c():
        for i, cfg in enumerate(configs):
            simulate(cfg, range(1 + 50 * i, 51 + 50 * i))

    return {
        "A 70 settings x same 50 seeds, 1 call": ("A", shape_a, sws_a, sig_a),
        "B 1 setting x 3,500 seeds, 1 call": ("B", shape_b, np.full(3500, 4), np.full(3500, 2.0)),
        "C 70 calls x own 50 seeds": ("C", shape_c, sws_a, sig_a),
    }


def whole_process(args: list[str], repeats: int = 5) -> float:
    exe = Path(sys.executable).with_name("hotcold")
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([str(exe), *args], check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def peak_memory_mb(runs: int) -> float:
    cfg = SimConfig.reference(cycles=200, radio={"sigma_db": 2.0})
    simulate(cfg, range(runs))  # warm-up: one-time allocations are not counted
    tracemalloc.start()
    simulate(cfg, range(runs))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2**20


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    total = 7_000_000
    t0 = time.perf_counter()
    simulate(sweep_configs()[:2], range(1, 400))  # parallel kernels
    simulate(SimConfig.reference(), [1])  # serial kernels
    print("batch engine, Hot-Cold, reference model, 2000-cycle runs")
    print(f"  compile / cache load : {time.perf_counter() - t0:.2f} s (not counted below)")
    for label, (_, run, sws, sig) in shapes().items():
        rates, first, r_np, r_py = [], [], [], []
        for rep in range(args.repeats):
            t0 = time.perf_counter()
            run()  # the first call after the baselines (untimed for the ratios)
            first.append(total / (time.perf_counter() - t0))
            t0 = time.perf_counter()
            run()
            rates.append(total / (time.perf_counter() - t0))
            t0 = time.perf_counter()
            numpy_batch(sws, sig, rep)
            np_rate = sws.shape[0] * CYCLES / (time.perf_counter() - t0)
            sample = range(0, sws.shape[0], max(1, sws.shape[0] // 14))
            t0 = time.perf_counter()
            for i in sample:
                python_run(rep * 10_000 + i, int(sws[i]), float(sig[i]))
            py_rate = len(sample) * CYCLES / (time.perf_counter() - t0)
            r_np.append(rates[-1] / np_rate)
            r_py.append(rates[-1] / py_rate)
        print(f"  {label}")
        print(
            f"    engine   : {statistics.median(rates) / 1e6:6.1f} M robot-cycles/s median "
            f"({min(rates) / 1e6:.1f}-{max(rates) / 1e6:.1f} over {args.repeats} repeats)"
        )
        print(
            f"    1st call : {statistics.median(first) / 1e6:6.1f} M robot-cycles/s median "
            f"({min(first) / 1e6:.1f}-{max(first) / 1e6:.1f}), right after the baselines"
        )
        print(
            f"    vs numpy : {statistics.median(r_np):6.1f}x the NumPy batch implementation "
            f"(range {min(r_np):.1f}-{max(r_np):.1f}x)"
        )
        print(
            f"    vs python: {statistics.median(r_py):6.0f}x the pure-Python loop "
            f"(range {min(r_py):.0f}-{max(r_py):.0f}x)"
        )
    print(
        f"  by setting: 1 setting x 3,500 seeds, sigma 2 dB (median of {args.repeats}; "
        "shape B is SWS 4):"
    )
    for sws in (1, 4, 10):
        cfg = SimConfig.reference(radio={"sigma_db": 2.0}, policy={"sws": sws})
        rates = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            simulate(cfg, range(1, 3501))
            rates.append(total / (time.perf_counter() - t0))
        print(f"    SWS {sws:2d}   : {statistics.median(rates) / 1e6:6.1f} M robot-cycles/s")
    print("  whole process, warm cache (median of 5):")
    for argv in (
        ["--help"],
        ["simulate", "--help"],
        ["sweep", "--help"],
        ["reproduce", "--help"],
        ["analyze", "--help"],
        ["analyze", "exhaustive", "--help"],
        ["simulate", "--runs", "1"],
        ["simulate", "--radio", "reference", "--sigma", "2", "--runs", "3500", "--json"],
    ):
        print(f"    hotcold {' '.join(argv):55s} {whole_process(argv):.2f} s")
    small, large = peak_memory_mb(2_000), peak_memory_mb(100_000)
    print(
        f"  peak traced memory   : {small:.1f} MiB for 2,000 runs, {large:.1f} MiB for "
        f"100,000 runs of 200 cycles (result columns included): ratio {large / small:.1f}"
    )


if __name__ == "__main__":
    main()
