"""The runtime's CSV log: one row per reading and per event, written as the run goes.

Columns (``COLUMNS``), times in seconds since the start of the run:

``received_s``   when the loop received it (the broadcast period's tick)
``time_s``       the reading's own time stamp (NaN for rows that are no reading)
``seq``          the sender's sequence number, where known
``rssi_dbm``     the reading as received (empty: a lost packet; a rejected value as it was)
``event``        ``ok`` (a valid reading), ``lost`` (a lost packet), ``missing`` (nothing
                 acceptable arrived in the period: fed as a lost reading), ``rejected``,
                 ``avoid`` (an avoidance manoeuvre), ``stop`` (the end of the run)
``reason``       why a reading was rejected, why the run stopped, what the rangers saw
``turning``      a rotation or manoeuvre was in progress as the reading arrived (0/1)
``move``, ``turn_rad``, ``heading_rad``, ``halted``, ``indication``, ``window``,
``window_dbm``   the controller's decision (``hotcold.policies.Decision``)
``x_m``, ``y_m``, ``pose_heading_rad``   the odometry's pose, where there is one
``distance_m``   the true distance, where known (a simulated world)

Each row is flushed as it is written, so a run that is interrupted keeps its log. The
replay source (``hotcold.runtime.adapters.replay``) reads the ``ok``, ``lost`` and
``rejected`` rows back and delivers them at their ``received_s``.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hotcold.errors import HotColdError

__all__ = ["COLUMNS", "ReadingLog", "Row"]

COLUMNS = (
    "received_s",
    "time_s",
    "seq",
    "rssi_dbm",
    "event",
    "reason",
    "turning",
    "move",
    "turn_rad",
    "heading_rad",
    "halted",
    "indication",
    "window",
    "window_dbm",
    "x_m",
    "y_m",
    "pose_heading_rad",
    "distance_m",
)


@dataclass(frozen=True)
class Row:
    """One row of the log (see the module docstring)."""

    received_s: float
    event: str
    time_s: float = math.nan
    seq: int | None = None
    rssi: Any = None
    reason: str = ""
    turning: bool | None = None
    decision: Any = None  # hotcold.policies.Decision
    pose: Any = None  # hotcold.policies.Pose
    distance_m: float | None = None
    turn_rad: float | None = None  # an avoidance manoeuvre's turn


def _num(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return repr(v)
    return str(v)


class ReadingLog:
    """A CSV log being written (``COLUMNS``); ``close()`` when done."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            self._file = self.path.open("w", newline="", encoding="utf-8")
        except OSError as exc:
            why = exc.strerror or exc
            raise HotColdError(f"log {self.path}: cannot write it ({why})") from None
        self._writer = csv.writer(self._file)
        self._writer.writerow(COLUMNS)
        self._file.flush()
        self.rows = 0

    def write(self, row: Row) -> None:
        if self._file.closed:
            return
        d = row.decision
        p = row.pose
        rssi = row.rssi
        self._writer.writerow(
            [
                _num(row.received_s),
                _num(row.time_s),
                _num(row.seq),
                _num(rssi) if isinstance(rssi, (int, float)) or rssi is None else str(rssi),
                row.event,
                row.reason,
                _num(row.turning),
                _num(None if d is None else d.move),
                _num(row.turn_rad if d is None else d.turn),
                _num(None if d is None else d.heading),
                _num(None if d is None else d.halted),
                "" if d is None or d.indication is None else d.indication,
                "" if d is None or d.window is None else d.window,
                _num(None if d is None else d.window_dbm),
                _num(None if p is None else p.x),
                _num(None if p is None else p.y),
                _num(None if p is None else p.heading),
                _num(row.distance_m),
            ]
        )
        self._file.flush()
        self.rows += 1

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> ReadingLog:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
