"""An RSSI source that plays back a CSV log (the one ``hotcold follow --log`` writes).

The file needs the columns ``time_s`` and ``rssi_dbm``; ``received_s`` (when the loop
received the reading), ``seq`` and ``event`` are used where present. Rows whose ``event`` is
no reading (``missing``, ``avoid``, ``stop``) are skipped: a period in which nothing
arrived is replayed as a period in which nothing arrives. A row is delivered at the first
poll at or after its ``received_s`` (else its ``time_s``), counted from the first poll;
its time stamp is ``time_s`` on the same origin. Values are passed on as they were
logged, rejected ones included, so the loop rejects them again for the same reason; an
empty ``rssi_dbm`` is a lost packet. After the last row the source is lost
(``SourceLost``): the replay has ended.

The whole file is read and checked when the source is made: a missing column or a field
that is not a number (where a number belongs) is a ``ReadingError`` naming the line.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from hotcold.errors import ReadingError
from hotcold.runtime.protocols import Reading, SourceLost

__all__ = ["ReplaySource"]

READING_EVENTS = ("ok", "lost", "rejected", "")
_EPS = 1e-9


def _float(text: str, name: str, where: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ReadingError(f"{where}: {name} {text!r} is not a number") from None


class ReplaySource:
    """Plays back the readings of a CSV log file (``RssiSource``)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            with self.path.open(newline="", encoding="utf-8") as f:
                reader = csv.DictReader(f)
                fields = reader.fieldnames or []
                missing = [c for c in ("time_s", "rssi_dbm") if c not in fields]
                if missing:
                    raise ReadingError(
                        f"replay {self.path}: missing column(s) {', '.join(missing)} "
                        f"(found: {', '.join(fields) or 'none'})"
                    )
                self._rows = [
                    r for r in (self._parse(row, i + 2) for i, row in enumerate(reader)) if r
                ]
        except OSError as exc:
            why = exc.strerror or exc
            raise ReadingError(f"replay {self.path}: cannot read it ({why})") from None
        except UnicodeDecodeError as exc:
            raise ReadingError(f"replay {self.path}: not a text file ({exc.reason})") from None
        except csv.Error as exc:
            raise ReadingError(f"replay {self.path}: not a CSV file ({exc})") from None
        self._next = 0
        self._origin: float | None = None
        self.closed = False

    def _parse(self, row: dict, line: int) -> tuple[float, Reading] | None:
        where = f"replay {self.path} line {line}"
        event = (row.get("event") or "").strip()
        if event not in READING_EVENTS:
            return None
        t = _float((row.get("time_s") or "").strip() or "nan", "time_s", where)
        received_text = (row.get("received_s") or "").strip()
        received = _float(received_text, "received_s", where) if received_text else t
        if not math.isfinite(received):
            raise ReadingError(f"{where}: no finite received_s or time_s to replay it at")
        seq_text = (row.get("seq") or "").strip()
        seq: int | None = None
        if seq_text:
            try:
                seq = int(seq_text)
            except ValueError:
                raise ReadingError(f"{where}: seq {seq_text!r} is not an integer") from None
        text = (row.get("rssi_dbm") or "").strip()
        rssi: float | str | None
        if text == "":
            rssi = None
        else:
            try:
                rssi = float(text)
            except ValueError:
                if event != "rejected":
                    raise ReadingError(f"{where}: rssi_dbm {text!r} is not a number") from None
                rssi = text  # a rejected value as it was received: rejected again
        return received, Reading(t, rssi, seq)  # type: ignore[arg-type]

    def __len__(self) -> int:
        return len(self._rows)

    def poll(self, now_s: float) -> list[Reading]:
        if self.closed:
            raise SourceLost(f"replay {self.path}: closed")
        if self._origin is None:
            self._origin = now_s
        if self._next >= len(self._rows):
            raise SourceLost(f"replay {self.path} ended after {len(self._rows)} readings")
        elapsed = now_s - self._origin
        out = []
        while self._next < len(self._rows) and self._rows[self._next][0] <= elapsed + _EPS:
            _, r = self._rows[self._next]
            out.append(Reading(self._origin + r.time_s, r.rssi_dbm, r.seq))
            self._next += 1
        return out

    def close(self) -> None:
        self.closed = True
