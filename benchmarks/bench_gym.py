"""hotcold/Follow-v0 stepped N robots at a time, against Gymnasium's SyncVectorEnv over the
single environment, measured in the same run.

Run: ``.venv/bin/python benchmarks/bench_gym.py [--robots 1024] [--repeats 3]`` (or
``make bench``).

Both sides step the same configuration (the ``paper`` preset at σ = 4 dB, 2,000-cycle
episodes with autoreset) with the same pre-drawn random actions, after a warm-up step that
compiles. ``vector``: :class:`hotcold.gym.FollowVectorEnv`, N robots in one compiled call,
``--vector-steps`` steps; ``sync``: ``gymnasium.vector.SyncVectorEnv`` of N
:class:`hotcold.gym.FollowEnv`, ``--sync-steps`` steps (each is N single steps from Python).
Environment steps per second = robots × vector steps / seconds; the median over the
repeats, the two sides interleaved within every repeat so that they share the machine's
load. The ratio is the issue's target (at least 100× at 1,024 robots).

With ``--es`` (on by default) the same run also times one generation of the optimised
follower's evolution strategy on the engine (``hotcold.experiments.learn.evaluate``:
population 32 × 50 seeds × 2,000 cycles in one condition, the paper's preset at σ = 2 dB,
one ``simulate`` call), against one ``simulate`` call of Hot-Cold over the same 32 × 50
runs. (The shipped training scores 8 conditions × 40 seeds per candidate.)
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from gymnasium.vector import SyncVectorEnv

from hotcold.gym import FollowEnv, FollowVectorEnv

CONFIG = {"sigma_db": 4.0}


def _actions(rng: np.random.Generator, steps: int, n: int) -> np.ndarray:
    return rng.uniform([-0.2, -np.pi], [1.0, np.pi], (steps, n, 2))


def _time_vector(env, actions: np.ndarray) -> float:
    t = time.perf_counter()
    for a in actions:
        env.step(a)
    return time.perf_counter() - t


def _es_generation(population: int, seeds: int, cycles: int) -> tuple[float, float]:
    from hotcold.experiments.learn import Training, evaluate
    from hotcold.sim import SimConfig, simulate

    condition = {"radio": {"sigma_db": 2.0}}  # one condition: 32 x 50 runs in all
    training = Training(seeds=range(1, seeds + 1), cycles=cycles, conditions=(condition,))
    rng = np.random.default_rng(0)
    x0 = training.x0()
    pop = [np.clip(x0 + 0.2 * rng.standard_normal(x0.shape), 0, 1) for _ in range(population)]
    evaluate(training, pop[:1])  # compile (the parallel path: 50 seeds)
    t = time.perf_counter()
    evaluate(training, pop)
    es = time.perf_counter() - t
    base = [SimConfig.paper(cycles=cycles, radio={"sigma_db": 2.0})] * population
    simulate(base[:1], range(1, seeds + 1))  # compile
    t = time.perf_counter()
    simulate(base, range(1, seeds + 1))
    return es, time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=1024)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--vector-steps", type=int, default=2000)
    ap.add_argument("--sync-steps", type=int, default=10)
    ap.add_argument("--no-es", action="store_true", help="leave out the ES generation")
    args, _ = ap.parse_known_args()
    n = args.robots
    rng = np.random.default_rng(1)
    vec = FollowVectorEnv(n, **CONFIG)
    sync = SyncVectorEnv([lambda: FollowEnv(**CONFIG) for _ in range(n)])
    vec.reset(seed=0)
    sync.reset(seed=0)
    vec.step(_actions(rng, 1, n)[0])  # compile / warm
    sync.step(_actions(rng, 1, n)[0])
    fast, slow = [], []
    for _ in range(args.repeats):
        a = _actions(rng, args.vector_steps, n)
        fast.append(n * args.vector_steps / _time_vector(vec, a))
        a = _actions(rng, args.sync_steps, n)
        slow.append(n * args.sync_steps / _time_vector(sync, a))
    v, s = statistics.median(fast), statistics.median(slow)
    print(f"hotcold/Follow-v0, {n} robots, paper preset, sigma 4 dB, {args.repeats} repeats")
    print(f"  FollowVectorEnv (one compiled call) {v:14,.0f} env steps/s")
    print(f"  SyncVectorEnv over FollowEnv        {s:14,.0f} env steps/s")
    print(f"  ratio                               {v / s:14,.0f}x  (target >= 100x)")
    if not args.no_es:
        es, hc = _es_generation(32, 50, 2000)
        print("one ES generation (population 32 x 50 seeds x 2,000 cycles, one simulate call):")
        print(f"  optimised follower  {es:6.2f} s  ({32 * 50 * 2000 / es:,.0f} robot-cycles/s)")
        print(f"  Hot-Cold, same runs {hc:6.2f} s  (ratio {es / hc:.2f})")


if __name__ == "__main__":
    main()
