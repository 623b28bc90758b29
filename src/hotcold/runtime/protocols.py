"""The interfaces between the robot runtime and the world: an RSSI source, a drive, the two
ultrasonic range sensors and a clock.

Every adapter (simulated, replayed, or hardware: XBee, BLE, EV3, the sensor node) implements
one of these protocols; the loop sees nothing else. Units: seconds on the runtime's clock,
metres, radians (counter-clockwise positive, so a positive rotation is to the left), dBm.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from hotcold.errors import HotColdError

__all__ = ["Clock", "Drive", "Odometry", "RangeSensors", "Reading", "RssiSource", "SourceLost"]


class SourceLost(HotColdError):
    """The RSSI source is gone for good (device unplugged, file ended, node unreachable).

    A ``HotColdError`` (so an ``Exception``), as every error of the package."""


@dataclass(frozen=True)
class Reading:
    """One received broadcast, or the record that one was expected and not received."""

    time_s: float  # when it was received, on the runtime's clock
    rssi_dbm: float | None  # None: the packet was lost
    seq: int | None = None  # the sender's sequence number, where the source knows it


@runtime_checkable
class RssiSource(Protocol):
    def poll(self, now_s: float) -> list[Reading]:
        """The readings received since the last poll, oldest first (empty when none).
        Raises ``SourceLost`` when the source is gone."""
        ...

    def close(self) -> None: ...


@runtime_checkable
class Drive(Protocol):
    def forward(self, speed_mps: float) -> None:
        """Drive straight on at ``speed_mps`` until told otherwise."""
        ...

    def rotate(self, angle_rad: float) -> None:
        """Stop, rotate in place by ``angle_rad`` (+: left), then stand."""
        ...

    def reverse(self, distance_m: float) -> None:
        """Stop, then back up ``distance_m`` in a straight line, then stand."""
        ...

    def stop(self) -> None: ...

    def busy(self) -> bool:
        """Whether a rotation or a reversal is still in progress."""
        ...

    def close(self) -> None: ...


@runtime_checkable
class Odometry(Protocol):
    def pose(self):  # -> hotcold.policies.controller.Pose | None
        """The robot's pose as its odometry knows it (None where the drive cannot tell);
        the policies that need a pose (trilateration) read it."""
        ...


@runtime_checkable
class RangeSensors(Protocol):
    def ranges(self) -> tuple[float, float]:
        """The left and right ultrasonic ranges [m]; NaN where a sensor has no echo."""
        ...


@runtime_checkable
class Clock(Protocol):
    def now(self) -> float:
        """Seconds, monotonic."""
        ...

    def sleep_until(self, t_s: float) -> None:
        """Return at time ``t_s`` (a simulated clock advances to it at once)."""
        ...
