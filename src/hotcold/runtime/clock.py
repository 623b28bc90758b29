"""The runtime's clocks: the real monotonic clock of a robot, and a simulated one.

Both implement ``hotcold.runtime.protocols.Clock``. The loop reads the time only from its
clock and waits only through it, so the same loop runs a robot in real time or a simulated
follow as fast as the computer can (a 60 s follow in a fraction of a second).
"""

from __future__ import annotations

import math
import time

from hotcold.errors import ConfigError

__all__ = ["MonotonicClock", "SimClock"]


class MonotonicClock:
    """Real time: ``time.monotonic`` (seconds, never going backwards)."""

    def now(self) -> float:
        return time.monotonic()

    def sleep_until(self, t_s: float) -> None:
        """Sleep until ``t_s``; a time already past returns at once. Ctrl-C interrupts it."""
        delay = t_s - time.monotonic()
        if delay > 0:
            time.sleep(delay)


class SimClock:
    """Simulated time: ``sleep_until`` advances the clock to the time asked for at once.

    ``start_s``: the time it starts at. ``realtime_factor``: ``None`` (the default) runs as
    fast as possible; a number ``f`` also sleeps ``Δt / f`` of real time for each simulated
    ``Δt`` (``f = 1``: real time, ``f = 10``: ten times faster), for watching a simulation.
    """

    def __init__(self, start_s: float = 0.0, realtime_factor: float | None = None) -> None:
        if not math.isfinite(start_s):
            raise ConfigError(f"start_s: must be a finite time [s], got {start_s!r}")
        if realtime_factor is not None and not (
            math.isfinite(realtime_factor) and realtime_factor > 0
        ):
            raise ConfigError(
                f"realtime_factor: must be a positive number or None, got {realtime_factor!r}"
            )
        self._now = float(start_s)
        self._factor = realtime_factor

    def now(self) -> float:
        return self._now

    def sleep_until(self, t_s: float) -> None:
        """Advance to ``t_s`` (never backwards: a time already past leaves the clock)."""
        if t_s > self._now:
            if self._factor is not None:
                time.sleep((t_s - self._now) / self._factor)
            self._now = float(t_s)

    def advance(self, dt_s: float) -> None:
        """Advance by ``dt_s`` seconds (tests)."""
        self.sleep_until(self._now + dt_s)
