"""The sensor platform (the person's device): generated vitals, one signed packet every 0.5 s
over UDP (standing in for the 802.15.4 broadcast of the prototype's XBee module).

``seq`` starts at the Unix time in milliseconds, so it keeps increasing when the platform
restarts (``packet``); the packet's time is the platform's clock (Unix seconds).
"""

from __future__ import annotations

import contextlib
import ipaddress
import socket
import threading
import time

from hotcold.errors import ConfigError
from hotcold.iot import packet as pk
from hotcold.iot.vitals import Event, VitalsGenerator

__all__ = ["SensorPlatform", "run_platform", "source_address"]

INTERVAL_S = 0.5  # the prototype's broadcast period [s]


def source_address(dest_host: str) -> str:
    """The local address a platform sends to ``dest_host`` from: loopback for a loopback
    destination (nothing of the platform is then reachable from beyond this machine), else
    the address of the interface the kernel routes ``dest_host`` through (found with a
    connected UDP socket, which sends nothing)."""
    family = socket.AF_INET6 if ":" in dest_host else socket.AF_INET
    loopback = False
    with contextlib.suppress(ValueError):  # a host name: routed like any other
        loopback = ipaddress.ip_address(dest_host).is_loopback
    if loopback:
        return "::1" if family == socket.AF_INET6 else "127.0.0.1"
    with socket.socket(family, socket.SOCK_DGRAM) as probe:
        try:
            probe.connect((dest_host, 9))
        except OSError as exc:
            raise ConfigError(f"--to: no route to {dest_host}: {exc.strerror or exc}") from None
        return probe.getsockname()[0]


class SensorPlatform:
    """Makes the platform's datagrams; no I/O (see :func:`run_platform`)."""

    def __init__(
        self,
        platform_id: str,
        key: bytes,
        *,
        seed: int = 0,
        events: list[Event] | None = None,
        seq_start: int | None = None,
    ) -> None:
        self.platform_id = platform_id
        self.key = key
        self.vitals = VitalsGenerator(seed, events)
        self.seq = int(time.time() * 1000) if seq_start is None else int(seq_start)
        self._t0: float | None = None

    def next_datagram(self, now: float | None = None) -> tuple[pk.Packet, bytes]:
        """The next packet at Unix time ``now`` and its signed datagram."""
        now = time.time() if now is None else now
        if self._t0 is None:
            self._t0 = now
        readings = self.vitals.sample(max(now - self._t0, self.vitals._t))
        p = pk.Packet(self.platform_id, self.seq, now, readings)
        self.seq += 1
        return p, pk.encode(p, self.key)


def run_platform(
    platform: SensorPlatform,
    dest: tuple[str, int],
    *,
    interval_s: float = INTERVAL_S,
    count: int | None = None,
    duration_s: float | None = None,
    stop: threading.Event | None = None,
    on_send=None,
    bind: str | None = None,
) -> int:
    """Broadcast ``platform``'s packets to ``dest`` every ``interval_s`` on an absolute
    schedule (no drift) until ``count`` packets, ``duration_s`` or ``stop``; returns the number
    sent. ``on_send(packet)`` is called after each send. The sending socket is bound to
    ``bind`` (default: :func:`source_address` of ``dest``), never left to the OS's wildcard."""
    if count is None and duration_s is None and stop is None:
        raise ValueError("give count, duration_s or stop: the broadcast must end")
    family = socket.AF_INET6 if ":" in dest[0] else socket.AF_INET
    sent = 0
    with socket.socket(family, socket.SOCK_DGRAM) as sock:
        local = source_address(dest[0]) if bind is None else bind
        try:
            sock.bind((local, 0))
        except OSError as exc:
            raise ConfigError(f"--bind: cannot send from {local}: {exc.strerror or exc}") from None
        start = time.monotonic()
        while count is None or sent < count:
            if stop is not None and stop.is_set():
                break
            due = start + sent * interval_s
            if duration_s is not None and due - start >= duration_s:
                break
            delay = due - time.monotonic()
            if delay > 0:
                if stop is not None:
                    if stop.wait(delay):
                        break
                else:
                    time.sleep(delay)
            p, datagram = platform.next_datagram()
            # no route / refused: a broadcast has no receiver to wait for
            with contextlib.suppress(OSError):
                sock.sendto(datagram, dest)
            sent += 1
            if on_send is not None:
                on_send(p)
    return sent
