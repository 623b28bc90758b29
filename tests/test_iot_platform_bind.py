"""The platform's sending socket stays on loopback (issue 18, items 1 and 10): bound to
127.0.0.1 when it sends to a loopback node, to ``--bind`` when given, never to 0.0.0.0."""

from __future__ import annotations

import socket
import sys
import threading
from pathlib import Path

import pytest

from hotcold.iot.platform import SensorPlatform, run_platform, source_address
from iot_helpers import KEY1


def local_addresses_of_port(port: int) -> list[str]:
    """The local IPv4 addresses of the UDP sockets bound to ``port`` (/proc/net/udp)."""
    out = []
    for line in Path("/proc/net/udp").read_text().splitlines()[1:]:
        hexip, _, hexport = line.split()[1].partition(":")
        if int(hexport, 16) == port:
            out.append(socket.inet_ntoa(bytes.fromhex(hexip)[::-1]))
    return out


def first_source(bind: str | None) -> tuple[tuple[str, int], list[str]]:
    """Run a platform to a loopback receiver; the first datagram's source address, and the
    addresses its sending socket is bound to while it still runs."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as rx:
        rx.bind(("127.0.0.1", 0))
        rx.settimeout(10)
        stop = threading.Event()
        platform = SensorPlatform("P1", KEY1)
        options = {"stop": stop, "interval_s": 0.05, "bind": bind}
        sender = threading.Thread(
            target=run_platform, args=(platform, rx.getsockname()), kwargs=options
        )
        sender.start()
        try:
            _, source = rx.recvfrom(2048)
            bound = local_addresses_of_port(source[1]) if sys.platform == "linux" else []
        finally:
            stop.set()
            sender.join(10)
    return source, bound


@pytest.mark.skipif(sys.platform != "linux", reason="reads the bound address in /proc/net/udp")
def test_a_platform_sending_to_loopback_binds_loopback() -> None:
    source, bound = first_source(None)
    assert source[0] == "127.0.0.1"
    assert bound == ["127.0.0.1"]  # before: 0.0.0.0, open to datagrams from the network


@pytest.mark.skipif(sys.platform != "linux", reason="127.0.0.2 is a loopback address on Linux")
def test_a_platform_sends_from_the_address_it_is_told_to_bind() -> None:
    source, bound = first_source("127.0.0.2")
    assert source[0] == "127.0.0.2"
    assert bound == ["127.0.0.2"]


def test_the_source_address_of_a_destination() -> None:
    assert source_address("127.0.0.1") == "127.0.0.1"
    assert source_address("127.1.2.3") == "127.0.0.1"
    assert source_address("::1") == "::1"
