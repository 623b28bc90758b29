"""The simulated world answers the target's position at any cycle, in any order (issue 18,
item 6: the demo crashed with "cycle N: the simulated target has moved on past it" when one
thread's clock reading crossed into a new chunk of the walk before another, earlier reading
was used). A clock that jumps stands in for the threads' readings, deterministically."""

from __future__ import annotations

import numpy as np

from hotcold.runtime.adapters.sim import SimWorld
from hotcold.sim import SimConfig


class JumpingClock:
    """A clock that reads whatever it is set to."""

    def __init__(self, t: float = 100.0) -> None:
        self.t = t

    def now(self) -> float:
        return self.t


def reference_walk(cfg: SimConfig, seed: int, cycles: int) -> np.ndarray:
    """The target's positions asked for in order, cycle by cycle, on a world of its own."""
    world = SimWorld(cfg, seed, JumpingClock())
    return np.array([world.target_at_cycle(k) for k in range(cycles)])


def test_a_reading_from_before_a_new_chunk_still_gets_its_cycle() -> None:
    cfg = SimConfig()
    clock = JumpingClock(100.0)
    world = SimWorld(cfg, 3, clock)
    walk = reference_walk(cfg, 3, 2000)
    period = cfg.cycle_s
    clock.t = 100.0 + 300.25 * period  # one thread reads the clock in cycle 300 ...
    assert world.target(clock.now()) == tuple(walk[300])
    stale = 100.0 + 22.5 * period  # ... another uses the time it read in cycle 22
    assert world.target(stale) == tuple(walk[22])
    clock.t = 100.0 + 1999.0 * period  # far ahead at once: several chunks in one call
    assert world.target(clock.now()) == tuple(walk[1999])
    assert world.target(100.0 + 255.9 * period) == tuple(walk[255])  # a chunk's last cycle
    assert world.target(100.0 + 256.0 * period) == tuple(walk[256])  # and the next's first


def test_any_order_of_cycles_gives_the_walk_in_order() -> None:
    cfg = SimConfig()
    walk = reference_walk(cfg, 11, 1500)
    world = SimWorld(cfg, 11, JumpingClock())
    order = np.random.default_rng(0).permutation(1500)
    got = np.array([world.target_at_cycle(int(k)) for k in order])
    np.testing.assert_array_equal(got, walk[order])
