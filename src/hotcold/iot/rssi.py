"""What the sensor node attaches to each received packet: an RSSI and the two positions.

On hardware the radio adapter measures the RSSI of every frame (an XBee API receive frame
carries it) and reports it with :meth:`ReportedRssi.report`; in simulation the RSSI comes from
``hotcold.radio``'s link budget at the distance between the robot and the person, whose
positions a ``PositionProvider`` supplies (the simulated robot and target). The positions are
stored with the observation, so a recorded run can be replayed and scored against the truth.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from typing import Protocol, runtime_checkable

__all__ = [
    "FunctionPositions",
    "NoRssi",
    "PositionProvider",
    "RadioModelRssi",
    "ReportedRssi",
    "RssiProvider",
    "StaticPositions",
]

XY = tuple[float, float]


@runtime_checkable
class PositionProvider(Protocol):
    def positions(self, thing: str, t: float) -> tuple[XY | None, XY | None]:
        """``(robot, target)`` positions [m] at Unix time ``t`` (None where unknown)."""
        ...


@runtime_checkable
class RssiProvider(Protocol):
    def measure(self, thing: str, t: float) -> tuple[float | None, XY | None, XY | None]:
        """``(rssi_dbm, robot, target)`` for a packet of ``thing`` received at ``t``."""
        ...


class StaticPositions:
    """Fixed positions; ``targets`` maps a platform id to its position. Call :meth:`move` to
    change them (thread-safe)."""

    def __init__(self, robot: XY | None = None, targets: dict[str, XY] | None = None) -> None:
        self._lock = threading.Lock()
        self._robot = robot
        self._targets = dict(targets or {})

    def move(self, *, robot: XY | None = None, thing: str | None = None, target: XY | None = None):
        with self._lock:
            if robot is not None:
                self._robot = robot
            if thing is not None and target is not None:
                self._targets[thing] = target

    def positions(self, thing: str, t: float) -> tuple[XY | None, XY | None]:
        with self._lock:
            return self._robot, self._targets.get(thing)


class FunctionPositions:
    """Positions from a function ``f(thing, t) -> (robot, target)`` (a simulated world)."""

    def __init__(self, f: Callable[[str, float], tuple[XY | None, XY | None]]) -> None:
        self._f = f

    def positions(self, thing: str, t: float) -> tuple[XY | None, XY | None]:
        return self._f(thing, t)


class NoRssi:
    """No RSSI measurement (a fixed node without a radio that reports one)."""

    def __init__(self, positions: PositionProvider | None = None) -> None:
        self._positions = positions

    def measure(self, thing: str, t: float):
        robot, target = self._positions.positions(thing, t) if self._positions else (None, None)
        return None, robot, target


class RadioModelRssi:
    """RSSI from ``hotcold.radio``'s link budget: ``RSS(d) + sigma·N(0, 1)`` at the distance
    between robot and target (None when either position is unknown).

    ``radio``: a ``hotcold.radio.RadioConfig`` (the paper's table by default); ``seed``: the
    shadowing draws come from ``numpy.random.default_rng(seed)``.
    """

    def __init__(self, positions: PositionProvider, radio=None, seed: int = 0) -> None:
        import numpy as np

        from hotcold.radio import MIN_DISTANCE_M, RadioConfig

        self._positions = positions
        self.radio = radio if radio is not None else RadioConfig()
        self._link = self.radio.link_budget()
        self._min_d = MIN_DISTANCE_M
        self._rng = np.random.default_rng(seed)
        self._lock = threading.Lock()

    def measure(self, thing: str, t: float):
        robot, target = self._positions.positions(thing, t)
        if robot is None or target is None:
            return None, robot, target
        d = max(math.dist(robot, target), self._min_d)
        with self._lock:
            z = float(self._rng.standard_normal())
        rssi = float(self._link.rss_dbm(d)) + self.radio.sigma_db * z
        return round(rssi, 2), robot, target


class ReportedRssi:
    """RSSI reported by a radio adapter per received frame (hardware): the adapter calls
    :meth:`report` when it hands a frame over; a packet takes the newest report of its platform
    made within ``max_age_s`` (None otherwise)."""

    def __init__(self, positions: PositionProvider | None = None, max_age_s: float = 1.0) -> None:
        self._positions = positions
        self._max_age = max_age_s
        self._lock = threading.Lock()
        self._last: dict[str, tuple[float, float]] = {}

    def report(self, thing: str, rssi_dbm: float, t: float) -> None:
        if not math.isfinite(rssi_dbm):
            return
        with self._lock:
            self._last[thing] = (rssi_dbm, t)

    def measure(self, thing: str, t: float):
        robot, target = self._positions.positions(thing, t) if self._positions else (None, None)
        with self._lock:
            last = self._last.get(thing)
        if last is None or abs(t - last[1]) > self._max_age:
            return None, robot, target
        return last[0], robot, target
