"""What one decision of each follower costs, against Hot-Cold's measured in the same run.

Run: ``.venv/bin/python benchmarks/bench_followers.py [--repeats 5]`` (or ``make bench``).

Three measurements per policy (Hot-Cold SWS 4, trilateration moving_lsq, the particle filter
with 100, 300, 1,000 and 3,000 particles, the gradient follower, the static control), each
the median over the repeats, the policies interleaved within every repeat so that they share
the machine's load:

  step        the follower's compiled step alone, in a compiled loop of 4,000 cycles: a
              robot closes on a target walking at 0.5 m/cycle, fading σ = 4 dB, the robot
              driven by its own decisions (so the filter resamples and probes as it would)
  controller  ``Controller.step`` from Python, one reading and pose per call, 2,000 calls:
              what the robot runtime pays per broadcast (validation and the batch-of-one
              call included)
  engine      the batch engine, one 2,000-cycle run per seed, 8 seeds, on one thread

Ratios are against Hot-Cold's value of the same repeat. The last lines state the particle
filter's margin at 1,000 particles on a Raspberry-Pi-class CPU: a broadcast every 0.5 s
(2 Hz), and a Pi 4 (Cortex-A72, 1.5 GHz) taken as 4-6x slower per core than this machine
(an assumption, not a measurement).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numba
import numpy as np
from numba import njit

from hotcold.policies import Controller, PolicyConfig, Pose, pack_policy
from hotcold.policies.codegen import bind
from hotcold.policies.core import signal_loss_rule
from hotcold.radio import RadioConfig, mean_rss
from hotcold.rng import STREAM_FADING, STREAM_POLICY, normal, stream_key
from hotcold.sim import SimConfig, simulate

LINK = RadioConfig().link_budget()
SIGMA = 4.0
STEP_CYCLES = 4000
CONTROLLER_CALLS = 2000
BROADCAST_S = 0.5  # 2 Hz
PI_SLOWDOWN = (4.0, 6.0)  # assumed: a Pi 4 core against this machine's


def follower_step(p, s, buf, reading, valid, x, y, h, aux, turning):  # pragma: no cover
    """Placeholder: bound to each follower's compiled step (``hotcold.policies.codegen``)."""
    raise NotImplementedError


def _closed_loop_template(params, state, buf, cycles, sigma, fading_key, intercept, slope):
    """``cycles`` decisions of one robot following a walking target; returns a checksum
    (the robot's final x) so the loop cannot be optimised away."""
    p = params[0]
    s = state[0]
    b = buf[0]
    aux = np.full(6, np.nan)
    rx, ry, h = 0.0, 20.0, 0.0
    tx, ty = 0.0, 0.0
    for k in range(cycles):
        a = 2.0 * math.pi * k / 400.0  # a 32 m-radius circle at 0.5 m/cycle
        tx = 32.0 * math.cos(a) - 32.0
        ty = 32.0 * math.sin(a)
        d = math.hypot(rx - tx, ry - ty)
        z = mean_rss(intercept, slope, d) + sigma * normal(fading_key, k)
        move, new_h, halted, win, ind = follower_step(p, s, b, z, True, rx, ry, h, aux, False)
        move, h, _, _, _ = signal_loss_rule(p, s, True, h, move, new_h, halted, win, ind)
        if move:
            rx += math.cos(h)
            ry += math.sin(h)
    return rx


_LOOPS: dict[str, object] = {}


def _closed_loop(cfg: PolicyConfig):
    """The closed loop compiled for ``cfg``'s follower (once per follower)."""
    spec = cfg.spec()
    if spec.name not in _LOOPS:
        _LOOPS[spec.name] = njit(bind(_closed_loop_template, follower_step=spec.step))
    return _LOOPS[spec.name]


POLICIES = {
    "Hot-Cold (SWS 4)": {"name": "hotcold", "sws": 4},
    "static": {"name": "static"},
    "trilateration (moving_lsq)": {"name": "trilateration"},
    "gradient": {"name": "gradient"},
    "particle filter, 100": {"name": "particle_filter", "particles": 100},
    "particle filter, 300": {"name": "particle_filter", "particles": 300},
    "particle filter, 1000": {"name": "particle_filter", "particles": 1000},
    "particle filter, 3000": {"name": "particle_filter", "particles": 3000},
}


def time_step(cfg: PolicyConfig, rep: int) -> float:
    """Seconds per compiled decision."""
    params = pack_policy(cfg, LINK)[None]
    state = np.zeros(1, dtype=cfg.spec().state_dtype())
    state["rng_key"] = stream_key(rep, STREAM_POLICY)
    buf = np.zeros((1, cfg.buffer_size()))
    key = np.uint64(stream_key(rep, STREAM_FADING))
    loop = _closed_loop(cfg)
    t0 = time.perf_counter()
    loop(params, state, buf, STEP_CYCLES, SIGMA, key, LINK.intercept_dbm, LINK.slope_db)
    return (time.perf_counter() - t0) / STEP_CYCLES


def time_controller(cfg: PolicyConfig, rep: int) -> float:
    """Seconds per ``Controller.step`` call."""
    ctl = Controller(cfg, LINK)
    ctl.reset(seed=rep)
    rng = np.random.default_rng(rep)
    rx, ry, h = 0.0, 20.0, 0.0
    zs = rng.normal(0.0, SIGMA, CONTROLLER_CALLS)
    t0 = time.perf_counter()
    for k in range(CONTROLLER_CALLS):
        d = math.hypot(rx - 10.0, ry)
        dec = ctl.step(float(LINK.rss_dbm(max(d, 0.1))) + zs[k], Pose(rx, ry, h))
        h = dec.heading
        if dec.move:
            rx += math.cos(h)
            ry += math.sin(h)
    return (time.perf_counter() - t0) / CONTROLLER_CALLS


def time_engine(policy: dict, rep: int) -> float:
    """Seconds per robot-cycle of the batch engine (one thread: 8 runs of 2,000 cycles)."""
    cfg = SimConfig.paper(radio={"sigma_db": SIGMA}, policy=policy)
    t0 = time.perf_counter()
    simulate(cfg, range(1 + 8 * rep, 9 + 8 * rep))
    return (time.perf_counter() - t0) / (8 * cfg.cycles)


def _fmt(s: float) -> str:
    return f"{s * 1e6:9.2f} µs" if s >= 1e-6 else f"{s * 1e9:9.1f} ns"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    numba.set_num_threads(1)
    t0 = time.perf_counter()
    for name, pol in POLICIES.items():  # compile / load every path once
        cfg = PolicyConfig(**pol)
        time_step(cfg, 0)
        time_controller(cfg, 0) if "3000" not in name else None
        simulate(SimConfig.paper(cycles=10, policy=pol), [1])
    print(f"followers: compile / cache load {time.perf_counter() - t0:.1f} s (not counted)")
    results: dict[str, dict[str, list[float]]] = {
        n: {"step": [], "controller": [], "engine": []} for n in POLICIES
    }
    for rep in range(1, args.repeats + 1):
        for name, pol in POLICIES.items():
            cfg = PolicyConfig(**pol)
            results[name]["step"].append(time_step(cfg, rep))
            results[name]["controller"].append(time_controller(cfg, rep))
            results[name]["engine"].append(time_engine(pol, rep))
    base = {k: statistics.median(v) for k, v in results["Hot-Cold (SWS 4)"].items()}
    print(f"per decision, median of {args.repeats} repeats (ratio: against Hot-Cold, same run)")
    print(
        f"  {'policy':28s} {'step':>12s} {'ratio':>8s} {'controller':>12s} {'ratio':>7s} "
        f"{'engine':>12s} {'ratio':>7s}"
    )
    med = {}
    for name, r in results.items():
        m = {k: statistics.median(v) for k, v in r.items()}
        med[name] = m
        print(
            f"  {name:28s} {_fmt(m['step'])} {m['step'] / base['step']:8.0f}x "
            f"{_fmt(m['controller'])} {m['controller'] / base['controller']:6.1f}x "
            f"{_fmt(m['engine'])} {m['engine'] / base['engine']:6.0f}x"
        )
    pf = med["particle filter, 1000"]
    per_update = max(pf["step"], pf["controller"])
    budget = BROADCAST_S
    for slow in PI_SLOWDOWN:
        pi = per_update * slow
        print(
            f"  particle filter, 1000 particles on a Pi 4 assumed {slow:g}x slower per core: "
            f"{pi * 1e3:.2f} ms per update, {100 * pi / budget:.2f} % of the 0.5 s between "
            f"broadcasts (margin {budget / pi:,.0f}x)"
        )


if __name__ == "__main__":
    main()
