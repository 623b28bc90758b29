"""The RSSI of IEEE 802.15.4 frames received by a Digi XBee module (the testbed's radio),
through the ``digi-xbee`` library (``pip install 'hotcold[xbee]'``).

The module must be in API mode with the 802.15.4 firmware: every received frame is an RX
(Receive) 64-bit or 16-bit packet (``digi.xbee.packets.raw.RX64Packet`` /
``RX16Packet``) whose RSSI byte holds the received power as ``-dBm``. The library delivers
packets on its own reader thread; this source stamps each with the runtime's clock and
queues it, and ``poll`` hands the queue over. Packets of other types (and frames whose
RSSI is not known) are counted in ``ignored`` and not passed on. ``sender`` (a 64-bit
address as hex text) keeps only the frames of one sensor platform.
"""

from __future__ import annotations

import contextlib
import threading
from collections import deque

from hotcold.errors import HotColdError
from hotcold.runtime.adapters import require
from hotcold.runtime.protocols import Reading, SourceLost

__all__ = ["XBeeSource"]

#: how many received frames are kept between two polls (about 8 min of broadcasts)
QUEUE_LIMIT = 1000


class XBeeSource:
    """``RssiSource`` over an XBee on a serial ``port``."""

    def __init__(
        self, port: str, *, clock, baud_rate: int = 9600, sender: str | None = None
    ) -> None:
        if not isinstance(port, str) or not port.strip():
            raise HotColdError("xbee: a serial port is required, e.g. xbee:/dev/ttyUSB0")
        if isinstance(baud_rate, bool) or not isinstance(baud_rate, int) or baud_rate <= 0:
            raise HotColdError(f"xbee: baud rate must be a positive integer, got {baud_rate!r}")
        devices = require("digi.xbee.devices", "xbee", "--rssi xbee")
        raw = require("digi.xbee.packets.raw", "xbee", "--rssi xbee")
        self._rx_types = tuple(
            t for t in (getattr(raw, "RX64Packet", None), getattr(raw, "RX16Packet", None)) if t
        )
        self.port = port
        self.clock = clock
        self.sender = sender.upper() if sender else None
        self.ignored = 0
        self.dropped = 0
        self._queue: deque[Reading] = deque()
        self._lock = threading.Lock()
        try:
            self.device = devices.XBeeDevice(port, baud_rate)
            self.device.open()
        except Exception as exc:  # noqa: BLE001 - serial and library errors alike
            raise HotColdError(
                f"xbee: cannot open the XBee on {port} at {baud_rate} Bd "
                f"({type(exc).__name__}: {exc}); is it plugged in, in API mode, and the "
                "port right?"
            ) from None
        self.device.add_packet_received_callback(self._on_packet)
        self.closed = False

    def _on_packet(self, packet, *_sender) -> None:
        """The library's callback (its reader thread): queue the frame's RSSI."""
        if not isinstance(packet, self._rx_types):
            self.ignored += 1
            return
        rssi = getattr(packet, "rssi", None)
        if isinstance(rssi, bool) or not isinstance(rssi, (int, float)):
            self.ignored += 1
            return
        if self.sender is not None:
            addr = getattr(packet, "x64bit_source_addr", None)
            if addr is None:
                addr = getattr(packet, "x16bit_source_addr", None)
            if addr is None or str(addr).upper() != self.sender:
                self.ignored += 1
                return
        reading = Reading(self.clock.now(), -abs(float(rssi)))
        with self._lock:
            if len(self._queue) >= QUEUE_LIMIT:
                self._queue.popleft()
                self.dropped += 1
            self._queue.append(reading)

    def poll(self, now_s: float) -> list[Reading]:
        if self.closed:
            raise SourceLost(f"xbee on {self.port}: closed")
        try:
            is_open = self.device.is_open()
        except Exception as exc:  # noqa: BLE001
            raise SourceLost(f"xbee on {self.port}: {type(exc).__name__}: {exc}") from None
        with self._lock:
            out = list(self._queue)
            self._queue.clear()
        if not is_open and not out:
            raise SourceLost(f"xbee on {self.port}: the device is no longer open")
        return out

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        # a library version without it closes the device anyway
        with contextlib.suppress(Exception):
            self.device.del_packet_received_callback(self._on_packet)
        if self.device.is_open():
            self.device.close()
