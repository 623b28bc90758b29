"""The RSSI of Bluetooth LE advertisements of one sensor platform, through ``bleak``
(``pip install 'hotcold[ble]'``).

Advertisements arrive irregularly (an advertising interval is not the broadcast period,
and scanning hops between channels), and some Bluetooth stacks de-duplicate them (report a
device again only when its data changes). So this source offers **windows by time**: each
broadcast period ``[t0 + j·P, t0 + (j+1)·P)`` (``t0``: the first poll) gives one reading,
the ``reduce`` (mean, median, max or last) of the RSSI of the advertisements of the
``address`` received in it, or a lost reading (``None``) when there was none. A poll returns
the windows that have ended since the one before, stamped at their end, with ``seq = j``.

The scanner runs on an asyncio loop in a thread of its own; the detection callback stamps
each advertisement with the runtime's clock. On Linux (BlueZ), an advertiser whose data
does not change may be reported only once per scan; give it changing data (a counter), or
expect lost windows.
"""

from __future__ import annotations

import asyncio
import statistics
import threading
from collections import deque

from hotcold.errors import HotColdError
from hotcold.runtime.adapters import require
from hotcold.runtime.protocols import Reading, SourceLost

__all__ = ["REDUCERS", "BleSource", "windows"]

REDUCERS = {
    "mean": statistics.fmean,
    "median": statistics.median,
    "max": max,
    "last": lambda values: values[-1],
}
#: advertisements kept between two polls
QUEUE_LIMIT = 10_000


def windows(events, t0: float, period_s: float, first: int, last: int, reduce) -> list[Reading]:
    """Windows ``first .. last-1`` of ``(time, rssi)`` events: one reading each (module
    docstring)."""
    out = []
    for j in range(first, last):
        lo = t0 + j * period_s
        hi = lo + period_s
        values = [v for t, v in events if lo <= t < hi]
        out.append(Reading(hi, float(reduce(values)) if values else None, j))
    return out


class BleSource:
    """``RssiSource`` over the advertisements of the BLE device ``address``."""

    def __init__(
        self,
        address: str,
        *,
        clock,
        period_s: float = 0.5,
        reduce: str = "mean",
        start_timeout_s: float = 10.0,
    ) -> None:
        if not isinstance(address, str) or not address.strip():
            raise HotColdError("ble: a device address is required, e.g. ble:AA:BB:CC:DD:EE:FF")
        if reduce not in REDUCERS:
            raise HotColdError(f"ble: reduce must be one of {', '.join(REDUCERS)}, got {reduce!r}")
        if not period_s > 0:
            raise HotColdError(f"ble: period must be positive, got {period_s!r}")
        bleak = require("bleak", "ble", "--rssi ble")
        self.address = address.strip().upper()
        self.clock = clock
        self.period_s = period_s
        self._reduce = REDUCERS[reduce]
        self._events: deque[tuple[float, float]] = deque(maxlen=QUEUE_LIMIT)
        self._lock = threading.Lock()
        self._t0: float | None = None
        self._next = 0  # the next window to deliver
        self._error: BaseException | None = None
        self._stop = threading.Event()
        self._started = threading.Event()
        self._scanner_class = bleak.BleakScanner
        self._thread = threading.Thread(target=self._run, name="hotcold-ble", daemon=True)
        self._thread.start()
        if not self._started.wait(start_timeout_s) or self._error is not None:
            self._stop.set()
            why = (
                "timed out"
                if self._error is None
                else (f"{type(self._error).__name__}: {self._error}")
            )
            raise HotColdError(
                f"ble: cannot start scanning for {self.address} ({why}); is Bluetooth on "
                "and the adapter present?"
            )
        self.closed = False

    def _on_advertisement(self, device, advertisement_data) -> None:
        if str(getattr(device, "address", "")).upper() != self.address:
            return
        rssi = getattr(advertisement_data, "rssi", None)
        if isinstance(rssi, bool) or not isinstance(rssi, (int, float)):
            return
        with self._lock:
            self._events.append((self.clock.now(), float(rssi)))

    def _run(self) -> None:
        try:
            asyncio.run(self._scan())
        except BaseException as exc:  # noqa: BLE001 - reported to the poller
            self._error = exc
            self._started.set()

    async def _scan(self) -> None:
        scanner = self._scanner_class(detection_callback=self._on_advertisement)
        await scanner.start()
        self._started.set()
        try:
            while not self._stop.is_set():
                await asyncio.sleep(0.05)
        finally:
            await scanner.stop()

    def poll(self, now_s: float) -> list[Reading]:
        if self.closed:
            raise SourceLost(f"ble {self.address}: closed")
        if self._error is not None:
            raise SourceLost(f"ble {self.address}: {type(self._error).__name__}: {self._error}")
        if self._t0 is None:
            self._t0 = now_s
        last = int((now_s - self._t0) / self.period_s + 1e-9)  # windows ended by now
        if last <= self._next:
            return []
        with self._lock:
            events = list(self._events)
            cutoff = self._t0 + last * self.period_s
            while self._events and self._events[0][0] < cutoff:
                self._events.popleft()
        out = windows(events, self._t0, self.period_s, self._next, last, self._reduce)
        self._next = last
        return out

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        self._stop.set()
        self._thread.join(timeout=5.0)
